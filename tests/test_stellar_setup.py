"""Checks of pysph_iad.scenes.ics.stellar_setup: equal-mass stars by stretched lattice and random sampling.

Measured (n = 3/2 star; the Kolmogorov-Smirnov distance D of the cumulative mass profile is
independent of the profile, since the radial maps are monotone):
  N ~ 5000:  stretched cubic D = 2.35e-2, fcc 2.11e-2; random mean 1.31e-2 (20 seeds, max 2.27e-2)
  N ~ 20000: stretched cubic D = 1.11e-2, fcc 1.24e-2; random mean 6.7e-3 (20 seeds, max 1.03e-2)
The stretched grid's D is *not* below random sampling's: it is set by the lattice itself, whose
particles come in degenerate shells of equal radius (up to ~400 of them at N = 2e4: steps of
~1e-2 in the cumulative profile) and whose point count inside a sphere fluctuates about the
volume (the Gauss sphere problem); refitting R0 lowers D by < 10%.  What the stretched grid does
deliver is a nearly noise-free SPH density: its scatter about the model is ~1e-3 against
~20% for random positions (test_sph_density_noise below).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from pysph_iad.reference.lane_emden import MSUN_CGS, Polytrope
from pysph_iad.scenes.ics.stellar_setup import (
    RadialProfile,
    mass_profile_deviation,
    polytrope_internal_energy,
    random_sampling,
    smoothing_lengths,
    stretched_grid,
    to_state,
)

N = 5000


@pytest.fixture(scope="module")
def star() -> Polytrope:
    return Polytrope(1.5, 0.6 * MSUN_CGS, 8e8)


def _com(s) -> np.ndarray:
    return (s.mass[:, None] * s.pos).sum(axis=0) / s.mass.sum()


def _check_common(s, p) -> None:
    """Exact particle number/masses, positions inside R, radii consistent with positions."""
    assert s.pos.shape == (s.n, 3) and s.mass.shape == s.h.shape == s.r.shape == (s.n,)
    assert np.all(s.mass == p.mass / s.n)
    assert s.mass.sum() == pytest.approx(p.mass, rel=1e-13)
    rad = np.linalg.norm(s.pos, axis=1)
    np.testing.assert_allclose(rad, s.r, rtol=1e-13, atol=1e-13 * p.radius)
    assert rad.max() <= p.radius * (1 + 1e-13)
    assert np.all(np.isfinite(s.h)) and np.all(s.h > 0.0)


@pytest.mark.parametrize("lattice", ["cubic", "close_packed"])
def test_stretched_grid(star: Polytrope, lattice: str) -> None:
    s = stretched_grid(star, N, lattice=lattice)
    _check_common(s, star)
    assert abs(s.n - N) < 0.02 * N       # whole lattice shells: N is approached, not hit
    # Inversion symmetry of the lattice about its central point: COM at 0 to round-off.
    assert np.max(np.abs(_com(s))) < 1e-14 * star.radius
    d = mass_profile_deviation(s.r, s.mass, star)
    assert d < 3e-2                      # measured 2.35e-2 (cubic), 2.11e-2 (fcc); see header
    # Deterministic, rotation only turns the set
    s2 = stretched_grid(star, N, lattice=lattice, rotation_seed=3)
    assert s2.n == s.n and np.array_equal(s2.pos, stretched_grid(star, N, lattice, rotation_seed=3).pos)
    np.testing.assert_allclose(np.sort(s2.r), np.sort(s.r), rtol=1e-12)
    assert np.max(np.abs(_com(s2))) < 1e-14 * star.radius


def test_stretched_grid_converges(star: Polytrope) -> None:
    """D falls with N (lattice discrepancy ~N^-1/2 or faster)."""
    d1 = mass_profile_deviation(*_rm(stretched_grid(star, 2000)), star)
    d2 = mass_profile_deviation(*_rm(stretched_grid(star, 20000)), star)
    assert d2 < 0.5 * d1 and d2 < 1.5e-2


def _rm(s) -> tuple[np.ndarray, np.ndarray]:
    return s.r, s.mass


def test_random_sampling(star: Polytrope) -> None:
    s = random_sampling(star, N, seed=7)
    _check_common(s, star)
    assert s.n == N
    # 99% quantile of the KS statistic is 1.63/sqrt(N); the seed makes this deterministic.
    assert mass_profile_deviation(s.r, s.mass, star) < 1.63 / math.sqrt(N)
    # Centre of mass: random, ~sqrt(<r^2>/(3N)) per component
    assert np.linalg.norm(_com(s)) < 5.0 * math.sqrt(np.mean(s.r**2) / N)
    # Isotropy: mean direction ~0, <z^2/r^2> = 1/3
    unit = s.pos / s.r[:, None]
    assert np.max(np.abs(unit.mean(axis=0))) < 4.0 / math.sqrt(N)
    np.testing.assert_allclose((unit**2).mean(axis=0), 1.0 / 3.0, atol=4.0 / math.sqrt(N))
    # Deterministic with the seed, different with another
    assert np.array_equal(s.pos, random_sampling(star, N, seed=7).pos)
    assert not np.array_equal(s.pos, random_sampling(star, N, seed=8).pos)


@pytest.mark.parametrize("n_shells", [N, 250, 37])
def test_stratified_sampling(star: Polytrope, n_shells: int) -> None:
    """Shells of equal mass bound D by one shell (N / n_shells particles, rounded up)."""
    s = random_sampling(star, N, seed=1, n_shells=n_shells)
    _check_common(s, star)
    per_shell = math.ceil(N / n_shells)
    assert mass_profile_deviation(s.r, s.mass, star) <= per_shell / N * (1 + 1e-9) + 1e-12
    # Each shell's mass range holds its N/n_shells (+-1) particles: the i-th smallest mass
    # fraction lies in the range of the shell that particle i belongs to.
    q = np.sort(star.enclosed_mass(s.r) / star.mass)
    counts = np.full(n_shells, N // n_shells)
    counts[: N % n_shells] += 1
    edges = np.concatenate([[0], np.cumsum(counts)]) / N
    shell = np.repeat(np.arange(n_shells), counts)
    assert np.all(q >= edges[shell] - 1e-9) and np.all(q <= edges[shell + 1] + 1e-9)


def _sph_density(pos: np.ndarray, m: np.ndarray, h: np.ndarray, k: int = 400) -> np.ndarray:
    """Gather SPH density with the M4 cubic spline (support 2h), from k nearest neighbours."""
    dist, idx = cKDTree(pos).query(pos, k=k)
    assert np.all(dist[:, -1] > 2 * h), "k too small for the kernel support"
    qq = dist / h[:, None]
    w = np.where(qq < 1, 1 - 1.5 * qq**2 + 0.75 * qq**3, np.where(qq < 2, 0.25 * (2 - qq) ** 3, 0.0))
    return (m[idx] * w).sum(axis=1) / (math.pi * h**3)


def test_sph_density_noise(star: Polytrope) -> None:
    """In the interior (r < 0.6 R) the SPH density of the stretched lattice scatters about the
    model by < 1% (measured std 9e-4 fcc, 1.7e-3 cubic, mean 0.985 at N = 5000), random
    positions by ~20% (Poisson noise of ~100 neighbours; mean 1.08 from the self-contribution
    a lattice's neighbours compensate): the lattice's real advantage over sampling."""
    scatter = {}
    for name, s in (("fcc", stretched_grid(star, N)), ("cubic", stretched_grid(star, N, "cubic")),
                    ("random", random_sampling(star, N, seed=2))):
        inner = s.r < 0.6 * star.radius
        ratio = _sph_density(s.pos, s.mass, s.h)[inner] / star.density(s.r[inner])
        scatter[name] = float(np.std(ratio))
        if name != "random":
            # h = eta (m/rho)^(1/3) with nb = 100 reproduces the model density to ~1%
            assert np.mean(ratio) == pytest.approx(1.0, abs=0.02)
    assert scatter["fcc"] < 0.01 and scatter["cubic"] < 0.01
    assert scatter["random"] > 10 * max(scatter["fcc"], scatter["cubic"])


def test_smoothing_lengths(star: Polytrope) -> None:
    from pysph_iad.geometry.kernels import eta_from_nb
    s = stretched_grid(star, N, nb=64)
    eta = eta_from_nb(64, 3)
    assert 32 * math.pi * eta**3 / 3 == pytest.approx(64)
    inner = s.r < 0.8 * star.radius
    np.testing.assert_allclose(s.h[inner], eta * (s.mass[inner] / star.density(s.r[inner])) ** (1 / 3),
                               rtol=1e-12)
    # Near the surface the density floor keeps h bounded (outermost nb/2 particles' layer)
    assert s.h.max() < 0.5 * star.radius
    h = smoothing_lengths(star, np.array([0.0, star.radius]), star.mass / N, nb=64)
    assert h[0] == pytest.approx(eta * (star.mass / N / star.rho_c) ** (1 / 3), rel=1e-12)
    assert np.isfinite(h[1])


def test_radial_profile_callable_matches_polytrope() -> None:
    """A callable density (the n = 1 polytrope's sin(x)/x) gives the same m(r) and radii."""
    M, R = 2.0e33, 5e8
    p = Polytrope(1.0, M, R)
    shape = lambda r: np.sinc(np.asarray(r) / R)          # sin(pi r/R)/(pi r/R), unnormalised
    prof = RadialProfile(shape, R, mass=M)
    r = np.linspace(0, R, 1001)
    np.testing.assert_allclose(prof.enclosed_mass(r), p.enclosed_mass(r), rtol=1e-10, atol=1e-12 * M)
    np.testing.assert_allclose(prof.density(r), p.density(r), rtol=1e-10, atol=1e-12 * p.rho_c)
    assert prof.scale == pytest.approx(p.rho_c, rel=1e-10)
    a, b = stretched_grid(prof, 3000), stretched_grid(p, 3000)
    np.testing.assert_allclose(a.pos, b.pos, rtol=0, atol=1e-8 * R)
    # mass=None: the callable taken as it is
    uni = RadialProfile(lambda r: np.full_like(np.asarray(r, dtype=float), 2.0), 3.0)
    assert uni.mass == pytest.approx(2.0 * 4 / 3 * math.pi * 27, rel=1e-13) and uni.scale == 1.0
    with pytest.raises(ValueError):
        RadialProfile(lambda r: -np.ones_like(r), 1.0)


def test_internal_energy_and_state(star: Polytrope) -> None:
    s = stretched_grid(star, N)
    u = polytrope_internal_energy(star, s.pos)                   # gamma = 1 + 1/n = 5/3
    np.testing.assert_allclose(u, 1.5 * star.pressure(s.r) / np.maximum(star.density(s.r), 1e-300),
                               rtol=1e-9, atol=1e-12 * u.max())
    # The particles' total internal energy approaches the model's (measured 3e-4 at N = 5000)
    assert (s.mass * u).sum() == pytest.approx(star.internal_energy(), rel=3e-3)
    u7 = polytrope_internal_energy(star, s.pos, gamma=1.4)
    np.testing.assert_allclose(u7, u * (2.0 / 3.0) / 0.4, rtol=1e-12)
    st = to_state(s, u)
    assert st.n == s.n and np.all(st.vel == 0) and np.array_equal(st.ids, np.arange(s.n))
    assert np.array_equal(st.pos, s.pos) and np.array_equal(st.u, u)


def test_bad_arguments(star: Polytrope) -> None:
    with pytest.raises(ValueError):
        stretched_grid(star, 100, lattice="hexagonal")
    with pytest.raises(ValueError):
        random_sampling(star, 100, n_shells=101)
    with pytest.raises(ValueError):
        random_sampling(star, 0)
