"""Time to solution: Sedov 3D to t = 0.1 with individual (block) and global time steps, and
optionally Phantom's sedov run in a scratch folder, one after the other.

    .venv/bin/python benchmarks/time_to_solution.py [--sizes 32,64] [--threads 2]
        [--density summation|continuity] [--phantom /tmp/phantom/run32]
        # --phantom: a folder holding phantom and its sedov.in

Prints, per size and mode: wall time, steps (substeps for block steps), particle updates (the
number of single-particle force evaluations: N per global step, the active count per
substep), L1 density error within 1.5 shock radii (the scene's ``measure``), the shock-radius
error and max |dE|/E0 over the run; then the ratios against global steps in the same run, and
against Phantom's wall and CPU time when ``--phantom`` is given (a folder where
``phantomsetup sedov`` has been run once: each measurement re-runs it for the initial dump,
then ``phantom sedov.in``). On a shared machine the CPU time is the steadier figure.

The n = 3/2 polytrope and the merger (self-gravity, the merger's braking) are measured by
``benchmarks/time_to_solution_gravity.py``.
"""
from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from sedov_runs import sedov_text  # noqa: E402

from pysph_iad.driver import run  # noqa: E402
from pysph_iad.io.diagnostics import read_diagnostics  # noqa: E402
from pysph_iad.loader import config_from_text  # noqa: E402
from pysph_iad.scenes.sedov import measure  # noqa: E402


#: the time-step criterion of the block-step runs (README "Time to solution"): the per-pair
#: signal velocity at Phantom's Courant factor 0.3, with the acceleration criterion at 0.1,
#: which holds the explosion's first steps (where the energy error is made) and binds almost
#: nowhere else (global steps at 32^3: 149 against 147 with 0.25)
CRITERION = {"courant": 0.3, "force": 0.1}


def sedov(nside: int, individual: bool, threads: int, scheme: str = "iad0",
          courant: float = CRITERION["courant"], force: float = CRITERION["force"],
          density: str = "summation", preset: str = "paper") -> dict:
    text = sedov_text(nside, scheme, preset=preset).replace("  courant = 0.2", f"  courant = {courant}").replace(
        "  force = 0.25", f"  force = {force}").replace(
        "  signal = 'particle'\n  individual = .false.",
        f"  signal = 'pair'\n  individual = {'.true.' if individual else '.false.'}")
    if density != "summation":
        text = text.replace(f"  scheme = '{scheme}'", f"  scheme = '{scheme}'\n  density = '{density}'")
        assert f"density = '{density}'" in text
    # outputs (block ends: every particle synchronised) as shipped, every 0.02
    text = text.replace("  dt_snap = 0.05", "  dt_snap = 0.02")
    cfg = config_from_text(text, f"<sedov {nside}>")
    out = Path(tempfile.mkdtemp(prefix=f"tts_{nside}_{individual}_"))
    t0, c0 = time.perf_counter(), time.process_time()
    res = run(cfg, output_dir=out, quiet=True, threads=threads)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    m = measure(cfg, res.state)
    diag = read_diagnostics(out / "diagnostics.csv")
    e = diag["e_tot"]
    # the energy where every particle is synchronised (the outputs: block ends), and over
    # every substep (a particle inside its step counts with its predicted v and u there)
    sync = np.abs(diag["time"] / cfg.dt_snap - np.round(diag["time"] / cfg.dt_snap)) < 1e-9
    return {"dE_sync": float(np.max(np.abs(e[sync] - e[0])) / abs(e[0])),"nside": nside, "mode": "individual" if individual else "global", "wall": wall,
            "steps": res.steps, "updates": res.updates, "l1": m["l1_density"],
            "rs_err": m.get("shock_radius_error", float("nan")),
            "dE": float(np.max(np.abs(e - e[0])) / abs(e[0])), "t_eval": res.t_eval,
            "t_book": res.t_book, "cpu": cpu}


def phantom(folder: Path, threads: int) -> tuple[float, float]:
    """Phantom's sedov run in ``folder`` (its dumps removed first): its wall and CPU time."""
    for old in folder.glob("sedov_0*"):
        if old.name != "sedov_00000.tmp":     # phantomsetup's initial dump, which it reads
            old.unlink()
    for old in folder.glob("sedov*.ev"):
        old.unlink()
    env = {"OMP_NUM_THREADS": str(threads), "PATH": "/usr/bin:/bin"}
    subprocess.run(["./phantomsetup", "sedov"], cwd=folder, env=env, capture_output=True, check=True)
    t0 = time.perf_counter()
    c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    p = subprocess.run(["./phantom", "sedov.in"], cwd=folder, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
    if p.returncode != 0 or "Total wall time" not in p.stdout:
        raise RuntimeError(f"phantom failed in {folder}:\n{p.stdout[-2000:]}{p.stderr[-2000:]}")
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="32")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--phantom", type=Path, default=None)
    ap.add_argument("--courant", type=float, default=CRITERION["courant"])
    ap.add_argument("--force", type=float, default=CRITERION["force"])
    ap.add_argument("--limiter", type=float, default=None,
                    help="the gathered limiter's factor (pysph_iad.blocksteps.LIMITER, 2 as shipped)")
    ap.add_argument("--no-global", action="store_true", help="the block-step run only")
    ap.add_argument("--density", choices=("summation", "continuity"), default="summation",
                    help="&sph density of our runs (continuity: the integrated rho)")
    ap.add_argument("--preset", choices=("paper", "continuity_ve"), default="paper",
                    help="&sph preset of our runs (default 'paper': the README's table; "
                    "continuity_ve: the shipped namelist's default)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="measure each size this many times, ours and Phantom alternating")
    args = ap.parse_args()
    if args.limiter is not None:
        from pysph_iad import blocksteps
        blocksteps.LIMITER = float(args.limiter)
    rows = []
    for nside in [int(s) for s in args.sizes.split(",")] * max(1, args.repeat):
        for individual in ((True,) if args.no_global else (True, False)):
            r = sedov(nside, individual, args.threads, courant=args.courant, force=args.force,
                      density=args.density, preset=args.preset)
            rows.append(r)
            print(f"sedov {nside}^3 {r['mode']:10s} wall {r['wall']:7.1f} s  steps {r['steps']:5d}  "
                  f"updates {r['updates']:10d} ({r['updates'] / nside**3:6.1f} N)  L1 {r['l1']:.4f}  "
                  f"R_s err {r['rs_err']:+.4f}  |dE|/E0 {r['dE']:.2e} (at the outputs {r['dE_sync']:.2e})"
                  f"  cpu {r['cpu']:.1f} s"
                  + (f"  bookkeeping {r['t_book']:.1f} s of {r['t_book'] + r['t_eval']:.1f}"
                     if individual else ""), flush=True)
        ind, glob = (rows[-1], None) if args.no_global else (rows[-2], rows[-1])
        if glob is not None:
            print(f"  individual / global: wall {ind['wall'] / glob['wall']:.2f}, updates "
                  f"{ind['updates'] / glob['updates']:.2f}, L1 {ind['l1'] / glob['l1']:.3f}")
        if args.phantom is not None and nside == 32:
            wp, cp = phantom(args.phantom, args.threads)
            print(f"  phantom sedov (its folder {args.phantom}): wall {wp:.1f} s, cpu {cp:.1f} s; "
                  f"ours / phantom, wall (cpu): individual {ind['wall'] / wp:.2f} ({ind['cpu'] / cp:.2f})"
                  + (f", global {glob['wall'] / wp:.2f} ({glob['cpu'] / cp:.2f})" if glob else ""))


if __name__ == "__main__":
    main()
