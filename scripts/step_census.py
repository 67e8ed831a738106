"""What sets the time step, and how far a step moves the integrated density (the README's
figures on the default preset's Sedov cost and on the step guard come from it).

    # per particle, which criterion (Courant, force, energy) sets its step, in one evaluation of
    # a snapshot: how many particles lie within 2x of the smallest step, which criterion sets
    # theirs, and where they are (median radius from the origin, median u)
    .venv/bin/python scripts/step_census.py criteria SNAPSHOT [SNAPSHOT ...]
    # a run of NAMELIST (``--set group.key=value`` overrides, from &sph preset = 'paper' unless
    # set): the largest dt |d ln rho/dt| any particle takes in a step (the integrator's guard,
    # pysph_iad.timestepping.integrator.MAX_DLNRHO, refuses a step above it)
    .venv/bin/python scripts/step_census.py dlnrho NAMELIST [--set group.key=value ...]

Both on global steps: ``criteria`` evaluates the snapshot's namelist with ``individual =
.false.``; ``dlnrho`` wraps the global kick-drift-kick (set ``timestep.individual=false`` for a
namelist with block steps).

    # a run of NAMELIST on its block steps: over every substep, what set each active particle's
    # step limit (its own Courant, force or energy criterion, or the limiter: a factor times a
    # neighbour's limit, or 1 times it for a strict pair, limiter_dlnrho), weighted by the
    # updates, and how much of its limit the power-of-two level used (step / limit)
    .venv/bin/python scripts/step_census.py blocks NAMELIST [--set group.key=value ...]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from star_entropy import _config  # noqa: E402  (the --set parsing, from preset 'paper')


def criteria(snapshots: list[str]) -> None:
    from pysph_iad.io.snapshot import read_snapshot
    from pysph_iad.scenes.loader import config_from_text
    from pysph_iad.timestepping.step import Step
    for snap in snapshots:
        st, meta = read_snapshot(snap)
        cfg = config_from_text(meta.namelist_text.replace("individual = .true.",
                                                          "individual = .false."))
        step = Step.from_config(cfg)
        step.compute(st)
        hy = step.term("hydro")
        h = step.search.timestep_h(st)
        limits = np.vstack([hy.courant * h / np.maximum(hy.vsig, 1e-300),
                            hy.force * np.sqrt(h / np.maximum(np.linalg.norm(st.acc, axis=1), 1e-300)),
                            hy.energy * st.u / np.maximum(np.abs(st.dudt), 1e-300)])
        dt = limits.min(axis=0)
        near = dt < 2.0 * dt.min()
        which = np.bincount(np.argmin(limits, axis=0)[near], minlength=3)
        r = np.linalg.norm(st.pos, axis=1)
        print(f"{snap} ({cfg.sph.method_label}, t = {st.time:.4g}): smallest step {dt.min():.3g}; "
              f"{int(near.sum())} particles within 2x of it, set by Courant {which[0]}, force "
              f"{which[1]}, energy {which[2]}; their median r {np.median(r[near]):.3f}, median u "
              f"{np.median(st.u[near]):.3g}")


def dlnrho(namelist: str, sets: list[str]) -> None:
    import pysph_iad.run.driver as driver
    import pysph_iad.timestepping.integrator as integrator
    cfg = _config(namelist, [*sets, "output.plots=false"])
    worst = {"x": 0.0, "steps": 0}
    real = integrator.kdk_step

    def kdk(state, step, dt):
        new, rep = real(state, step, dt)
        for s in (state, new):
            if s.has("drhodt"):
                worst["x"] = max(worst["x"], float(np.max(np.abs(dt * s.drhodt / s.rho))))
        worst["steps"] += 1
        return new, rep

    driver.kdk_step = kdk
    driver.run(cfg, output_dir=Path(tempfile.mkdtemp(prefix="step_census_")), quiet=True)
    print(f"{namelist} ({cfg.sph.method_label}, {' '.join(sets)}): largest dt |d ln rho/dt| "
          f"{worst['x']:.3g} over {worst['steps']} steps (the guard: {integrator.MAX_DLNRHO})")


def blocks(namelist: str, sets: list[str]) -> None:
    import collections

    import pysph_iad.run.driver as driver
    import pysph_iad.timestepping.blocksteps as bs
    cfg = _config(namelist, [*sets, "output.plots=false", "timestep.individual=true"])
    tally: collections.Counter = collections.Counter()
    used: list[np.ndarray] = []
    real_limits, real_substep = bs._new_limits, bs.block_substep

    def limits(state, step, act, limiter):
        real_limits(state, step, act, limiter)
        if act.size == 0:
            return
        hy = step.term("hydro")
        h = step.search.timestep_h(state)
        amag = np.linalg.norm(state.acc[act], axis=1)
        own = np.vstack([hy.courant * h[act] / np.maximum(hy.vsig[act], 1e-300),
                         hy.force * np.sqrt(h[act] / np.maximum(amag, 1e-300)),
                         np.where(state.dudt[act] < 0, hy.energy * state.u[act]
                                  / np.maximum(-state.dudt[act], 1e-300), np.inf)])
        lim = state.dt_limit[act]
        which = np.array(["courant", "force", "energy"])[np.argmin(own, axis=0)]
        capped = lim < own.min(axis=0) * (1 - 1e-12)
        # a capped particle: strict if its cap is a neighbour's limit times 1
        s = step.search
        nnb = s.nnb[act].astype(np.int64)
        ia = np.repeat(np.arange(act.size), nnb)
        first = np.cumsum(nnb) - nnb
        b = s.nlist[np.repeat(s.noff[act], nnb) + np.arange(int(nnb.sum())) - np.repeat(first, nnb)] - 1
        nb_lim = np.where(state.active[b] != 0, step.dt_part[b], state.dt_limit[b])
        nb_min = np.full(act.size, np.inf)
        np.minimum.at(nb_min, ia, nb_lim)
        strict = capped & (np.abs(lim - nb_min) <= 1e-12 * lim)
        which = np.where(capped, np.where(strict, "limiter (strict pair)", f"limiter (x{limiter.factor:g})"), which)
        for w, c in zip(*np.unique(which, return_counts=True)):
            tally[str(w)] += int(c)

    def substep(state, step, block):
        out = real_substep(state, step, block)
        act = np.flatnonzero(out[0].active)
        if act.size:
            t0, t1 = block.time(out[0].tick0[act]), block.time(out[0].tick1[act])
            ok = t1 > t0
            used.append((t1 - t0)[ok] / out[0].dt_limit[act][ok])
        return out

    bs._new_limits, bs.block_substep, driver.block_substep = limits, substep, substep
    res = driver.run(cfg, output_dir=Path(tempfile.mkdtemp(prefix="step_census_")), quiet=True)
    total = sum(tally.values())
    frac = np.concatenate(used) if used else np.zeros(1)
    print(f"{namelist} ({cfg.sph.method_label}, {' '.join(sets)}): {res.steps} substeps, "
          f"{res.updates} updates ({res.updates / res.state.n:.1f} N); what set the active "
          "particles' limits, by updates: " + ", ".join(f"{k} {v / total:.1%}" for k, v in tally.most_common())
          + f"; their step / limit (the levels' powers of two): median {np.median(frac):.2f}, "
          f"mean {np.mean(frac):.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    c = sub.add_parser("criteria")
    c.add_argument("snapshots", nargs="+")
    d = sub.add_parser("dlnrho")
    d.add_argument("namelist")
    d.add_argument("--set", action="append", default=[], dest="sets")
    bl = sub.add_parser("blocks")
    bl.add_argument("namelist")
    bl.add_argument("--set", action="append", default=[], dest="sets")
    a = ap.parse_args()
    if a.what == "criteria":
        criteria(a.snapshots)
    elif a.what == "blocks":
        blocks(a.namelist, a.sets)
    else:
        dlnrho(a.namelist, a.sets)


if __name__ == "__main__":
    main()
