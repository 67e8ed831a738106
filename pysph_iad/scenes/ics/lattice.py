"""Regular particle lattices filling a box (the usual starting point of uniform scenes)."""
from __future__ import annotations

import numpy as np


def cubic(ndim: int, nside: int, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """nside^d points at cell centres of a square/cubic lattice; (N, 3), z = 0 in 2D."""
    axes = [lo[k] + (np.arange(nside) + 0.5) * (hi[k] - lo[k]) / nside for k in range(ndim)]
    grid = np.meshgrid(*axes, indexing="ij")
    pos = np.zeros((nside**ndim, 3))
    for k in range(ndim):
        pos[:, k] = grid[k].ravel()
    return pos


def close_packed(ndim: int, nside: int, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Hexagonal (2D) or face-centred cubic (3D) lattice with about nside^d points that tiles
    a periodic box (row counts rounded so the pattern closes on itself)."""
    ext = hi - lo
    if ndim == 2:
        nx = nside
        ny = max(2, 2 * int(round(nside * 2.0 / np.sqrt(3.0) / 2.0)))
        dx, dy = ext[0] / nx, ext[1] / ny
        j, i = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
        pos = np.zeros((nx * ny, 3))
        pos[:, 0] = lo[0] + (i.ravel() + 0.25 + 0.5 * (j.ravel() % 2)) * dx
        pos[:, 1] = lo[1] + (j.ravel() + 0.5) * dy
        return pos
    ncell = max(1, int(round(nside / 4.0 ** (1.0 / 3.0))))
    basis = np.array([[0.25, 0.25, 0.25], [0.75, 0.75, 0.25], [0.75, 0.25, 0.75], [0.25, 0.75, 0.75]])
    cells = np.stack(np.meshgrid(*[np.arange(ncell)] * 3, indexing="ij"), axis=-1).reshape(-1, 1, 3)
    frac = (cells + basis[None, :, :]).reshape(-1, 3) / ncell
    return lo + frac * ext
