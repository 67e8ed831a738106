"""A peer's test problems run as ours: SWIFT's examples/HydroTests/SodShock_BCC_3D, its initial
conditions written by its own scripts, run by pysph_iad through the IC-file scene
(``inputs/peers/sodshock_bcc_3d.nml``) in our three configurations and, with ``--swift``, by
SWIFT itself on the same file with its example's parameters; the L1 of the density against the
exact Riemann solution for every run.

    .venv/bin/python benchmarks/peer_suite.py --swift-src /path/to/swift   # a fetched snapshot
        [--swift /path/to/swift/binary] [--n 64] [--work DIR] [--runs default,paper,std]
        [--threads 2] [--json PATH]

Nothing of SWIFT is in this repository: ``--swift-src`` is a SWIFT source tree (its
``examples/HydroTests/SodShock_BCC_3D`` is copied into ``--work``, and its ``makeGlass.py -n N``
and ``-n N/2`` and ``makeIC.py`` run there: they need h5py, swiftsimio and unyt, which our test
extra installs). ``--n`` is makeGlass's -n of the dense side (the example's 64: 131,072 +
16,384 particles; 32: 16,384 + 2,048). The measurement: at t = 0.2 the particles within
|x - 1| < 0.5 (the waves of the periodic box's second interface at x = 0 do not reach it),
mean |rho - rho_exact| / rho_left, with our exact solver (``pysph_iad.reference.riemann_exact``)
for SWIFT's states (rho 1 / 0.125, P 1 / 0.1, gamma 5/3), SWIFT's density its own output's.
"""
from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NAMELIST = ROOT / "inputs" / "peers" / "sodshock_bcc_3d.nml"
EXAMPLE = Path("examples") / "HydroTests" / "SodShock_BCC_3D"
T_END, X0, WINDOW = 0.2, 1.0, 0.5
RUNS = {"default": {}, "paper": {"preset": "paper"}, "std": {"preset": "paper", "scheme": "std"}}


def exact_l1(x: np.ndarray, rho: np.ndarray, t: float) -> float:
    from pysph_iad.reference.riemann_exact import RiemannSolution
    sol = RiemannSolution(1.0, 0.0, 1.0, 0.125, 0.0, 0.1, gamma=5.0 / 3.0, x0=X0)
    inside = np.abs(x - X0) < WINDOW
    rho_e, _, _ = sol.profile(x[inside], t)
    return float(np.mean(np.abs(rho[inside] - rho_e)) / sol.rho_l)


def make_ic(src: Path, work: Path, n: int) -> Path:
    """SWIFT's own scripts, unchanged, in a copy of its example folder."""
    if work.exists():
        shutil.rmtree(work)
    shutil.copytree(src / EXAMPLE, work)
    py = sys.executable
    for args in (["makeGlass.py", "-n", str(n), "-o", "glassCube_64.hdf5"],
                 ["makeGlass.py", "-n", str(n // 2), "-o", "glassCube_32.hdf5"], ["makeIC.py"]):
        subprocess.run([py, *args], cwd=work, check=True, capture_output=True, text=True)
    return work / "sodShock.hdf5"


def ours(ic: Path, run: str, threads: int, out: Path) -> dict:
    from pysph_iad.driver import run as run_sph
    from pysph_iad.loader import load_config
    cfg = load_config(NAMELIST, {"ic_file": {"file": str(ic)}, "sph": RUNS[run]})
    t0 = time.perf_counter()
    res = run_sph(cfg, output_dir=out, quiet=True, threads=threads)
    wall = time.perf_counter() - t0
    st = res.state
    return {"code": "pysph_iad", "run": run, "n": st.n, "steps": res.steps, "wall": wall,
            "l1": exact_l1(st.pos[:, 0], st.rho, st.time)}


def swift(binary: Path, work: Path, threads: int) -> dict:
    t0 = time.perf_counter()
    p = subprocess.run([str(binary), "--hydro", f"--threads={threads}", "sodShock.yml"], cwd=work,
                       capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"swift failed ({p.returncode}): {p.stderr[-800:]}")
    snap = sorted(work.glob("sodShock_[0-9]*.hdf5"))[-1]
    with h5py.File(snap, "r") as f:
        t = float(np.ravel(f["Header"].attrs["Time"])[0])
        x = f["PartType0/Coordinates"][:, 0]
        rho = f["PartType0/Densities"][:]
        n = x.shape[0]
    return {"code": "swift", "run": "sphenix", "n": int(n), "steps": None, "wall": wall,
            "l1": exact_l1(x, rho, t), "time": t}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--swift-src", type=Path, required=True)
    ap.add_argument("--swift", type=Path, default=None)
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--work", type=Path, default=None)
    ap.add_argument("--runs", default=",".join(RUNS))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    work = a.work or Path(tempfile.mkdtemp(prefix="peer_suite_")) / "SodShock_BCC_3D"
    ic = make_ic(a.swift_src, work, a.n)
    rows = []
    for run in a.runs.split(","):
        rows.append(ours(ic, run, a.threads, work / f"pysph_{run}"))
        print(rows[-1], flush=True)
    if a.swift is not None:
        rows.append(swift(a.swift, work, a.threads))
        print(rows[-1], flush=True)
    print(f"\nSWIFT SodShock_BCC_3D (makeGlass -n {a.n}, {rows[0]['n']} particles), t = {T_END}, "
          f"L1 of rho in |x - 1| < {WINDOW} against the exact solution:")
    for r in rows:
        steps = "-" if r["steps"] is None else str(r["steps"])
        print(f"  {r['code']:>10s} {r['run']:>8s}  L1 {r['l1']:.4f}  steps {steps:>5s}  wall {r['wall']:7.1f} s")
    if a.json:
        a.json.write_text(json.dumps({"n_glass": a.n, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
