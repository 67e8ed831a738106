"""Self-gravity: octree force error against cost, and time against N, beside direct summation.

What is measured
----------------
The particles are a Plummer sphere (scale radius 1, cut at r = 10: centrally condensed,
as the paper's stellar-core benchmark), equal masses summing to 1, G = 1, with SPH
smoothing lengths (sinc kernel n = 5, nb = 100, solved by NeighbourSearch.density) as the
adaptive softening. One evaluation = ``Gravity.tree`` (octree build, moments and the group
walk with its defaults, leafsize 8 and groupsize 16, all in Fortran) or ``Gravity.direct``
(O(N^2)); the softening correction term (an SPH-neighbour loop) is not included.

1. Error against cost at N = ``--n-error``: for theta = 0.3, 0.5, 0.7, 0.9, with and without
   quadrupoles, the rms and 99th percentile of |a_tree - a_direct|/|a_direct| over the
   particles, the relative error of the potential energy, the median wall time of
   ``--repeat`` evaluations and the interactions (node + particle) per particle.
2. Time against N (``--sizes``) at theta = ``--theta-scaling`` with quadrupoles: median wall
   time, its least-squares slope in log t against log N, and the slope N log N itself would
   have over the same sizes; direct summation up to ``--direct-max`` particles (its
   slope should be 2).

The host has 2 cores shared with other work: times are noisy, the errors are exact.
Results go to benchmarks/results/bench_gravity.json and .png.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
THETAS = (0.3, 0.5, 0.7, 0.9)
NB = 100.0


def plummer(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    mfrac = rng.uniform(0.0, (100 / 101) ** 1.5, n)
    r = 1.0 / np.sqrt(mfrac ** (-2.0 / 3.0) - 1.0)
    d = rng.normal(size=(n, 3))
    return np.ascontiguousarray(d / np.linalg.norm(d, axis=1)[:, None] * r[:, None])


def sph_h(pos: np.ndarray, kernel) -> np.ndarray:
    from pysph_iad.core.state import ParticleState
    from pysph_iad.geometry.kernels import eta_from_nb
    from pysph_iad.geometry.neighbours import Domain, NeighbourSearch
    n = pos.shape[0]
    st = ParticleState(pos=pos.copy(), vel=np.zeros((n, 3)), mass=np.full(n, 1.0 / n), u=np.zeros(n),
                       h=np.full(n, 2.0 * n ** (-1.0 / 3.0)), ids=np.arange(n))
    s = NeighbourSearch(kernel, Domain.make(3, [-11.0] * 3, [11.0] * 3, [False] * 3), eta_from_nb(NB, 3), 1e-5)
    s.sort(st)
    if s.density(st):
        raise RuntimeError("h did not converge")
    h = np.empty(n)
    h[st.ids] = st.h
    return h


def timed(fn, repeat: int) -> tuple[float, Any]:
    ts, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), out


def error_table(n: int, repeat: int, kernel, seed: int = 1) -> dict[str, Any]:
    from pysph_iad.physics.gravity import Gravity
    pos = plummer(n, seed)
    mass = np.full(n, 1.0 / n)
    h = sph_h(pos, kernel)
    t_dir, ref = timed(lambda: Gravity(kernel, G=1.0).direct(pos, mass, h), 1)
    rows = []
    for quad in (True, False):
        for th in THETAS:
            g = Gravity(kernel, G=1.0, theta=th, quadrupole=quad)
            t, res = timed(lambda: g.tree(pos, mass, h), repeat)
            e = np.linalg.norm(res.acc - ref.acc, axis=1) / np.linalg.norm(ref.acc, axis=1)
            rows.append({"quadrupole": quad, "theta": th, "rms": float(np.sqrt(np.mean(e**2))),
                         "p99": float(np.percentile(e, 99)), "max": float(e.max()),
                         "epot_rel": float(abs(res.epot / ref.epot - 1.0)), "time_s": t,
                         "inter_per_particle": (res.n_multipole + res.n_direct) / n,
                         "multipole_per_particle": res.n_multipole / n,
                         "direct_per_particle": res.n_direct / n, "nnode": res.nnode})
    return {"n": n, "direct_time_s": t_dir, "rows": rows}


def scaling(sizes: list[int], theta: float, direct_max: int, repeat: int, kernel) -> dict[str, Any]:
    from pysph_iad.physics.gravity import Gravity
    g = Gravity(kernel, G=1.0, theta=theta)
    runs = []
    for n in sizes:
        pos = plummer(n, seed=n)
        mass = np.full(n, 1.0 / n)
        h = sph_h(pos, kernel)
        t, res = timed(lambda: g.tree(pos, mass, h), repeat)
        r = {"n": n, "tree_s": t, "inter_per_particle": (res.n_multipole + res.n_direct) / n,
             "nnode": res.nnode}
        if n <= direct_max:
            r["direct_s"], _ = timed(lambda: g.direct(pos, mass, h), 1)
        runs.append(r)
        print(f"  done N={n}: tree {t:.3f} s" + (f", direct {r['direct_s']:.2f} s" if "direct_s" in r else ""),
              file=sys.stderr, flush=True)
    ns = np.array([r["n"] for r in runs], dtype=float)
    fit = lambda y: float(np.polyfit(np.log(ns[: len(y)]), np.log(y), 1)[0]) if len(y) > 1 else float("nan")  # noqa: E731
    return {"theta": theta, "runs": runs,
            "slope_tree": fit([r["tree_s"] for r in runs]),
            "slope_nlogn": fit(ns * np.log(ns)),
            "slope_direct": fit([r["direct_s"] for r in runs if "direct_s" in r])}


def report(err: dict[str, Any], sc: dict[str, Any], threads: int) -> list[str]:
    n = err["n"]
    lines = [f"Force error against cost: Plummer sphere, N = {n}, SPH h (sinc n = 5, nb = 100), "
             f"{threads} threads; direct summation {err['direct_time_s']:.2f} s",
             f"{'moments':>10} {'theta':>5} | {'rms':>8} {'99%':>8} {'max':>8} {'|dW/W|':>8} | "
             f"{'time s':>7} {'x direct':>8} | {'inter/part':>10} {'(node+part)':>13}"]
    lines.append("-" * len(lines[-1]))
    for r in err["rows"]:
        lines.append(f"{'quadrupole' if r['quadrupole'] else 'monopole':>10} {r['theta']:5.1f} | "
                     f"{r['rms']:8.2e} {r['p99']:8.2e} {r['max']:8.2e} {r['epot_rel']:8.1e} | "
                     f"{r['time_s']:7.3f} {r['time_s'] / err['direct_time_s']:8.3f} | "
                     f"{r['inter_per_particle']:10.0f} {r['multipole_per_particle']:6.0f}+{r['direct_per_particle']:<6.0f}")
    q5 = next(r for r in err["rows"] if r["quadrupole"] and r["theta"] == 0.5)
    lines.append(f"target: rms < 1e-3 at theta = 0.5 with quadrupoles: {q5['rms']:.2e} "
                 f"{'PASS' if q5['rms'] < 1e-3 else 'MISS'}")
    lines += ["", f"Time against N (theta = {sc['theta']}, quadrupoles), Plummer sphere",
              f"{'N':>8} | {'tree s':>8} {'us/part':>8} {'inter/part':>10} | {'direct s':>9} {'direct/tree':>11}"]
    lines.append("-" * len(lines[-1]))
    for r in sc["runs"]:
        d = r.get("direct_s")
        lines.append(f"{r['n']:>8} | {r['tree_s']:8.3f} {1e6 * r['tree_s'] / r['n']:8.2f} "
                     f"{r['inter_per_particle']:10.0f} | "
                     + (f"{d:9.2f} {d / r['tree_s']:11.1f}" if d is not None else f"{'-':>9} {'-':>11}"))
    lines.append(f"fitted slope d log t / d log N: tree {sc['slope_tree']:.2f} "
                 f"(N log N over these sizes: {sc['slope_nlogn']:.2f}; paper: 1.09), "
                 f"direct {sc['slope_direct']:.2f} (expected 2)")
    return lines


def plot(err: dict[str, Any], sc: dict[str, Any], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for quad, mk in ((True, "o-"), (False, "s--")):
        rows = [r for r in err["rows"] if r["quadrupole"] == quad]
        name = "quadrupole" if quad else "monopole"
        ax1.plot([r["time_s"] for r in rows], [r["rms"] for r in rows], mk, label=f"{name}, rms")
        ax1.plot([r["time_s"] for r in rows], [r["p99"] for r in rows], mk, alpha=0.5, label=f"{name}, 99%")
        for r in rows:
            ax1.annotate(f"{r['theta']}", (r["time_s"], r["rms"]), fontsize=7, xytext=(3, 3),
                         textcoords="offset points")
    ax1.axhline(1e-3, color="grey", ls=":", label="1e-3")
    ax1.axvline(err["direct_time_s"], color="k", ls=":", label="direct summation")
    ax1.set_xscale("log")
    ax1.set_yscale("log")
    ax1.set_xlabel("wall time per evaluation [s]")
    ax1.set_ylabel("relative force error")
    ax1.set_title(f"error against cost, Plummer N = {err['n']} (labels: theta)")
    ax1.legend(fontsize=7)
    ns = np.array([r["n"] for r in sc["runs"]], dtype=float)
    tt = np.array([r["tree_s"] for r in sc["runs"]])
    ax2.loglog(ns, tt, "o-", label=f"tree, theta = {sc['theta']} (slope {sc['slope_tree']:.2f})")
    ref = ns * np.log(ns)
    ax2.loglog(ns, ref * tt[0] / ref[0], ":", color="grey", label="N log N")
    dn = [r["n"] for r in sc["runs"] if "direct_s" in r]
    if dn:
        dt = [r["direct_s"] for r in sc["runs"] if "direct_s" in r]
        ax2.loglog(dn, dt, "s-", label=f"direct (slope {sc['slope_direct']:.2f})")
    ax2.set_xlabel("N")
    ax2.set_ylabel("wall time [s]")
    ax2.set_title("time against N")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n-error", type=int, default=20000, help="N of the error-against-cost table")
    ap.add_argument("--sizes", default="10000,30000,100000,300000")
    ap.add_argument("--theta-scaling", type=float, default=0.5)
    ap.add_argument("--direct-max", type=int, default=100000, help="largest N timed by direct summation")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="N = 5000 table; sizes 1e4, 3e4")
    ap.add_argument("--json", type=Path, default=HERE / "results" / "bench_gravity.json")
    a = ap.parse_args(argv)
    from pysph_iad.geometry.kernels import Kernel
    from pysph_iad.timestepping.step import set_threads
    threads = set_threads(a.threads)
    kernel = Kernel.build("sinc", 5.0, 3)
    n_err = 5000 if a.quick else a.n_error
    sizes = [10000, 30000] if a.quick else [int(s) for s in a.sizes.split(",")]
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores "
          "(shared host: times are noisy)", flush=True)
    t0 = time.perf_counter()
    err = error_table(n_err, a.repeat, kernel)
    sc = scaling(sizes, a.theta_scaling, a.direct_max, a.repeat, kernel)
    lines = report(err, sc, threads)
    print("\n".join(lines))
    a.json.parent.mkdir(parents=True, exist_ok=True)
    a.json.write_text(json.dumps({"threads": threads, "cpu_count": os.cpu_count(),
                                  "load_avg_end": os.getloadavg()[0], "error": err, "scaling": sc,
                                  "wall_s": time.perf_counter() - t0}, indent=1))
    png = a.json.with_suffix(".png")
    plot(err, sc, png)
    print(f"\nwrote {a.json} and {png} ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
