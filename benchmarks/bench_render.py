"""Renderer cost: our Fortran renderer (pysph_iad.analysis.render) against sarracen on one snapshot.

    OMP_NUM_THREADS=2 NUMBA_NUM_THREADS=2 .venv/bin/python benchmarks/bench_render.py SNAPSHOT

Density slice through the box centre and column-density projection, 512^2 pixels, one after
the other, best of ``--repeat`` calls (sarracen's numba code compiled by a first, untimed
call). Like for like: the cubic spline M4 in both (sarracen has no sinc kernel), open box (sarracen
does not wrap periodic boxes); ours also with the run's sinc n = 5 and periodic images.
sarracen is not a dependency: ``pip install sarracen scikit-learn`` to measure it.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from pysph_iad.analysis.render import column_table, kernel_table, render
from pysph_iad.io.snapshot import read_snapshot


def best(fn, repeat: int) -> tuple[float, np.ndarray]:
    out, times = None, []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("snapshot", type=Path)
    ap.add_argument("--npix", type=int, default=512)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    s, m = read_snapshot(a.snapshot)
    lo, hi = np.array(m.box_lo), np.array(m.box_hi)
    c = 0.5 * (lo + hi)
    print(f"{a.snapshot}: {s.n} particles, {a.npix}^2 pixels")
    for k in ("m4", "sinc"):   # tables built once per kernel, outside the timings
        kernel_table(k, 5.0, 3), column_table(k, 5.0)
    res = {}
    for kern, per in (("m4", (False,) * 3), ("sinc", (False,) * 3), ("sinc", (True,) * 3)):
        for kind in ("slice", "projection"):
            t, img = best(lambda: render(s.pos, s.h, s.mass, s.rho, kind=kind, centre=c,
                                         npix=a.npix, box_lo=lo, box_hi=hi, periodic=per,
                                         kernel=kern, kernel_index=5.0).data, a.repeat)
            res[(kern, per[0], kind)] = img
            print(f"pysph_iad {kern:4s} {'periodic' if per[0] else 'open    '} {kind:10s} {t:7.3f} s")
    try:
        import pandas as pd
        import sarracen
        from sarracen.interpolate import interpolate_3d_cross, interpolate_3d_proj
    except ImportError as exc:
        print(f"sarracen not measured ({exc})")
        return
    sdf = sarracen.SarracenDataFrame(pd.DataFrame({
        "x": s.pos[:, 0], "y": s.pos[:, 1], "z": s.pos[:, 2], "h": s.h, "m": s.mass,
        "rho": s.rho}), params={"hfact": 1.0})
    kern = sarracen.kernels.CubicSplineKernel()
    lim = dict(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), x_pixels=a.npix, y_pixels=a.npix)
    cross = lambda: interpolate_3d_cross(sdf, "rho", z_slice=float(c[2]), kernel=kern,
                                         normalize=False, **lim)
    proj = lambda: interpolate_3d_proj(sdf, "rho", kernel=kern, normalize=False, **lim)
    for name, fn, ours in (("slice", cross, res[("m4", False, "slice")]),
                           ("projection", proj, res[("m4", False, "projection")])):
        t0 = time.perf_counter()
        fn()
        first = time.perf_counter() - t0
        t, img = best(fn, a.repeat)
        img = np.asarray(img)
        rel = np.max(np.abs(img - ours)) / np.max(np.abs(ours))
        print(f"sarracen  m4   open     {name:10s} {t:7.3f} s  (first call, with numba "
              f"compilation: {first:.1f} s; max |sarracen - ours| / max = {rel:.1e})")


if __name__ == "__main__":
    main()
