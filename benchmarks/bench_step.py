"""Wall-clock cost and peak memory of one full hydro step (Step.compute).

What is measured
----------------
One call of ``Step.compute`` = tree build (including reordering the particle arrays
into tree order), density and h iteration, neighbour lists, EOS, IAD0 coefficients (iad0
only), momentum and energy equations, and the time-step criteria. The set-up is a 3D
periodic unit box holding an ``nside^3`` cubic lattice jittered by up to 0.2 spacing, with
small random velocities (so artificial viscosity is switched on for approaching pairs),
u in [1, 2), ideal gas gamma = 5/3, sinc kernel n = 5, nb = 100 and h initialised to
eta_from_nb(nb) times the spacing.

Each (N, threads, scheme) runs in a fresh subprocess (OMP_NUM_THREADS and set_threads both
set): one warm-up step (which also converges h from the initial guess), then ``--repeat``
timed steps with time.perf_counter; the median is reported. Per-phase times are the
medians of ForceReport.timings (eos: the EOS call per particle); "other" is the median of (total - tree - density - lists
- eos - iad - forces), i.e. time-step criteria and Python glue. Peak memory is the child's
``ru_maxrss`` minus that of a baseline child which only imports numpy and pysph_iad,
divided by N (so it includes the set-up arrays, not just the solver's work arrays).

The host has 2 cores shared with other work: the numbers are noisy (tens of per cent
between repeats is common), so read the PASS/MISS lines as indicative. The "cpu" column
(process CPU time / (wall x threads) over the timed steps) shows whether the threads
actually got the cores.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
PHASES = ("tree", "density", "lists", "eos", "iad", "forces")
TARGET_US = 5.0        # iad0, 2 threads, 64^3: us / particle / step
TARGET_OVERHEAD = 0.15
TARGET_SPEEDUP = 1.8
TARGET_BYTES = 1024.0  # per particle at 1e6


def source_hash() -> str:
    """Hash of the Fortran and Python sources: the editable install rebuilds on import, so a
    change during the run would mix code versions between configurations."""
    import hashlib
    h = hashlib.sha1()
    for f in sorted([*(HERE.parent / "fortran").rglob("*.f90"), *(HERE.parent / "fortran").rglob("*.inc"),
                     *(HERE.parent / "pysph_iad").glob("*.py")]):
        h.update(f.name.encode() + f.read_bytes())
    return h.hexdigest()[:12]


def _maxrss_bytes() -> int:
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024  # KiB on Linux


def child_baseline() -> dict[str, Any]:
    import numpy  # noqa: F401

    import pysph_iad.geometry.kernels  # noqa: F401
    import pysph_iad.scenes.ics.lattice  # noqa: F401
    import pysph_iad.timestepping.step  # noqa: F401
    return {"maxrss": _maxrss_bytes()}


def child_run(nside: int, threads: int, scheme: str, repeat: int, seed: int = 0) -> dict[str, Any]:
    import numpy as np
    sys.path.insert(0, str(HERE.parent / "tests"))
    from helpers import solver as make_step

    from pysph_iad.core.state import ParticleState
    from pysph_iad.geometry.kernels import eta_from_nb
    from pysph_iad.scenes.ics.lattice import cubic
    from pysph_iad.timestepping.step import set_threads

    nthr = set_threads(threads)
    nb = 100.0
    rng = np.random.default_rng(seed)
    lo, hi = np.full(3, -0.5), np.full(3, 0.5)
    pos = cubic(3, nside, lo, hi)
    n = pos.shape[0]
    pos += rng.uniform(-0.2, 0.2, (n, 3)) / nside
    pos = np.mod(pos + 0.5, 1.0) - 0.5
    vel = 0.05 * rng.normal(size=(n, 3))
    state = ParticleState(pos=pos, vel=vel, mass=np.full(n, 1.0 / n), u=1.0 + rng.random(n),
                          h=np.full(n, eta_from_nb(nb, 3) / nside), ids=np.arange(n))
    del pos, vel
    solver = make_step(3, scheme=scheme, nb=nb)   # box [-0.5, 0.5]^3, periodic, sinc n = 5
    setup_rss = _maxrss_bytes()
    totals: list[float] = []
    phases: dict[str, list[float]] = {k: [] for k in (*PHASES, "other")}
    report = None
    cpu = 0.0
    for step in range(repeat + 1):
        c0, t0 = time.process_time(), time.perf_counter()
        report = solver.compute(state)
        dt = time.perf_counter() - t0
        if step == 0:
            continue  # warm-up
        totals.append(dt)
        cpu += time.process_time() - c0
        named = 0.0
        for k in PHASES:
            phases[k].append(report.timings.get(k, 0.0))
            named += report.timings.get(k, 0.0)
        phases["other"].append(dt - named)
    assert report is not None
    return {"nside": nside, "n": n, "threads": nthr, "scheme": scheme, "repeat": repeat,
            "total_s": statistics.median(totals), "total_all_s": totals,
            "cpu_use": cpu / (sum(totals) * nthr),
            "phases_s": {k: statistics.median(v) for k, v in phases.items()},
            "nneigh_mean": report.nneigh_mean, "n_fallback": report.n_fallback,
            "maxrss": _maxrss_bytes(), "setup_maxrss": setup_rss}


def spawn(args: list[str], threads: int) -> dict[str, Any]:
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), *args],
                          env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"child {args} failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def us(r: dict[str, Any], t: float) -> float:
    return 1e6 * t / r["n"]


def flag(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def analyse(runs: list[dict[str, Any]], baseline: int) -> tuple[list[str], dict[str, Any]]:
    lines: list[str] = []
    idx = {(r["n"], r["threads"], r["scheme"]): r for r in runs}
    hdr = (f"{'N':>8} {'thr':>3} {'scheme':>6} | {'total':>7} | {'tree':>6} {'dens':>6} {'lists':>6} "
           f"{'eos':>6} {'iad':>6} {'forces':>6} {'other':>6} | {'nneigh':>6} {'B/part':>7} {'cpu':>4}")
    lines += ["us per particle per step (median)", hdr, "-" * len(hdr)]
    for r in runs:
        p = r["phases_s"]
        r["bytes_per_particle"] = (r["maxrss"] - baseline) / r["n"]
        lines.append(f"{r['n']:>8} {r['threads']:>3} {r['scheme']:>6} | {us(r, r['total_s']):7.2f} | "
                     + " ".join(f"{us(r, p[k]):6.2f}" for k in (*PHASES, "other"))
                     + f" | {r['nneigh_mean']:6.1f} {r['bytes_per_particle']:7.0f} {100 * r['cpu_use']:3.0f}%")
    lines.append(f"(B/part: peak RSS minus baseline {baseline / 2**20:.1f} MiB of interpreter + imports; "
                 "cpu: process CPU time / (wall time x threads) over the timed steps; "
                 "well under 100% means the threads did not get the cores)")
    derived: dict[str, Any] = {"overhead": [], "speedup": [], "memory": [], "targets": []}
    # eq. 27 counts what IAD0 adds: its coefficient pass (t_CAL) and the extra cost of its
    # momentum loop. Our IAD pass also shrinks the step's superset neighbour lists to the exact
    # ones, work that the std step does in its lists phase: so the lists phases are compared
    # too, or the filtering would be charged to IAD0 twice.
    lines += ["", "IAD0 overhead (same N, threads):  t_iad0/t_std - 1  |  eq. 27 "
              "(t_iad + (t_forces + t_lists)_iad0 - (t_forces + t_lists)_std)/t_std"]
    for (n, thr, sch), ri in sorted(idx.items()):
        rs = idx.get((n, thr, "std"))
        if sch != "iad0" or rs is None:
            continue
        ov = ri["total_s"] / rs["total_s"] - 1.0
        pi, ps = ri["phases_s"], rs["phases_s"]
        eq27 = (pi["iad"] + pi["forces"] + pi["lists"] - ps["forces"] - ps["lists"]) / rs["total_s"]
        derived["overhead"].append({"n": n, "threads": thr, "ratio": ov, "eq27": eq27})
        lines.append(f"  N={n:>8} thr={thr}: {100 * ov:+6.1f}% {flag(ov < TARGET_OVERHEAD)}  |  "
                     f"{100 * eq27:+6.1f}% {flag(eq27 < TARGET_OVERHEAD)}   (target < 15%)")
    lines += ["", "OpenMP speed-up t(1 thread)/t(2 threads)  (target > 1.8)"]
    for (n, thr, sch), r1 in sorted(idx.items()):
        r2 = idx.get((n, 2, sch))
        if thr != 1 or r2 is None:
            continue
        s = r1["total_s"] / r2["total_s"]
        derived["speedup"].append({"n": n, "scheme": sch, "speedup": s})
        lines.append(f"  N={n:>8} {sch:>5}: {s:5.2f} {flag(s > TARGET_SPEEDUP)}")
    lines += ["", "Peak memory per particle  (target < 1 KiB at N = 1e6)"]
    for r in runs:
        b = r["bytes_per_particle"]
        derived["memory"].append({"n": r["n"], "threads": r["threads"], "scheme": r["scheme"], "bytes": b})
        mark = flag(b < TARGET_BYTES) if r["n"] >= 10**6 else "    "
        lines.append(f"  N={r['n']:>8} thr={r['threads']} {r['scheme']:>5}: {b:7.0f} B {mark}")
    lines += ["", "Targets"]
    r = idx.get((64**3, 2, "iad0"))
    if r is None:
        lines.append("  iad0, 2 threads, 64^3 < 5 us/particle/step: not measured")
    else:
        v = us(r, r["total_s"])
        derived["targets"].append({"name": "iad0_64_2thr_us", "value": v, "pass": v < TARGET_US})
        lines.append(f"  iad0, 2 threads, 64^3 < 5 us/particle/step: {v:.2f} {flag(v < TARGET_US)}")
    for key, name, lim, cmp in (("overhead", "IAD0 overhead (eq. 27) < 15%", TARGET_OVERHEAD, "eq27"),
                                ("speedup", "OpenMP speed-up > 1.8", TARGET_SPEEDUP, "speedup")):
        vals = [d[cmp] for d in derived[key]]
        if vals:
            ok = max(vals) < lim if key == "overhead" else min(vals) > lim
            derived["targets"].append({"name": key, "worst": max(vals) if key == "overhead" else min(vals),
                                       "pass": ok})
            worst = max(vals) if key == "overhead" else min(vals)
            shown = f"{100 * worst:+.1f}%" if key == "overhead" else f"{worst:.2f}"
            lines.append(f"  {name}: worst {shown} {flag(ok)}")
    big = [d["bytes"] for d in derived["memory"] if d["n"] >= 10**6]
    if big:
        derived["targets"].append({"name": "memory_1e6", "worst": max(big), "pass": max(big) < TARGET_BYTES})
        lines.append(f"  peak memory at 1e6 < 1 KiB/particle: worst {max(big):.0f} B {flag(max(big) < TARGET_BYTES)}")
    else:
        lines.append("  peak memory at 1e6 < 1 KiB/particle: not measured")
    return lines, derived


def plot(runs: list[dict[str, Any]], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4))
    for sch in sorted({r["scheme"] for r in runs}):
        for thr in sorted({r["threads"] for r in runs}):
            sel = sorted((r for r in runs if r["scheme"] == sch and r["threads"] == thr), key=lambda r: r["n"])
            if sel:
                ax.plot([r["n"] for r in sel], [us(r, r["total_s"]) for r in sel], "o-",
                        label=f"{sch}, {thr} thread{'s' if thr > 1 else ''}")
    ax.axhline(TARGET_US, color="grey", ls=":", label="target (iad0, 2 thr, 64^3)")
    ax.set_xscale("log")
    ax.set_xlabel("N particles")
    ax.set_ylabel("us / particle / step")
    ax.set_title("Step.compute, 3D, nb = 100, sinc n = 5")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="32,64,100", help="nside values (N = nside^3)")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--repeat", type=int, default=5, help="timed steps after one warm-up")
    ap.add_argument("--schemes", default="std,iad0")
    ap.add_argument("--quick", action="store_true", help="nside 32 only")
    ap.add_argument("--json", type=Path, default=HERE / "results" / "bench_step.json")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--child-baseline", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child_baseline:
        print(json.dumps(child_baseline()))
        return 0
    if a.child:
        nside, thr, sch, rep = a.child.split(",")
        print(json.dumps(child_run(int(nside), int(thr), sch, int(rep))))
        return 0
    sizes = [32] if a.quick else [int(s) for s in a.sizes.split(",")]
    threads = [int(t) for t in a.threads.split(",")]
    schemes = a.schemes.split(",")
    src0 = source_hash()
    baseline = int(spawn(["--child-baseline"], 1)["maxrss"])
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores "
          "(shared host: figures are noisy)", flush=True)
    runs: list[dict[str, Any]] = []
    for nside in sizes:
        for thr in threads:
            for sch in schemes:
                t0 = time.perf_counter()
                r = spawn(["--child", f"{nside},{thr},{sch},{a.repeat}"], thr)
                r["load_avg"] = os.getloadavg()[0]
                runs.append(r)
                print(f"  done N={r['n']} thr={thr} {sch}: {us(r, r['total_s']):.2f} us/particle "
                      f"({time.perf_counter() - t0:.0f} s wall)", file=sys.stderr, flush=True)
    lines, derived = analyse(runs, baseline)
    src1 = source_hash()
    lines.append(f"\nsources {src0}" + ("" if src1 == src0 else
                 f" -> {src1}: WARNING, sources changed during the run (mixed code versions)"))
    print("\n".join(lines))
    a.json.parent.mkdir(parents=True, exist_ok=True)
    a.json.write_text(json.dumps({"baseline_maxrss": baseline, "repeat": a.repeat, "runs": runs,
                                  "derived": derived, "cpu_count": os.cpu_count(),
                                  "sources": [src0, src1]}, indent=1))
    png = a.json.with_suffix(".png")
    plot(runs, png)
    print(f"\nwrote {a.json} and {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
