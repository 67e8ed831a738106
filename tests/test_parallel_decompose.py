"""The domain decomposition's arithmetic (pysph_iad.parallel): Peano-Hilbert keys that walk a
grid cell by cell through face neighbours, and cuts along them that balance measured work."""
from __future__ import annotations

import numpy as np
import pytest

from pysph_iad.parallel.decompose import REBALANCE_THRESHOLD, cut_by_work, imbalance
from pysph_iad.parallel.hilbert import MAX_BITS, cells, hilbert_keys, keys_from_cells


@pytest.mark.parametrize("d, bits", [(2, 1), (2, 3), (2, 5), (3, 1), (3, 2), (3, 4)])
def test_the_curve_visits_every_cell_once_through_face_neighbours(d: int, bits: int) -> None:
    """The defining property of a Hilbert curve: the keys of the 2^(d bits) cells are a
    permutation of 0..N-1, and the cells of consecutive keys share a face."""
    side = 1 << bits
    grid = np.stack(np.meshgrid(*[np.arange(side)] * d, indexing="ij"), axis=-1).reshape(-1, d)
    keys = keys_from_cells(grid, bits)
    assert np.array_equal(np.sort(keys), np.arange(side**d, dtype=np.uint64))
    walk = grid[np.argsort(keys)]
    steps = np.abs(np.diff(walk.astype(np.int64), axis=0)).sum(axis=1)
    assert np.all(steps == 1)
    assert np.array_equal(walk[0], np.zeros(d))     # the curve starts at the origin's cell


def test_keys_at_full_depth_are_ordered_like_the_coarse_curve() -> None:
    """A key at 21 bits per axis refines the 4-bit curve: truncating it gives the coarse key
    (so a range of fine keys is a union of coarse cells: compact domains at any depth)."""
    rng = np.random.default_rng(3)
    pos = rng.random((5000, 3))
    fine = hilbert_keys(pos, np.zeros(3), np.ones(3))
    coarse = hilbert_keys(pos, np.zeros(3), np.ones(3), bits=4)
    assert np.array_equal(fine >> np.uint64(3 * (MAX_BITS[3] - 4)), coarse)


def test_cells_refuse_particles_outside_the_box() -> None:
    with pytest.raises(ValueError, match="outside the box"):
        cells(np.array([[0.5, 1.5, 0.5]]), np.zeros(3), np.ones(3), 4)
    with pytest.raises(ValueError, match="must exceed lo"):
        cells(np.zeros((1, 3)), np.zeros(3), np.array([1.0, 0.0, 1.0]), 4)
    assert cells(np.array([[1.0, 1.0, 1.0]]), np.zeros(3), np.ones(3), 4).tolist() == [[15, 15, 15]]


@pytest.mark.parametrize("nranks", [1, 2, 3, 4, 7, 16])
def test_the_cut_balances_work_not_particle_count(nranks: int) -> None:
    """Particles in a box whose one octant costs 10x more per particle (as a blast's or a star's
    neighbourhood does): each rank's work within one particle's work of the mean, while the
    counts per rank differ (the ranks of the dear octant hold fewer particles)."""
    rng = np.random.default_rng(7)
    n = 20000
    pos = rng.random((n, 3))
    dear = np.all(pos < 0.5, axis=1)
    work = np.where(dear, 10.0, 1.0) * rng.uniform(0.8, 1.2, n)
    keys = hilbert_keys(pos, np.zeros(3), np.ones(3))
    dec = cut_by_work(keys, work, nranks)
    owner = dec.owner(keys)
    per = np.bincount(owner, weights=work, minlength=nranks)
    assert owner.min() == 0 and owner.max() == nranks - 1
    assert np.all(np.abs(per - per.mean()) <= work.max())
    assert imbalance(work, owner, nranks) <= work.max() / per.mean()
    if nranks >= 4:
        counts = np.bincount(owner, minlength=nranks)
        assert counts.max() > 1.5 * counts.min()      # by work, not by count
    assert not dec.needs_rebalance(keys, work)


def test_a_drifted_load_asks_for_a_rebalance_and_a_new_cut_restores_it() -> None:
    rng = np.random.default_rng(11)
    pos = rng.random((8000, 2))
    keys = hilbert_keys(pos, np.zeros(2), np.ones(2))
    dec = cut_by_work(keys, np.ones(8000), 4)
    work = np.where(pos[:, 0] < 0.25, 5.0, 1.0)        # one corner's particles got dearer
    assert imbalance(work, dec.owner(keys), 4) > REBALANCE_THRESHOLD
    assert dec.needs_rebalance(keys, work)
    assert not cut_by_work(keys, work, 4).needs_rebalance(keys, work)


def test_every_rank_gets_a_particle_and_bad_input_is_named() -> None:
    keys = np.array([5, 1, 9], dtype=np.uint64)
    dec = cut_by_work(keys, np.array([1.0, 100.0, 1.0]), 3)
    assert sorted(dec.owner(keys).tolist()) == [0, 1, 2]
    with pytest.raises(ValueError, match="4 ranks for 3 particles"):
        cut_by_work(keys, np.ones(3), 4)
    with pytest.raises(ValueError, match="work"):
        cut_by_work(keys, np.array([1.0, 0.0, 1.0]), 2)
    with pytest.raises(ValueError, match="nranks"):
        cut_by_work(keys, np.ones(3), 0)
