"""The paper's Table 3: the cost of IAD0 against standard SPH in a self-gravitating star.

What is measured
----------------
Quasi-random Sobol points (``scipy.stats.qmc.Sobol``, scrambled) in the unit ball, stretched
radially to a centrally condensed stellar core: each point keeps its direction and moves from
radius r0 to the radius r where the enclosed mass fraction m(r)/M equals (r0/1)^3 (the paper's
"stretching technique"). The paper's profile is the central core of a 15 Msun pre-collapse
star (Heger et al. 2005) with the Lattimer-Swesty EOS; we have neither, so the core is an
n = 3 polytrope (M = 1.4 Msun, R = 1e9 cm, density contrast 54) with the ideal gas, gamma = 4/3,
u on its adiabat. Sinc kernel n = 5, nb = 100, open box, self-gravity by the octree with
quadrupoles and the Price & Monaghan correction (``&gravity``), at theta = 0.6 and 0.3.

Each (N, threads, theta) runs in a fresh subprocess (OMP_NUM_THREADS and set_threads both set)
which builds the set once and evolves two copies of it, one ``std`` and one ``iad0``, in
alternating kick-drift-kick steps (so that a change of the machine's load hits both alike),
the velocities zeroed after every step (the frozen structure of the paper); the first step of
each is a warm-up (it converges h). The wall time per step and per phase (``ForceReport.timings``,
each the median over ``--steps`` timed steps):

* ``nd``: neighbours and density: tree build and reorder, superset lists, h and rho solve
  (``tree + lists + density``); for ``std`` it also filters the lists to the exact ones,
  which the ``iad0`` step does inside its IAD pass;
* ``cal``: the IAD0 coefficients (``iad``: tau, its inverse, and the list filtering);
* ``mom``: the momentum and energy equations (``forces``);
* ``grav``: gravity (octree build and walk, the softening correction);
* ``eos``: the equation of state;
* ``other``: the rest (time-step criteria, the integrator's kicks and drift, Python glue).

The overhead of the paper's eq. 27 is (t_cal_iad0 + t_mom_iad0 - t_mom_std) / t_tot_std;
since our IAD pass also does the list filtering that the std step does in ``nd``, the table
also gives the difference of whole steps, t_tot_iad0 / t_tot_std - 1, and the slope of
log t_tot against log N (least squares over the sizes run) per (threads, theta, scheme).
The "cpu" column is process CPU time / (wall x threads): below ~0.9 the threads did not get
the cores (the machine is shared).

The command::

    python -m pysph_iad iad-overhead-study                 # the paper's sizes up to 1.5e6
    python -m pysph_iad iad-overhead-study --quick         # 2e4 and 5e4, 1 thread, theta 0.6
    python -m pysph_iad iad-overhead-study --huge          # also 5e6 (~6 GB, long)
        [--sizes 20000,50000] [--threads 1,2] [--theta03-sizes 50000,150000] [--steps 3]
        [--clock wall|cpu] [--json iad_overhead.json] [--table-only]

(``benchmarks/iad_overhead.py`` runs the same with ``--json benchmarks/results/iad_overhead.json``.)

Results are appended to the JSON file as each configuration finishes (so a long run that is
stopped keeps what it measured); ``--table-only`` prints the table of a JSON file again.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

SIZES = (20_000, 50_000, 150_000, 500_000, 1_500_000)
HUGE = 5_000_000
THETA03_SIZES = (50_000, 150_000)       # the paper's theta = 0.3 rows (serial)
MSUN = 1.989e33

# the paper's Table 3: (N, threads, theta): (t_tot_std, t_mom_std, t_tot_iad0, t_cal, t_mom_iad0, overhead %)
PAPER = {
    (20_000, 1, 0.6): (3.84, 0.85, 4.51, 0.55, 0.99, 17.97),
    (50_000, 1, 0.6): (11.27, 2.45, 13.32, 1.40, 3.05, 17.75),
    (150_000, 1, 0.6): (40.29, 8.12, 47.18, 4.80, 10.26, 17.22),
    (500_000, 1, 0.6): (148.87, 28.24, 175.40, 18.11, 36.42, 17.66),
    (1_500_000, 1, 0.6): (474.68, 88.50, 558.69, 56.33, 116.56, 17.78),
    (5_000_000, 1, 0.6): (1750.95, 341.29, 2082.26, 198.11, 473.78, 18.88),
    (500_000, 12, 0.6): (27.27, 3.73, 30.37, 1.73, 4.33, 8.50),
    (5_000_000, 12, 0.6): (311.51, 38.08, 347.76, 18.23, 48.70, 9.26),
    (50_000, 1, 0.3): (14.28, 2.47, 16.46, 1.42, 3.09, 14.29),
    (150_000, 1, 0.3): (48.25, 8.16, 55.10, 4.81, 10.22, 14.24),
}
PAPER_SLOPE = {"std": 1.0907, "iad0": 1.0919}
PHASES = ("nd", "cal", "mom", "grav", "eos", "other")


def core_star(n: int, seed: int = 0):
    """(pos, mass, h, u) of N equal-mass particles: Sobol points in the unit ball stretched
    to the n = 3 polytrope's m(r)."""
    import numpy as np
    from scipy.stats import qmc

    from pysph_iad.reference.lane_emden import Polytrope
    from pysph_iad.scenes.ics.stellar_setup import smoothing_lengths

    poly = Polytrope(3.0, 1.4 * MSUN, 1.0e9)
    need = int(math.ceil(n * 6.0 / math.pi * 1.02)) + 64     # the ball fills pi/6 of the cube
    sob = qmc.Sobol(d=3, scramble=True, seed=seed)
    pts = 2.0 * sob.random_base2(int(math.ceil(math.log2(need)))) - 1.0
    r0 = np.sqrt(np.einsum("ij,ij->i", pts, pts))
    inside = np.flatnonzero((r0 < 1.0) & (r0 > 0.0))[:n]
    if inside.size < n:
        raise RuntimeError("too few Sobol points inside the ball")
    pts, r0 = pts[inside], r0[inside]
    r = poly.radius_of_mass(r0**3 * poly.mass)
    pos = pts * (r / r0)[:, None]
    m = poly.mass / n
    mass = np.full(n, m)
    h = smoothing_lengths(poly, r, m, 100.0)
    u = poly.specific_internal_energy(r, 4.0 / 3.0)
    return pos, mass, h, u


def config(scheme: str, theta: float):
    from pysph_iad.scenes.loader import config_from_text
    lo, hi = -2.0e9, 2.0e9
    return config_from_text(
        "&run scene = 'sedov', t_end = 1 /",     # the scene is a placeholder: the step never reads it
        overrides={"domain": {"ndim": 3, "box_lo": [lo] * 3, "box_hi": [hi] * 3,
                              "periodic": [False] * 3},
                   "sph": {"scheme": scheme, "nb": 100.0, "kernel": "sinc", "kernel_index": 5.0,
                           "preset": "paper"},
                   "eos": {"kind": "ideal", "gamma": 4.0 / 3.0},
                   "gravity": {"enabled": True, "theta": theta, "quadrupole": True}})


def child(n: int, threads: int, theta: float, steps: int, clock: str = "wall") -> dict[str, Any]:
    wall_clock = time.perf_counter
    if clock == "cpu":
        # the step's phase timers (time.perf_counter in pysph_iad.timestepping.step) read the process's CPU
        # time instead: on a shared machine a phase then costs what it computes, not what the
        # other jobs took from it (with threads > 1: CPU seconds summed over the threads)
        time.perf_counter = time.process_time
    import numpy as np

    from pysph_iad.core.state import ParticleState
    from pysph_iad.timestepping.integrator import kdk_step
    from pysph_iad.timestepping.step import Step, set_threads

    nthr = set_threads(threads)
    t0 = time.perf_counter()
    pos, mass, h, u = core_star(n)
    t_setup = time.perf_counter() - t0
    runs = {}
    for scheme in ("std", "iad0"):
        solver = Step.from_config(config(scheme, theta))
        state = ParticleState(pos=pos.copy(), vel=np.zeros((n, 3)), mass=mass.copy(), u=u.copy(),
                              h=h.copy(), ids=np.arange(n))
        rep = solver.compute(state)             # converges h from the set-up's guess
        state.dt = rep.dt
        runs[scheme] = {"solver": solver, "state": state, "tot": [], "wall": [], "cpu": 0.0,
                        "phases": {k: [] for k in PHASES}, "report": rep}
    del pos, mass, h, u
    for k in range(steps + 1):
        for scheme, r in runs.items():
            state = r["state"]
            c0, w0 = time.process_time(), wall_clock()
            new, rep = kdk_step(state, r["solver"], state.dt)
            new.vel[:] = 0.0                    # the frozen structure
            new.dt = rep.dt
            wall = wall_clock() - w0
            cpu = time.process_time() - c0
            r["state"], r["report"] = new, rep
            if k == 0:
                continue                        # warm-up
            t = rep.timings
            ph = {"nd": t.get("tree", 0.0) + t.get("lists", 0.0) + t.get("density", 0.0),
                  "cal": t.get("iad", 0.0), "mom": t.get("forces", 0.0),
                  "grav": t.get("gravity", 0.0), "eos": t.get("eos", 0.0)}
            tot = cpu if clock == "cpu" else wall
            ph["other"] = tot - sum(ph.values())
            r["tot"].append(tot)
            r["wall"].append(wall)
            r["cpu"] += cpu
            for key, v in ph.items():
                r["phases"][key].append(v)
    out: dict[str, Any] = {"n": n, "threads": nthr, "theta": theta, "steps": steps, "clock": clock,
                           "setup_s": t_setup, "load": os.getloadavg()[0]}
    for scheme, r in runs.items():
        out[scheme] = {"tot": statistics.median(r["tot"]), "tot_all": r["tot"],
                       "wall": statistics.median(r["wall"]),
                       "cpu_use": r["cpu"] / (sum(r["wall"]) * nthr),
                       "phases": {k: statistics.median(v) for k, v in r["phases"].items()},
                       "nneigh_mean": r["report"].nneigh_mean, "n_fallback": r["report"].n_fallback}
    return out


def spawn(n: int, threads: int, theta: float, steps: int, clock: str) -> dict[str, Any]:
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    proc = subprocess.run([sys.executable, "-m", "pysph_iad.studies.iad_overhead", "--child",
                           json.dumps([n, threads, theta, steps, clock])],
                          env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"child N={n} threads={threads} theta={theta} failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def overheads(r: dict[str, Any]) -> tuple[float, float]:
    """(eq. 27, whole-step) overheads of one configuration, as fractions."""
    s, i = r["std"], r["iad0"]
    eq27 = (i["phases"]["cal"] + i["phases"]["mom"] - s["phases"]["mom"]) / s["tot"]
    return eq27, i["tot"] / s["tot"] - 1.0


def slope(points: list[tuple[int, float]]) -> float:
    import numpy as np
    if len(points) < 2:
        return float("nan")
    x, y = np.log([p[0] for p in points]), np.log([p[1] for p in points])
    return float(np.polyfit(x, y, 1)[0])


def table(results: list[dict[str, Any]]) -> str:
    lines = []
    hdr = (f"{'N':>9} {'thr':>3} {'theta':>5} | {'t_tot std':>9} {'t_mom std':>9} | {'t_tot iad0':>10} "
           f"{'t_cal':>7} {'t_mom':>7} | {'eq.27':>6} {'whole':>6} | {'paper eq.27':>11} | "
           f"{'nd':>6} {'grav':>6} {'eos':>6} {'other':>6} (iad0) | {'cpu':>4} {'load':>4}")
    clocks = sorted({r.get("clock", "wall") for r in results})
    lines.append(f"times: {'/'.join(clocks)}-clock seconds per step (median); nd/grav/eos/other of the iad0 step")
    lines.append(hdr)
    lines.append("-" * len(hdr))
    for r in sorted(results, key=lambda r: (r["theta"] != 0.6, r["threads"], r["n"])):
        s, i = r["std"], r["iad0"]
        eq27, whole = overheads(r)
        p = PAPER.get((r["n"], r["threads"], r["theta"]))
        ps = f"{p[5]:10.2f}%" if p else f"{'':>11}"
        cpu = min(s["cpu_use"], i["cpu_use"])
        lines.append(
            f"{r['n']:>9} {r['threads']:>3} {r['theta']:>5.1f} | {s['tot']:9.4f} {s['phases']['mom']:9.4f} | "
            f"{i['tot']:10.4f} {i['phases']['cal']:7.4f} {i['phases']['mom']:7.4f} | "
            f"{100 * eq27:5.1f}% {100 * whole:5.1f}% | {ps} | "
            f"{i['phases']['nd']:6.3f} {i['phases']['grav']:6.3f} {i['phases']['eos']:6.4f} "
            f"{i['phases']['other']:6.3f}        | {cpu:4.2f} {r.get('load', float('nan')):4.1f}")
    lines.append("")
    lines.append("slope of log t_tot against log N (paper, serial theta 0.6: std 1.0907, iad0 1.0919):")
    groups = sorted({(r["threads"], r["theta"]) for r in results})
    for thr, th in groups:
        rows = sorted((r for r in results if r["threads"] == thr and r["theta"] == th), key=lambda r: r["n"])
        if len(rows) < 2:
            continue
        sl = {sc: slope([(r["n"], r[sc]["tot"]) for r in rows]) for sc in ("std", "iad0")}
        lines.append(f"  threads {thr}, theta {th}: std {sl['std']:.3f}, iad0 {sl['iad0']:.3f} "
                     f"(N = {rows[0]['n']} ... {rows[-1]['n']})")
    return "\n".join(lines)


def markdown(results: list[dict[str, Any]]) -> str:
    """The table as markdown (for the README), the paper's figures beside ours."""
    out = ["| N | threads | theta | t_tot std | t_mom std | t_tot iad0 | t_cal iad0 | t_mom iad0 | "
           "eq. 27 | paper | whole step | nd / grav / eos (iad0) | load |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(results, key=lambda r: (r["theta"] != 0.6, r["threads"], r["n"])):
        s, i = r["std"], r["iad0"]
        eq27, whole = overheads(r)
        p = PAPER.get((r["n"], r["threads"], r["theta"]))
        out.append(f"| {r['n']:,} | {r['threads']} | {r['theta']} | {s['tot']:.3f} | {s['phases']['mom']:.3f} | "
                   f"{i['tot']:.3f} | {i['phases']['cal']:.3f} | {i['phases']['mom']:.3f} | "
                   f"{100 * eq27:.1f}% | {f'{p[5]:.1f}%' if p else ''} | {100 * whole:.1f}% | "
                   f"{i['phases']['nd']:.3f} / {i['phases']['grav']:.3f} / {i['phases']['eos']:.4f} | "
                   f"{r.get('load', float('nan')):.0f} |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pysph_iad iad-overhead-study", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--sizes", default=",".join(map(str, SIZES)))
    ap.add_argument("--huge", action="store_true", help=f"also N = {HUGE} (several GB, long)")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--theta03-sizes", default=",".join(map(str, THETA03_SIZES)),
                    help="sizes also run at theta = 0.3 (serial, as the paper)")
    ap.add_argument("--steps", type=int, default=3, help="timed steps per scheme (after a warm-up)")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                    help="time the steps and phases by the wall clock (the paper's) or by the "
                    "process's CPU time (a shared machine: what each phase computes; with 2 "
                    "threads, CPU seconds of both)")
    ap.add_argument("--quick", action="store_true", help="2e4 and 5e4, 1 thread, theta 0.6, 2 steps")
    ap.add_argument("--json", type=Path, default=Path("iad_overhead.json"))
    ap.add_argument("--table-only", action="store_true", help="print the table of --json and stop")
    ap.add_argument("--markdown", action="store_true", help="with --table-only: as markdown too")
    a = ap.parse_args(argv)
    if a.child:
        n, threads, theta, steps, clock = json.loads(a.child)
        print(json.dumps(child(int(n), int(threads), float(theta), int(steps), clock)))
        return 0
    if a.table_only:
        results = [r for path in str(a.json).split(",") for r in json.loads(Path(path).read_text())["results"]]
        print(table(results))
        if a.markdown:
            print()
            print(markdown(results))
        return 0
    sizes = [int(float(s)) for s in a.sizes.split(",") if s]
    threads = [int(t) for t in a.threads.split(",") if t]
    t03 = [int(float(s)) for s in a.theta03_sizes.split(",") if s]
    steps = a.steps
    if a.quick:
        sizes, threads, t03, steps = [20_000, 50_000], [1], [], 2
    if a.huge:
        sizes.append(HUGE)
    configs = [(n, thr, 0.6) for thr in threads for n in sizes]
    configs += [(n, 1, 0.3) for n in t03 if 1 in threads]
    configs.sort(key=lambda c: c[0])       # small first: a stopped run keeps the small sizes
    a.json.parent.mkdir(parents=True, exist_ok=True)
    results: list[dict[str, Any]] = []
    meta = {"machine": os.uname().nodename, "cores": os.cpu_count(), "started": time.strftime("%Y-%m-%d %H:%M:%S"),
            "command": " ".join(sys.argv)}
    for n, thr, th in configs:
        t0 = time.perf_counter()
        r = spawn(n, thr, th, steps, a.clock)
        results.append(r)
        a.json.write_text(json.dumps({"meta": meta, "results": results}, indent=1))
        eq27, whole = overheads(r)
        print(f"N = {n:>8}, {thr} thread(s), theta {th} ({a.clock} clock): std {r['std']['tot']:.3f} s, iad0 "
              f"{r['iad0']['tot']:.3f} s per step, eq. 27 {100 * eq27:.1f}%, whole step "
              f"{100 * whole:.1f}% (load {r['load']:.1f}; {time.perf_counter() - t0:.0f} s)", flush=True)
    print()
    print(table(results))
    print(f"\n(written to {a.json})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
