"""The Sedov-Taylor blast wave (``&run scene = 'sedov'``, group ``&sedov``).

:data:`SCENE` is the registered scene; its implementation (set-up, the exact similarity
solution, the L1 and shock-radius errors) is :mod:`pysph_iad.scenes.sedov.blast`, imported when
a method runs. Its functions are reachable here too (``pysph_iad.scenes.sedov.measure``).
"""
from __future__ import annotations

from pysph_iad.scenes.base import Metric, ModuleScene, lazy_attributes, register_scene
from pysph_iad.scenes.sedov.params import SedovParams

#: the &timestep of the README's Sedov method tables, the method tests and the studies that
#: compare schemes (``accuracy-study``, ``benchmarks/method_table.py``): global steps with the
#: per-particle criterion at courant 0.2, which hold the time integration fixed and exactly
#: conservative while the spatial method varies. The shipped ``inputs/sedov.nml`` runs block
#: steps at the per-pair criterion instead (docs "Performance": "Time to solution").
GLOBAL_STEPS = {"courant": 0.2, "force": 0.25, "energy": 0.3, "signal": "particle",
                "individual": False}


class Sedov(ModuleScene):
    """A point explosion in a uniform, cold medium, against the similarity solution."""

    name = "sedov"
    implementation = "pysph_iad.scenes.sedov.blast"
    params = SedovParams
    metrics = (Metric("l1_density", "L1", "{:.4f}", legend="L1 {:.3f}"),
               Metric("shock_radius_error", "shock radius error", "{:.2%}"))


__getattr__ = lazy_attributes(__name__, Sedov.implementation)

SCENE = register_scene(Sedov())
