"""The Rayleigh-Taylor instability (``&run scene = 'rayleigh_taylor'``, group
``&rayleigh_taylor``; paper I's 2D test, set up after Abel 2011 and Frontiere et al. 2017).

Heavy gas over light in a uniform field g along -y, periodic in x, between two layers of
frozen particles (the walls; :class:`pysph_iad.physics.terms.external.Frozen`), hydrostatic pressure,
a smoothed interface and a seeded single mode. The scene adds the terms ``UniformGravity`` and
``Frozen``, records the mode amplitude every step and fits its growth rate against
sqrt(A k g) and the smoothed interface's incompressible rate. Implementation: :mod:`.box`.
"""
from __future__ import annotations

from pysph_iad.scenes.base import lazy_attributes, register_scene
from pysph_iad.scenes.growth_scene import GrowthScene
from pysph_iad.scenes.rayleigh_taylor.params import RayleighTaylorParams


class RayleighTaylor(GrowthScene):
    """A seeded heavy-over-light interface in uniform gravity, frozen walls."""

    name = "rayleigh_taylor"
    label = "Rayleigh-Taylor"
    periodic_y = False
    implementation = "pysph_iad.scenes.rayleigh_taylor.box"
    params = RayleighTaylorParams
    fields = ("frozen",)
    monitor_columns = ("amplitude", "e_kin_y", "work")

    def cross_check_more(self, cfg):
        out = []
        d, p = cfg.domain, cfg.scene
        if cfg.gravity.enabled:
            out.append(("gravity", "enabled", "the box has a uniform field (&rayleigh_taylor g), "
                        "not self-gravity"))
        if cfg.timestep.individual:
            out.append(("timestep", "individual", "the frozen walls and the external field need "
                        "global time steps"))
        height = d.box_hi[1] - d.box_lo[1]
        if p.g * p.rho_heavy * 0.75 * height >= p.p_interface:
            out.append(("rayleigh_taylor", "p_interface", "too small: the hydrostatic pressure "
                        "would reach 0 in the upper wall"))
        return out


__getattr__ = lazy_attributes(__name__, RayleighTaylor.implementation)

SCENE = register_scene(RayleighTaylor())
