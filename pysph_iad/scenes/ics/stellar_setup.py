"""Equal-mass particle realisations of spherically symmetric stars (before any relaxation).

Two ways to place N particles of mass M/N so that their cumulative mass follows m(r)/M:

* :func:`stretched_grid` (Herant 1992): cut a sphere out of a uniform lattice (cubic or
  face-centred cubic from :mod:`pysph_iad.scenes.ics.lattice`) and move every point radially, keeping its
  direction, from lattice radius r0 to the radius r where m(r)/M = (r0/R0)^3, the lattice's
  enclosed volume fraction.  Locally the lattice is stretched, not shuffled, so the radial
  profile is almost noise-free and the set keeps the lattice's inversion symmetry (centre of
  mass at 0 to round-off); the price is anisotropic spacing where the density varies fast.
* :func:`random_sampling` (the paper's section 3.2): radii by inverse-transform sampling of
  m(r), isotropic random directions; optionally stratified in equal-mass shells, which bounds
  the radial noise by the shell size instead of ~1/sqrt(N).

Smoothing lengths follow the local model density, h = eta (m/rho(r))^(1/3) with
nb = 32 pi eta^3 / 3 neighbours inside 2h (the convention of :func:`pysph_iad.geometry.kernels.eta_from_nb`).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from pysph_iad.core.state import ParticleState
from pysph_iad.reference.lane_emden import Polytrope
from pysph_iad.scenes.ics.lattice import close_packed, cubic

__all__ = ["RadialProfile", "StarProfile", "StarSetup", "stretched_grid", "random_sampling",
           "smoothing_lengths", "polytrope_internal_energy", "mass_profile_deviation", "to_state"]


class StarProfile(Protocol):
    """What the set-ups need of a star; :class:`pysph_iad.reference.lane_emden.Polytrope` provides it."""

    mass: float
    radius: float

    def density(self, r: np.ndarray) -> np.ndarray: ...
    def enclosed_mass(self, r: np.ndarray) -> np.ndarray: ...
    def radius_of_mass(self, m: np.ndarray) -> np.ndarray: ...


class RadialProfile:
    """A star given by a density callable rho(r) on [0, R], normalised to total mass M.

    The callable fixes the *shape*; it is rescaled by ``scale = M / int_0^R 4 pi r^2 rho dr``
    (exposed as an attribute: 1 up to quadrature error for a callable already in cgs), so that
    particle masses M/N and the density used for h agree.  m(r) comes from 8-point
    Gauss-Legendre quadrature on ``nint`` uniform intervals, interpolated by cubic Hermite
    splines with the exact derivative 4 pi r^2 rho (m ~ r^3 at the centre is reproduced exactly).
    """

    def __init__(self, density: Callable[[np.ndarray], np.ndarray], radius: float,
                 mass: float | None = None, nint: int = 4000) -> None:
        if not (radius > 0.0 and math.isfinite(radius)):
            raise ValueError(f"radius must be finite and > 0, got {radius!r}")
        self.radius = float(radius)
        self._rho = density
        edges = np.linspace(0.0, self.radius, nint + 1)
        x, w = np.polynomial.legendre.leggauss(8)
        half = 0.5 * np.diff(edges)
        nodes = (0.5 * (edges[:-1] + edges[1:]))[:, None] + half[:, None] * x[None, :]
        f = 4.0 * math.pi * nodes**2 * np.asarray(density(nodes), dtype=float)
        if np.any(~np.isfinite(f)) or np.any(f < 0.0):
            raise ValueError("the density callable must be finite and >= 0 on [0, R]")
        m_edges = np.concatenate([[0.0], np.cumsum((f * w[None, :]).sum(axis=1) * half)])
        total = float(m_edges[-1])
        if not total > 0.0:
            raise ValueError("the density profile encloses no mass")
        self.mass = total if mass is None else float(mass)
        self.scale = self.mass / total
        dm_edges = 4.0 * math.pi * edges**2 * np.asarray(density(edges), dtype=float)
        self._m = CubicHermiteSpline(edges, m_edges * self.scale, dm_edges * self.scale)

    def density(self, r: np.ndarray | float) -> np.ndarray:
        r = np.asarray(r, dtype=float)
        rho = self.scale * np.asarray(self._rho(np.minimum(r, self.radius)), dtype=float)
        return np.where(r > self.radius, 0.0, rho)

    def enclosed_mass(self, r: np.ndarray | float) -> np.ndarray:
        r = np.asarray(r, dtype=float)
        m = np.clip(self._m(np.clip(r, 0.0, self.radius)), 0.0, self.mass)
        return np.where(r >= self.radius, self.mass, m)

    def radius_of_mass(self, m: np.ndarray | float) -> np.ndarray:
        """Vectorised bisection (robust where dm/dr -> 0 at the surface, unlike Newton)."""
        m = np.asarray(m, dtype=float)
        lo, hi = np.zeros_like(m), np.full_like(m, self.radius)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            below = self.enclosed_mass(mid) < m
            lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        return np.where(m >= self.mass, self.radius, 0.5 * (lo + hi))


@dataclass
class StarSetup:
    """Particles of one star: positions (N, 3) about the origin, masses (N,) all M/N,
    smoothing lengths (N,), and the radii |pos| (kept: the set-ups computed them exactly)."""

    pos: np.ndarray
    mass: np.ndarray
    h: np.ndarray
    r: np.ndarray

    @property
    def n(self) -> int:
        return int(self.pos.shape[0])


def _eta_from_nb(nb: float) -> float:
    # Same relation as pysph_iad.geometry.kernels.eta_from_nb(nb, 3); repeated here because importing
    # kernels loads the compiled extension, and set-ups should not need it (a test checks both).
    return (3.0 * nb / (32.0 * math.pi)) ** (1.0 / 3.0)


def smoothing_lengths(profile: StarProfile, r: np.ndarray, m_particle: float,
                      nb: float = 100.0) -> np.ndarray:
    """h = eta (m / rho(r))^(1/3), with rho floored near the surface.

    The model density vanishes at R, which would give the outermost particles kernels as big
    as the star; their SPH density is in fact set by the ~nb/2 particles beneath them, so rho
    is floored at its value at the radius enclosing mass fraction 1 - nb/(2N) (N = M/m).  This
    is only the starting guess: the solver adjusts h to its neighbour target anyway."""
    n_part = profile.mass / m_particle
    q_floor = 1.0 - min(0.5, 0.5 * nb / n_part)
    rho_floor = float(profile.density(profile.radius_of_mass(np.array(q_floor * profile.mass))))
    rho = np.maximum(profile.density(r), rho_floor)
    return _eta_from_nb(nb) * (m_particle / rho) ** (1.0 / 3.0)


def _lattice_ball(kind: str, n_target: int) -> tuple[np.ndarray, float]:
    """Points of an infinite lattice (one at the origin) inside a ball holding ~n_target of
    them, cut between two shells of equal |x| so the set is inversion-symmetric.  Lattice
    units: cubic spacing 1, fcc cubic cell side 1.  Returns (points, volume per point)."""
    if kind == "cubic":
        v_cell, snap = 1.0, 1.0
    elif kind == "close_packed":
        v_cell, snap = 0.25, 0.5     # 4 points per unit cell; coordinates are multiples of 1/2
    else:
        raise ValueError(f"lattice must be 'cubic' or 'close_packed', got {kind!r}")
    r_cut = (3.0 * n_target * v_cell / (4.0 * math.pi)) ** (1.0 / 3.0)
    ncell = 2 * int(math.ceil(r_cut + 2.0))          # box of half-width >= r_cut + 2 cells
    lo, hi = np.full(3, -ncell / 2.0), np.full(3, ncell / 2.0)
    if kind == "cubic":
        pts = cubic(3, ncell, lo, hi)
    else:
        pts = close_packed(3, ncell * 4.0 ** (1.0 / 3.0), lo, hi)  # its nside -> ncell cells
    # Bravais lattices are inversion-symmetric about any of their points: centre on one, and
    # snap to the exact lattice coordinates so the symmetry survives round-off.
    pts = pts - pts[np.argmin(np.einsum("ij,ij->i", pts, pts))]
    pts = np.round(pts / snap) * snap
    r2 = np.einsum("ij,ij->i", pts, pts)
    order = np.argsort(r2, kind="stable")
    pts, r2 = pts[order], r2[order]
    # Candidate cut counts: after the last point of each shell (exact r2 equality after snap).
    ends = np.flatnonzero(np.diff(r2) > 0.0) + 1
    ends = ends[r2[ends - 1] < (r_cut + 1.0) ** 2]
    k = int(ends[np.argmin(np.abs(ends - n_target))])
    return pts[:k], v_cell


def stretched_grid(profile: StarProfile, n_target: int, lattice: str = "close_packed",
                   nb: float = 100.0, rotation_seed: int | None = None) -> StarSetup:
    """Herant's stretched lattice with about ``n_target`` particles (whole lattice shells are
    kept, so N differs from n_target by less than one shell; every particle has mass M/N).

    R0 is the radius of the ball the N lattice cells fill, (3 N v_cell / 4 pi)^(1/3): then
    (r0/R0)^3 is the fraction of lattice cells inside r0.  If the outermost shell lies beyond
    it (lattice discrepancy) R0 is enlarged so that shell keeps at least half a particle's mass
    outside it, rather than being squashed onto the surface.  ``rotation_seed`` turns the
    lattice by a random rotation first (axes not aligned with x, y, z; symmetry kept).
    """
    if n_target < 1:
        raise ValueError(f"n_target must be >= 1, got {n_target!r}")
    x, v_cell = _lattice_ball(lattice, int(n_target))
    if rotation_seed is not None:
        from scipy.spatial.transform import Rotation
        x = x @ Rotation.random(random_state=rotation_seed).as_matrix().T
    n = x.shape[0]
    r0 = np.sqrt(np.einsum("ij,ij->i", x, x))
    big_r0 = (3.0 * n * v_cell / (4.0 * math.pi)) ** (1.0 / 3.0)
    big_r0 = max(big_r0, float(r0.max()) * (1.0 - 0.5 / n) ** (-1.0 / 3.0))
    q = (r0 / big_r0) ** 3
    r = profile.radius_of_mass(q * profile.mass)
    with np.errstate(invalid="ignore", divide="ignore"):
        stretch = np.where(r0 > 0.0, r / r0, 0.0)   # the point at the origin stays there
    pos = x * stretch[:, None]
    m = profile.mass / n
    return StarSetup(pos=pos, mass=np.full(n, m), h=smoothing_lengths(profile, r, m, nb), r=r)


def random_sampling(profile: StarProfile, n: int, seed: int = 0, n_shells: int | None = None,
                    nb: float = 100.0) -> StarSetup:
    """N particles at radii drawn from m(r)/M and isotropic random directions (deterministic
    for a given seed).  With ``n_shells`` the mass is split into that many shells holding
    N/n_shells particles each (+-1), each particle uniformly random in its shell's mass range:
    the cumulative-mass error is then bounded by one shell (n_shells = N: by 1/N)."""
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n!r}")
    rng = np.random.default_rng(seed)
    if n_shells is None:
        q = rng.random(n)
    else:
        if not 1 <= n_shells <= n:
            raise ValueError(f"n_shells must be in [1, n], got {n_shells!r}")
        counts = np.full(n_shells, n // n_shells)
        counts[: n % n_shells] += 1
        start = np.repeat(np.concatenate([[0], np.cumsum(counts)[:-1]]), counts)
        q = (start + np.repeat(counts, counts) * rng.random(n)) / n
    r = profile.radius_of_mass(q * profile.mass)
    mu = rng.uniform(-1.0, 1.0, n)               # cos(polar angle): uniform for isotropy
    phi = rng.uniform(0.0, 2.0 * math.pi, n)
    s = np.sqrt(1.0 - mu**2)
    pos = r[:, None] * np.column_stack([s * np.cos(phi), s * np.sin(phi), mu])
    m = profile.mass / n
    return StarSetup(pos=pos, mass=np.full(n, m), h=smoothing_lengths(profile, r, m, nb), r=r)


def polytrope_internal_energy(poly: Polytrope, pos: np.ndarray, gamma: float | None = None) -> np.ndarray:
    """u = P/((gamma - 1) rho) of a :class:`~pysph_iad.reference.lane_emden.Polytrope` at the particles'
    radii (gamma defaults to 1 + 1/n); with ideal-gas gamma this puts the star in equilibrium."""
    r = np.sqrt(np.einsum("ij,ij->i", pos, pos))
    return poly.specific_internal_energy(r, gamma)


def mass_profile_deviation(r: np.ndarray, mass: np.ndarray, profile: StarProfile) -> float:
    """Kolmogorov-Smirnov distance between the particles' cumulative mass fraction and
    m(r)/M: sup over r of |F_particles(r) - m(r)/M| (ties, i.e. lattice shells, handled)."""
    order = np.argsort(r, kind="stable")
    cum = np.cumsum(mass[order]) / profile.mass
    before = cum - mass[order] / profile.mass
    q = profile.enclosed_mass(r[order]) / profile.mass
    return float(max(np.max(cum - q), np.max(q - before)))


def to_state(setup: StarSetup, u: np.ndarray | float, vel: np.ndarray | None = None) -> ParticleState:
    """A ParticleState (ids 0..N-1, at rest unless vel is given) from a set-up."""
    n = setup.n
    return ParticleState(pos=setup.pos.copy(), vel=np.zeros((n, 3)) if vel is None else vel,
                         mass=setup.mass.copy(), u=np.broadcast_to(u, (n,)).astype(float),
                         h=setup.h.copy(), ids=np.arange(n, dtype=np.int64))
