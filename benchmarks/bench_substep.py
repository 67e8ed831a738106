"""What a block-step substep costs against what it updates, on a real Sedov state.

    .venv/bin/python benchmarks/bench_substep.py [--nside 32] [--preset continuity_ve]
        [--t 0.04] [--fractions 1,0.5,0.3,0.1,0.03,0.01] [--repeat 5] [--threads 2]
        [--halo predicted|solved] [--deposit phantom|kernel]

The shipped Sedov namelist (``inputs/sedov.nml``, block steps, the preset given) runs to
``--t`` (the state of a real blast: the shell, the hot centre, the cold ambient); then, for
each active fraction f, the f N particles with the smallest step limit (those a real substep
finds active: the finest levels) are put on the finest level and every other particle on
the block's step, and one substep (``pysph_iad.timestepping.blocksteps.block_substep``: drift, tree refit,
lists, h and density, IAD, forces, time step, kicks, limiter; then what the driver does after
each substep: the state's checks, the energy guard and the diagnostics row) is timed
``--repeat`` times on a copy of that state. The baseline, measured in the same run on the same state: one global
evaluation (``Step.compute`` of every particle, tree built), per particle.

Printed per fraction: the wall time per phase (ms), the cost per active particle update in
us, and its ratio to the global step's cost per particle (the issue's target: at most 1.5
from 100% down to 10% active, at most 3 at 1%); and since the particles with the shortest
steps are the blast's hottest, with the longest lists (the ceiling's 2 nb, where the average
is ~1.3 nb), the same ratio per list entry. The ratios are measured, not a timed test: on a
shared machine read them to ~20%.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

PHASES = ("drift", "tree", "lists", "density", "eos", "iad", "forces", "timestep", "kick", "limiter",
          "driver")


def real_state(nside: int, preset: str, t: float, threads: int, halo: str, deposit: str):
    """(cfg, step, state) of the shipped Sedov on block steps at time t (a block's end)."""
    from pysph_iad.run.driver import Run
    from pysph_iad.scenes.loader import config_from_text
    from pysph_iad.timestepping.step import set_threads
    text = (ROOT / "inputs" / "sedov.nml").read_text()
    text = text.replace("nside = 32", f"nside = {nside}").replace(
        "preset = 'continuity_ve'", f"preset = '{preset}'").replace("t_end = 0.1", f"t_end = {t}")
    text = text.replace("  dt_snap = 0.02", f"  dt_snap = {t}\n  plots = .false.").replace(
        "deposit = 'phantom'", f"deposit = '{deposit}'")
    cfg = config_from_text(text, f"<sedov {nside}>", overrides={"timestep": {"halo": halo}})
    set_threads(threads)
    r = Run(cfg, Path(tempfile.mkdtemp(prefix="bench_substep_")), quiet=True)
    res = r.execute()
    return cfg, r, res.state


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nside", type=int, default=32)
    ap.add_argument("--preset", default="continuity_ve", choices=("continuity_ve", "paper"))
    ap.add_argument("--t", type=float, default=0.04)
    ap.add_argument("--fractions", default="1,0.5,0.3,0.1,0.03,0.01")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--halo", default="predicted", choices=("predicted", "solved"))
    ap.add_argument("--deposit", default="phantom", choices=("phantom", "kernel"))
    args = ap.parse_args()
    from pysph_iad.io.diagnostics import DiagnosticsFile, conserved
    from pysph_iad.run.stability import EnergyGuard
    from pysph_iad.timestepping import blocksteps
    from pysph_iad.timestepping.blocksteps import LEVELS, TICKS, Block
    from pysph_iad.timestepping.integrator import unphysical

    cfg, run, state0 = real_state(args.nside, args.preset, args.t, args.threads, args.halo, args.deposit)
    guard = EnergyGuard.start(1.0, state0, 0.0)
    diag = DiagnosticsFile(Path(tempfile.mkdtemp(prefix="bench_substep_diag_")) / "diagnostics.csv")
    step = run.step
    n = state0.n
    # the baseline: one global evaluation of this state (tree built), per particle
    # (evaluated once first: the state at a block end carries the h of its last evaluation,
    # from which a global step's solve starts, as in a run; the tree is built each time)
    glob = []
    s = state0.copy()
    step.compute(s, predicted=True)
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        step.compute(s, predicted=True)
        glob.append(time.perf_counter() - t0)
    t_glob = statistics.median(glob)
    us_glob = 1e6 * t_glob / n
    nb_glob = float(step.search.nnb.mean())       # the global evaluation's mean list length
    ns_pair_glob = 1e9 * t_glob / float(step.search.nnb.sum())
    print(f"Sedov {args.nside}^3 ({cfg.sph.method_label}, halo {args.halo}) at t = {state0.time:.3g}, "
          f"{args.threads} threads: a global evaluation {1e3 * t_glob:.1f} ms = {us_glob:.2f} us "
          f"per particle (median of {args.repeat})")
    order = np.argsort(state0.dt_limit, kind="stable")
    fine = 6                      # the active particles' level: 2^6 substeps per block
    length = 0.02
    print(f"{'active':>8s} {'n':>7s} " + " ".join(f"{p:>8s}" for p in PHASES)
          + f" {'python':>8s} {'total':>8s} {'us/upd':>8s} {'ratio':>6s} {'nb/upd':>6s} {'ratio/pair':>10s}")
    for f in [float(x) for x in args.fractions.split(",")]:
        nact = max(1, int(round(f * n)))
        rows = []
        for _ in range(args.repeat):
            s = state0.copy()
            # a substep inside a block: the active ones open their second fine step at T0
            # (their opening kick with the last rates) and end it at 2 T0, everyone else is
            # inside the block's step; the tree is the run's last one, refitted
            # (the others two levels coarser, as the limiter allows without waking them: their
            # step of 4 T0 opened at tick 0, with its opening kicks: the half-step v, u and,
            # with the integrated rho, its half-step value and rate)
            T0 = TICKS >> fine
            coarse_len = length * 4 * T0 / TICKS
            s.level[:] = fine - 2
            s.level[order[:nact]] = fine
            s.tick0[:] = 0
            s.tick1[:] = 4 * T0
            s.tick0[order[:nact]] = T0
            s.tick1[order[:nact]] = 2 * T0
            coarse = np.ones(n, dtype=bool)
            coarse[order[:nact]] = False
            s.vel[coarse] += 0.5 * coarse_len * s.acc[coarse]
            s.u[coarse] += 0.5 * coarse_len * s.dudt[coarse]
            if step.continuity:
                rate = s.drhodt[coarse] / s.rho[coarse]
                s.rho_rate[coarse] = rate
                s.rho_half[coarse] = s.rho[coarse] * np.exp(0.5 * coarse_len * rate)
            block = Block(s.time - length * T0 / TICKS, length, T0, limiter=run.limiter,
                          tree_cost0=step.search.tree_cost0, tree_pad=step.search.tree_pad)
            t0 = time.perf_counter()
            s, rep, _, na = blocksteps.block_substep(s, step, block)
            t1 = time.perf_counter()
            # what the driver does after each substep (pysph_iad.run.driver.Run._substep): the
            # state's checks, the energy guard and the diagnostics row
            bad = unphysical(s)
            sums = conserved(s, blocksteps.open_steps(s, block))
            unstable = guard.check(s, 0.0, 0.0, sums["e_tot"])
            diag.append(s, 0.0, f"block:{na}", rep.n_fallback, 0.0, {}, 0.0, sums=sums)
            t2 = time.perf_counter()
            assert na == nact and not bad and not unstable, (na, nact, bad, unstable)
            pairs = float(step.search.nnb[np.flatnonzero(s.active)].sum())
            rows.append({**{p: rep.timings.get(p, 0.0) for p in PHASES}, "driver": t2 - t1,
                         "total": t2 - t0, "pairs": pairs})
        med = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
        py = med["total"] - sum(med[p] for p in PHASES)
        us = 1e6 * med["total"] / nact
        ns_pair = 1e9 * med["total"] / med["pairs"]
        print(f"{100 * f:7.1f}% {nact:7d} " + " ".join(f"{1e3 * med[p]:8.2f}" for p in PHASES)
              + f" {1e3 * py:8.2f} {1e3 * med['total']:8.2f} {us:8.2f} {us / us_glob:6.2f}"
              f" {med['pairs'] / nact:6.0f} {ns_pair / ns_pair_glob:10.2f}", flush=True)
    print(f"(phases in ms, medians; ratio: us per active update over the global evaluation's us per "
          f"particle (targets: <= 1.5 from 100% to 10%, <= 3 at 1%); nb/upd: the active particles' "
          f"mean list length (the global evaluation's: {nb_glob:.0f}); ratio/pair: "
          f"the same ratio per list entry, which the active particles' longer lists do not move)")
    _ = LEVELS


if __name__ == "__main__":
    sys.exit(main())
