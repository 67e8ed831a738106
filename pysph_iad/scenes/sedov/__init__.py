"""The Sedov-Taylor blast wave (``&run scene = 'sedov'``, group ``&sedov``).

:data:`SCENE` is the registered scene; its implementation (set-up, the exact similarity
solution, the L1 and shock-radius errors) is :mod:`pysph_iad.scenes.sedov.blast`, imported when
a method runs. Its functions are reachable here too (``pysph_iad.scenes.sedov.measure``).
"""
from __future__ import annotations

import importlib
from pathlib import Path

from pysph_iad.scenes.base import Metric, Scene, register_scene
from pysph_iad.scenes.sedov.params import SedovParams

_IMPL = "pysph_iad.scenes.sedov.blast"


class Sedov(Scene):
    """A point explosion in a uniform, cold medium, against the similarity solution."""

    name = "sedov"
    params = SedovParams
    metrics = (Metric("l1_density", "L1", "{:.4f}", legend="L1 {:.3f}"),
               Metric("shock_radius_error", "shock radius error", "{:.2%}"))

    def setup(self, cfg, outdir: Path | None = None):
        return _impl().setup(cfg, outdir)

    def measure(self, cfg, state):
        return _impl().measure(cfg, state)

    def report(self, cfg, state, outdir: Path):
        return _impl().report(cfg, state, outdir)

    def exact(self, cfg, t: float):
        return _impl().exact(cfg, t)


def _impl():
    return importlib.import_module(_IMPL)


def __getattr__(name: str):
    """setup, measure, report, exact, ... of the implementation, on first use."""
    if name.startswith("__"):
        raise AttributeError(name)
    try:
        return getattr(_impl(), name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


SCENE = register_scene(Sedov())
