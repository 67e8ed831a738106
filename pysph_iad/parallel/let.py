"""The locally essential tree: what of one rank's mass another rank's particles need for their
gravity, and the far field of what it receives.

:func:`export` walks this rank's particles top-down on the cells of their Peano-Hilbert keys
(a cell of level l is the particles sharing the top ``ndim * l`` bits: an octree cell, the
curve visiting each one in one stretch) against the box of another rank's particles. A cell
is **accepted** (sent as its mass, centre of mass and traceless quadrupole) when every point of
that box passes the serial walk's opening test (``fortran/gravity/walk.f90``): farther from the
cell's centre of mass than r_crit = s/theta + |com - centre| (s the side of the cell's particle
box), outside the cell's box, and farther from it than 2 max(h of the cell, h of the box);
these are tested with the box's nearest point, so they hold for every target. A cell that
fails with at most ``LEAF`` particles (or at the finest level) sends its **particles** (position,
mass, h: the receiver sums them with the softened law); the others are opened. The receiver
builds its tree over its own particles and the received ones and adds the received cells'
far field (:func:`far_field`, monopole + quadrupole): no rank sees all particles. Plain numpy,
vectorised over the cells of a level.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pysph_iad.parallel.hilbert import MAX_BITS, hilbert_keys

#: a failing cell of at most this many particles is sent as its particles
LEAF = 8


@dataclass
class Export:
    """What one rank sends another: accepted cells and single particles (row indices)."""

    com: np.ndarray      # (k, 3)
    mass: np.ndarray     # (k,)
    quad: np.ndarray     # (k, 6): xx yy zz xy xz yz of sum m (3 x x - r^2 I)
    rows: np.ndarray     # (p,) indices into the rank's particles


class LocalCells:
    """This rank's particles sorted along the curve, for :func:`export` (built once per
    evaluation, walked once per other rank)."""

    def __init__(self, pos: np.ndarray, mass: np.ndarray, h: np.ndarray, ndim: int) -> None:
        self.ndim = ndim
        n = pos.shape[0]
        self.n = n
        if n == 0:
            self.order = np.zeros(0, dtype=np.int64)
            return
        lo = pos.min(axis=0)[:ndim]
        side = float(np.max(pos.max(axis=0)[:ndim] - lo)) or 1.0
        lo = lo - 1e-6 * side
        hi = lo + side * (1.0 + 2e-6)
        keys = hilbert_keys(pos[:, :ndim], lo, hi)
        self.order = np.argsort(keys, kind="stable")
        self.keys = keys[self.order]
        self.ref = pos.mean(axis=0)
        x = pos[self.order] - self.ref
        m = mass[self.order]
        pad = lambda a: np.concatenate([a, np.zeros((1, *a.shape[1:]))])   # noqa: E731
        self.x = pad(x)
        self.m = pad(m)
        self.mx = pad(m[:, None] * x)
        self.mxx = pad(np.stack([m * x[:, 0] * x[:, 0], m * x[:, 1] * x[:, 1], m * x[:, 2] * x[:, 2],
                                 m * x[:, 0] * x[:, 1], m * x[:, 0] * x[:, 2], m * x[:, 1] * x[:, 2]],
                                axis=1))
        self.h = pad(h[self.order])

    def _cells(self, s: np.ndarray, e: np.ndarray):
        """Moments and boxes of the cells [s, e) (sorted, disjoint, non-empty)."""
        idx = np.empty(2 * s.size, dtype=np.int64)
        idx[0::2], idx[1::2] = s, e
        red = lambda f, a: f.reduceat(a, idx, axis=0)[0::2]     # noqa: E731
        mass = red(np.add, self.m)
        com = red(np.add, self.mx) / mass[:, None]
        sxx = red(np.add, self.mxx)
        c = com
        sxx = sxx - mass[:, None] * np.stack([c[:, 0] * c[:, 0], c[:, 1] * c[:, 1], c[:, 2] * c[:, 2],
                                              c[:, 0] * c[:, 1], c[:, 0] * c[:, 2], c[:, 1] * c[:, 2]], axis=1)
        tr = sxx[:, 0] + sxx[:, 1] + sxx[:, 2]
        quad = 3.0 * sxx
        quad[:, :3] -= tr[:, None]
        bmin = red(np.minimum, self.x)
        bmax = red(np.maximum, self.x)
        hmax = red(np.maximum, self.h)
        return mass, com, quad, bmin, bmax, hmax


def _box_gap(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Distance of points p (k, 3) to the box [lo, hi] (0 inside)."""
    d = np.maximum(np.maximum(lo - p, p - hi), 0.0)
    return np.sqrt(np.sum(d * d, axis=1))


def _box_box_gap(alo: np.ndarray, ahi: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    d = np.maximum(np.maximum(lo - ahi, alo - hi), 0.0)
    return np.sqrt(np.sum(d * d, axis=1))


def export(cells: LocalCells, lo: np.ndarray, hi: np.ndarray, hmax_box: float,
           theta: float) -> Export:
    """The cells and particles of ``cells`` that the targets in the box [lo, hi] (their
    largest h ``hmax_box``) need (the module doc)."""
    empty = Export(np.zeros((0, 3)), np.zeros(0), np.zeros((0, 6)), np.zeros(0, dtype=np.int64))
    if cells.n == 0:
        return empty
    lo = np.asarray(lo, dtype=np.float64) - cells.ref
    hi = np.asarray(hi, dtype=np.float64) - cells.ref
    nd, bits = cells.ndim, MAX_BITS[cells.ndim]
    s, e = np.array([0]), np.array([cells.n])
    level = 0
    out_com, out_m, out_q, out_rows = [], [], [], []
    while s.size:
        mass, com, quad, bmin, bmax, hmax = cells._cells(s, e)
        side = np.max((bmax - bmin)[:, :nd], axis=1)
        centre = 0.5 * (bmin + bmax)
        rcrit = side / theta + np.sqrt(np.sum((com - centre) ** 2, axis=1))
        far = ((_box_gap(com, lo, hi) > rcrit)
               & (_box_box_gap(bmin, bmax, lo, hi) > 2.0 * np.maximum(hmax, hmax_box)))
        count = e - s
        accept = far & (count > LEAF)
        leaf = ~accept & ((count <= LEAF) | (level >= bits))
        # far cells of few particles go as particles too (exact, and cheaper to evaluate)
        if accept.any():
            out_com.append(com[accept] + cells.ref)
            out_m.append(mass[accept])
            out_q.append(quad[accept])
        if leaf.any():
            ls, le = s[leaf], e[leaf]
            lens = le - ls
            out_rows.append(np.arange(lens.sum()) + np.repeat(ls - np.cumsum(lens) + lens, lens))
        op = ~accept & ~leaf
        if not op.any():
            break
        os_, oe = s[op], e[op]
        lens = oe - os_
        idx = np.arange(lens.sum()) + np.repeat(os_ - np.cumsum(lens) + lens, lens)
        level += 1
        shift = np.uint64(nd * (bits - level))
        p = cells.keys[idx] >> shift
        new = np.ones(idx.size, dtype=bool)
        new[1:] = (p[1:] != p[:-1]) | (idx[1:] != idx[:-1] + 1)
        first = np.flatnonzero(new)
        s = idx[first]
        e = np.append(idx[first[1:] - 1] + 1, idx[-1] + 1)
    if not (out_m or out_rows):
        return empty
    rows = np.concatenate(out_rows) if out_rows else np.zeros(0, dtype=np.int64)
    return Export(np.concatenate(out_com) if out_com else empty.com,
                  np.concatenate(out_m) if out_m else empty.mass,
                  np.concatenate(out_q) if out_q else empty.quad,
                  cells.order[rows])


def far_field(pos: np.ndarray, com: np.ndarray, mass: np.ndarray, quad: np.ndarray, G: float,
              quadrupole: bool = True, chunk: int = 1024) -> tuple[np.ndarray, np.ndarray]:
    """Acceleration (n, 3) and potential (n,) at ``pos`` of the cells (Newtonian: an accepted
    cell is beyond every target's softening): phi = -G (M/r + r.Q.r / (2 r^5)),
    a = -grad phi."""
    n = pos.shape[0]
    acc, phi = np.zeros((n, 3)), np.zeros(n)
    if n == 0 or mass.size == 0:
        return acc, phi
    q = quad
    for i in range(0, n, chunk):
        d = pos[i:i + chunk, None, :] - com[None, :, :]          # (c, k, 3)
        r2 = np.sum(d * d, axis=2)
        rinv = 1.0 / np.sqrt(r2)
        rinv3 = rinv ** 3
        a = -(mass * rinv3)[:, :, None] * d
        p = -(mass * rinv)
        if quadrupole:
            qd = np.stack([q[:, 0] * d[..., 0] + q[:, 3] * d[..., 1] + q[:, 4] * d[..., 2],
                           q[:, 3] * d[..., 0] + q[:, 1] * d[..., 1] + q[:, 5] * d[..., 2],
                           q[:, 4] * d[..., 0] + q[:, 5] * d[..., 1] + q[:, 2] * d[..., 2]], axis=2)
            rqr = np.sum(qd * d, axis=2)
            rinv5 = rinv3 * rinv * rinv
            p -= 0.5 * rqr * rinv5
            a += qd * rinv5[:, :, None] - (2.5 * rqr * rinv5 * rinv * rinv)[:, :, None] * d
        acc[i:i + chunk] = G * a.sum(axis=1)
        phi[i:i + chunk] = G * p.sum(axis=1)
    return acc, phi
