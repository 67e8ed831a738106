"""The thermal wave (``&run scene = 'thermal_wave'``, group ``&thermal_wave``; the paper's
section 4, eq. 26).

:data:`SCENE` is the registered scene; its implementation (lattice set-up, masses for a
uniform density, eq. 26, the L2 error) is :mod:`pysph_iad.scenes.thermal_wave.wave`, imported
when a method runs. Its functions are reachable here too
(``pysph_iad.scenes.thermal_wave.uniform_density_masses``).
"""
from __future__ import annotations

from pysph_iad.scenes.base import Metric, ModuleScene, lazy_attributes, register_scene
from pysph_iad.scenes.thermal_wave.params import ThermalWaveParams


class ThermalWave(ModuleScene):
    """A spherical thermal wave through particles at rest, against eq. 26."""

    name = "thermal_wave"
    implementation = "pysph_iad.scenes.thermal_wave.wave"
    params = ThermalWaveParams
    metrics = (Metric("l2", "L2", "{:.4f}", legend="L2 {:.3f}"),
               Metric("linf", "max error", "{:.2%}"))
    profile = "specific internal energy"

    def cross_check(self, cfg):
        if cfg.domain.ndim != 3:
            return [("domain", "ndim", "the thermal_wave scene is 3D (eq. 26 with d = 3): set "
                     "ndim = 3")]
        return []


__getattr__ = lazy_attributes(__name__, ThermalWave.implementation)

SCENE = register_scene(ThermalWave())
