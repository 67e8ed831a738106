"""Equal-mass particles in horizontal rows following a density profile rho(y) (2D): the
lattice of the shear-layer and Rayleigh-Taylor scenes, whose layers differ in density.

Equal masses at two densities need two spacings (dx = dy = sqrt(m / rho) locally, a square
cell in each layer, not a lattice stretched in y only). Each row j holds nx_j =
round(L sqrt(rho(y_j) / m)) particles evenly spaced in x (every other row shifted by half a
spacing: a near-hexagonal packing) and takes the band of column mass nx_j m / L above the
last row's; its height is where the cumulative column mass int rho dy reaches the band's
middle. The bands are then scaled by one factor (within 1/rows of 1) so that they fill the
interval exactly, so the mean density of every band is rho's to that factor and a smooth
profile (a tanh or exponential layer of width ~ a few spacings) is followed row by row.
"""
from __future__ import annotations

from typing import Callable

import numpy as np


def strata(rho: Callable[[np.ndarray], np.ndarray], x_lo: float, x_hi: float, y_lo: float,
           y_hi: float, mass: float, samples: int = 20001) -> tuple[np.ndarray, np.ndarray, float]:
    """Positions (N, 3) (z = 0), the row index (N,) and the particle mass of equal-mass
    particles filling [x_lo, x_hi) x [y_lo, y_hi) with density rho(y), periodic in x: about
    ``mass`` each, scaled by the factor that makes the rows fill the interval (so that N m is
    the profile's mass exactly)."""
    length = x_hi - x_lo
    ys = np.linspace(y_lo, y_hi, samples)
    r = rho(ys)
    if np.any(r <= 0):
        raise ValueError("the density profile must be positive")
    mu = np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(ys))])  # column mass
    total = mu[-1]

    def y_of(m):
        return np.interp(m, mu, ys)

    mids, counts = [], []
    done = 0.0
    while done < total * (1 - 1e-12):
        yc = y_of(done)
        for _ in range(4):          # the row's count from the density at its middle
            nx = max(1, int(round(length * np.sqrt(float(rho(np.array([yc]))[0]) / mass))))
            band = nx * mass / length
            yc = y_of(min(done + 0.5 * band, total))
        mids.append(done + 0.5 * band)
        counts.append(nx)
        done += band
    scale = total / done            # the last band overshoots: scale all bands to fit
    pos, row = [], []
    for j, (mid, nx) in enumerate(zip(mids, counts)):
        y = float(y_of(mid * scale))
        x = x_lo + (np.arange(nx) + 0.25 + 0.5 * (j % 2)) * length / nx
        p = np.zeros((nx, 3))
        p[:, 0], p[:, 1] = x, y
        pos.append(p)
        row.append(np.full(nx, j))
    return np.concatenate(pos), np.concatenate(row), mass * scale
