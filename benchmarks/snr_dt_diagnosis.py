"""Which particle sets the supernova remnant's first time step, and why?

Builds ``inputs/snr.nml`` at ``--ejecta N`` (the ambient lattice follows from ``--mass-ratio``,
so it refines with N), evaluates the forces once (h converged from the guesses), and prints
the particles with the shortest steps: their criterion (Courant, force, energy), origin,
radius, h, neighbour count (ejecta / ambient), u against their neighbours', du/dt split into
the pressure (P/(Omega rho^2) sum m_b v_ab . G_a) and the viscosity part, the SPH estimate of
div v against homologous 3/(t0 + t) for the run's gradient and for the standard kernel
gradient, and the IAD matrix's condition number. Not part of the test suite.

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/snr_dt_diagnosis.py --ejecta 64000 [--top 4]
        [--scheme iad0] [--relax-steps 0] [--nb-floor 0] [--set GROUP.KEY=VALUE ...]

The shipped namelist has ``ambient_gap = 0.5``; ``--set snr.ambient_gap=0`` gives the set-up
whose first step collapsed at the paper scale (the README's table), ``--set
viscosity.direction=radial`` the sign-definite viscous heating.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PC = 3.0857e18


def pair_terms(step, state, a: int, std: bool) -> dict:
    # (std=True on an iad0 run: the kernel gradients with the run's viscosity direction)
    """Particle a's du/dt and div v rebuilt pair by pair in numpy (the Fortran's arithmetic)."""
    s, k = step.search, step.kernel
    nb = s.neighbours(a)
    dx = state.pos[a] - state.pos[nb]
    r = np.linalg.norm(dx, axis=1)
    ha, hb = state.h[a], state.h[nb]
    wa, dwa = k.interpolate(r / ha)
    wb, dwb = k.interpolate(r / hb)
    if std:
        rinv = np.where(r > 0, 1.0 / np.maximum(r, 1e-300), 0.0)
        ga = (dwa / ha ** 4 * rinv)[:, None] * dx
        gb = (dwb / hb ** 4 * rinv)[:, None] * dx
    else:
        def cmat(c):
            return np.array([[c[0], c[3], c[4]], [c[3], c[1], c[5]], [c[4], c[5], c[2]]])
        ca = cmat(step.cij[:, a])
        ga = -(wa / ha ** 3)[:, None] * (dx @ ca.T)
        cb = np.stack([cmat(step.cij[:, b]) for b in nb])
        gb = -(wb / hb ** 3)[:, None] * np.einsum("kij,kj->ki", cb, dx)
    dv = state.vel_pred[a] - state.vel_pred[nb]
    vdotr = np.einsum("ij,ij->i", dv, dx)
    hab = 0.5 * (ha + hb)
    mu = np.where(vdotr < 0, hab * vdotr / (r ** 2 + 0.01 * hab ** 2), 0.0)
    cs = state.cs
    alpha, beta = step.terms[0].alpha, step.terms[0].beta
    piab = np.where(vdotr < 0, (-alpha * 0.5 * (cs[a] + cs[nb]) * mu + beta * mu * mu)
                    / (0.5 * (state.rho[a] + state.rho[nb])), 0.0)
    gbar = 0.5 * (ga + gb)
    if step.terms[0].direction == "radial":    # Gbar's component along r_ab where Pi > 0
        rad = (np.einsum("ij,ij->i", dx, gbar) / np.maximum(r ** 2, 1e-300))[:, None] * dx
        gbar = np.where((piab > 0)[:, None], rad, gbar)
    m = state.mass[nb]
    pa = state.pressure[a] / (state.omega[a] * state.rho[a] ** 2)
    vga = np.einsum("ij,ij->i", dv, ga)
    du_p = pa * m * vga
    du_v = 0.5 * m * piab * np.einsum("ij,ij->i", dv, gbar)
    divv = -np.sum(m * vga) / (state.rho[a] * state.omega[a])
    return {"nb": nb, "r": r, "du_p": du_p, "du_v": du_v, "divv": divv,
            "dudt": float(du_p.sum() + du_v.sum())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ejecta", type=int, default=64000)
    ap.add_argument("--mass-ratio", type=float, default=4.7)
    ap.add_argument("--scheme", default="iad0")
    ap.add_argument("--nb", type=float, default=100.0)
    ap.add_argument("--nb-floor", type=float, default=0.0)
    ap.add_argument("--relax-steps", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--top", type=int, default=4)
    ap.add_argument("--placement", default="random")
    ap.add_argument("--set", nargs="*", default=[], metavar="GROUP.KEY=VALUE",
                    help="extra overrides, e.g. snr.edge='cut'")
    a = ap.parse_args()

    from pysph_iad.scenes.loader import load_config
    from pysph_iad.scenes.snr.remnant import centre, ejecta_profile, setup
    from pysph_iad.timestepping.step import Step, set_threads

    set_threads(a.threads)
    snr = {"ejecta_particles": a.ejecta, "mass_ratio": a.mass_ratio, "ejecta_placement": a.placement}
    if a.relax_steps > 0:
        snr |= {"relax": "tangential", "relax_max_steps": a.relax_steps, "relax_tol": 1e-9}
    else:
        snr["relax"] = "none"
    over = {"snr": snr, "sph": {"nb": a.nb, "scheme": a.scheme, "nb_floor": a.nb_floor, "preset": "paper"}}
    for kv in a.set:
        key, val = kv.split("=", 1)
        grp, name = key.split(".")
        try:
            val = float(val) if "." in val or "e" in val.lower() else int(val)
        except ValueError:
            val = val.strip("'\"")
        over.setdefault(grp, {})[name] = val
    cfg = load_config(ROOT / "inputs" / "snr.nml", over)
    t = time.perf_counter()
    state = setup(cfg)
    step = Step.from_config(cfg)
    rep = step.compute(state)
    cpu = time.process_time()
    print(f"N = {state.n} ({int((state.origin == 1).sum())} ejecta), set-up + evaluation "
          f"{time.perf_counter() - t:.1f} s wall, {cpu:.1f} s CPU; dt {rep.dt:.3e} s "
          f"({rep.dt_criterion}); nneigh min/mean/max {rep.nneigh_min}/{rep.nneigh_mean:.1f}/"
          f"{rep.nneigh_max}; omega_min hits {rep.omega_min_hits}, IAD fall-backs {rep.n_fallback}")
    c = centre(cfg)
    t0 = cfg.scene.t0
    rr = np.linalg.norm(state.pos - c, axis=1)
    prof = ejecta_profile(cfg)
    dtp = step.dt_part
    # the energy criterion alone, per particle (C_u u / |du/dt| where du/dt < 0)
    du = state.dudt
    dte = np.where(du < 0, cfg.timestep.energy * state.u / np.maximum(-du, 1e-300), np.inf)
    ej = state.origin == 1
    for name, sel in (("ejecta", ej), ("ambient", ~ej)):
        print(f"{name}: energy dt min {dte[sel].min():.3e} s, particle dt min {dtp[sel].min():.3e}"
              f" s; particles with energy dt < 1e6 s: {int((dte[sel] < 1e6).sum())}, < 1e8 s: "
              f"{int((dte[sel] < 1e8).sum())}")
    # where the short energy steps sit: radius histogram of the ejecta with dte < 1e8
    short = ej & (dte < 1e8)
    if short.any():
        print(f"ejecta with energy dt < 1e8 s: r/R_ej quantiles (0, 0.5, 1) "
              f"{np.quantile(rr[short] / (cfg.scene.r_ej * PC), [0, 0.5, 1]).round(4)}; "
              f"nneigh median {np.median(state.nneigh[short]):.0f} (all ejecta "
              f"{np.median(state.nneigh[ej]):.0f})")
    order = list(np.argsort(dtp)[:a.top])
    ie = int(np.argmin(dte))
    if ie not in order:
        order.append(ie)        # the shortest energy step, if it is not among them
    for i in order:
        nbs = step.search.neighbours(i)
        o = state.origin[nbs]
        rho_model = float(prof.density(rr[i])) if state.origin[i] == 1 and rr[i] < cfg.scene.r_ej * PC \
            else cfg.scene.rho_ambient
        run = pair_terms(step, state, i, std=(a.scheme == "std"))
        stdt = pair_terms(step, state, i, std=True)
        print(f"\nparticle {i}: dt {dtp[i]:.3e} s (energy {dte[i]:.3e}), origin {state.origin[i]}, "
              f"r {rr[i] / PC:.4f} pc, h {state.h[i] / PC:.4f} pc, nneigh {state.nneigh[i]} "
              f"({int((o == 1).sum())} ejecta, {int((o == 0).sum())} ambient), rho "
              f"{state.rho[i]:.3e} (model {rho_model:.3e}), omega {state.omega[i]:.3f}")
        print(f"  u {state.u[i]:.3e}, neighbours' u min/max {state.u[nbs].min():.3e}/"
              f"{state.u[nbs].max():.3e}; |v| {np.linalg.norm(state.vel[i]) / 1e5:.0f} km/s, "
              f"|a| {np.linalg.norm(state.acc[i]):.3e}")
        print(f"  du/dt Fortran {du[i]:.4e}, rebuilt {run['dudt']:.4e} = pressure "
              f"{run['du_p'].sum():.4e} + viscosity {run['du_v'].sum():.4e}; u/|du/dt| "
              f"{state.u[i] / abs(du[i]):.3e} s (homologous t0/(3(gamma-1)) "
              f"{t0 / (3 * (cfg.eos.gamma - 1)):.3e})")
        neg = run["du_v"] < 0
        print(f"  viscosity: {int(neg.sum())} pairs cool (sum {run['du_v'][neg].sum():.4e}), "
              f"{int((run['du_v'] > 0).sum())} heat (sum {run['du_v'][~neg].sum():.4e}); with the "
              f"std gradient the viscosity gives {stdt['du_v'].sum():.4e} (pressure "
              f"{stdt['du_p'].sum():.4e})")
        print(f"  div v x t0/3: {a.scheme} {run['divv'] * t0 / 3:.4g}, std gradient "
              f"{stdt['divv'] * t0 / 3:.4g}")
        if a.scheme != "std":
            cm = step.cij[:, i]
            cmat = np.array([[cm[0], cm[3], cm[4]], [cm[3], cm[1], cm[5]], [cm[4], cm[5], cm[2]]])
            ev = np.linalg.eigvalsh(cmat)
            print(f"  IAD c = tau^-1 eigenvalues x h^2 {np.sort(ev * state.h[i] ** 2).round(4)} "
                  f"(cond {ev.max() / ev.min():.3g}; fall-back flag {state.iad_fallback[i]})")
        top = np.argsort(-np.abs(run["du_p"] + run["du_v"]))[:6]
        for j in top:
            b = run["nb"][j]
            rab = state.pos[i] - state.pos[b]
            vab = state.vel[i] - state.vel[b]
            cosang = float(rab @ vab / max(np.linalg.norm(rab) * np.linalg.norm(vab), 1e-300))
            print(f"    nb {b}: origin {state.origin[b]}, r_ab/h {run['r'][j] / state.h[i]:.3f}, "
                  f"|v_ab| {np.linalg.norm(vab) / 1e5:.0f} km/s, angle(v_ab, r_ab) "
                  f"{np.degrees(np.arccos(np.clip(cosang, -1, 1))):.1f} deg, du_p "
                  f"{run['du_p'][j]:.3e}, du_v {run['du_v'][j]:.3e}")


if __name__ == "__main__":
    main()
