"""Peano-Hilbert keys of particle positions: the order along which a run's particles are cut
into domains (as GADGET and SWIFT order theirs).

The box is divided into 2^bits cells per axis; a particle's key is the index of its cell along
the Hilbert curve through them (Skilling 2004, "Programming the Hilbert curve", AIP Conf. Proc.
707, 381: the axes transposed to the curve's Gray-coded form, then the bits interleaved),
computed for all particles at once. Consecutive keys are face-neighbouring cells, so a range of
keys is a compact region with little surface: the ghosts a domain must receive scale with it.
"""
from __future__ import annotations

import numpy as np

#: the bits per axis that fit one uint64 key (3D: 63 bits; 2D: 62)
MAX_BITS = {2: 31, 3: 21}


def cells(pos: np.ndarray, lo: np.ndarray, hi: np.ndarray, bits: int) -> np.ndarray:
    """Integer cell coordinates (N, d) in [0, 2^bits) of positions in the box [lo, hi] (a
    position on the upper face goes to the last cell)."""
    pos = np.asarray(pos, dtype=np.float64)
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    if np.any(hi <= lo):
        raise ValueError(f"box: hi {hi} must exceed lo {lo} on every axis")
    side = 1 << bits
    c = np.floor((pos - lo) / (hi - lo) * side)
    if np.any(c < 0) or np.any(c > side):
        raise ValueError("pos: particles outside the box")
    return np.minimum(c, side - 1).astype(np.uint64)


def keys_from_cells(c: np.ndarray, bits: int) -> np.ndarray:
    """The Hilbert index (uint64) of each row of cell coordinates ``c`` (N, d), d = 2 or 3."""
    c = np.asarray(c, dtype=np.uint64)
    n, d = c.shape
    if d not in MAX_BITS or not 1 <= bits <= MAX_BITS[d]:
        raise ValueError(f"bits: {bits} per axis does not fit a 64-bit key in {d}D (1-{MAX_BITS.get(d)})")
    x = [c[:, i].copy() for i in range(d)]
    one = np.uint64(1)
    # Skilling's AxestoTranspose: undo the excess work of the Gray code, axis by axis
    q = one << np.uint64(bits - 1)
    while q > one:
        p = q - one
        for i in range(d):
            has = (x[i] & q) != 0
            x[0] = np.where(has, x[0] ^ p, x[0])
            t = np.where(has, np.uint64(0), (x[0] ^ x[i]) & p)
            x[0] ^= t
            x[i] ^= t
        q >>= one
    # Gray encode
    for i in range(1, d):
        x[i] ^= x[i - 1]
    t = np.zeros(n, dtype=np.uint64)
    q = one << np.uint64(bits - 1)
    while q > one:
        t = np.where((x[d - 1] & q) != 0, t ^ (q - one), t)
        q >>= one
    for i in range(d):
        x[i] ^= t
    # interleave: the curve's index, most significant bits first
    key = np.zeros(n, dtype=np.uint64)
    for b in range(bits - 1, -1, -1):
        for i in range(d):
            key = (key << one) | ((x[i] >> np.uint64(b)) & one)
    return key


def hilbert_keys(pos: np.ndarray, lo: np.ndarray, hi: np.ndarray, bits: int | None = None) -> np.ndarray:
    """The Peano-Hilbert key (uint64) of each position (N, d) in the box [lo, hi]; ``bits`` per
    axis (default the most that fit 64 bits: 21 in 3D, 31 in 2D)."""
    d = np.asarray(pos).shape[1]
    bits = MAX_BITS[d] if bits is None else bits
    return keys_from_cells(cells(pos, lo, hi, bits), bits)
