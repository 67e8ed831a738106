"""Domains cut along the Peano-Hilbert curve by measured work (not particle count).

A decomposition is R + 1 splitting keys: rank r owns the particles whose key k has
``splitters[r] <= k < splitters[r + 1]``. :func:`cut_by_work` places the splitters so that each
rank's summed work (a particle's measured cost of its last step: its neighbour count, its
tree-walk interactions, its substeps) is as close to the mean as the particles' granularity
allows; :func:`imbalance` measures it, and :meth:`Decomposition.needs_rebalance` says when it
has drifted past the stated threshold. The arithmetic is the same on every rank (serial numpy
on the gathered keys and work, or on their histogram), so every rank computes the same cut.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: the imbalance (max over ranks of the work over its mean, minus 1) past which a run
#: re-decomposes (GADGET-4 and SWIFT rebalance at 10-30%; a rebalance costs a migration)
REBALANCE_THRESHOLD = 0.2


@dataclass(frozen=True)
class Decomposition:
    """Splitting keys (R + 1, uint64, non-decreasing; the first 0, the last past every key)."""

    splitters: np.ndarray

    @property
    def nranks(self) -> int:
        return int(self.splitters.size - 1)

    def owner(self, keys: np.ndarray) -> np.ndarray:
        """The rank (int32) owning each key."""
        return (np.searchsorted(self.splitters, np.asarray(keys, dtype=np.uint64), side="right") - 1).astype(np.int32)

    def needs_rebalance(self, keys: np.ndarray, work: np.ndarray,
                        threshold: float = REBALANCE_THRESHOLD) -> bool:
        """Whether the work of the particles as they are now owned is imbalanced past ``threshold``."""
        return imbalance(work, self.owner(keys), self.nranks) > threshold


def cut_by_work(keys: np.ndarray, work: np.ndarray, nranks: int) -> Decomposition:
    """Splitters that give each of ``nranks`` ranks a contiguous range of keys whose summed work
    is nearest k W / R at its upper end (W the total). Every rank gets at least one particle
    (more ranks than particles are refused); particles of equal key are never split between
    ranks, so a run of equal keys across a cut goes to the later rank whole."""
    keys = np.asarray(keys, dtype=np.uint64)
    work = np.asarray(work, dtype=np.float64)
    n = keys.size
    if keys.shape != work.shape or keys.ndim != 1:
        raise ValueError(f"keys {keys.shape} and work {work.shape} must be the same 1-D length")
    if not isinstance(nranks, (int, np.integer)) or nranks < 1:
        raise ValueError(f"nranks: {nranks!r} must be a positive integer")
    if nranks > n:
        raise ValueError(f"{nranks} ranks for {n} particles: each rank needs at least one particle")
    if not np.all(np.isfinite(work)) or np.any(work <= 0):
        raise ValueError("work: every particle's work must be positive and finite")
    order = np.argsort(keys, kind="stable")
    ks, cum = keys[order], np.cumsum(work[order])
    targets = cum[-1] * np.arange(1, nranks) / nranks
    # the boundary b_k (the first particle of rank k) where the cumulative work before it is
    # nearest the target: before or after the particle at which the sum crosses it
    i = np.searchsorted(cum, targets, side="left")
    before = np.where(i > 0, cum[np.maximum(i - 1, 0)], 0.0)
    b = np.where(targets - before <= cum[i] - targets, i, i + 1)
    # every rank at least one particle: b_k strictly increasing within [k, n - R + k]
    k = np.arange(1, nranks)
    b = np.maximum.accumulate(np.maximum(b, k) - k) + k
    b = np.minimum(b, n - nranks + k)
    # rank k owns the keys from ks[b_k]: particles of equal key go to the same (the later) rank
    top = np.uint64(np.iinfo(np.uint64).max)
    return Decomposition(np.concatenate([[np.uint64(0)], ks[b], [top]]).astype(np.uint64))


def imbalance(work: np.ndarray, owner: np.ndarray, nranks: int) -> float:
    """max_r W_r / mean_r W_r - 1 of the work summed per rank (0: perfect)."""
    per = np.bincount(np.asarray(owner), weights=np.asarray(work, dtype=np.float64), minlength=nranks)
    return float(per.max() / per.mean() - 1.0)
