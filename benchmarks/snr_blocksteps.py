"""Block (individual) time steps against global ones on the supernova remnant.

Runs ``inputs/snr.nml`` (the shipped size unless ``--ejecta``) to ``--t-end-yr`` twice, with
``&timestep individual = .false.`` and ``.true.`` (the scene has no gravity, so block steps
apply), one after the other, and prints per mode: steps (substeps for block steps), particle
updates (single-particle force evaluations: N per global step, the active count per
substep) and updates per simulated year, wall and CPU time, max |dE|/E0 over the run and at
its end, the forward-shock radius; then the block/global ratios. On the shared machine the
CPU time and the update count are the steadier figures. Not part of the test suite.

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/snr_blocksteps.py [--t-end-yr 50]
        [--ejecta 16000] [--threads 2] [--ambient-gap G (default: the namelist's)]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end-yr", type=float, default=50.0)
    ap.add_argument("--ejecta", type=int, default=None)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--ambient-gap", type=float, default=None)
    ap.add_argument("--modes", nargs="+", default=["global", "individual"])
    a = ap.parse_args()

    from pysph_iad.io.diagnostics import read_diagnostics
    from pysph_iad.run.driver import run
    from pysph_iad.scenes.loader import load_config
    from pysph_iad.scenes.snr.model import PC, YR

    rows = {}
    for mode in a.modes:
        snr: dict = {}
        if a.ejecta:
            snr["ejecta_particles"] = a.ejecta
        if a.ambient_gap is not None:
            snr["ambient_gap"] = a.ambient_gap
        t_end = a.t_end_yr * YR
        cfg = load_config(ROOT / "inputs" / "snr.nml", {
            "snr": snr, "run": {"t_end": t_end}, "sph": {"preset": "paper"},
            "output": {"dt_snap": t_end, "plots": False},
            "timestep": {"individual": mode == "individual"}})
        out = Path(tempfile.mkdtemp(prefix=f"snr_{mode}_"))
        w, c = time.perf_counter(), time.process_time()
        res = run(cfg, output_dir=out, quiet=True, threads=a.threads)
        wall, cpu = time.perf_counter() - w, time.process_time() - c
        d = read_diagnostics(out / "diagnostics.csv")
        e = d["e_tot"]
        de_max = float(np.max(np.abs(e - e[0])) / abs(e[0]))
        de_end = float(abs(e[-1] - e[0]) / abs(e[0]))
        rep = res.report or {}
        rows[mode] = dict(steps=res.steps, updates=res.updates, per_yr=res.updates / a.t_end_yr,
                          wall=wall, cpu=cpu, de_max=de_max, de_end=de_end,
                          r_fs=rep.get("r_fs", np.nan) / PC, n=res.state.n)
        r = rows[mode]
        print(f"{mode:10s} N {r['n']}: {r['steps']} steps, {r['updates']:.4g} particle updates "
              f"({r['per_yr']:.4g} per yr), wall {wall:.0f} s, CPU {cpu:.0f} s, max |dE|/E0 "
              f"{de_max:.2e} (end {de_end:.2e}), R_fs {r['r_fs']:.3f} pc; output {out}", flush=True)
    if {"global", "individual"} <= set(rows):
        g, b = rows["global"], rows["individual"]
        print(f"block / global: updates {b['updates'] / g['updates']:.3f}, CPU "
              f"{b['cpu'] / g['cpu']:.3f}, wall {b['wall'] / g['wall']:.3f}, max |dE|/E0 "
              f"{b['de_max'] / g['de_max']:.2f}x, R_fs {b['r_fs'] / g['r_fs']:.4f}")


if __name__ == "__main__":
    main()
