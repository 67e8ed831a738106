"""Cost of one EOS call per particle: the ideal gas against the tabulated EOS.

What is measured: ``EquationOfState.update`` (the call the step makes, all particles at once)
on N particles, median of ``--repeat`` calls after a warm-up, in ns per particle. The table is
an analytic one (ideal ions + electrons + radiation, cgs; pysph_iad.physics.eos_table) of a typical
production size, 200 x 180 x 60 by default (``--shape``); the states are random
inside it. "table, warm" starts each inversion from the previous T (what the step does);
"table, cold" from no guess (the middle of the T axis). The host is shared: indicative only.

    .venv/bin/python benchmarks/bench_eos.py [--n 200000] [--threads 2]
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from pysph_iad.core.state import ParticleState
from pysph_iad.physics.eos import EquationOfState
from pysph_iad.physics.eos_table import MEV_K, ideal_radiation, ideal_radiation_table, read_table
from pysph_iad.timestepping.step import set_threads


def timed(fn, repeat: int) -> float:
    fn()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200_000)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--shape", type=int, nargs=3, default=(200, 180, 60))
    a = ap.parse_args()
    nthr = set_threads(a.threads)
    nr, nt, ny = a.shape
    axes = (np.linspace(3.0, 15.0, nr), np.linspace(-2.0, 2.0, nt), np.linspace(0.035, 0.55, ny))
    with tempfile.TemporaryDirectory() as tmp:
        table = read_table(ideal_radiation_table(Path(tmp) / "t.h5", *axes, 1e18))
    rng = np.random.default_rng(0)
    n = a.n
    rho = 10.0 ** rng.uniform(3.5, 14.5, n)
    temp = MEV_K * 10.0 ** rng.uniform(-1.5, 1.5, n)
    ye = rng.uniform(0.05, 0.5, n)
    u = ideal_radiation(rho, temp, ye)[1]
    st = ParticleState(pos=np.zeros((n, 3)), vel=np.zeros((n, 3)), mass=np.ones(n), u=u,
                       h=np.ones(n), ids=np.arange(n), extra_fields=("ye", "temp"))
    st.rho[:] = rho
    st.ye[:] = ye
    ideal = EquationOfState("ideal", 5.0 / 3.0)
    tab = EquationOfState("table", 5.0 / 3.0, table=table)
    t_ideal = timed(lambda: ideal.update(st, u), a.repeat)
    tab.update(st, u)                                      # T now holds the solution

    def cold():
        st.temp[:] = 0.0
        tab.update(st, u)
    t_warm = timed(lambda: tab.update(st, u), a.repeat)
    t_cold = timed(cold, a.repeat)
    t_zero = timed(lambda: st.temp.__setitem__(slice(None), 0.0), a.repeat)
    print(f"EOS call per particle, N = {n}, {nthr} threads, table {nr}x{nt}x{ny}:")
    print(f"  ideal gas      {1e9 * t_ideal / n:8.1f} ns/particle")
    print(f"  table, warm    {1e9 * t_warm / n:8.1f} ns/particle   (previous T as the guess)")
    print(f"  table, cold    {1e9 * (t_cold - t_zero) / n:8.1f} ns/particle   (no guess)")


if __name__ == "__main__":
    main()
