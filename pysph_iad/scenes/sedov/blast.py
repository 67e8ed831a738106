"""Sedov-Taylor point blast in a uniform periodic box (2D or 3D): set-up, exact solution,
measurement (the scene object is :data:`pysph_iad.scenes.sedov.SCENE`).

The common set-up of other codes (Phantom, SWIFT, SPH-EXA), so that figures compare: a lattice
of equal-mass particles at rho0 with a negligible ambient pressure, the energy E deposited in
the central particles with a kernel (or Gaussian) profile. The exact solution is our own
similarity solver (pysph_iad.reference.sedov_exact).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pysph_iad.config.schema import Config
from pysph_iad.core.state import ParticleState
from pysph_iad.geometry.kernels import Kernel, eta_from_nb
from pysph_iad.reference.sedov_exact import SedovSolution
from pysph_iad.scenes.base import ExactSolution, Picture
from pysph_iad.scenes.ics.lattice import close_packed, cubic


def setup(cfg: Config, outdir: Path | None = None) -> ParticleState:
    p = cfg.scene
    ndim = cfg.domain.ndim
    lo = np.array(cfg.domain.box_lo, dtype=float)
    hi = np.array(cfg.domain.box_hi, dtype=float)
    pos = (cubic if p.lattice == "cubic" else close_packed)(ndim, p.nside, lo, hi)
    n = pos.shape[0]
    volume = float(np.prod((hi - lo)[:ndim]))
    spacing = (volume / n) ** (1.0 / ndim)
    if p.perturb > 0:
        rng = np.random.default_rng(p.seed)
        pos[:, :ndim] += rng.uniform(-p.perturb, p.perturb, (n, ndim)) * spacing
        pos[:, :ndim] = lo[:ndim] + np.mod(pos[:, :ndim] - lo[:ndim], (hi - lo)[:ndim])
    mass = np.full(n, p.rho0 * volume / n)
    h = np.full(n, eta_from_nb(cfg.sph.nb, ndim) * spacing)
    gamma = cfg.eos.gamma
    u = np.full(n, p.p_ambient / ((gamma - 1.0) * p.rho0))
    centre = 0.5 * (lo + hi)
    r = np.linalg.norm(pos[:, :ndim] - centre[:ndim], axis=1)
    r_dep = p.r_deposit if p.r_deposit > 0 else 2.0 * h[0]
    if p.deposit == "phantom":
        # Phantom's setup_sedov: u_i = E W(r_i, h_s) / h_s^3 with the M4 kernel, h_s = 2 hfact
        # dx (hfact = 1.2), renormalised below so that sum m u = E exactly
        r_dep = 2.0 * (2.0 * 1.2 * spacing)
        kernel = Kernel.build("m4", 3.0, ndim, 2001)
        weight, _ = kernel.interpolate(2.0 * r / r_dep)
    elif p.deposit == "kernel":
        kernel = Kernel.build(cfg.sph.kernel, cfg.sph.kernel_index, ndim, 2001)
        weight, _ = kernel.interpolate(2.0 * r / r_dep)
    else:
        weight = np.exp(-((2.0 * r / r_dep) ** 2))
        weight[r >= r_dep] = 0.0
    if not np.any(weight > 0):
        weight = (r == r.min()).astype(float)
    # u_i = E w_i / sum_j m_j w_j, so that sum_i m_i u_i = E exactly in the blast
    u = u + p.e_blast * weight / np.sum(mass * weight)
    return ParticleState(pos=pos, vel=np.zeros((n, 3)), mass=mass, u=u, h=h, ids=np.arange(1, n + 1))


def exact(cfg: Config, t: float) -> ExactSolution:
    """The similarity solution at t (gamma from &eos, rho0 and e_blast from &sedov): rho, v, P
    and u = P / ((gamma - 1) rho) against radius, and the shock radius."""
    if not t > 0.0:
        raise ValueError(f"the snapshot is at t = {t:g} (the similarity solution needs t > 0)")
    gamma = cfg.eos.gamma
    sol = SedovSolution(gamma, cfg.domain.ndim, rho0=cfg.scene.rho0, energy=cfg.scene.e_blast)
    rs = sol.shock_radius(t)

    def profiles(r: np.ndarray) -> dict[str, np.ndarray]:
        rho, v, p = sol.profile(r, t)
        with np.errstate(invalid="ignore", divide="ignore"):
            u = np.where(rho > 0, p / ((gamma - 1.0) * rho), np.nan)
        return {"density": rho, "radial velocity": v, "pressure": p, "specific internal energy": u}

    return ExactSolution("exact Sedov", profiles, radius=float(rs), marks=(("exact shock R", float(rs)),))


def measure(cfg: Config, state: ParticleState) -> dict[str, float]:
    """L1 density error within 1.5 shock radii (in units of the post-shock density) and the
    relative shock-radius error, against the exact solution at the state's time."""
    p = cfg.scene
    ndim = cfg.domain.ndim
    exact = SedovSolution(cfg.eos.gamma, ndim, rho0=p.rho0, energy=p.e_blast)
    centre = 0.5 * (np.array(cfg.domain.box_lo) + np.array(cfg.domain.box_hi))
    r = np.linalg.norm(state.pos[:, :ndim] - centre[:ndim], axis=1)
    rs = exact.shock_radius(state.time)
    rho_ex, _, _ = exact.profile(r, state.time)
    inside = r < 1.5 * rs
    l1 = float(np.mean(np.abs(state.rho[inside] - rho_ex[inside])) / exact.post_shock_density())
    # measured shock radius: the peak of the radially binned mean density, refined by a
    # parabola through the three bins around the maximum (bins of a quarter spacing)
    extent = np.array(cfg.domain.box_hi) - np.array(cfg.domain.box_lo)
    spacing = (float(np.prod(extent[:ndim])) / state.n) ** (1.0 / ndim)
    width = 0.25 * spacing
    edges = np.arange(0.0, 1.5 * rs + width, width)
    idx = np.digitize(r, edges) - 1
    ok = (idx >= 0) & (idx < edges.size - 1)
    sums = np.bincount(idx[ok], weights=state.rho[ok], minlength=edges.size - 1)
    counts = np.bincount(idx[ok], minlength=edges.size - 1)
    mean = np.where(counts > 0, sums / np.maximum(counts, 1), 0.0)
    k = int(np.argmax(mean))
    r_peak = 0.5 * (edges[k] + edges[k + 1])
    if 0 < k < mean.size - 1:
        y0, y1, y2 = mean[k - 1], mean[k], mean[k + 1]
        curv = y0 - 2.0 * y1 + y2
        if curv < 0:
            r_peak += 0.5 * (y0 - y2) / curv * width
    return {"time": float(state.time), "n": state.n, "l1_density": l1,
            "shock_radius_exact": float(rs), "shock_radius_measured": float(r_peak),
            "shock_radius_error": float(abs(r_peak - rs) / rs),
            "rho_max": float(state.rho.max()), "rho_post_exact": float(exact.post_shock_density())}


def report(cfg: Config, state: ParticleState, outdir: Path) -> dict[str, float]:
    """Written at the end of a run: errors against the exact solution (JSON) and the profile."""
    result = measure(cfg, state)
    result["scheme"] = cfg.sph.scheme  # type: ignore[assignment]
    result["method"] = cfg.sph.method_label  # type: ignore[assignment]
    (outdir / "sedov_errors.json").write_text(json.dumps(result, indent=2) + "\n")
    print(f"Sedov at t={result['time']:.4g}: L1 density error {result['l1_density']:.4f} "
          f"(of the post-shock density), shock radius {result['shock_radius_measured']:.4f} "
          f"vs exact {result['shock_radius_exact']:.4f} ({100 * result['shock_radius_error']:.2f}%)")
    return result


def pictures(cfg: Config, state: ParticleState, meta) -> list[Picture]:
    """The density slice through the blast centre and the column density (3D), both with
    the exact shock radius (code units, as the &sedov group has them)."""
    try:
        circles = (("exact shock R", exact(cfg, meta.time).radius),)
    except ValueError:  # t = 0
        circles = ()
    out = [Picture("slice", "density", units="code units", circles=circles)]
    if cfg.domain.ndim == 3:
        out.append(Picture("projection", "column density", kind="projection",
                           units="code units", circles=circles))
    return out


def hot_centre_entropy(start: ParticleState, state: ParticleState, gamma: float,
                       count: int = 20) -> dict[str, float]:
    """How well the hot centre keeps its entropy: the median over the ``count`` initially
    hottest particles (largest u in ``start``, followed by id) of P/rho^gamma in ``state``
    divided by its value in ``start`` (both with their own rho and P; an adiabatic centre
    keeps 1, the viscous heating of the first steps raises it, a too large PdV work drains
    it): the issue's criterion, median at the end over median at the start."""
    hot = start.ids[np.argsort(start.u, kind="stable")[::-1][:count]]
    a0 = start.pressure / start.rho ** gamma
    a1 = state.pressure / state.rho ** gamma
    i0 = np.searchsorted(np.sort(start.ids), hot)
    order0, order1 = np.argsort(start.ids), np.argsort(state.ids)
    s0 = a0[order0][i0]
    s1 = a1[order1][np.searchsorted(state.ids[order1], hot)]
    return {"entropy_hot_start": float(np.median(s0)), "entropy_hot_end": float(np.median(s1)),
            "entropy_hot_ratio": float(np.median(s1) / np.median(s0))}
