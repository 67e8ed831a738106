"""Neighbour search and density: lists equal brute force; h and rho satisfy h = eta (m/rho)^(1/d)."""
from __future__ import annotations

import numpy as np
import pytest
from helpers import brute_force_pairs, clustered_state, lattice_state, solver


def lists_of(s, state) -> list[set[int]]:
    s.search.sort(state)
    assert s.search.density(state) == 0
    s.search.lists(state)
    return [set(s.search.neighbours(a).tolist()) for a in range(state.n)]


def check_against_brute_force(s, state) -> None:
    lists = lists_of(s, state)
    ref = brute_force_pairs(state.pos, state.h, s.domain)
    for a in range(state.n):
        got = lists[a]
        assert got == ref[a], f"particle {a}: missing {ref[a] - got}, extra {got - ref[a]}"
        assert len(got) == s.search.nnb[a]  # no duplicates


@pytest.mark.parametrize("ndim,nside", [(3, 12), (2, 40)])
def test_uniform_periodic_lists_equal_brute_force(ndim: int, nside: int) -> None:
    state = lattice_state(ndim, nside, jitter=0.3, seed=1, nb=60 if ndim == 3 else 30)
    check_against_brute_force(solver(ndim, nb=60 if ndim == 3 else 30), state)


def test_random_periodic_lists_equal_brute_force() -> None:
    rng = np.random.default_rng(3)
    state = lattice_state(3, 12, seed=2)
    state.pos[:] = rng.uniform(-0.5, 0.5, state.pos.shape)  # wraps across every face
    check_against_brute_force(solver(3, nb=50), state)


def test_clustered_open_lists_equal_brute_force_over_1e4_contrast() -> None:
    state = clustered_state(3000, seed=4)
    s = solver(3, periodic=False, nb=50)
    check_against_brute_force(s, state)
    assert state.rho.max() / state.rho.min() > 1e4
    # the search adapts: core (r < 0.01) and halo particles have alike neighbour numbers
    r = np.linalg.norm(state.pos, axis=1)
    core, halo = np.median(state.nneigh[r < 0.01]), np.median(state.nneigh[r > 0.1])
    assert 20 < core < 60 and 20 < halo < 60 and abs(core - halo) < 0.3 * max(core, halo)


@pytest.mark.parametrize("ndim", [2, 3])
def test_h_solves_the_density_relation(ndim: int) -> None:
    state = clustered_state(2000, seed=5) if ndim == 3 else lattice_state(2, 50, jitter=0.4, nb=40)
    # the relation itself, so without the count floor and ceiling (a few random-cluster
    # particles solve it with fewer than nb/4 neighbours, those at the core's edge with more
    # than 2 nb; tests/test_bounds.py tests both bounds)
    s = solver(ndim, periodic=(ndim == 2), nb=40, sph={"h_tol": 1e-8, "nb_floor": 0.0,
                                                       "nb_ceiling": 0.0})
    lists_of(s, state)
    h_expected = s.eta * (state.mass / state.rho) ** (1.0 / ndim)
    assert np.allclose(state.h, h_expected, rtol=1e-6)
    # Omega = 1 + h/(d rho) d rho_sum/dh, checked by finite differences of rho_sum(h)
    kern = s.kernel
    for a in range(0, state.n, 397):
        def rho_sum(hh: float) -> float:
            dx = state.pos - state.pos[a]
            if s.domain.periodic[0]:
                dx -= np.round(dx)
            w, _ = kern.closed_form(np.linalg.norm(dx, axis=1) / hh)
            return float(np.sum(state.mass * w) / hh**ndim)
        hh, e = state.h[a], 1e-6 * state.h[a]
        drho = (rho_sum(hh + e) - rho_sum(hh - e)) / (2 * e)
        assert state.omega[a] == pytest.approx(1 + hh * drho / (ndim * rho_sum(hh)), rel=1e-3, abs=1e-4)


def test_density_of_a_uniform_lattice_is_rho0() -> None:
    state = lattice_state(3, 16, nb=100)
    lists_of(solver(3, nb=100), state)
    assert np.allclose(state.rho, 1.0, rtol=2e-3)
    assert np.allclose(state.omega, 1.0, atol=5e-2)


@pytest.mark.parametrize("drift", [0.0, 0.02, 0.3])
def test_superset_lists_filtered_in_a_full_step_equal_brute_force(drift: float) -> None:
    """compute() builds lists with the previous h and a slack, then filters them (or walks
    again when some h grew past the slack): either way the result is the exact list."""
    state = clustered_state(2500, seed=8)
    s = solver(3, periodic=False, nb=50)
    s.compute(state)
    rng = np.random.default_rng(9)
    state.pos += drift * state.h[:, None] * rng.normal(size=state.pos.shape)
    if drift > 0.1:
        state.h *= 0.6  # forces h to grow past the slack on the next solve
    s.compute(state)
    ref = brute_force_pairs(state.pos, state.h, s.domain)
    for a in range(state.n):
        assert set(s.search.neighbours(a).tolist()) == ref[a]


def test_mixed_periodicity_per_axis_equals_brute_force() -> None:
    """Periodic in x and z, open in y: images across the x and z faces only."""
    rng = np.random.default_rng(21)
    state = lattice_state(3, 11, seed=4)
    state.pos[:] = rng.uniform(-0.5, 0.5, state.pos.shape)
    s = solver(3, nb=50, domain={"periodic": [True, False, True]})
    check_against_brute_force(s, state)
    # a particle near the open y faces has fewer neighbours than one in the middle
    edge = np.abs(state.pos[:, 1]) > 0.45
    assert state.nneigh[edge].mean() < state.nneigh[~edge].mean()


@pytest.mark.parametrize("n", [1, 17, 1000])
def test_tree_partition_depends_on_n_alone(n: int) -> None:
    """The build's partition (node ranges and children) is tree_ranges', whatever the
    positions, coincident particles included: what lets a block-step restart replay the tree
    (NeighbourSearch.restore). Every node's box holds its particles."""
    from pysph_iad.core.extension import _core
    from pysph_iad.geometry.neighbours import LEAFSIZE, tree_capacity
    rng = np.random.default_rng(n)
    maxnode = tree_capacity(n, LEAFSIZE)
    ranges = [np.zeros(maxnode, np.int32), np.zeros(maxnode, np.int32), np.zeros((maxnode, 2), np.int32).T]
    nr, ierr = _core.tree_ranges(n, LEAFSIZE, *ranges)
    assert ierr == 0 and nr == maxnode
    for pos in (rng.random((n, 3)), np.zeros((n, 3)), np.repeat(rng.random((1, 3)), n, axis=0)):
        order = np.zeros(n, np.int32)
        lo, hi = np.zeros((maxnode, 3)).T, np.zeros((maxnode, 3)).T
        st, en, ch = np.zeros(maxnode, np.int32), np.zeros(maxnode, np.int32), np.zeros((maxnode, 2), np.int32).T
        nnode, ierr = _core.build_tree(3, pos.T, LEAFSIZE, order, lo, hi, st, en, ch)
        assert ierr == 0 and nnode == maxnode
        assert np.array_equal(st, ranges[0]) and np.array_equal(en, ranges[1]) and np.array_equal(ch, ranges[2])
        assert sorted(order) == list(range(1, n + 1))
        p = pos[order - 1]
        for k in range(nnode):
            seg = p[st[k] - 1:en[k]]
            assert np.all(seg >= lo[:, k]) and np.all(seg <= hi[:, k])
