"""Physics checks of pysph_iad.reference.sedov_exact against published constants and conservation laws.

Published reference values (Kamm & Timmes 2007, LA-UR-07-2849, "standard" gamma = 1.4 cases, as
shipped with LANL ExactPack): E0 = 0.851072 (spherical), 0.311357 (cylindrical), 0.0673185
(planar, energy integrated over dV = dr, i.e. ONE side of the slab) put the shock at r = 1,
0.75 and 0.5 at t = 1 with rho0 = 1.  xi0(ndim=3, gamma=5/3) = 1.15167 is the classic value.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from pysph_iad.reference.sedov_exact import SedovSolution

GAMMAS = [1.1, 1.4, 5.0 / 3.0, 2.0, 3.0]
NDIMS = [1, 2, 3]
SIGMA = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}  # our volume element: SIGMA r^(n-1) dr


def _radial_grid(rs: float) -> np.ndarray:
    """Fine grid on [0, R]: uniform plus geometric clustering at the shock, where the density
    jumps to its maximum and (for gamma -> 1) almost all the mass sits in a thin shell."""
    lam = np.unique(np.concatenate([np.linspace(0.0, 1.0, 200001),
                                    1.0 - np.geomspace(1e-10, 1e-2, 4000)]))
    return rs * lam


# ----------------------------------------------------------------------------- published numbers
def test_xi0_spherical_gamma_5_3() -> None:
    assert SedovSolution(5.0 / 3.0, 3).xi0 == pytest.approx(1.15167, abs=1e-4)


def test_spherical_gamma_1_4_kamm_timmes() -> None:
    s = SedovSolution(1.4, 3)
    assert s.xi0 == pytest.approx(1.0328, abs=1e-4)
    assert s.alpha == pytest.approx(0.851072, rel=1e-5)
    assert SedovSolution(1.4, 3, energy=0.851072).shock_radius(1.0) == pytest.approx(1.0, abs=1e-5)


def test_cylindrical_gamma_1_4_kamm_timmes() -> None:
    s = SedovSolution(1.4, 2)
    assert s.alpha == pytest.approx(0.9840, abs=1e-4)  # Kamm & Timmes table value (4 digits)
    # E0 = 0.311357 is quoted to 6 digits; it implies alpha = 0.984041, ours 0.984074 (3e-5).
    assert SedovSolution(1.4, 2, energy=0.311357).shock_radius(1.0) == pytest.approx(0.75, abs=1e-4)


def test_planar_gamma_1_4_kamm_timmes() -> None:
    """Kamm & Timmes integrate the planar energy over one side (dV = dr); we count both sides
    (dV = 2 dr), so their alpha is ours / 2 and their E0 corresponds to our energy = 2 E0.

    Their E0 = 0.0673185 implies alpha_KT = 0.538548; we get 0.538743 (3.6e-4 higher, i.e. the
    shock at 0.49994 instead of 0.5).  The discrepancy grows with the weight of the centre in
    the energy integral (3D: 1e-7, 2D: 3e-5, 1D: 4e-4), plausibly quadrature error at the
    centre singularity of their parametric form.  Our value is confirmed independently by the
    direct quadrature of the profile (test_total_energy) and by the full-system integration
    below.
    """
    s = SedovSolution(1.4, 1)
    assert s.alpha / 2.0 == pytest.approx(0.538548, rel=5e-4)
    assert SedovSolution(1.4, 1, energy=2 * 0.0673185).shock_radius(1.0) == pytest.approx(
        0.5, abs=2e-4)


def test_planar_alpha_independent_full_system() -> None:
    """Re-derive alpha(ndim=1, gamma=1.4) without Sedov's energy first integral: integrate the
    three similarity ODEs (continuity, momentum, entropy) for v, rho, p inward in lam itself
    with a different integrator (RK45).  In 1D this system is only mildly unstable (errors grow
    like 1/lam) so it can be taken close to the centre."""
    from scipy.integrate import solve_ivp

    gam, n = 1.4, 1

    def rhs(lam: float, y: np.ndarray) -> list[float]:
        f, g, h, _ = y  # f = v/Rdot, g = rho/rho0, h = p/(rho0 Rdot^2)
        a = f - lam
        # Linear system from the three Euler equations in similarity form:
        #   a g' + g f' = -(n-1) g f/lam ;  g a f' + h' = n g f/2 ;  a h' - gam a h g'/g = n h
        m = np.array([[a, g, 0.0], [0.0, g * a, 1.0], [-gam * a * h / g, 0.0, a]])
        b = np.array([-(n - 1) * g * f / lam, n * g * f / 2.0, n * h])
        dg, df, dh = np.linalg.solve(m, b)
        return [df, dg, dh, -(0.5 * g * f * f + h / (gam - 1.0)) * lam ** (n - 1)]

    y0 = [2 / (gam + 1), (gam + 1) / (gam - 1), 2 / (gam + 1), 0.0]
    sol = solve_ivp(rhs, (1.0, 1e-5), y0, method="RK45", rtol=1e-11, atol=1e-13)
    energy_integral = sol.y[3, -1] + sol.y[2, -1] / (gam - 1.0) * 1e-5  # + centre tail
    alpha = SIGMA[n] * (2.0 / (n + 2)) ** 2 * energy_integral
    assert SedovSolution(gam, n).alpha == pytest.approx(alpha, rel=1e-6)


# ----------------------------------------------------------------------------- conservation
@pytest.mark.parametrize("ndim", NDIMS)
@pytest.mark.parametrize("gamma", GAMMAS)
def test_total_energy(gamma: float, ndim: int) -> None:
    energy, rho0, t = 2.3, 1.7, 0.37
    s = SedovSolution(gamma, ndim, rho0=rho0, energy=energy)
    r = _radial_grid(s.shock_radius(t))
    rho, v, p = s.profile(r, t)
    e_tot = np.trapezoid((0.5 * rho * v**2 + p / (gamma - 1.0)) * SIGMA[ndim] * r ** (ndim - 1), r)
    assert e_tot == pytest.approx(energy, rel=1e-4)


@pytest.mark.parametrize("ndim", NDIMS)
@pytest.mark.parametrize("gamma", GAMMAS)
def test_mass_conservation(gamma: float, ndim: int) -> None:
    rho0, t = 1.7, 0.37
    s = SedovSolution(gamma, ndim, rho0=rho0, energy=2.3)
    rs = s.shock_radius(t)
    r = _radial_grid(rs)
    mass = np.trapezoid(s.profile(r, t)[0] * SIGMA[ndim] * r ** (ndim - 1), r)
    assert mass == pytest.approx(rho0 * SIGMA[ndim] * rs**ndim / ndim, rel=1e-4)


@pytest.mark.parametrize("ndim", NDIMS)
@pytest.mark.parametrize("gamma", [1.4, 5.0 / 3.0])
def test_euler_equations_residual(gamma: float, ndim: int) -> None:
    """The returned fields must satisfy the time-dependent Euler equations (checked with
    centred finite differences in r and t, independent of the similarity reduction)."""
    s = SedovSolution(gamma, ndim, rho0=1.3, energy=0.8)
    t, dt = 0.5, 1e-4
    r = s.shock_radius(t) * np.linspace(0.3, 0.95, 27)
    dr = 1e-4 * s.shock_radius(t)

    def fields(rr: np.ndarray, tt: float) -> dict[str, np.ndarray]:
        rho, v, p = s.profile(rr, tt)
        return {"rho": rho, "v": v, "p": p, "flux": rr ** (ndim - 1) * rho * v,
                "entropy": p / rho**gamma}

    q, qt1, qt0 = fields(r, t), fields(r, t + dt), fields(r, t - dt)
    qr1, qr0 = fields(r + dr, t), fields(r - dr, t)
    d_t = {k: (qt1[k] - qt0[k]) / (2 * dt) for k in q}
    d_r = {k: (qr1[k] - qr0[k]) / (2 * dr) for k in q}
    continuity = d_t["rho"] + d_r["flux"] / r ** (ndim - 1)
    momentum = d_t["v"] + q["v"] * d_r["v"] + d_r["p"] / q["rho"]
    entropy = d_t["entropy"] + q["v"] * d_r["entropy"]
    assert np.max(np.abs(continuity)) < 1e-3 * np.max(np.abs(d_t["rho"]))
    assert np.max(np.abs(momentum)) < 1e-3 * np.max(np.abs(d_t["v"]))
    assert np.max(np.abs(entropy)) < 1e-3 * np.max(q["entropy"]) / t


# ----------------------------------------------------------------------------- shock and centre
@pytest.mark.parametrize("ndim", NDIMS)
@pytest.mark.parametrize("gamma", GAMMAS)
def test_rankine_hugoniot_at_shock(gamma: float, ndim: int) -> None:
    rho0, t = 0.6, 1.9
    s = SedovSolution(gamma, ndim, rho0=rho0, energy=4.0)
    rs, us = s.shock_radius(t), s.shock_velocity(t)
    assert us == pytest.approx(2.0 / (ndim + 2) * rs / t, rel=1e-12)
    assert s.post_shock_density() == pytest.approx(rho0 * (gamma + 1) / (gamma - 1), rel=1e-12)
    rho, v, p = s.profile(np.array([rs * (1 - 1e-9), rs]), t)
    np.testing.assert_allclose(rho, rho0 * (gamma + 1) / (gamma - 1), rtol=1e-6)
    np.testing.assert_allclose(v, 2.0 / (gamma + 1) * us, rtol=1e-6)
    np.testing.assert_allclose(p, 2.0 * rho0 * us**2 / (gamma + 1), rtol=1e-6)


@pytest.mark.parametrize("ndim", NDIMS)
@pytest.mark.parametrize("gamma", GAMMAS)
def test_centre_behaviour(gamma: float, ndim: int) -> None:
    s = SedovSolution(gamma, ndim)
    t = 1.0
    rs = s.shock_radius(t)
    rho, v, p = s.profile(np.array([0.0, 1e-3 * rs, 2e-3 * rs]), t)
    assert rho[0] == 0.0 and v[0] == 0.0
    assert 0.0 < p[0] < 2.0 * s.rho0 * s.shock_velocity(t) ** 2 / (gamma + 1)
    # Regular centre: rho ~ r^(n/(gamma-1)), v -> Rdot lam / gamma, p -> const.
    if rho[1] > 1e-250:
        slope = math.log(rho[2] / rho[1]) / math.log(2.0)
        assert slope == pytest.approx(ndim / (gamma - 1), rel=1e-3)
    assert v[1] == pytest.approx(s.shock_velocity(t) * 1e-3 / gamma, rel=1e-4)
    assert p[1] == pytest.approx(p[0], rel=1e-4)
    # Density rises monotonically from the centre to the shock.
    r = np.linspace(0.0, rs, 5001)
    assert np.all(np.diff(s.profile(r, t)[0]) >= 0.0)


# ----------------------------------------------------------------------------- API behaviour
def test_ambient_outside_and_shapes() -> None:
    s = SedovSolution(1.4, 3, rho0=2.5, energy=3.0)
    t = 0.8
    rs = s.shock_radius(t)
    r = np.array([rs * (1 + 1e-12), 1.5 * rs, 1e3 * rs])
    rho, v, p = s.profile(r, t)
    np.testing.assert_array_equal(rho, 2.5)
    np.testing.assert_array_equal(v, 0.0)
    np.testing.assert_array_equal(p, 0.0)
    grid = np.linspace(0.0, 2 * rs, 60).reshape(3, 4, 5)
    for out in s.profile(grid, t):
        assert out.shape == (3, 4, 5)
    assert all(np.shape(q) == () for q in s.profile(0.5 * rs, t))
    assert all(q.shape == (0,) for q in s.profile(np.array([]), t))


def test_planar_symmetric_in_x() -> None:
    s = SedovSolution(1.4, 1)
    xs = np.linspace(0.0, 1.2, 121) * s.shock_radius(1.0)
    x = np.concatenate([-xs[::-1], xs])  # exact mirror pairs (incl. both sides of the shock)
    for q in s.profile(x, 1.0):
        np.testing.assert_array_equal(q, q[::-1])


def test_scaling_with_energy_density_time() -> None:
    s = SedovSolution(5.0 / 3.0, 2, rho0=1.7, energy=2.3)
    for t in (0.1, 1.0, 7.0):
        assert s.shock_radius(t) == pytest.approx(s.xi0 * (2.3 * t**2 / 1.7) ** 0.25, rel=1e-12)
    assert s.xi0 == pytest.approx(s.alpha ** -0.25, rel=1e-12)
    assert SedovSolution(5.0 / 3.0, 2).xi0 == s.xi0  # xi0, alpha do not depend on E, rho0


def test_million_radii() -> None:
    s = SedovSolution(1.4, 3)
    r = np.random.default_rng(1).uniform(0.0, 1.5 * s.shock_radius(1.0), 1_000_000)
    rho, v, p = s.profile(r, 1.0)
    assert rho.shape == v.shape == p.shape == (1_000_000,)
    assert np.all(np.isfinite(rho)) and np.all(np.isfinite(v)) and np.all(np.isfinite(p))


def test_internal_consistency() -> None:
    for gamma in GAMMAS:
        for ndim in NDIMS:
            s = SedovSolution(gamma, ndim)
            assert s._mass_integral * ndim == pytest.approx(1.0, abs=1e-9)
            assert s._first_integral_error < 1e-6


@pytest.mark.parametrize("args", [(1.0, 3), (0.9, 2), (float("nan"), 1), (1.4, 0), (1.4, 4),
                                  (7.0, 3), (8.0, 3)])
def test_invalid_parameters_raise(args: tuple[float, int]) -> None:
    with pytest.raises(ValueError):
        SedovSolution(*args)


def test_invalid_time_raises() -> None:
    s = SedovSolution(1.4, 3)
    with pytest.raises(ValueError):
        s.profile(np.array([0.1]), 0.0)
    with pytest.raises(ValueError):
        s.shock_radius(-1.0)
