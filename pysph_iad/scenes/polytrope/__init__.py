"""The equilibrium polytrope (``&run scene = 'polytrope'``, group ``&polytrope``; the paper's
section 3.2, Table 2, Figs. 7-9).

:data:`SCENE` is the registered scene; its implementation (the Lane-Emden model, placement,
relaxation, the like-for-like measurements) is :mod:`pysph_iad.scenes.polytrope.star`, imported
when a method runs. Its functions are reachable here too (``pysph_iad.scenes.polytrope.relax_star``).
"""
from __future__ import annotations

import importlib
from pathlib import Path

from pysph_iad.scenes.base import Metric, Scene, register_scene
from pysph_iad.scenes.polytrope.params import PolytropeParams

_IMPL = "pysph_iad.scenes.polytrope.star"


class PolytropeScene(Scene):
    """A self-gravitating Lane-Emden star, relaxed, then evolved freely."""

    name = "polytrope"
    params = PolytropeParams
    # (the energies of every step are in diagnostics.csv already)
    monitor_columns = ("rho_c", "rho_c_model", "r_s", "r_s_model")
    metrics = (Metric("drho_c", "drho_c/rho_c", "{:+.3f}", legend="drho_c {:+.3f}"),
               Metric("dr_s", "dR_s/R_s", "{:+.3f}"))

    def cross_check(self, cfg):
        """The other groups a star needs: 3D, an open box, self-gravity, and with a
        polytropic EOS the star's own K (the Lane-Emden model: scipy, no set-up)."""
        out = []
        if cfg.domain.ndim != 3:
            out.append(("domain", "ndim", "the polytrope scene is 3D: set ndim = 3"))
        if any(cfg.domain.periodic):
            out.append(("domain", "periodic", "a star needs an open box: set "
                        "periodic = .false., .false., .false."))
        if not cfg.gravity.enabled:
            out.append(("gravity", "enabled", "a star is held together by self-gravity: "
                        "set enabled = .true."))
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

    def setup(self, cfg, outdir: Path | None = None):
        return _impl().setup(cfg, outdir)

    def monitor(self, cfg, state):
        return _impl().monitor(cfg, state)

    def measure(self, cfg, state):
        return _impl().measure(cfg, state)

    def report(self, cfg, state, outdir: Path):
        return _impl().report(cfg, state, outdir)

    def exact(self, cfg, t: float):
        return _impl().exact(cfg, t)


def _impl():
    return importlib.import_module(_IMPL)


def __getattr__(name: str):
    """setup, relax_star, model, measure, ... of the implementation, on first use."""
    if name.startswith("__"):
        raise AttributeError(name)
    try:
        return getattr(_impl(), name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


SCENE = register_scene(PolytropeScene())
