"""Time to solution with self-gravity: the shipped n = 3/2 polytrope
(``inputs/polytrope_n1.5.nml``, 5000 particles) over one radial oscillation period (~10 s,
README "Self-gravity and polytropes"), on individual (block) and on global time steps, one
after the other from the same relaxed star.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/time_to_solution_gravity.py \
        [--particles 5000] [--t-end 10] [--dt-snap 10] [--threads 1] [--star FILE] [--epot]

The star is relaxed once (as the namelist does it) and written to ``--star`` (reused when it
exists). Prints per mode: substeps (steps), particle updates and updates per unit simulated
time, wall and CPU time (the CPU time is the steadier figure on a shared machine), the
evaluations' and the gravity term's CPU time (and the gravity's wall time), |dE|/E0 at the outputs (block ends: every particle synchronised)
and over every step, the end's R_s and rho_c errors against the model (the scene's
``measure``) and against the global run; then block / global ratios.

``--merger``: the shipped white-dwarf merger (``inputs/wd_merger.nml``, 2 x 2000 particles,
with the scene's braking, applied to the active particles only) to ``--t-end``: the same
columns, with the energy budget e_tot - W (W the braking's work), the separation and Lz.

``--epot``: walks the first block again substep by substep and compares, after each, the
diagnostics' E_pot = 0.5 sum m phi (the inactive particles' phi from their last evaluation)
with a full potential pass over every particle at the current positions, and times that pass
against the substep (what a full pass per substep, or per block end, would cost).
"""
from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from pysph_iad.io.diagnostics import read_diagnostics
from pysph_iad.physics.terms import gravity as gravity_term
from pysph_iad.run.driver import Run, run
from pysph_iad.scenes.loader import load_config
from pysph_iad.timestepping import blocksteps
from pysph_iad.timestepping.step import Step, set_threads

ROOT = Path(__file__).resolve().parents[1]
N15 = ROOT / "inputs" / "polytrope_n1.5.nml"


def config(particles: int, individual: bool, t_end: float, dt_snap: float, star: Path | None,
           extra: dict | None = None):
    scene = {"particles": particles}
    if star is not None:
        scene["relaxed_star"] = str(star)
    over = {"polytrope": scene, "run": {"t_end": t_end}, "sph": {"preset": "paper"},
            "timestep": {"individual": individual} | (extra or {}),
            "output": {"plots": False, "dt_snap": dt_snap, "progress_every": 10**6}}
    return load_config(N15, over)


def relaxed_star(particles: int, path: Path, threads: int) -> Path:
    if path.is_file():
        return path
    out = Path(tempfile.mkdtemp(prefix="ttsg_relax_"))
    cfg = config(particles, False, 1e-6, 1.0, None)
    run(cfg, output_dir=out, quiet=True, threads=threads, max_steps=1)
    path.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(out / "relaxed_star.hdf5", path)
    return path


class GravityClock:
    """Seconds spent in the gravity term (SelfGravity.apply) and in the whole force
    evaluations (Step.compute), wall and CPU (process time: the steadier figure on a shared
    machine, with one thread), patched in for a run."""

    def __init__(self) -> None:
        self.seconds = self.cpu = self.eval_cpu = 0.0
        self._apply = gravity_term.SelfGravity.apply
        self._compute = Step.compute

    def __enter__(self) -> "GravityClock":
        clock, apply, compute = self, self._apply, self._compute

        def timed(term, state, geo, t):
            t0, c0 = time.perf_counter(), time.process_time()
            apply(term, state, geo, t)
            clock.seconds += time.perf_counter() - t0
            clock.cpu += time.process_time() - c0

        def timed_compute(step, *a, **kw):
            c0 = time.process_time()
            try:
                return compute(step, *a, **kw)
            finally:
                clock.eval_cpu += time.process_time() - c0
        gravity_term.SelfGravity.apply = timed
        Step.compute = timed_compute
        return self

    def __exit__(self, *exc) -> None:
        gravity_term.SelfGravity.apply = self._apply
        Step.compute = self._compute


def one(particles: int, individual: bool, t_end: float, dt_snap: float, star: Path,
        threads: int, extra: dict | None = None) -> dict:
    cfg = config(particles, individual, t_end, dt_snap, star, extra)
    out = Path(tempfile.mkdtemp(prefix=f"ttsg_{individual}_"))
    with GravityClock() as g:
        t0, c0 = time.perf_counter(), time.process_time()
        res = run(cfg, output_dir=out, quiet=True, threads=threads)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    d = read_diagnostics(out / "diagnostics.csv")
    e = d["e_tot"]
    de = (e - e[0]) / abs(e[0])
    sync = np.abs(d["time"] / dt_snap - np.round(d["time"] / dt_snap)) < 1e-9
    rep = json.loads((out / "polytrope_report.json").read_text())
    levels = np.bincount(res.state.level) if res.state.has("level") else np.zeros(0, int)
    return {"mode": "block" if individual else "global", "steps": res.steps,
            "updates": res.updates, "n": res.state.n, "wall": wall, "cpu": cpu,
            "t_grav": g.seconds, "cpu_grav": g.cpu, "cpu_eval": g.eval_cpu, "dE_sync": float(np.max(np.abs(de[sync]))),
            "dE_end": float(de[-1]), "dE_max": float(np.max(np.abs(de))),
            "dr_s": rep["dr_s"], "drho_c": rep["drho_c"], "r_s": rep["r_s"], "rho_c": rep["rho_c"],
            "t_eval": res.t_eval, "t_book": res.t_book, "t": float(res.state.time),
            "levels": {int(k): int(c) for k, c in enumerate(levels) if c}}


def epot_check(particles: int, dt_snap: float, star: Path, threads: int) -> None:
    """The first block substep by substep: the diagnostics' E_pot against a full pass."""
    set_threads(threads)
    cfg = config(particles, True, dt_snap, dt_snap, star)
    r = Run(cfg, Path(tempfile.mkdtemp(prefix="ttsg_epot_")), quiet=True)
    step = r.step
    grav = step.term("gravity")
    state = r.scene.setup(cfg, r.outdir)
    block = blocksteps.begin(state, step, dt_snap)
    from pysph_iad.io.diagnostics import energies
    e0 = energies(state)["e_tot"]
    worst, t_sub, t_full, k, at = 0.0, 0.0, 0.0, 0, (0.0, 0)
    while not block.done:
        t0 = time.perf_counter()
        state, _, _, nact = blocksteps.block_substep(state, step, block)
        t_sub += time.perf_counter() - t0
        t0 = time.perf_counter()
        if grav.shared_tree:
            g = grav.gravity.kdtree(state.pos, state.mass, state.h, step.search)
        else:
            g = grav.gravity.tree(state.pos, state.mass, state.h)
        t_full += time.perf_counter() - t0
        stale = 0.5 * float(np.dot(state.mass, state.phi))
        err = (stale - g.epot) / abs(e0)
        worst = max(worst, abs(err))
        k += 1
        if abs(err) == worst and worst > 0:
            at = (block.now, nact)
    if worst > 0:
        print(f"  the largest at t = {at[0]:.4f} ({at[1]} of {state.n} active); 0 where every "
              f"particle is active (the block's end)")
    print(f"  first block: {k} substeps, largest |E_pot error| / |E0| {worst:.2e}; a full potential "
          f"pass {1e3 * t_full / k:.1f} ms against {1e3 * t_sub / k:.1f} ms per substep "
          f"(one per block end: {100 * t_full / k / (t_sub / 1):.2f}% of the block)")


def merger(individual: bool, t_end: float, dt_snap: float, threads: int, particles: int,
           star: Path) -> dict:
    """The shipped merger (``inputs/wd_merger.nml``: 2 x 2000 particles, the braking of eq. 23
    until P = 29.3 s) to t_end, from the relaxed star file ``star`` (built when missing)."""
    from pysph_iad.config.shipped import shipped_namelist
    from pysph_iad.io.diagnostics import read_series
    over = {"wd_merger": {"particles": particles, "relaxed_star": str(star)},
            "run": {"t_end": t_end}, "timestep": {"individual": individual},
            "sph": {"preset": "paper"},
            "output": {"plots": False, "dt_snap": dt_snap, "progress_every": 10**6}}
    cfg = load_config(shipped_namelist("wd_merger.nml"), over)
    out = Path(tempfile.mkdtemp(prefix=f"ttsg_merger_{individual}_"))
    with GravityClock() as g:
        t0, c0 = time.perf_counter(), time.process_time()
        res = run(cfg, output_dir=out, quiet=True, threads=threads)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    d = read_diagnostics(out / "diagnostics.csv")
    sync = np.abs(d["time"] / dt_snap - np.round(d["time"] / dt_snap)) < 1e-9
    work = float(d["e_work"][-1])
    budget = d["e_budget"] - d["e_budget"][0]
    s = read_series(out / "scene_diagnostics.csv")
    levels = np.bincount(res.state.level) if res.state.has("level") else np.zeros(0, int)
    return {"mode": "block" if individual else "global", "steps": res.steps, "updates": res.updates,
            "n": res.state.n, "wall": wall, "cpu": cpu, "t_grav": g.seconds, "cpu_grav": g.cpu,
            "cpu_eval": g.eval_cpu, "t": float(res.state.time),
            "work": work, "budget_sync": float(np.max(np.abs(budget[sync]))) / abs(d["e_tot"][0]),
            "budget_max": float(np.max(np.abs(budget))) / abs(d["e_tot"][0]),
            "separation_rs": float(s["separation_rs"][-1]), "lz_lz0": float(s["lz_lz0"][-1]),
            "t_eval": res.t_eval, "t_book": res.t_book,
            "levels": {int(k): int(c) for k, c in enumerate(levels) if c}}


def warm_up(cfg, threads: int) -> None:
    """Two steps of a run first (imports, the first calls into the library, the scene's
    model), so that the first timed run does not pay them."""
    run(cfg, output_dir=Path(tempfile.mkdtemp(prefix="ttsg_warm_")), quiet=True, threads=threads,
        max_steps=2)


def main_merger(args) -> None:
    star = args.star or Path(tempfile.gettempdir()) / f"ttsg_merger_star{args.particles}.hdf5"
    from pysph_iad.config.shipped import shipped_namelist
    warm_up(load_config(shipped_namelist("wd_merger.nml"),
                        {"wd_merger": {"particles": args.particles, "relaxed_star": str(star)},
                         "sph": {"preset": "paper"}, "output": {"plots": False}}), args.threads)
    rows = []
    for individual in (True, False):
        r = merger(individual, args.t_end, args.dt_snap, args.threads, args.particles, star)
        rows.append(r)
        print(f"merger {_run_head(r)}  braking work "
              f"{r['work']:.4e}  |d(E - W)|/|E0| at the outputs {r['budget_sync']:.2e} (max {r['budget_max']:.2e})  "
              f"d12/R_s {r['separation_rs']:.4f}  Lz/Lz0 {r['lz_lz0']:.5f}{_block_tail(r)}", flush=True)
    b, g = rows
    print(f"  block / global: {_cost_ratios(b, g)}; work "
          f"{b['work'] / g['work'] - 1:+.2e}, d12 {b['separation_rs'] / g['separation_rs'] - 1:+.2e}, "
          f"Lz {b['lz_lz0'] / g['lz_lz0'] - 1:+.2e} relative to global")


def _run_head(r: dict) -> str:
    """A run's size, span, mode, steps, particle updates and cost (the start of its line)."""
    return (f"N={r['n']} to t={r['t']:g} {r['mode']:6s}: steps {r['steps']:5d}  updates "
            f"{r['updates']:9d} ({r['updates'] / r['n']:.1f} N, {r['updates'] / r['n'] / r['t']:.2f} N per s)  "
            f"{_cost(r)}")


def _block_tail(r: dict) -> str:
    """A block-step run's bookkeeping time and levels ('' for a global run)."""
    if r["mode"] != "block":
        return ""
    return f"  bookkeeping {r['t_book']:.1f} s of {r['t_book'] + r['t_eval']:.1f}  levels {r['levels']}"


def _cost(r: dict) -> str:
    """A run's wall and CPU time, split into the evaluations and their gravity."""
    return (f"wall {r['wall']:6.1f} s  cpu {r['cpu']:6.1f} s (evaluations {r['cpu_eval']:.1f}, gravity "
            f"{r['cpu_grav']:.1f}; gravity wall {r['t_grav']:.1f} s)")


def _cost_ratios(b: dict, g: dict) -> str:
    """Block over global: updates, wall, CPU, the evaluations' and the gravity's CPU."""
    return (f"updates {b['updates'] / g['updates']:.3f}, wall {b['wall'] / g['wall']:.2f}, "
            f"cpu {b['cpu'] / g['cpu']:.2f}, evaluations' cpu {b['cpu_eval'] / g['cpu_eval']:.2f}, gravity cpu "
            f"{b['cpu_grav'] / max(g['cpu_grav'], 1e-9):.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, default=5000)
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--dt-snap", type=float, default=10.0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--star", type=Path, default=None)
    ap.add_argument("--epot", action="store_true")
    ap.add_argument("--signal", default="", help="also set &timestep signal (e.g. 'pair')")
    ap.add_argument("--courant", type=float, default=0.0, help="&timestep courant (0: shipped)")
    ap.add_argument("--merger", action="store_true",
                    help="the shipped merger instead (--particles per star, default 2000 as shipped)")
    args = ap.parse_args()
    if args.merger:
        if args.particles == 5000:
            args.particles = 2000
        main_merger(args)
        return
    star = args.star or Path(tempfile.gettempdir()) / f"ttsg_star{args.particles}.hdf5"
    t0 = time.perf_counter()
    relaxed_star(args.particles, star, args.threads)
    print(f"relaxed star {star} ({time.perf_counter() - t0:.0f} s)", flush=True)
    warm_up(config(args.particles, True, args.t_end, args.dt_snap, star), args.threads)
    extra = {}
    if args.signal:
        extra["signal"] = args.signal
    if args.courant > 0:
        extra["courant"] = args.courant
    rows = []
    for individual in (True, False):
        r = one(args.particles, individual, args.t_end, args.dt_snap, star, args.threads, extra)
        rows.append(r)
        print(f"polytrope {_run_head(r)}  |dE|/E0 at the outputs {r['dE_sync']:.2e} (end {r['dE_end']:+.2e}, "
              f"max {r['dE_max']:.2e})  dR_s/R_s {r['dr_s']:+.4f}  drho_c/rho_c {r['drho_c']:+.4f}"
              f"{_block_tail(r)}", flush=True)
    b, g = rows
    print(f"  block / global: {_cost_ratios(b, g)}; R_s "
          f"{b['r_s'] / g['r_s'] - 1:+.2e}, rho_c {b['rho_c'] / g['rho_c'] - 1:+.2e} relative to global")
    if args.epot:
        epot_check(args.particles, args.dt_snap, star, args.threads)


if __name__ == "__main__":
    main()
