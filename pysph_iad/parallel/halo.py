"""A rank's particles and its ghosts: the decomposition applied, particles migrated with every
field they carry, and the ghost copies of other ranks' particles exchanged and refreshed.

Each rank owns the particles of a contiguous range of Peano-Hilbert keys
(:mod:`~pysph_iad.parallel.decompose`). The cut is computed from a histogram of the work over
``HIST_BITS`` bits of key, summed over the ranks (8 MB whatever N: no rank gathers the keys),
so every rank computes the same splitters; a particle's work is its neighbour count of the
last evaluation (the pair loops' cost), one before the first.

Ghosts (:class:`Halo`): a particle b of rank s is sent to rank r when it lies within
``max(R_b, R_r)`` of the box of r's particles (periodic axes by the nearest image), R_b its own
reach and R_r the largest of r's: so every pair a (on r), b with r_ab < max(R_a, R_b) is seen
by r. The caller gives the reach (the lists' 2 SLACK h times a margin for the h solve's growth).
The ghosts keep their owner's coordinates (the kernels take the periodic nearest image), and
``refresh`` sends the named fields of the same particles again after a phase, in whatever order
the caller has put the state since (the ``halo_slot`` field follows every permutation).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from pysph_iad.core.fields import Field, declare
from pysph_iad.core.state import ParticleState
from pysph_iad.geometry.neighbours import Domain
from pysph_iad.parallel.comm import Serial
from pysph_iad.parallel.decompose import Decomposition, cut_by_work, imbalance
from pysph_iad.parallel.hilbert import MAX_BITS, hilbert_keys

#: key bits of the work histogram the cut is placed on (2^20 bins: a rank's share is exact to
#: one bin's work; at 1e8 particles on 128 ranks about 1e-4 of a rank's)
HIST_BITS = 20

HALO_FIELDS: tuple[str, ...] = tuple(declare(f).name for f in (
    Field("halo_slot", np.int64, (), "scratch", None,
          doc="runs across ranks: the particle's slot in the last ghost exchange (the rank's own "
              "particles first, then the ghosts by source rank)"),
    Field("walk_count", np.int32, (), "scratch", None,
          doc="runs across ranks: the particle's count in the last neighbour walk (the next "
              "walk's list capacity)"),
))


def _concat(parts: Sequence[dict[str, np.ndarray]], like: ParticleState) -> ParticleState:
    """One state of the parts' rows (each part a dict of the same fields), with ``like``'s
    scalars."""
    arrays = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
    return ParticleState(time=like.time, step=like.step, dt=like.dt,
                         forces_valid=like.forces_valid, **arrays)


def _rows(state: ParticleState, idx: np.ndarray, names: Iterable[str] | None = None) -> dict[str, np.ndarray]:
    arrays = state.arrays()
    return {k: np.ascontiguousarray(arrays[k][idx]) for k in (names or arrays)}


def key_box(w: Serial, pos: np.ndarray, lo: np.ndarray, hi: np.ndarray,
            periodic: np.ndarray, ndim: int) -> tuple[np.ndarray, np.ndarray]:
    """The cube the keys are taken in: the periodic box on its periodic axes, the particles'
    extent (over every rank) on the open ones, widened to a cube so that cells are cubes."""
    big = np.finfo(np.float64).max
    mn = pos.min(axis=0) if pos.shape[0] else np.full(3, big)
    mx = pos.max(axis=0) if pos.shape[0] else np.full(3, -big)
    mn = w.allreduce(np.asarray(mn, dtype=np.float64), "min")
    mx = w.allreduce(np.asarray(mx, dtype=np.float64), "max")
    klo, khi = mn.copy(), mx.copy()
    for k in range(ndim):
        if periodic[k]:
            klo[k], khi[k] = lo[k], hi[k]
    side = float(np.max((khi - klo)[:ndim])) or 1.0
    klo[:ndim] -= 1e-6 * side
    return klo[:ndim], klo[:ndim] + side * (1.0 + 2e-6)


def keys_of(pos: np.ndarray, klo: np.ndarray, khi: np.ndarray, ndim: int) -> np.ndarray:
    return hilbert_keys(np.clip(pos[:, :ndim], klo, khi), klo, khi)


def decompose(w: Serial, keys: np.ndarray, work: np.ndarray, ndim: int) -> Decomposition:
    """The cut every rank computes alike from the summed work histogram of the keys."""
    shift = np.uint64(ndim * MAX_BITS[ndim] - HIST_BITS)
    bins = (keys >> shift).astype(np.int64)
    hist = np.bincount(bins, weights=np.asarray(work, dtype=np.float64), minlength=1 << HIST_BITS)
    hist = w.allreduce(hist, "sum")
    full = np.flatnonzero(hist)      # (every particle's work is > 0: the cells that hold one)
    if full.size < w.size:
        raise ValueError(f"{w.size} ranks for {int(w.allreduce(keys.size))} particles in "
                         f"{full.size} cells of the curve: each rank needs at least one")
    cut = cut_by_work(full.astype(np.uint64), hist[full], w.size)
    split = cut.splitters.copy()
    split[1:-1] = split[1:-1] << shift
    return Decomposition(split)


def migrate(w: Serial, state: ParticleState, dest: np.ndarray) -> ParticleState:
    """Every particle to rank ``dest`` (int), with every field it carries; the result holds
    the rank's particles in source-rank order."""
    if w.size == 1:
        return state
    order = np.argsort(dest, kind="stable")
    bounds = np.searchsorted(dest[order], np.arange(w.size + 1))
    parts = [_rows(state, order[bounds[r]:bounds[r + 1]]) for r in range(w.size)]
    return _concat(w.alltoall(parts), state)


def scatter_from_root(w: Serial, state: ParticleState, domain: Domain) -> ParticleState:
    """Rank 0's whole state (the others hold an empty one with the same fields) dealt out by
    the decomposition (a set-up, a restart): one unit of work per particle until the first
    evaluation has measured it."""
    if w.size == 1:
        return state
    return rebalance(w, state, np.ones(state.n), domain)


def rebalance(w: Serial, state: ParticleState, work: np.ndarray, domain: Domain) -> ParticleState:
    """The particles cut again by their work along the curve and migrated to their owners."""
    klo, khi = key_box(w, state.pos, domain.box_lo, domain.box_hi, domain.periodic, domain.ndim)
    keys = keys_of(state.pos, klo, khi, domain.ndim)
    cut = decompose(w, keys, work, domain.ndim)
    return migrate(w, state, cut.owner(keys))


def work_imbalance(w: Serial, work: float) -> float:
    """:func:`imbalance` of each rank's measured work (the same on every rank)."""
    per = np.asarray(w.allgather(float(work)))
    return imbalance(per, np.arange(w.size), w.size) if per.sum() > 0 else 0.0


def gather_to_root(w: Serial, state: ParticleState) -> ParticleState | None:
    """Every rank's particles on rank 0 (rank order), None elsewhere."""
    if w.size == 1:
        return state
    parts = w.gather(_rows(state, slice(None)))
    return _concat(parts, state) if w.rank == 0 else None


def _box_distance(pos: np.ndarray, lo: np.ndarray, hi: np.ndarray, boxsize: np.ndarray,
                  periodic: np.ndarray, ndim: int, top: np.ndarray | None = None) -> np.ndarray:
    """Distance of each point to the box [lo, hi] (0 inside), nearest periodic image; with
    ``top``, of each box [pos, top] to it (the gap between two boxes)."""
    top = pos if top is None else top
    d2 = np.zeros(pos.shape[0])
    for k in range(ndim):
        x, y = pos[:, k], top[:, k]
        dk = np.maximum(np.maximum(lo[k] - y, x - hi[k]), 0.0)
        if periodic[k]:
            L = boxsize[k]
            for s in (-L, L):
                dk = np.minimum(dk, np.maximum(np.maximum(lo[k] - (y + s), (x + s) - hi[k]), 0.0))
        d2 += dk * dk
    return np.sqrt(d2)


@dataclass
class Halo:
    """One ghost exchange: which of this rank's particles went to which rank, and how many
    ghosts came from each; ``refresh`` repeats it for named fields."""

    w: Serial
    nlocal: int = 0
    send: list[np.ndarray] = field(default_factory=list)   # local slots sent to each rank
    recv: list[int] = field(default_factory=list)          # ghosts received from each rank
    bytes_sent: int = 0

    def attach(self, state: ParticleState, reach: np.ndarray, boxsize: np.ndarray,
               periodic: np.ndarray, ndim: int, need: np.ndarray | None = None) -> ParticleState:
        """The rank's particles (first, in their order, ``active`` = 1) and the ghosts
        (``active`` = 0) its pairs reach: a new state with every field of ``state``.
        ``need`` (bool per particle): only these particles' pairs are summed (block steps:
        the active ones), so only the ghosts within their reach are sent."""
        w = self.w
        n = state.n
        pos = state.pos
        sel = slice(None) if need is None else need
        if n and (need is None or need.any()):
            box = (pos[sel].min(axis=0), pos[sel].max(axis=0), float(reach[sel].max()))
        else:
            box = (np.full(3, np.inf), np.full(3, -np.inf), 0.0)
        boxes = w.allgather(box)
        self.nlocal = n
        self.send = []
        if n:        # this rank's whole box and reach: the ranks it cannot reach are skipped
            mine = (pos.min(axis=0)[None], pos.max(axis=0)[None], float(reach.max()))
        for r, (lo, hi, rr) in enumerate(boxes):
            if (r == w.rank or not n or not np.all(np.isfinite(lo))
                    or _box_distance(mine[0], lo, hi, boxsize, periodic, ndim, mine[1])[0]
                    >= max(mine[2], rr)):
                self.send.append(np.zeros(0, dtype=np.int64))
                continue
            dist = _box_distance(pos, lo, hi, boxsize, periodic, ndim)
            self.send.append(np.flatnonzero(dist < np.maximum(reach, rr)))
        keep = [k for k in state.field_names if k not in ("active", "halo_slot")]
        parts = [_rows(state, idx, keep) for idx in self.send]
        self.bytes_sent = int(sum(a.nbytes for p in parts for a in p.values()))
        got = w.alltoall(parts)
        self.recv = [int(p["pos"].shape[0]) for p in got]
        got[w.rank] = _rows(state, slice(None), keep)
        order = [w.rank] + [r for r in range(w.size) if r != w.rank]
        full = _concat([got[r] for r in order], state)
        # ghosts in source-rank order after the locals: remember where each rank's start
        self._order = order
        full.ensure_fields(("active", "halo_slot"))
        full.active[:] = 0
        full.active[:n] = 1
        full.halo_slot[:] = np.arange(full.n)
        return full

    @staticmethod
    def _where(state: ParticleState) -> np.ndarray:
        """Row of each slot of the last attach in the state's current order."""
        where = np.empty(state.n, dtype=np.int64)
        where[state.halo_slot] = np.arange(state.n)
        return where

    def refresh(self, state: ParticleState, names: Sequence[str]) -> None:
        """The named fields of the ghosts again, from their owners' current values."""
        arrays = state.arrays()
        self.refresh_arrays(state, [arrays[k] for k in names])

    def refresh_array(self, state: ParticleState, values: np.ndarray) -> None:
        """``refresh`` for a per-particle array in the state's current row order."""
        self.refresh_arrays(state, [values])

    def refresh_arrays(self, state: ParticleState, values: Sequence[np.ndarray]) -> None:
        """The ghost rows of each per-particle array (in the state's row order, in place) set
        from their owners' rows: one exchange for all of them."""
        w = self.w
        where = self._where(state)
        parts = [[np.ascontiguousarray(v[where[idx]]) for v in values] for idx in self.send]
        self.bytes_sent += int(sum(a.nbytes for p in parts for a in p))
        got = w.alltoall(parts)
        start = self.nlocal
        for r in self._order[1:]:
            rows = where[start:start + self.recv[r]]
            for v, g in zip(values, got[r]):
                v[rows] = g
            start += self.recv[r]

    def reverse_max(self, state: ParticleState, values: np.ndarray) -> np.ndarray:
        """The other way: each ghost's value sent back to its owner, which keeps the largest of
        its own and every copy's; returns the rank's own particles' values by their slot (the
        order of the state ``attach`` was given)."""
        w = self.w
        where = self._where(state)
        parts: list = [None] * w.size
        start = self.nlocal
        for r in self._order[1:]:
            cnt = self.recv[r]
            parts[r] = np.ascontiguousarray(values[where[start:start + cnt]])
            start += cnt
        got = w.alltoall(parts)
        own = values[where[:self.nlocal]].copy()
        for r, idx in enumerate(self.send):
            if r != w.rank and idx.size:
                np.maximum.at(own, idx, got[r])
        return own

    @property
    def nghost(self) -> int:
        return int(sum(c for r, c in enumerate(self.recv) if r != self.w.rank))


__all__ = ["Halo", "HALO_FIELDS", "decompose", "gather_to_root", "imbalance", "key_box",
           "keys_of", "migrate", "rebalance", "scatter_from_root", "work_imbalance"]
