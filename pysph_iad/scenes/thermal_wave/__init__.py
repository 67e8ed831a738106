"""The thermal wave (``&run scene = 'thermal_wave'``, group ``&thermal_wave``; the paper's
section 4, eq. 26).

:data:`SCENE` is the registered scene; its implementation (lattice set-up, masses for a
uniform density, eq. 26, the L2 error) is :mod:`pysph_iad.scenes.thermal_wave.wave`, imported
when a method runs. Its functions are reachable here too
(``pysph_iad.scenes.thermal_wave.uniform_density_masses``).
"""
from __future__ import annotations

import importlib
from pathlib import Path

from pysph_iad.scenes.base import Metric, Scene, register_scene
from pysph_iad.scenes.thermal_wave.params import ThermalWaveParams

_IMPL = "pysph_iad.scenes.thermal_wave.wave"


class ThermalWave(Scene):
    """A spherical thermal wave through particles at rest, against eq. 26."""

    name = "thermal_wave"
    params = ThermalWaveParams
    metrics = (Metric("l2", "L2", "{:.4f}", legend="L2 {:.3f}"),
               Metric("linf", "max error", "{:.2%}"))
    profile = "specific internal energy"

    def cross_check(self, cfg):
        if cfg.domain.ndim != 3:
            return [("domain", "ndim", "the thermal_wave scene is 3D (eq. 26 with d = 3): set "
                     "ndim = 3")]
        return []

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
    """setup, measure, u_exact, uniform_density_masses, ... of the implementation, on first use."""
    if name.startswith("__"):
        raise AttributeError(name)
    try:
        return getattr(_impl(), name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


SCENE = register_scene(ThermalWave())
