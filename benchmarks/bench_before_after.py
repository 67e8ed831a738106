"""Step cost of two checkouts side by side: this one and a baseline (an older commit built in
its own folder), measured one after the other in the same session, interleaved.

Cases (the redesign issue's): the 2e4-particle n = 3/2 star with self-gravity (the polytrope
scene's set-up, placed at random by its mass profile as shipped, not relaxed: the step cost, not the physics,
is measured) and the Sedov blast at 64^3 (the shipped deposit), both with the shipped iad0
scheme on 2 threads. Each measurement runs in a child process of the checkout's own
interpreter: set-up, one warm-up evaluation (h converges, lists are sized), then ``--repeat``
timed force evaluations on the same particles; the median wall time per evaluation and per
phase is reported. The checkouts alternate ``--rounds`` times so that a noisy neighbour hurts
both alike; the ratio (this / baseline) of the medians is the figure.

    .venv/bin/python benchmarks/bench_before_after.py --baseline /path/to/old/checkout
    git worktree add /tmp/base <commit> && (cd /tmp/base && bash scripts/bootstrap.sh setup)

The child code speaks both APIs: ``pysph_iad.timestepping.step.Step`` (now) and the older
``pysph_iad.run.driver.make_solver``/``HydroSolver`` (before the redesign).
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

CHILD = r'''
import json, sys, tempfile, time
case, repeat, threads = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
try:
    from pysph_iad.scenes.loader import load_config
except ImportError:
    from pysph_iad.config.schema import load_config
try:
    from pysph_iad.timestepping.step import Step, set_threads
    make = Step.from_config
    compute = lambda s, st: s.compute(st)
except ImportError:
    from pysph_iad.run.driver import make_solver as make
    from pysph_iad.hydro import set_threads
    compute = lambda s, st: s.compute(st)[0]
import importlib
root = sys.argv[4]
if case.startswith("star2e4"):
    over = {"polytrope": {"particles": 20000, "relax": "none"}, "output": {"plots": False}}
    try:                              # the paper's iad0, where &sph preset exists
        load_config(root + "/inputs/polytrope_n1.5.nml", {**over, "sph": {"preset": "paper"}})
        over["sph"] = {"preset": "paper"}
    except Exception:
        pass
    if case == "star2e4_shared":      # one tree for neighbours and gravity, where the key exists
        try:
            cfg = load_config(root + "/inputs/polytrope_n1.5.nml", {**over, "gravity": {"tree": "shared"}})
        except Exception:             # a checkout before &gravity tree: its octree
            cfg = load_config(root + "/inputs/polytrope_n1.5.nml", over)
    else:
        cfg = load_config(root + "/inputs/polytrope_n1.5.nml", over)
else:
    sed = {"sedov": {"nside": 64}, "output": {"plots": False}}
    try:                              # the paper's iad0 (the figures' scheme), where the key exists
        cfg = load_config(root + "/inputs/sedov.nml", {**sed, "sph": {"preset": "paper"}})
    except Exception:                 # a checkout before &sph preset: its default is the paper's
        cfg = load_config(root + "/inputs/sedov.nml", sed)
nthr = set_threads(threads)
scene = importlib.import_module("pysph_iad.scenes." + cfg.run.scene)
with tempfile.TemporaryDirectory() as tmp:
    state = scene.setup(cfg, tmp)
step = make(cfg)
compute(step, state)
walls, phases = [], {}
for _ in range(repeat):
    t0 = time.perf_counter()
    rep = compute(step, state)
    walls.append(time.perf_counter() - t0)
    for k, v in rep.timings.items():
        phases.setdefault(k, []).append(v)
print(json.dumps({"n": int(state.n), "threads": nthr, "walls": walls,
                  "phases": {k: sorted(v)[len(v) // 2] for k, v in phases.items()}}))
'''


def measure(python: Path, root: Path, case: str, repeat: int, threads: int) -> dict:
    out = subprocess.run([str(python), "-c", CHILD, case, str(repeat), str(threads), str(root)],
                         capture_output=True, text=True, cwd=root)
    if out.returncode:
        raise RuntimeError(f"{python} {case}: {out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--baseline", type=Path, required=True, help="checkout with its own .venv")
    p.add_argument("--cases", default="star2e4,star2e4_shared,sedov64",
                   help="star2e4 (shipped &gravity), star2e4_shared (this checkout with &gravity "
                   "tree = 'shared' where it has the key), sedov64")
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--json", type=Path, default=HERE / "results" / "bench_before_after.json")
    a = p.parse_args()
    roots = {"baseline": a.baseline.resolve(), "this": HERE.parent}
    results: dict[str, dict[str, list[dict]]] = {}
    for case in a.cases.split(","):
        results[case] = {"baseline": [], "this": []}
        for _ in range(a.rounds):
            for which, root in roots.items():
                results[case][which].append(measure(root / ".venv/bin/python", root, case,
                                                    a.repeat, a.threads))
    summary = {}
    for case, runs in results.items():
        row = {}
        for which, rs in runs.items():
            walls = [w for r in rs for w in r["walls"]]
            ph = {k: statistics.median(r["phases"][k] for r in rs if k in r["phases"])
                  for k in rs[0]["phases"]}
            row[which] = {"n": rs[0]["n"], "median_s": statistics.median(walls),
                          "us_per_particle": 1e6 * statistics.median(walls) / rs[0]["n"], "phases_s": ph}
        row["ratio"] = row["this"]["median_s"] / row["baseline"]["median_s"]
        summary[case] = row
        b, t = row["baseline"], row["this"]
        print(f"{case}: N = {t['n']}, {a.threads} threads: baseline {b['median_s'] * 1e3:8.1f} ms "
              f"({b['us_per_particle']:.2f} us/particle), this {t['median_s'] * 1e3:8.1f} ms "
              f"({t['us_per_particle']:.2f} us/particle), ratio this/baseline {row['ratio']:.3f}")
        for k in sorted(set(b["phases_s"]) | set(t["phases_s"])):
            print(f"    {k:10s} baseline {1e3 * b['phases_s'].get(k, 0.0):8.1f} ms   "
                  f"this {1e3 * t['phases_s'].get(k, 0.0):8.1f} ms")
    a.json.parent.mkdir(parents=True, exist_ok=True)
    a.json.write_text(json.dumps({"baseline": str(roots["baseline"]), "threads": a.threads,
                                  "summary": summary}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
