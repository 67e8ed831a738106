"""Every shipped namelist a few steps on one rank and on R ranks, the particles matched by id:
the largest relative density difference and the largest position difference over the box.

    .venv/bin/python benchmarks/mpi_same_answers.py [--ranks 2] [--steps 3] [--only sedov,snr]

Each run is ``python -m pysph_iad inputs/NAME.nml --max-steps K --threads 1`` (plots off), the
multi-rank one under ``mpirun -n R --oversubscribe``; the last snapshot both wrote is compared.
``ic_file.nml`` needs a file of the user's and is skipped. The table of docs "Across ranks"
("Same answers: every shipped scene on 2 ranks") is this script's output.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from pysph_iad.io.snapshot import read_snapshot

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
MPIRUN = str(Path(PY).with_name("mpirun"))


def run(nml: Path, out: Path, ranks: int, steps: int) -> None:
    args = [PY, "-m", "pysph_iad", str(nml), "--output", str(out), "--max-steps", str(steps),
            "--threads", "1", "--quiet", "--set", "output.plots=.false."]
    if ranks > 1:
        args = [MPIRUN, "-n", str(ranks), "--oversubscribe", *args]
    env = dict(os.environ, OMP_NUM_THREADS="1", OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    r = subprocess.run(args, capture_output=True, text=True, env=env)
    if r.returncode:
        raise RuntimeError(f"{' '.join(args)}:\n{r.stderr[-2000:]}")


def differences(a_path: Path, b_path: Path) -> tuple[float, float]:
    a, meta = read_snapshot(a_path)
    b, _ = read_snapshot(b_path)
    ia, ib = np.argsort(a.ids), np.argsort(b.ids)
    if not np.array_equal(a.ids[ia], b.ids[ib]):
        raise RuntimeError(f"{a_path.name}: not the same particles")
    box = float(np.max((np.asarray(meta.box_hi) - np.asarray(meta.box_lo))[:meta.ndim]))
    drho = float(np.max(np.abs(a.rho[ia] - b.rho[ib]) / a.rho[ia]))
    dpos = float(np.max(np.abs(a.pos[ia] - b.pos[ib]))) / box
    return drho, dpos


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--only", default="", help="comma-separated namelist names (default: all)")
    a = ap.parse_args(argv)
    names = [n for n in a.only.split(",") if n] or sorted(
        p.stem for p in (ROOT / "inputs").glob("*.nml") if p.stem != "ic_file")
    print("| namelist | rho (max relative) | positions / box |\n|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            nml = ROOT / "inputs" / f"{name}.nml"
            one, many = Path(tmp) / f"{name}_1", Path(tmp) / f"{name}_{a.ranks}"
            run(nml, one, 1, a.steps)
            run(nml, many, a.ranks, a.steps)
            last = sorted(p.name for p in one.glob("snapshot_[0-9]*.hdf5"))[-1]
            drho, dpos = differences(one / last, many / last)
            print(f"| {name} | {drho:.2g} | {dpos:.2g} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
