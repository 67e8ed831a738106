"""Two regularisations of the continuity density tried on a star, as an experiment (not
options of the code): README "Continuity density".

The run is a namelist as given (with ``&sph density = 'continuity'``), its integrator step
wrapped so that after each step the integrated rho is

* ``reinit``: set to the kernel sum (``rho_sum``) every ``--every`` steps;
* ``delta``: diffused by the delta-SPH term of Antuono et al. (2010), applied for the step's
  dt (operator split): D_a = delta h_a c_a sum_b V_b psi_ab . grad_a W_ab(h_a) with psi_ab =
  2 [(rho_b - rho_a) - (grad rho_a + grad rho_b)/2 . x_ba] x_ba / r^2 and grad rho the IAD0
  gradient (the step's matrices), so that a linear stratification is not diffused;

with u kept (``--u keep``: the energy unchanged, the entropy changed) or moved along its
adiabat (``--u adiabat``: u (rho_new/rho)^(gamma - 1), the entropy kept, the energy changed).
Open boxes only (no minimum image); a numpy pass over the lists: small stars only.

    .venv/bin/python scripts/continuity_regularisation.py NAMELIST --output DIR \\
        --method reinit|delta|none [--every 20] [--delta 0.1] [--u keep|adiabat]
"""
from __future__ import annotations

import argparse

import numpy as np

import pysph_iad.run.driver as driver
from pysph_iad.core.state import ParticleState
from pysph_iad.scenes.loader import load_config
from pysph_iad.timestepping.integrator import kdk_step
from pysph_iad.timestepping.step import Step


def _pairs(step: Step, n: int) -> tuple[np.ndarray, np.ndarray]:
    s = step.search
    nnb = s.nnb[:n].astype(np.int64)
    a = np.repeat(np.arange(n), nnb)
    first = np.cumsum(nnb) - nnb
    within = np.arange(int(nnb.sum())) - np.repeat(first, nnb)
    b = s.nlist[np.repeat(s.noff[:-1], nnb) + within].astype(np.int64) - 1
    return a, b


def delta_rate(state: ParticleState, step: Step, delta: float) -> np.ndarray:
    """The delta-SPH term D_a (3D, open box) on the step's exact lists and IAD matrices."""
    n = state.n
    a, b = _pairs(step, n)
    dx = state.pos[b] - state.pos[a]                         # x_b - x_a
    r = np.sqrt((dx ** 2).sum(1))
    h = state.h[a]
    w, dw = step.kernel.interpolate(r / h)
    W, dWdr = w / h ** 3, dw / h ** 4
    V = state.mass / state.rho
    c = step.cij                                              # xx yy zz xy xz yz
    C = np.empty((n, 3, 3))
    C[:, 0, 0], C[:, 1, 1], C[:, 2, 2] = c[0], c[1], c[2]
    C[:, 0, 1] = C[:, 1, 0] = c[3]
    C[:, 0, 2] = C[:, 2, 0] = c[4]
    C[:, 1, 2] = C[:, 2, 1] = c[5]
    drho = state.rho[b] - state.rho[a]
    g = np.zeros((n, 3))
    np.add.at(g, a, (V[b] * drho * W)[:, None] * dx)
    grad = np.einsum("nij,nj->ni", C, g)                      # IAD0: sum V (rho_b - rho_a) c x_ba W
    psi = 2.0 * (drho - 0.5 * ((grad[a] + grad[b]) * dx).sum(1)) / np.maximum(r, 1e-300) ** 2
    d = np.zeros(n)
    np.add.at(d, a, V[b] * psi * (-r * dWdr))                 # psi x_ba . grad_a W, grad_a W = -x_ba/r W'
    return delta * state.h * state.cs * d


def ell_diffusion_rate(state: ParticleState, step: Step, kappa: float) -> np.ndarray:
    """d ln rho_a/dt of the ell diffusion (``ldiff``), ell = ln(rho/rho_sum): a pair exchange
    (1/(m_a q_a)) sum_b K_ab (ell_b - ell_a) with K_ab = m_a m_b qbar_ab Wbar_ab / (rhobar_ab
    tau_ab) symmetric, q = P/rho, tau_ab = hbar_ab / (kappa cbar_ab); so sum_a m_a q_a d ln
    rho_a = 0: with u moved along its adiabat (du = q d ln rho) the energy is unchanged to first
    order and the entropy exactly, and only ell's particle-scale part is damped."""
    n = state.n
    a, b = _pairs(step, n)
    dx = state.pos[b] - state.pos[a]
    r = np.sqrt((dx ** 2).sum(1))
    wa, _ = step.kernel.interpolate(r / state.h[a])
    wb, _ = step.kernel.interpolate(r / state.h[b])
    wbar = 0.5 * (wa / state.h[a] ** 3 + wb / state.h[b] ** 3)
    q = state.pressure / state.rho
    ell = np.log(state.rho / state.rho_sum)
    qbar = 0.5 * (q[a] + q[b])
    rbar = 0.5 * (state.rho[a] + state.rho[b])
    rate_ab = kappa * 0.5 * (state.cs[a] + state.cs[b]) / (0.5 * (state.h[a] + state.h[b]))
    k = state.mass[b] * qbar * wbar / rbar * rate_ab           # K_ab / m_a
    out = np.zeros(n)
    np.add.at(out, a, k * (ell[b] - ell[a]))
    return out / q


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("namelist")
    ap.add_argument("--output", required=True)
    ap.add_argument("--method", choices=("reinit", "delta", "ldiff", "none"), required=True)
    ap.add_argument("--kappa", type=float, default=0.3, help="ldiff: rate kappa c/h")
    ap.add_argument("--every", type=int, default=20)
    ap.add_argument("--delta", type=float, default=0.1)
    ap.add_argument("--u", choices=("keep", "adiabat"), default="keep")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--restart", default=None, help="a snapshot to start from")
    args = ap.parse_args()
    steps = {"n": 0}

    def regularised(state: ParticleState, step: Step, dt: float):
        new, report = kdk_step(state, step, dt)
        steps["n"] += 1
        if args.method == "reinit" and steps["n"] % args.every == 0:
            rho = new.rho_sum.copy()
        elif args.method == "delta":
            rho = new.rho * np.exp(dt * delta_rate(new, step, args.delta) / new.rho)
        elif args.method == "ldiff":
            rho = new.rho * np.exp(dt * ell_diffusion_rate(new, step, args.kappa))
        else:
            return new, report
        if args.u == "adiabat":
            new.u = new.u * (rho / new.rho) ** (step.eos.gamma - 1.0)
        new.rho = rho
        return new, report

    driver.kdk_step = regularised
    cfg = load_config(args.namelist)
    if cfg.sph.density != "continuity":
        raise SystemExit(f"{args.namelist}: set &sph density = 'continuity'")
    driver.run(cfg, output_dir=args.output, quiet=True, threads=args.threads,
               restart=args.restart)


if __name__ == "__main__":
    main()
