"""Kernels: normalisation, tables against the closed form, the analytic IAD diagonal."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.spatial import cKDTree

from pysph_iad.geometry.kernels import Kernel, eta_from_nb


@pytest.mark.parametrize("ndim", [2, 3])
@pytest.mark.parametrize("n", [3, 4, 5, 6, 7, 8])
def test_sinc_normalised(ndim: int, n: int) -> None:
    k = Kernel.build("sinc", n, ndim)
    # independent quadrature of B_n * S(v)^n over the d-ball of radius 2
    s = lambda v: (np.sinc(v / 2.0)) ** n  # numpy sinc(x) = sin(pi x)/(pi x)
    surface = 4 * math.pi if ndim == 3 else 2 * math.pi
    total = k.bnorm * surface * quad(lambda v: s(v) * v ** (ndim - 1), 0, 2, epsabs=1e-13, epsrel=1e-13)[0]
    assert abs(total - 1.0) < 1e-6


@pytest.mark.parametrize("ndim,expected", [(3, 1.0 / math.pi), (2, 10.0 / (7.0 * math.pi))])
def test_m4_normalisation_matches_closed_form(ndim: int, expected: float) -> None:
    assert Kernel.build("m4", 3, ndim).bnorm == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("name,n", [("sinc", 3), ("sinc", 5), ("sinc", 6.5), ("m4", 3)])
@pytest.mark.parametrize("ndim", [2, 3])
def test_table_against_closed_form(name: str, n: float, ndim: int) -> None:
    k = Kernel.build(name, n, ndim, ntab=20000)
    v = np.linspace(0, 2.2, 7777)
    w_ex, dw_ex = k.closed_form(v)
    w, dw = k.interpolate(v)
    # linear interpolation on 20000 points: error ~ (dv^2/8) max|W''| ~ 1e-8 of W(0)
    assert np.max(np.abs(w - w_ex)) < 1e-6 * w_ex[0]
    assert np.max(np.abs(dw - dw_ex)) < 1e-5 * np.max(np.abs(dw_ex))
    assert np.all(w[v >= 2] == 0) and np.all(dw[v >= 2] == 0)
    # the closed form itself: W(0) = B_n, derivative by finite differences
    assert w_ex[0] == pytest.approx(k.bnorm)
    vv = np.linspace(0.1, 1.9, 50)
    e = 1e-6
    fd = (k.closed_form(vv + e)[0] - k.closed_form(vv - e)[0]) / (2 * e)
    assert np.allclose(fd, k.closed_form(vv)[1], rtol=1e-6, atol=1e-9)


def test_analytic_tau_for_n3_is_the_papers_value() -> None:
    # the paper (eq. 17 and after): tau^a_11 = tau^a_22 = tau^a_33 = 0.2916 h^2 for n = 3
    assert Kernel.build("sinc", 3, 3).tau_coef == pytest.approx(0.2916, abs=1e-4)


@pytest.mark.parametrize("ndim", [2, 3])
def test_tau_coef_is_the_second_moment(ndim: int) -> None:
    k = Kernel.build("sinc", 5, ndim)
    surface = 4 * math.pi if ndim == 3 else 2 * math.pi
    m2 = k.bnorm * surface * quad(lambda v: np.sinc(v / 2) ** 5 * v ** (ndim + 1), 0, 2, epsabs=1e-13)[0]
    assert k.tau_coef == pytest.approx(m2 / ndim, rel=1e-8)


@pytest.mark.parametrize("ndim,nb", [(3, 100.0), (3, 60.0), (2, 50.0), (2, 30.0)])
def test_eta_gives_the_neighbour_number(ndim: int, nb: float) -> None:
    """h = eta (m/rho)^(1/d) with eta = eta_from_nb(nb): N uniform random points in a periodic
    unit box (rho = 1, m = 1/N) have on average nb (N-1)/N others within 2h, counted here by an
    independent k-d tree. The mean count is twice the number of pairs (Poisson-like, mean N nb/2)
    over N, so its relative scatter is sqrt(2 / (nb N)): 1.0e-3 (nb 100) to 1.8e-3 (nb 30) for
    N = 20000, matching the std over 10 seeds (0.95e-3 to 1.8e-3). tol = 1% is >= 5.5 sigma,
    and an eta 1% off moves the count by 2% (2D) or 3% (3D)."""
    n = 20000
    x = np.random.default_rng(5).random((n, ndim))
    m, rho = 1.0 / n, 1.0
    h = eta_from_nb(nb, ndim) * (m / rho) ** (1.0 / ndim)
    count = cKDTree(x, boxsize=1.0).query_ball_point(x, 2 * h, return_length=True) - 1  # not itself
    assert count.mean() == pytest.approx(nb * (n - 1) / n, rel=0.01)
