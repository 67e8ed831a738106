"""Checks of pysph_iad.reference.lane_emden against tabulated constants, analytic cases and the physics.

Reference constants (xi_1, -xi_1^2 theta'(xi_1), rho_c/rho_mean), Chandrasekhar (1939),
"An Introduction to the Study of Stellar Structure", Table 4 (reproduced by Horedt 2004):
    n = 1.5: 3.65375, 2.71406, 5.99071
    n = 2  : 4.35287, 2.41105, 11.40254
    n = 2.5: 5.35528, 2.18720, 23.40646
    n = 3  : 6.89685, 2.01824, 54.1825
    n = 3.5: 9.53581, 1.89056, 152.884
    n = 4  : 14.97155, 1.79723, 622.408
    n = 4.5: 31.83646, 1.73780, 6189.47
We check them to one unit of the last quoted digit: the table's density contrast for n = 1.5,
5.99071, is not the rounding of xi_1^3/(3 omega) for its own xi_1, omega to more digits (ours:
3.6537537, 2.7140551 -> 5.9907045, which would round to 5.99070); the integrator's own precision (far
tighter) is checked by the analytic n = 0, 1 cases and by self-convergence in the tolerance.
Paper (section 3.2): rho_c = 3.3e6 g/cm^3 for n = 3/2, 0.6 Msun, R = 8e8 cm; rho_c = 1.9e9 for
n = 5/2, 1.35 Msun, R = 2e8 cm (Msun = 1.989e33 g).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from pysph_iad.reference.lane_emden import MSUN_CGS, Polytrope, solve_lane_emden

TABLE = [  # n, xi_1, omega, rho_c/rho_mean, as quoted (the number of decimals matters)
    (1.5, "3.65375", "2.71406", "5.99071"),
    (2.0, "4.35287", "2.41105", "11.40254"),
    (2.5, "5.35528", "2.18720", "23.40646"),
    (3.0, "6.89685", "2.01824", "54.1825"),
    (3.5, "9.53581", "1.89056", "152.884"),
    (4.0, "14.97155", "1.79723", "622.408"),
    (4.5, "31.83646", "1.73780", "6189.47"),
]


def _ulp(quoted: str) -> float:
    """One unit of the last quoted decimal."""
    return 10.0 ** -len(quoted.split(".")[1])


@pytest.mark.parametrize("n, xi1, omega, contrast", TABLE)
def test_tabulated_constants(n: float, xi1: str, omega: str, contrast: str) -> None:
    s = solve_lane_emden(n)
    for ours, quoted in ((s.xi_1, xi1), (s.omega, omega), (s.density_contrast, contrast)):
        assert abs(ours - float(quoted)) <= _ulp(quoted) * (1 + 1e-9), (n, ours, quoted)


@pytest.mark.parametrize("n", [0.5, 1.5, 3.0, 4.5])
def test_self_convergence(n: float) -> None:
    """Tolerances 1e-13 (default) and 1e-12 agree to ~1e-11 (measured): the constants are
    converged far beyond the table digits."""
    a, b = solve_lane_emden(n), solve_lane_emden(n, rtol=1e-12, atol=1e-14)
    assert a.xi_1 == pytest.approx(b.xi_1, rel=1e-10)
    assert a.omega == pytest.approx(b.omega, rel=1e-10)


def test_n0_uniform_sphere_exact() -> None:
    """theta = 1 - xi^2/6: xi_1 = sqrt 6, omega = 2 sqrt 6, uniform density."""
    s = solve_lane_emden(0.0)
    assert s.xi_1 == pytest.approx(math.sqrt(6.0), rel=1e-12)
    assert s.omega == pytest.approx(2.0 * math.sqrt(6.0), rel=1e-12)
    assert s.density_contrast == pytest.approx(1.0, rel=1e-12)
    assert np.max(np.abs(s.theta - (1.0 - s.xi**2 / 6.0))) < 1e-12
    p = Polytrope(0.0, 1.0, 1.0, G=1.0)
    r = np.linspace(0.0, 1.0, 1001)
    np.testing.assert_allclose(p.density(r[:-1]), 3.0 / (4.0 * math.pi), rtol=1e-12)
    np.testing.assert_allclose(p.enclosed_mass(r), r**3, rtol=1e-11, atol=1e-14)
    # Uniform sphere: P = (2 pi/3) G rho^2 (R^2 - r^2)
    rho = 3.0 / (4.0 * math.pi)
    np.testing.assert_allclose(p.pressure(r), 2.0 * math.pi / 3.0 * rho**2 * (1.0 - r**2),
                               rtol=1e-11, atol=1e-14)


def test_n1_sinc_exact() -> None:
    """theta = sin(xi)/xi: xi_1 = pi, omega = pi, rho_c/rho_mean = pi^2/3; profile exact."""
    s = solve_lane_emden(1.0)
    assert s.xi_1 == pytest.approx(math.pi, rel=1e-12)
    assert s.omega == pytest.approx(math.pi, rel=1e-12)
    assert s.density_contrast == pytest.approx(math.pi**2 / 3.0, rel=1e-12)
    p = Polytrope(1.0, 2.0, 3.0, G=1.0)
    r = np.linspace(0.0, 3.0, 20001)
    xi = r / p.alpha
    exact = np.sinc(xi / math.pi)  # np.sinc(x) = sin(pi x)/(pi x)
    # Between the table nodes too: the interpolant, not only the integrator, is checked.
    assert np.max(np.abs(p.theta(r) - exact)) < 1e-11
    m_exact = 2.0 * (np.sin(xi) - xi * np.cos(xi)) / math.pi
    assert np.max(np.abs(p.enclosed_mass(r) - m_exact)) < 1e-11


@pytest.mark.parametrize("n", [0.5, 1.5, 2.5, 3.0, 4.0])
def test_mass_integral_and_surface(n: float) -> None:
    """m(R) = M, and int 4 pi r^2 rho dr (independent quadrature of the density) = M."""
    M, R = 1.2e33, 7e8
    p = Polytrope(n, M, R)
    assert p.enclosed_mass(R) == M
    assert p.enclosed_mass(2 * R) == M and p.density(1.5 * R) == 0.0 and p.pressure(R) == 0.0
    r = np.linspace(0.0, R, 200001)
    mq = np.trapezoid(4 * math.pi * r**2 * p.density(r), r)
    assert mq / M == pytest.approx(1.0, abs=2e-6 if n < 1 else 1e-9)
    assert p.density(0.0) == pytest.approx(p.rho_c, rel=1e-14)
    assert p.pressure(0.0) == pytest.approx(p.p_c, rel=1e-14)
    if n > 0:
        assert p.p_c == pytest.approx(p.K * p.rho_c ** (1 + 1 / n), rel=1e-12)


@pytest.mark.parametrize("n", [1.5, 2.5, 3.0])
def test_hydrostatic_equilibrium(n: float) -> None:
    """dP/dr (centred finite differences of P(r)) = -G m rho / r^2 over the star."""
    p = Polytrope(n, 0.6 * MSUN_CGS, 8e8)
    r = np.linspace(0.02, 0.98, 97) * p.radius
    dr = 1e-5 * p.radius
    dpdr = (p.pressure(r + dr) - p.pressure(r - dr)) / (2 * dr)
    rhs = -p.G * p.enclosed_mass(r) * p.density(r) / r**2
    # FD truncation error ~ (dr/(R-r))^2 grows towards the surface, where P ~ (R-r)^(n+1).
    np.testing.assert_allclose(dpdr, rhs, rtol=2e-6)


@pytest.mark.parametrize("n", [1.5, 2.5, 3.5])
def test_energies_virial(n: float) -> None:
    """W = -int G m dm / r equals -3/(5-n) G M^2/R; U = int P dV/(gamma-1) matches
    internal_energy, i.e. the virial theorem 3 int P dV + W = 0 holds for the profile."""
    p = Polytrope(n, 1.0, 1.0, G=1.0)
    r = np.linspace(1e-9, 1.0, 400001)
    dm = 4 * math.pi * r**2 * p.density(r)
    w = -np.trapezoid(p.enclosed_mass(r) * dm / r, r)
    assert w == pytest.approx(p.gravitational_energy(), rel=1e-8)
    pdv = np.trapezoid(4 * math.pi * r**2 * p.pressure(r), r)
    assert 3 * pdv == pytest.approx(-w, rel=1e-8)
    assert pdv / (1.0 / n) == pytest.approx(p.internal_energy(), rel=1e-8)  # gamma = 1 + 1/n
    assert p.internal_energy(5.0 / 3.0) == pytest.approx(pdv * 1.5, rel=1e-8)
    # Specific internal energy integrates to the same total
    u = p.specific_internal_energy(r, 5.0 / 3.0)
    assert np.trapezoid(u * dm, r) == pytest.approx(p.internal_energy(5.0 / 3.0), rel=1e-8)


def test_paper_central_densities() -> None:
    """rho_c to the digits section 3.2 quotes (3.3e6 and 1.9e9 g/cm^3)."""
    p1 = Polytrope(1.5, 0.6 * MSUN_CGS, 8e8)
    p2 = Polytrope(2.5, 1.35 * MSUN_CGS, 2e8)
    assert float(f"{p1.rho_c:.1e}") == 3.3e6   # ours 3.3335e6
    assert float(f"{p2.rho_c:.1e}") == 1.9e9   # ours 1.8755e9
    assert p1.rho_c == pytest.approx(5.990705 * p1.rho_mean, rel=1e-6)


def test_radius_of_mass_inverts() -> None:
    p = Polytrope(2.5, 1.35 * MSUN_CGS, 2e8)
    r = np.concatenate([[0.0], np.geomspace(1e-4, 1.0, 300)]) * p.radius
    r_back = p.radius_of_mass(p.enclosed_mass(r))
    # dm/dr -> 0 at the surface: there r is only determined to ~(m round-off)^(1/(n+1)).
    inner = r < 0.95 * p.radius
    np.testing.assert_allclose(r_back[inner], r[inner], rtol=1e-9, atol=1e-12 * p.radius)
    assert np.max(np.abs(r_back - r)) < 3e-4 * p.radius  # (1e-16)^(1/3.5) ~ 3e-5
    assert p.radius_of_mass(p.mass) == pytest.approx(p.radius, rel=1e-6)


def test_vectorised_shapes_and_bad_input() -> None:
    p = Polytrope(1.5, 1.0, 1.0, G=1.0)
    r = np.random.default_rng(1).uniform(0, 1.2, (7, 5))
    for f in (p.density, p.pressure, p.enclosed_mass, p.theta, p.gravity):
        assert f(r).shape == (7, 5)
    assert np.isscalar(float(p.density(0.3)))
    with pytest.raises(ValueError):
        solve_lane_emden(5.0)
    with pytest.raises(ValueError):
        solve_lane_emden(-0.5)
    with pytest.raises(ValueError):
        Polytrope(1.5, -1.0, 1.0)
    with pytest.raises(ValueError):
        p.density(-1.0)
    with pytest.raises(ValueError):
        Polytrope(0.0, 1.0, 1.0).K
