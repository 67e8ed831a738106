"""The Kelvin-Helmholtz shear layer (``&run scene = 'kelvin_helmholtz'``, group
``&kelvin_helmholtz``; paper I's 2D test, set up as McNally, Lyra & Passy 2012).

A periodic 2D box: a band of density rho2 (1/4 < y < 3/4) moving at v2 in gas of rho1 moving
at v1, both layers smoothed over delta, uniform pressure, a seeded mode v_y = A sin(k x). The
scene records the mode amplitude every step (``scene_diagnostics.csv``) and at t_end fits its
growth rate, against the sharp-layer rate and the smoothed profile's incompressible rate
(:mod:`pysph_iad.reference.linear_modes`). Implementation: :mod:`.shear`.
"""
from __future__ import annotations

from pysph_iad.scenes.base import Metric, ModuleScene, lazy_attributes, register_scene
from pysph_iad.scenes.kelvin_helmholtz.params import KelvinHelmholtzParams


class KelvinHelmholtz(ModuleScene):
    """A seeded shear layer of density ratio rho2/rho1 in a periodic box."""

    name = "kelvin_helmholtz"
    implementation = "pysph_iad.scenes.kelvin_helmholtz.shear"
    params = KelvinHelmholtzParams
    monitor_columns = ("amplitude", "e_kin_y")
    metrics = (Metric("amplitude", "mode amplitude", "{:.4g}"),
               Metric("rate", "growth rate", "{:.3f}", legend="sigma {:.2f}"),
               Metric("rate_over_smooth", "rate / linear (smoothed)", "{:.3f}"))

    def cross_check(self, cfg):
        out = []
        d, p = cfg.domain, cfg.scene
        if d.ndim != 2:
            out.append(("domain", "ndim", "the Kelvin-Helmholtz box is 2D: set ndim = 2"))
        if not all(d.periodic[:2]):
            out.append(("domain", "periodic", "the shear layer is in a periodic box: set "
                        "periodic = .true., .true."))
        width = d.box_hi[0] - d.box_lo[0]
        modes = width / p.wavelength
        if abs(modes - round(modes)) > 1e-9 or round(modes) < 1:
            out.append(("kelvin_helmholtz", "wavelength", f"{p.wavelength:g} does not divide the "
                        f"box width {width:g}"))
        return out


__getattr__ = lazy_attributes(__name__, KelvinHelmholtz.implementation)

SCENE = register_scene(KelvinHelmholtz())
