"""pysph_iad: SPH for astrophysics with standard and IAD0 gradients (OpenMP Fortran via f2py).

The package is layered; each subpackage imports only those below it (the contract is in
pyproject.toml, checked by ``lint-imports``), from the top:

``cli`` > ``studies`` > ``run`` > ``analysis`` > ``scenes`` > ``timestepping`` > ``parallel`` >
``physics`` > ``io`` > ``config`` > ``geometry`` > ``reference`` > ``core``.

The compiled kernels as a library on your own numpy arrays: :mod:`pysph_iad.lib`
(``from pysph_iad import lib``: ``lib.neighbours``, ``lib.density``, ``lib.gradient``,
``lib.divergence``, ``lib.curl``, ``lib.hydro_forces``, ``lib.gravity``, ``lib.Particles``), the
face of the package that nothing inside it imports. ``import pysph_iad`` stays light (no
extension, no numpy).
"""
from __future__ import annotations

from typing import Any

from pysph_iad.core.version import __version__

__all__ = ["__version__", "lib", "Particles"]


def __getattr__(name: str) -> Any:
    # ``pysph_iad.lib`` and ``pysph_iad.Particles`` without importing the library first (it
    # loads the extension and numpy, so it is imported on first access only)
    if name in ("lib", "Particles"):
        import importlib

        mod = importlib.import_module("pysph_iad.lib")
        return mod if name == "lib" else mod.Particles
    raise AttributeError(f"module 'pysph_iad' has no attribute {name!r}")
