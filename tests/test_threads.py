"""Results do not depend on the OpenMP thread count: every particle sums its own neighbours
in an order fixed by the tree, so 1 and 2 threads give bit-identical forces.

The comparison means something only if the second run really was parallel: omp_threads (in
helpers) asserts set_threads(2) returns 2 and restores the count in force before, and the CPU
time of the OS threads other than the caller shows OpenMP's worker thread did part of the work.
Measured (2 shared cores, sinc n = 5, the two sets below, per scheme, several runs, also with
both cores kept busy by two other processes): 1 thread, 0.00 s on other threads; 2 threads,
0.12-0.16 s on the worker, about half the work."""
from __future__ import annotations

import numpy as np
import pytest
from helpers import (
    WORKER_MAX_1,
    WORKER_MIN_2,
    clustered_state,
    lattice_state,
    omp_threads,
    other_threads_cpu,
    solver,
)



@pytest.mark.parametrize("scheme", ["std", "iad0", "hybrid"])
def test_force_evaluation_is_independent_of_thread_count(scheme: str) -> None:
    results = []
    worker = {}
    for nthreads in (1, 2):
        with omp_threads(nthreads):
            for state, periodic in ((lattice_state(3, 12, jitter=0.4, seed=2, vel_scale=0.3), True),
                                    (clustered_state(3000, seed=3), False)):
                s = solver(3, scheme=scheme, periodic=periodic, nb=60)
                t0 = other_threads_cpu()
                s.compute(state)
                if t0 is not None:
                    worker[nthreads] = worker.get(nthreads, 0.0) + other_threads_cpu() - t0
                results.append((state.acc.copy(), state.dudt.copy(), state.h.copy(), state.rho.copy()))
    if worker:                              # Linux: the OpenMP worker ran only when asked to
        assert worker[1] <= WORKER_MAX_1, worker
        assert worker[2] >= WORKER_MIN_2, worker
    for one, two in zip(results[:2], results[2:]):
        for a, b in zip(one, two):
            assert np.array_equal(a, b)
