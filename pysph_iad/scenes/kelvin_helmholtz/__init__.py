"""The Kelvin-Helmholtz shear layer (``&run scene = 'kelvin_helmholtz'``, group
``&kelvin_helmholtz``; paper I's 2D test, set up as McNally, Lyra & Passy 2012).

A periodic 2D box: a band of density rho2 (1/4 < y < 3/4) moving at v2 in gas of rho1 moving
at v1, both layers smoothed over delta, uniform pressure, a seeded mode v_y = A sin(k x). The
scene records the mode amplitude every step (``scene_diagnostics.csv``) and at t_end fits its
growth rate, against the sharp-layer rate and the smoothed profile's incompressible rate
(:mod:`pysph_iad.reference.linear_modes`). Implementation: :mod:`.shear`.
"""
from __future__ import annotations

from pysph_iad.scenes.base import lazy_attributes, register_scene
from pysph_iad.scenes.growth_scene import GrowthScene
from pysph_iad.scenes.kelvin_helmholtz.params import KelvinHelmholtzParams


class KelvinHelmholtz(GrowthScene):
    """A seeded shear layer of density ratio rho2/rho1 in a periodic box."""

    name = "kelvin_helmholtz"
    label = "Kelvin-Helmholtz"
    implementation = "pysph_iad.scenes.kelvin_helmholtz.shear"
    params = KelvinHelmholtzParams
    monitor_columns = ("amplitude", "e_kin_y")


__getattr__ = lazy_attributes(__name__, KelvinHelmholtz.implementation)

SCENE = register_scene(KelvinHelmholtz())
