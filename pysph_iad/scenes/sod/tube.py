"""Sod's shock tube: the set-up on BCC lattices of density ratio 8, and its measurements
against the exact Riemann solution (:mod:`pysph_iad.reference.riemann_exact`).

The box is periodic, x in [-0.5, 0.5]: the dense state (rho_left, p_left) fills x < 0 on a BCC
lattice of nx cells per unit length, the thin one (rho_left / 8, p_right) x > 0 on nx / 2,
equal masses, gamma from &eos (Sod's 1.4 in the shipped namelist), at rest; the second
interface at x = +-0.5 sends its waves the other way, and the measurements take |x| < 0.25,
which those waves do not reach before t = 0.15 (the fastest, the shock, moves at 1.75 for
Sod's states). No smoothing of the jump (SWIFT's SodShock_BCC_3D, Phantom's shock tubes).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pysph_iad.config.schema import Config
from pysph_iad.core.state import ParticleState
from pysph_iad.geometry.kernels import eta_from_nb
from pysph_iad.reference.riemann_exact import RiemannSolution

#: the measured region: |x| < WINDOW
WINDOW = 0.25


def _bcc(cells: tuple[int, int, int], lo: np.ndarray, a: float) -> np.ndarray:
    nx, ny, nz = cells
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), axis=-1)
    g = g.reshape(-1, 3).astype(float)
    corner = lo + a * (g + 0.25)
    return np.vstack([corner, corner + 0.5 * a])


def setup(cfg: Config, outdir: Path | None = None) -> ParticleState:
    p, d = cfg.scene, cfg.domain
    lo, hi = np.array(d.box_lo, dtype=float), np.array(d.box_hi, dtype=float)
    w = hi - lo
    a_l, a_r = 1.0 / p.nx, 2.0 / p.nx
    left = _bcc((p.nx // 2, round(w[1] / a_l), round(w[2] / a_l)), np.array([-0.5, lo[1], lo[2]]), a_l)
    right = _bcc((p.nx // 4, round(w[1] / a_r), round(w[2] / a_r)), np.array([0.0, lo[1], lo[2]]), a_r)
    pos = np.vstack([left, right])
    n = pos.shape[0]
    m = p.rho_left * a_l**3 / 2.0
    gamma = cfg.eos.gamma
    is_left = np.arange(n) < left.shape[0]
    rho = np.where(is_left, p.rho_left, p.rho_left / 8.0)
    u = np.where(is_left, p.p_left, p.p_right) / ((gamma - 1.0) * rho)
    h = eta_from_nb(cfg.sph.nb, 3) * (m / rho) ** (1.0 / 3.0)
    return ParticleState(pos=pos, vel=np.zeros((n, 3)), mass=np.full(n, m), u=u, h=h,
                         ids=np.arange(1, n + 1))


def solution(cfg: Config) -> RiemannSolution:
    p = cfg.scene
    return RiemannSolution(p.rho_left, 0.0, p.p_left, p.rho_left / 8.0, 0.0, p.p_right,
                           gamma=cfg.eos.gamma)


def measure(cfg: Config, state: ParticleState) -> dict[str, float]:
    """In |x| < 0.25 at the state's time: the L1 density error (mean |rho - rho_exact| over the
    particles, in units of rho_left), the same for v_x (in units of the exact post-shock
    speed) and P, and the shock position (where the density first exceeds the mean of the
    post-shock and right densities, from the right) against the exact one."""
    t = state.time
    sol = solution(cfg)
    x = state.pos[:, 0]
    inside = np.abs(x) < WINDOW
    rho_e, v_e, p_e = sol.profile(x[inside], t)
    ps, vs = sol.star()
    g = cfg.eos.gamma
    rho_r = sol.rho_r
    rho2 = rho_r * (ps / sol.p_r + (g - 1) / (g + 1)) / ((g - 1) / (g + 1) * ps / sol.p_r + 1)
    shock_speed = vs * rho2 / (rho2 - rho_r)
    xs_exact = shock_speed * t
    # the measured shock: the largest x in the window where rho > (rho2 + rho_r) / 2
    xi, ri = x[inside], state.rho[inside]
    high = xi[(ri > 0.5 * (rho2 + rho_r)) & (xi > 0)]
    xs = float(high.max()) if high.size else 0.0
    return {"time": float(t), "n": int(state.n),
            "l1_density": float(np.mean(np.abs(ri - rho_e)) / sol.rho_l),
            "l1_velocity": float(np.mean(np.abs(state.vel[inside, 0] - v_e)) / vs),
            "l1_pressure": float(np.mean(np.abs(state.pressure[inside] - p_e)) / sol.p_l),
            "shock_position_exact": float(xs_exact), "shock_position_measured": xs,
            "shock_position_error": float(abs(xs - xs_exact) / xs_exact) if xs_exact > 0 else 0.0}


def monitor(cfg: Config, state: ParticleState) -> dict[str, float]:
    return {}


def report(cfg: Config, state: ParticleState, outdir: Path) -> dict[str, float]:
    result = measure(cfg, state)
    result["scheme"] = cfg.sph.scheme  # type: ignore[assignment]
    result["method"] = cfg.sph.method_label  # type: ignore[assignment]
    (outdir / "sod_errors.json").write_text(json.dumps(result, indent=2) + "\n")
    print(f"Sod at t={result['time']:.4g}: L1 density error {result['l1_density']:.4f} (of rho_left), "
          f"shock at x = {result['shock_position_measured']:.4f} vs exact "
          f"{result['shock_position_exact']:.4f}")
    return result


def figures(cfg: Config, state: ParticleState, outdir: Path) -> list[Path]:
    """Density, velocity and pressure against x in the measured window, with the exact ones."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    sol = solution(cfg)
    x = state.pos[:, 0]
    inside = np.abs(x) < WINDOW
    xe = np.linspace(-WINDOW, WINDOW, 1001)
    rho_e, v_e, p_e = sol.profile(xe, state.time)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for ax, data, exact, label in zip(axes, (state.rho, state.vel[:, 0], state.pressure),
                                      (rho_e, v_e, p_e), ("density", "v_x", "pressure")):
        ax.plot(x[inside], data[inside], ".", ms=1.5, alpha=0.4, label=f"{cfg.sph.method_label}")
        ax.plot(xe, exact, "k-", lw=1, label="exact")
        ax.set_xlabel("x")
        ax.set_title(label)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Sod shock tube at t = {state.time:.3g}, N = {state.n}")
    fig.tight_layout()
    path = outdir / "sod_profiles.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]
