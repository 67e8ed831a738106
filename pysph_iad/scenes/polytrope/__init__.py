"""The equilibrium polytrope (``&run scene = 'polytrope'``, group ``&polytrope``; the paper's
section 3.2, Table 2, Figs. 7-9).

:data:`SCENE` is the registered scene; its implementation (the Lane-Emden model, placement,
relaxation, the like-for-like measurements) is :mod:`pysph_iad.scenes.polytrope.star`, imported
when a method runs. Its functions are reachable here too (``pysph_iad.scenes.polytrope.relax_star``).
"""
from __future__ import annotations

from pysph_iad.scenes.base import (
    Metric,
    ModuleScene,
    lazy_attributes,
    register_scene,
    self_gravitating_problems,
)
from pysph_iad.scenes.polytrope.params import PolytropeParams


class PolytropeScene(ModuleScene):
    """A self-gravitating Lane-Emden star, relaxed, then evolved freely."""

    name = "polytrope"
    implementation = "pysph_iad.scenes.polytrope.star"
    params = PolytropeParams
    # (the energies of every step are in diagnostics.csv already)
    monitor_columns = ("rho_c", "rho_c_model", "r_s", "r_s_model")
    metrics = (Metric("drho_c", "drho_c/rho_c", "{:+.3f}", legend="drho_c {:+.3f}"),
               Metric("dr_s", "dR_s/R_s", "{:+.3f}"))

    def cross_check(self, cfg):
        """The other groups a star needs: 3D, an open box, self-gravity, and with a
        polytropic EOS the star's own K (the Lane-Emden model: scipy, no set-up)."""
        out = self_gravitating_problems(cfg, "polytrope", "a star")
        if cfg.eos.kind == "polytrope":
            from pysph_iad.reference.lane_emden import MSUN_CGS, Polytrope
            p = cfg.scene
            k_model = Polytrope(p.index, p.mass * MSUN_CGS, p.radius, G=cfg.gravity.gconst).K
            if abs(cfg.eos.k_polytrope / k_model - 1.0) > 1e-3:
                out.append(("eos", "k_polytrope",
                            f"{cfg.eos.k_polytrope:.6g} is not the star's polytropic constant "
                            f"{k_model:.6g} (with kind = 'polytrope' it must be, for the star "
                            "to be in equilibrium)"))
        return out


__getattr__ = lazy_attributes(__name__, PolytropeScene.implementation)

SCENE = register_scene(PolytropeScene())
