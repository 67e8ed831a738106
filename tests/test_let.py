"""The locally essential tree (pysph_iad.parallel.let): what one rank exports to another's box,
checked against direct summation over every source particle."""
from __future__ import annotations

import numpy as np
import pytest

from pysph_iad.parallel.let import LocalCells, export, far_field


def _direct(targets: np.ndarray, src: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = targets[:, None, :] - src[None, :, :]
    r = np.sqrt(np.sum(d * d, axis=2))
    return -np.sum((m / r ** 3)[:, :, None] * d, axis=1), -np.sum(m / r, axis=1)


def _let(targets, src, m, h, theta):
    ex = export(LocalCells(src, m, h, 3), targets.min(axis=0), targets.max(axis=0), float(h.max()), theta)
    acc, phi = far_field(targets, ex.com, ex.mass, ex.quad, 1.0)
    a2, p2 = _direct(targets, src[ex.rows], m[ex.rows])
    return ex, acc + a2, phi + p2


@pytest.fixture(scope="module")
def clumps():
    rng = np.random.default_rng(7)
    src = rng.normal(size=(6000, 3)) * 0.3 - np.array([1.0, 0.0, 0.0])
    tgt = rng.normal(size=(400, 3)) * 0.3 + np.array([1.0, 0.0, 0.0])
    return src, np.full(src.shape[0], 1.0 / src.shape[0]), np.full(src.shape[0], 0.01), tgt


@pytest.mark.parametrize("theta, bound", [(0.5, 2e-3), (0.3, 4e-4)])
def test_far_clump_goes_as_cells_within_the_opening_error(clumps, theta, bound) -> None:
    src, m, h, tgt = clumps
    ex, acc, phi = _let(tgt, src, m, h, theta)
    ref, pref = _direct(tgt, src, m)
    err = np.linalg.norm(acc - ref, axis=1) / np.linalg.norm(ref, axis=1)
    assert ex.mass.size > 20 and ex.mass.sum() > 0.5          # most of the mass as cells
    assert ex.rows.size + ex.mass.size < src.shape[0] / 3      # far fewer items than particles
    assert err.max() < bound and np.max(np.abs(phi / pref - 1)) < bound
    # every particle is in exactly one exported item: the masses add up
    assert np.isclose(ex.mass.sum() + m[ex.rows].sum(), m.sum(), rtol=1e-12)
    assert np.unique(ex.rows).size == ex.rows.size


def test_tiny_theta_sends_every_particle(clumps) -> None:
    src, m, h, tgt = clumps
    ex, acc, phi = _let(tgt, src, m, h, 1e-3)
    ref, _ = _direct(tgt, src, m)
    assert ex.mass.size == 0 and np.array_equal(np.sort(ex.rows), np.arange(src.shape[0]))
    assert np.allclose(acc, ref, rtol=1e-12, atol=0)


def test_overlapping_box_and_large_softening_open_the_cells() -> None:
    """Targets inside the sources' region, or within 2 h of a cell: particles, not cells."""
    rng = np.random.default_rng(3)
    src = rng.uniform(-1, 1, size=(2000, 3))
    m = np.full(2000, 1.0)
    ex = export(LocalCells(src, m, np.full(2000, 0.01), 3), np.array([-0.1] * 3), np.array([0.1] * 3),
                0.01, 0.5)
    near = np.all(np.abs(src[ex.rows]) < 0.3, axis=1)
    assert np.all(np.abs(src) < 0.3, axis=1).sum() == near.sum()    # all near ones as particles
    ex2 = export(LocalCells(src, m, np.full(2000, 5.0), 3), np.array([3.0] * 3), np.array([3.1] * 3),
                 5.0, 0.5)
    assert ex2.mass.size == 0 and ex2.rows.size == 2000              # softening reaches all
