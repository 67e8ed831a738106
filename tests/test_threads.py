"""Results do not depend on the OpenMP thread count: every particle sums its own neighbours
in an order fixed by the tree, so 1 and 2 threads give bit-identical forces."""
from __future__ import annotations

import os

import numpy as np
import pytest

from helpers import clustered_state, lattice_state, solver
from pysph_iad.step import set_threads


@pytest.mark.parametrize("scheme", ["std", "iad0", "hybrid"])
def test_force_evaluation_is_independent_of_thread_count(scheme: str) -> None:
    results = []
    try:
        for nthreads in (1, 2):
            set_threads(nthreads)
            for state, periodic in ((lattice_state(3, 12, jitter=0.4, seed=2, vel_scale=0.3), True),
                                    (clustered_state(3000, seed=3), False)):
                s = solver(3, scheme=scheme, periodic=periodic, nb=60)
                s.compute(state)
                results.append((state.acc.copy(), state.dudt.copy(), state.h.copy(), state.rho.copy()))
    finally:
        set_threads(os.cpu_count() or 1)
    for one, two in zip(results[:2], results[2:]):
        for a, b in zip(one, two):
            assert np.array_equal(a, b)
