"""Noh's wall-heating shock in 2D or 3D: set-up, exact solution, measurement (the scene
object is :data:`pysph_iad.scenes.noh.SCENE`).

Set-up: a lattice (hexagonal / fcc, or cubic) of equal-mass particles filling [-R, R]^d, cut
to r < R, density rho0, pressure p0 (cold), v = -v0 r_hat (the centre particle, if any, at
rest). The box is open: the gas's outer edge is a free surface of cold gas falling inward
ballistically (each particle keeps v0 until the shock reaches it: the pre-shock flow is the
exact solution's, with no pressure). The edge is at R - v0 t; its only influence on the gas
inside is the kernel's reach (2h of the edge's density deficit) and sound waves at the cold
gas's sound speed (~1e-3 for p0 = 1e-6), so the measured region r < r_measure (default 1.5 r_s)
is unaffected as long as it stays a few smoothing lengths inside R - v0 t_end: the scene's
cross_check refuses a t_end for which it does not, and ``measure`` reports the margin in
smoothing lengths (``edge_margin_h``).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pysph_iad.config.schema import Config
from pysph_iad.core.state import ParticleState
from pysph_iad.geometry.kernels import eta_from_nb
from pysph_iad.scenes.base import ExactSolution, Picture
from pysph_iad.scenes.ics.lattice import close_packed, cubic


def setup(cfg: Config, outdir: Path | None = None) -> ParticleState:
    p = cfg.scene
    ndim = cfg.domain.ndim
    lo = np.full(3, -p.radius)
    hi = np.full(3, p.radius)
    pos = (cubic if p.lattice == "cubic" else close_packed)(ndim, p.nside, lo, hi)
    n_box = pos.shape[0]
    spacing = (float(np.prod((hi - lo)[:ndim])) / n_box) ** (1.0 / ndim)
    r = np.linalg.norm(pos[:, :ndim], axis=1)
    keep = r < p.radius
    pos, r = pos[keep], r[keep]
    n = pos.shape[0]
    mass = np.full(n, p.rho0 * spacing**ndim)
    vel = np.zeros((n, 3))
    moving = r > 1e-12 * p.radius
    vel[moving, :ndim] = -p.v0 * pos[moving, :ndim] / r[moving, None]
    u = np.full(n, p.p0 / ((cfg.eos.gamma - 1.0) * p.rho0))
    h = np.full(n, eta_from_nb(cfg.sph.nb, ndim) * spacing)
    return ParticleState(pos=pos, vel=vel, mass=mass, u=u, h=h, ids=np.arange(1, n + 1))


def constants(cfg: Config) -> dict[str, float]:
    """The exact solution's numbers: shock speed, post-shock density and u."""
    p, gamma, d = cfg.scene, cfg.eos.gamma, cfg.domain.ndim
    return {"shock_speed": 0.5 * (gamma - 1.0) * p.v0,
            "rho_post": p.rho0 * ((gamma + 1.0) / (gamma - 1.0)) ** d,
            "u_post": 0.5 * p.v0**2}


def exact_profiles(cfg: Config, t: float, r: np.ndarray) -> dict[str, np.ndarray]:
    """rho, v_r, P, u of Noh's solution at t (0 density beyond the gas's edge R - v0 t)."""
    p, gamma, d = cfg.scene, cfg.eos.gamma, cfg.domain.ndim
    c = constants(cfg)
    r = np.asarray(r, dtype=float)
    r_s = c["shock_speed"] * t
    inside = r < r_s
    with np.errstate(divide="ignore", invalid="ignore"):
        pre = p.rho0 * (1.0 + p.v0 * t / np.maximum(r, 1e-300)) ** (d - 1)
    rho = np.where(inside, c["rho_post"], pre)
    rho = np.where(r > p.radius - p.v0 * t, 0.0, rho)
    v = np.where(inside, 0.0, -p.v0)
    u = np.where(inside, c["u_post"], 0.0)
    return {"density": rho, "radial velocity": v, "pressure": (gamma - 1.0) * rho * u,
            "specific internal energy": u}


def exact(cfg: Config, t: float) -> ExactSolution:
    if not t > 0.0:
        raise ValueError(f"the snapshot is at t = {t:g} (the shock forms at t > 0)")
    r_s = constants(cfg)["shock_speed"] * t
    return ExactSolution("exact Noh", lambda r: exact_profiles(cfg, t, r), radius=float(r_s),
                         marks=(("exact shock R", float(r_s)),))


def _binned(r: np.ndarray, q: np.ndarray, edges: np.ndarray) -> np.ndarray:
    idx = np.digitize(r, edges) - 1
    ok = (idx >= 0) & (idx < edges.size - 1)
    s = np.bincount(idx[ok], weights=q[ok], minlength=edges.size - 1)
    c = np.bincount(idx[ok], minlength=edges.size - 1)
    return np.where(c > 0, s / np.maximum(c, 1), np.nan)


def measure(cfg: Config, state: ParticleState) -> dict[str, float]:
    """Against the exact solution at the state's time, r_s = (gamma - 1)/2 v0 t:

    * ``l1_post``: mean |rho - rho_post| / rho_post over the particles with r < 0.9 r_s (the
      whole post-shock region, the wall-heating dip included); ``l1_plateau`` the same over
      0.3 r_s < r < 0.9 r_s (the dip left out);
    * ``l1_pre``: mean |rho - rho_exact| / rho_exact over 1.25 r_s < r < r_measure;
    * ``shock_radius``: where the radially binned mean density (bins of r_s/40) falls through
      the midpoint of rho_post and the pre-shock density at r_s (rho0 (1 + v0 t/r_s)^(d-1));
      ``shock_radius_error`` relative to r_s;
    * ``centre_dip``: 1 - rho_c / rho_post, rho_c the mean density of the particles within
      0.1 r_s of the centre (at least the 10 nearest): the wall-heating deficit;
      ``u_centre_excess``: u_c / u_post - 1 there (the heat that wall heating leaves);
    * ``edge_margin_h``: (edge radius - r_measure) / h at the edge, the gas between the
      measured region and the free outer edge, in smoothing lengths.
    """
    p, d = cfg.scene, cfg.domain.ndim
    t = float(state.time)
    c = constants(cfg)
    r = np.linalg.norm(state.pos[:, :d], axis=1)
    r_s = c["shock_speed"] * t
    r_meas = p.r_measure if p.r_measure > 0 else 1.5 * r_s
    rho_post, u_post = c["rho_post"], c["u_post"]
    out: dict[str, float] = {"time": t, "n": state.n, "shock_radius_exact": r_s,
                             "rho_post_exact": rho_post, "u_post_exact": u_post}
    if not r_s > 0:
        return out
    post = r < 0.9 * r_s
    plateau = (r > 0.3 * r_s) & post
    pre = (r > 1.25 * r_s) & (r < r_meas)
    rho_ex = exact_profiles(cfg, t, r)["density"]
    out["l1_post"] = float(np.mean(np.abs(state.rho[post] - rho_post)) / rho_post)
    out["l1_plateau"] = float(np.mean(np.abs(state.rho[plateau] - rho_post)) / rho_post)
    out["rho_plateau"] = float(np.median(state.rho[plateau]))
    out["l1_pre"] = float(np.mean(np.abs(state.rho[pre] - rho_ex[pre]) / rho_ex[pre]))
    rho_pre_s = p.rho0 * (1.0 + p.v0 * t / r_s) ** (d - 1)
    level = 0.5 * (rho_post + rho_pre_s)
    edges = np.linspace(0.0, r_meas, int(round(40 * r_meas / r_s)) + 1)
    mean = _binned(r, state.rho, edges)
    mid = 0.5 * (edges[1:] + edges[:-1])
    above = np.flatnonzero(np.nan_to_num(mean, nan=0.0) >= level)
    r_shock = float("nan")
    if above.size:
        k = int(above[-1])
        if k + 1 < mean.size and np.isfinite(mean[k + 1]):
            f = (mean[k] - level) / (mean[k] - mean[k + 1])
            r_shock = float(mid[k] + f * (mid[k + 1] - mid[k]))
        else:
            r_shock = float(mid[k])
    out["shock_radius"] = r_shock
    out["shock_radius_error"] = (r_shock - r_s) / r_s
    order = np.argsort(r)
    core = r < 0.1 * r_s
    if core.sum() < 10:
        core = np.zeros(state.n, dtype=bool)
        core[order[:10]] = True
    out["rho_centre"] = float(np.mean(state.rho[core]))
    out["centre_dip"] = 1.0 - out["rho_centre"] / rho_post
    out["u_centre_excess"] = float(np.mean(state.u[core])) / u_post - 1.0
    edge = r.max()
    h_edge = float(np.median(state.h[r > edge - 0.02 * p.radius]))
    out["edge_radius"] = float(edge)
    out["edge_margin_h"] = float((edge - r_meas) / h_edge)
    return out


def report(cfg: Config, state: ParticleState, outdir: Path) -> dict[str, float]:
    result = measure(cfg, state)
    result["scheme"] = cfg.sph.scheme          # type: ignore[assignment]
    result["method"] = cfg.sph.method_label    # type: ignore[assignment]
    result["volume"] = cfg.sph.volume          # type: ignore[assignment]
    (outdir / "noh_errors.json").write_text(json.dumps(result, indent=2) + "\n")
    if "l1_post" in result:
        print(f"Noh at t={result['time']:.4g}: L1 post-shock density {result['l1_post']:.4f} "
              f"(plateau {result['l1_plateau']:.4f}), shock radius {result['shock_radius']:.4f} "
              f"vs {result['shock_radius_exact']:.4f} ({100 * result['shock_radius_error']:+.2f}%), "
              f"centre density {result['rho_centre']:.2f} of {result['rho_post_exact']:g} "
              f"(dip {result['centre_dip']:.3f}), u at centre {result['u_centre_excess']:+.3f} "
              f"of u_post, edge {result['edge_margin_h']:.1f} h beyond the measured region")
    return result


def pictures(cfg: Config, state: ParticleState, meta) -> list[Picture]:
    try:
        circles = (("exact shock R", exact(cfg, meta.time).radius),)
    except ValueError:
        circles = ()
    p = cfg.scene
    width = 2.0 * p.radius
    return [Picture("slice", "density", centre=(0.0, 0.0, 0.0), width=width, circles=circles),
            Picture("u", "specific internal energy", field="u", centre=(0.0, 0.0, 0.0), normalise=True,
                    width=width, circles=circles)]
