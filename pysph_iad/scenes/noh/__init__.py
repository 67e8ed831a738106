"""The Noh wall-heating shock (``&run scene = 'noh'``, group ``&noh``; Noh 1987).

Cold gas (rho0, negligible pressure) moving radially inward at v0 in 2D (a cylinder) or 3D (a
sphere): a shock stands up at the centre and moves out at (gamma - 1)/2 v0; behind it the gas
is at rest with rho = rho0 ((gamma + 1)/(gamma - 1))^d (16 in 2D, 64 in 3D for gamma = 5/3) and
u = v0^2 / 2; ahead of it rho = rho0 (1 + v0 t / r)^(d - 1). The implementation (set-up, exact
profiles, the post-shock L1 error, the shock position and the wall-heating dip at the centre)
is :mod:`pysph_iad.scenes.noh.model`.
"""
from __future__ import annotations

from pysph_iad.scenes.base import Metric, ModuleScene, lazy_attributes, register_scene
from pysph_iad.scenes.noh.params import NohParams


class Noh(ModuleScene):
    """Cold gas falling onto the centre, against Noh's exact solution."""

    name = "noh"
    implementation = "pysph_iad.scenes.noh.model"
    params = NohParams
    metrics = (Metric("l1_post", "L1 post-shock", "{:.4f}", legend="L1 {:.3f}"),
               Metric("shock_radius_error", "shock radius error", "{:+.2%}"),
               Metric("centre_dip", "centre dip", "{:.3f}"),
               Metric("u_centre_excess", "u excess at centre", "{:+.3f}"))

    def cross_check(self, cfg):
        """An open box holding the gas, and t_end short enough that the infalling edge
        (at R - v0 t) stays outside the measured region."""
        out = []
        d, p = cfg.domain, cfg.scene
        if any(d.periodic[:d.ndim]):
            out.append(("domain", "periodic", "the Noh gas has a free outer edge: set an open "
                        "box (periodic = .false. on every axis)"))
        for k in range(d.ndim):
            if d.box_lo[k] > -p.radius or d.box_hi[k] < p.radius:
                out.append(("domain", "box_lo", f"the box must hold the gas: [-{p.radius:g}, "
                            f"{p.radius:g}] on every axis"))
                break
        gamma = cfg.eos.gamma
        r_s = 0.5 * (gamma - 1.0) * p.v0 * cfg.run.t_end
        r_meas = p.r_measure if p.r_measure > 0 else 1.5 * r_s
        edge = p.radius - p.v0 * cfg.run.t_end
        if r_meas >= edge:
            out.append(("run", "t_end", f"at t_end = {cfg.run.t_end:g} the gas's edge (R - v0 t "
                        f"= {edge:.3g}) is inside the measured radius {r_meas:.3g}: shorten t_end "
                        "or enlarge &noh radius"))
        return out


__getattr__ = lazy_attributes(__name__, Noh.implementation)

SCENE = register_scene(Noh())
