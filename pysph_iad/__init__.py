"""pysph_iad: SPH for astrophysics with standard and IAD0 gradients (OpenMP Fortran via f2py).

The compiled kernels as a library on your own numpy arrays: :mod:`pysph_iad.lib`
(``from pysph_iad import lib``: ``lib.neighbours``, ``lib.density``, ``lib.gradient``,
``lib.divergence``, ``lib.curl``, ``lib.hydro_forces``, ``lib.gravity``, ``lib.Particles``).
It is imported on first access, so ``import pysph_iad`` stays light (no extension, no numpy).
"""
from __future__ import annotations

from typing import Any

__version__ = "0.1.0"
__all__ = ["lib", "Particles"]


def __getattr__(name: str) -> Any:
    # ``lib.neighbours`` and ``lib.gravity`` share their names with the submodules
    # pysph_iad.neighbours and pysph_iad.gravity, so only the module and Particles are
    # exported here: the functions are reached as lib.<name>.
    if name in __all__:
        import importlib

        mod = importlib.import_module("pysph_iad.lib")
        return mod if name == "lib" else getattr(mod, name)
    raise AttributeError(f"module 'pysph_iad' has no attribute {name!r}")
