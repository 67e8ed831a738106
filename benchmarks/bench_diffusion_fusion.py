"""The continuity density's ell diffusion summed inside the force pass against the force pass
and the separate diffusion pass (``fortran/hydro/density.f90`` continuity_diffusion), on the same
state in one process, alternating: the times, their ratio, and that the rates are equal bit
for bit.

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/bench_diffusion_fusion.py [--nside 32] [--repeat 5]

The state: the shipped Sedov (the default preset's iad0) at --nside after its set-up
evaluation, with the kernel sum the diffusion compares with scattered by 2% (an integrated rho
that has drifted from it), so that the diffusion has something to diffuse.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nside", type=int, default=32)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    from pysph_iad import _core
    from pysph_iad.driver import scene_module
    from pysph_iad.loader import load_config
    from pysph_iad.step import Step, set_threads
    set_threads(a.threads)
    cfg = load_config(ROOT / "inputs" / "sedov.nml", {"sedov": {"nside": a.nside},
                                                      "output": {"plots": False}})
    step = Step.from_config(cfg)
    st = scene_module("sedov").setup(cfg)
    step.compute(st)
    n, geo = st.n, step.geometry
    s, d, kappa = geo.search, geo.domain, cfg.sph.continuity_diffusion
    st.rho_sum[:] = st.rho * np.exp(0.02 * np.random.default_rng(1).standard_normal(n))
    q, act, xv = st.pressure / st.rho, geo.active(n), geo.continuity_x(st)

    def forces(k: float, rate: np.ndarray) -> None:
        z = np.zeros(n)
        _core.forces(d.ndim, st.pos.T, st.vel_pred.T, st.mass, st.rho, st.h, st.omega,
                     st.pressure, st.cs, geo.cij, s.noff, s.nnb, s.nlist, d.boxsize, d.periodic,
                     geo.kernel.table, geo.scheme_id, 1.0, 2.0, np.zeros((n, 3)).T, z.copy(),
                     z.copy(), np.ones(n), 0, 0, 1, xv, -1.0, -1.0, z.copy(), act, z.copy(), k,
                     st.rho_sum, q, rate, 0)

    def separate(rate: np.ndarray) -> None:
        _core.continuity_diffusion(d.ndim, st.pos.T, st.mass, st.rho, st.rho_sum, st.h, q, st.cs,
                                   s.noff, s.nnb, s.nlist, d.boxsize, d.periodic,
                                   geo.kernel.table, kappa, act, rate)

    fused, apart = np.zeros(n), np.zeros(n)
    forces(kappa, fused)
    separate(apart)
    tf, ts = [], []
    for _ in range(a.repeat):
        t = time.perf_counter()
        forces(kappa, fused)
        tf.append(time.perf_counter() - t)
        t = time.perf_counter()
        forces(0.0, apart)
        separate(apart)
        ts.append(time.perf_counter() - t)
    print(f"sedov {a.nside}^3 (N = {n}, {s.pairs} pairs, {a.threads} threads): force pass with the "
          f"diffusion {np.median(tf) * 1e3:.1f} ms, force pass + separate pass "
          f"{np.median(ts) * 1e3:.1f} ms (medians of {a.repeat}); ratio {np.median(tf) / np.median(ts):.2f}; "
          f"rates equal bit for bit: {np.array_equal(fused, apart)}")


if __name__ == "__main__":
    main()
