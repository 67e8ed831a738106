"""Runs across MPI ranks: strong scaling (1 rank x 2 threads against 2 ranks x 1 thread on the
same Sedov lattice) and weak scaling (about N/R fixed over 1, 2, 4 ranks, 1 thread each), then
the per-rank figures a model of a large run rests on.

    .venv/bin/python benchmarks/mpi_scaling.py [--sizes 32,64] [--steps 12] [--repeat 2]
        [--weak 20,25,32] [--json benchmarks/results/mpi_scaling.json]

The work: the shipped ``inputs/sedov.nml`` (its text) on global steps (block steps do not run
across ranks yet, so both sides run global steps), plots off, ``--max-steps`` steps. Time per
step is read from the run's own ``diagnostics.csv`` (its ``wall`` column counts from the start
of the loop: the set-up on rank 0, the first evaluation and the process start are not in it),
over the steps after the first. The multi-rank runs also give ``ranks.json``: the largest
rank's share of its evaluations' wall spent in the exchanges (waiting at them included), the
work imbalance (each rank's evaluation seconds less its exchange seconds), ghosts and bytes
sent per rank per evaluation. The pairs run one after the other, A B A B (``--repeat``), and
the ratio is taken pair by pair: the baseline of each ratio is measured in the same run.

On a 2-core machine the weak series at 4 ranks oversubscribes the cores (4 processes on 2):
its time per step then doubles from sharing alone, which the table says.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
MPIRUN = str(Path(PY).with_name("mpirun"))


def namelist(nside: int) -> str:
    text = (ROOT / "inputs" / "sedov.nml").read_text()
    text = re.sub(r"nside = \d+", f"nside = {nside}", text)
    text = text.replace("individual = .true.", "individual = .false.")
    return text.replace("&output\n", "&output\n  plots = .false.\n")


def run(ranks: int, threads: int, nside: int, steps: int, work: Path) -> dict:
    nml = work / f"sedov{nside}.nml"
    nml.write_text(namelist(nside))
    out = work / f"r{ranks}t{threads}n{nside}"
    args = [PY, "-m", "pysph_iad", str(nml), "--output", str(out), "--threads", str(threads),
            "--max-steps", str(steps), "--quiet"]
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    if ranks > 1:
        args = [MPIRUN, "-n", str(ranks), "--oversubscribe", "--bind-to", "none", *args]
    r = subprocess.run(args, capture_output=True, text=True, env=env)
    if r.returncode:
        raise SystemExit(f"{' '.join(args)} failed:\n{r.stdout}\n{r.stderr}")
    with (out / "diagnostics.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    wall = [float(x["wall"]) for x in rows[1:]]          # rows[0]: the set-up evaluation
    per_step = (wall[-1] - wall[0]) / (len(wall) - 1)
    res = {"ranks": ranks, "threads": threads, "nside": nside, "n": nside ** 3,
           "steps": len(wall), "s_per_step": per_step}
    if ranks > 1:
        rk = json.loads((out / "ranks.json").read_text())
        res.update(comm_share=rk["comm_share_max"], imbalance=rk["imbalance"],
                   ghosts_per_rank=sum(r["ghosts_per_eval"] for r in rk["ranks"]) / ranks,
                   mb_per_rank=sum(r["bytes_per_eval"] for r in rk["ranks"]) / ranks / 1e6,
                   particles_per_rank=[r["particles"] for r in rk["ranks"]])
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="32,64")
    ap.add_argument("--steps", type=int, default=12)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--weak", default="20,25,32", help="nside for 1, 2, 4 ranks (N/R ~ 8,000)")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--plot", type=Path, default=None, help="a PNG of the two series")
    ap.add_argument("--from-json", type=Path, default=None, help="only draw --plot from this json")
    a = ap.parse_args(argv)
    if a.from_json:
        plot(json.loads(a.from_json.read_text()), a.plot)
        return 0
    out: dict = {"strong": [], "weak": [], "machine": f"{os.cpu_count()} cores"}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for nside in (int(x) for x in a.sizes.split(",") if x):
            steps = a.steps if nside <= 40 else max(4, a.steps // 2)
            for k in range(a.repeat):
                base = run(1, 2, nside, steps, work)
                two = run(2, 1, nside, steps, work)
                ratio = two["s_per_step"] / base["s_per_step"]
                out["strong"].append({"pair": k, "base": base, "ranks2": two, "ratio": ratio})
                print(f"{nside}^3  1 rank x 2 threads {base['s_per_step']:.3f} s/step   2 ranks x 1 "
                      f"thread {two['s_per_step']:.3f} s/step   ratio {ratio:.2f}   exchanges "
                      f"{100 * two['comm_share']:.0f}%  imbalance {100 * two['imbalance']:.1f}%  "
                      f"ghosts/rank {two['ghosts_per_rank']:.0f}  {two['mb_per_rank']:.2f} MB/rank/eval",
                      flush=True)
        sizes = [int(x) for x in a.weak.split(",") if x]
        for ranks, nside in zip((1, 2, 4), sizes):
            r = run(ranks, 1, nside, a.steps, work)
            out["weak"].append(r)
            per = nside ** 3 / ranks
            extra = (f"  exchanges {100 * r['comm_share']:.0f}%  imbalance {100 * r['imbalance']:.1f}%"
                     if ranks > 1 else "")
            note = "  (4 processes on 2 cores)" if ranks > (os.cpu_count() or 1) else ""
            print(f"weak {ranks} rank(s) {nside}^3 ({per:.0f} per rank): {r['s_per_step']:.3f} s/step "
                  f"efficiency {out['weak'][0]['s_per_step'] / r['s_per_step'] * (nside ** 3 / ranks) / sizes[0] ** 3:.2f}"
                  f"{extra}{note}", flush=True)
    if a.json:
        a.json.write_text(json.dumps(out, indent=1) + "\n")
    if a.plot:
        plot(out, a.plot)
    return 0


def plot(out: dict, path: Path) -> None:
    """Time per step of each pair (1 rank x 2 threads, 2 ranks x 1 thread) and the weak
    series' time per step, with the exchanges' share."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    sizes = sorted({p["base"]["nside"] for p in out["strong"]})
    for i, n in enumerate(sizes):
        pairs = [p for p in out["strong"] if p["base"]["nside"] == n]
        for j, p in enumerate(pairs):
            x = i + 0.18 * (j - (len(pairs) - 1) / 2)
            ax1.bar(x - 0.04, p["base"]["s_per_step"], 0.08, color="C0",
                    label="1 rank x 2 threads" if i == j == 0 else None)
            ax1.bar(x + 0.04, p["ranks2"]["s_per_step"], 0.08, color="C1",
                    label="2 ranks x 1 thread" if i == j == 0 else None)
            ax1.text(x + 0.04, p["ranks2"]["s_per_step"], f"{100 * p['ranks2']['comm_share']:.0f}%",
                     ha="center", va="bottom", fontsize=7)
    ax1.set_xticks(range(len(sizes)), [f"{n}^3" for n in sizes])
    ax1.set_yscale("log")
    ax1.set_ylabel("wall per global step (s)")
    ax1.set_title("strong: the same lattice (label: exchanges' share)")
    ax1.legend(fontsize=8)
    w = out["weak"]
    ax2.plot([r["ranks"] for r in w], [r["s_per_step"] for r in w], "o-")
    for r in w:
        ax2.annotate(f"{r['nside']}^3", (r["ranks"], r["s_per_step"]), fontsize=8,
                     xytext=(4, 4), textcoords="offset points")
    ax2.set_xlabel("ranks (1 thread each; 4 ranks share the 2 cores)")
    ax2.set_ylabel("wall per global step (s)")
    ax2.set_title("weak: ~8,000 particles per rank")
    fig.suptitle("Sedov on global steps across MPI ranks (" + out.get("machine", "") + ")")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    sys.exit(main())
