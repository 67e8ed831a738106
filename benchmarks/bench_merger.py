"""Where a white-dwarf merger step's time goes, and what a step costs at the paper's scale.

Builds the binary of ``inputs/wd_merger.nml`` (the relaxed star from its ``relaxed_star`` file
when it exists and has that many particles, else an unrelaxed star placed by the Lane-Emden
profile: a step costs the same within the noise), one warm-up evaluation, then ``--repeat``
full kick-drift-kick steps, and prints the median per-phase wall times of
``ForceReport.timings`` (tree, lists, density, eos, iad, forces: the momentum and energy
loop, gravity: the octree walk and the softening correction, braking, timestep) and the
rest ("other": the integrator's array copies and Python glue), for each particle number
per star given (default: the shipped 2000 and the paper's 20000).

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/bench_merger.py [--particles 2000 20000] [--repeat 5]

The host's 2 cores are shared: the "cpu" column (process CPU / (wall x threads)) says
whether the threads had them.
"""
from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def measure(particles: int, scheme: str, repeat: int, threads: int) -> dict[str, float]:
    from pysph_iad.scenes.base import step_for
    from pysph_iad.scenes.loader import load_config
    from pysph_iad.scenes.polytrope import star as poly
    from pysph_iad.scenes.wd_merger.binary import binary, star_config
    from pysph_iad.timestepping.integrator import kdk_step
    from pysph_iad.timestepping.step import set_threads

    set_threads(threads)
    cfg = load_config(ROOT / "inputs/wd_merger.nml",
                      {"wd_merger": {"particles": particles, "relaxed_star": ""}, "sph": {"scheme": scheme, "preset": "paper"}})
    scfg = star_config(cfg)
    st = binary(cfg, poly.place(scfg, poly.model(scfg)))
    step = step_for(cfg)
    rep = step.compute(st)
    st.dt = rep.dt
    phases: dict[str, list[float]] = {}
    walls, cpus = [], []
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        st, rep = kdk_step(st, step, st.dt)
        wall = time.perf_counter() - t0
        st.dt = rep.dt
        walls.append(wall)
        cpus.append((time.process_time() - c0) / (wall * threads))
        for k, v in rep.timings.items():
            phases.setdefault(k, []).append(v)
        phases.setdefault("other", []).append(wall - sum(rep.timings.values()))
    out = {k: statistics.median(v) for k, v in phases.items()}
    out["total"] = statistics.median(walls)
    out["cpu"] = statistics.median(cpus)
    out["dt"] = float(st.dt)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--particles", type=int, nargs="+", default=[2000, 20000], help="per star")
    ap.add_argument("--scheme", nargs="+", default=["iad0"])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, default=int(os.environ.get("OMP_NUM_THREADS", "2")))
    a = ap.parse_args()
    order = ("tree", "lists", "density", "eos", "iad", "forces", "gravity", "braking", "timestep", "other")
    print(f"{'N/star':>7} {'scheme':>6} {'step s':>8} " + " ".join(f"{k:>8}" for k in order)
          + f" {'cpu':>5} {'dt s':>8}")
    for n in a.particles:
        for scheme in a.scheme:
            r = measure(n, scheme, a.repeat, a.threads)
            tot = r["total"]
            print(f"{n:7d} {scheme:>6} {tot:8.3f} "
                  + " ".join(f"{100 * r.get(k, 0.0) / tot:7.1f}%" for k in order)
                  + f" {r['cpu']:5.2f} {r['dt']:8.3g}", flush=True)


if __name__ == "__main__":
    main()
