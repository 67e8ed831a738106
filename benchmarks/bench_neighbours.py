"""Neighbour search under a density contrast of 1e4 against a uniform set of the same size.

Times the tree build, the neighbour lists and the density/h solve (NeighbourSearch phases, one
warm-up evaluation first) for N particles (default 2e5) on (a) a jittered cubic lattice in a
periodic box and (b) an open set whose dense core (half the particles inside r < 0.01) sits
in a uniform halo, so that the density spans more than 1e4 (printed). A fixed cell grid
would hold thousands of particles per cell in the core; the tree's leaves follow the
particles, so the cost per particle should stay about the same: the script prints the ratio,
measured in the same run. Noisy on a shared host: read it to ~20%.

    .venv/bin/python benchmarks/bench_neighbours.py [--n 200000] [--threads 2] [--repeat 3]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from helpers import clustered_state, lattice_state, solver  # noqa: E402

from pysph_iad.geometry.neighbours import SLACK  # noqa: E402
from pysph_iad.timestepping.step import set_threads  # noqa: E402


def time_phases(s, state, repeat: int) -> dict[str, float]:
    s.compute(state)  # warm-up: converges h, sizes the lists
    out: dict[str, list[float]] = {"tree": [], "lists": [], "density": []}
    for _ in range(repeat):
        t0 = time.perf_counter(); s.search.sort(state); t1 = time.perf_counter()
        s.search.lists(state, SLACK); t2 = time.perf_counter()
        s.search.density(state, use_lists=True); t3 = time.perf_counter()
        out["tree"].append(t1 - t0); out["lists"].append(t2 - t1); out["density"].append(t3 - t2)
    return {k: statistics.median(v) / state.n * 1e6 for k, v in out.items()}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--n", type=int, default=200_000)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--repeat", type=int, default=3)
    a = p.parse_args()
    set_threads(a.threads)
    nside = round(a.n ** (1 / 3))
    uniform = lattice_state(3, nside, jitter=0.2, seed=1)
    clustered = clustered_state(nside**3, seed=2)
    res = {}
    for name, state, periodic in (("uniform", uniform, True), ("clustered", clustered, False)):
        s = solver(3, scheme="iad0", periodic=periodic, nb=100)
        res[name] = time_phases(s, state, a.repeat)
        contrast = state.rho.max() / state.rho.min()
        total = sum(res[name].values())
        print(f"{name:9s} N={state.n:8d} density contrast {contrast:9.3g}  "
              + "  ".join(f"{k} {v:5.2f}" for k, v in res[name].items())
              + f"  total {total:5.2f} us/particle  (nb mean {state.nneigh.mean():.1f})")
    ratio = sum(res["clustered"].values()) / sum(res["uniform"].values())
    print(f"clustered / uniform cost per particle: {ratio:.2f}  ({a.threads} threads)")


if __name__ == "__main__":
    main()
