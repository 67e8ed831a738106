"""Linear growth rates of the Kelvin-Helmholtz and Rayleigh-Taylor instabilities: the sharp
interface formulas and, for the smoothed profiles the scenes set up, the incompressible
eigenvalue problems solved on a grid (our own finite-difference solver, numpy / scipy only).

Kelvin-Helmholtz (no gravity): a streamfunction psi = phi(y) exp(ik(x - ct)) in a flow U(y)
of density rho(y) obeys (Drazin & Reid 2004, the inviscid Taylor-Goldstein equation without
gravity, not Boussinesq)

    (rho ((U - c) phi' - U' phi))' - k^2 rho (U - c) phi = 0,

i.e. A phi = c B phi with B phi = (rho phi')' - k^2 rho phi and A = U B - (rho U')'; the growth
rate is sigma = k max Im c. For a sharp layer (U = +-dv/2, rho1 | rho2) it is
sigma = k |dv| sqrt(rho1 rho2) / (rho1 + rho2) (Chandrasekhar 1961, section 101).

Rayleigh-Taylor (gravity -g y_hat, no flow): the vertical velocity v(y) exp(ikx + sigma t)
obeys (rho v')' - k^2 rho v = -(g k^2 / sigma^2) rho' v with v = 0 at walls; sigma^2 is the
largest eigenvalue of C v = sigma^2 B v, C = -g k^2 rho' (B symmetric negative definite). For a sharp interface far from the walls,
sigma = sqrt(A k g), A = (rho_h - rho_l)/(rho_h + rho_l) the Atwood number.

Both are incompressible: the scenes' sound speeds are 1.4-2.0 (KH) and 1.3-2.1 (RT) against flow
speeds 0.5 and growth rates of order 1, so compressibility lowers the rates a little; the
scenes report their measured rates against these.
"""
from __future__ import annotations

from typing import Callable

import numpy as np


def kh_sharp_rate(k: float, dv: float, rho1: float, rho2: float) -> float:
    """sigma = k |dv| sqrt(rho1 rho2) / (rho1 + rho2): a sharp, incompressible shear layer."""
    return float(k * abs(dv) * np.sqrt(rho1 * rho2) / (rho1 + rho2))


def rt_sharp_rate(k: float, g: float, rho_heavy: float, rho_light: float) -> float:
    """sigma = sqrt(A k g), A the Atwood number: a sharp interface, no walls."""
    atwood = (rho_heavy - rho_light) / (rho_heavy + rho_light)
    return float(np.sqrt(atwood * k * g))


def _second_derivative_operator(rho_half: np.ndarray, dy: float, periodic: bool) -> np.ndarray:
    """The matrix of phi -> (rho phi')' on n points (rho_half: rho at the n + 1 half points
    i - 1/2 (i = 0..n); periodic: rho_half[0] == rho_half[n] is the wrap)."""
    n = rho_half.size - 1
    m = np.zeros((n, n))
    idx = np.arange(n)
    m[idx, idx] = -(rho_half[:-1] + rho_half[1:]) / dy**2
    m[idx[1:], idx[:-1]] = rho_half[1:-1] / dy**2
    m[idx[:-1], idx[1:]] = rho_half[1:-1] / dy**2
    if periodic:
        m[0, n - 1] = rho_half[0] / dy**2
        m[n - 1, 0] = rho_half[n] / dy**2
    return m


def kh_rate(k: float, rho: Callable[[np.ndarray], np.ndarray], vx: Callable[[np.ndarray], np.ndarray],
            y_lo: float = 0.0, y_hi: float = 1.0, n: int = 800) -> float:
    """The largest incompressible KH growth rate k Im c of the flow vx(y), density rho(y) on the
    periodic interval [y_lo, y_hi) (n grid points, second-order differences)."""
    from scipy.linalg import eig

    dy = (y_hi - y_lo) / n
    y = y_lo + (np.arange(n) + 0.5) * dy
    yh = y_lo + np.arange(n + 1) * dy
    r, u = rho(y), vx(y)
    b = _second_derivative_operator(rho(yh), dy, True) - k**2 * np.diag(r)
    # (rho U')' by the same conservative differences: rho_{i+1/2}(U_{i+1} - U_i)/dy ...
    up = np.roll(u, -1) - u
    flux = rho(yh[1:]) * up / dy                    # at i + 1/2
    drho_u = (flux - np.roll(flux, 1)) / dy
    a = np.diag(u) @ b - np.diag(drho_u)
    c = eig(a, b, right=False)
    c = c[np.isfinite(c)]
    return float(k * np.max(c.imag)) if c.size else 0.0


def rt_rate(k: float, g: float, rho: Callable[[np.ndarray], np.ndarray], y_lo: float, y_hi: float,
            n: int = 800) -> float:
    """The incompressible RT growth rate sigma of density rho(y) under gravity -g y_hat between
    walls at y_lo and y_hi (v = 0 there), n grid points."""
    from scipy.linalg import eigh

    dy = (y_hi - y_lo) / (n + 1)
    y = y_lo + np.arange(1, n + 1) * dy             # interior points; v = 0 on the walls
    yh = y_lo + (np.arange(n + 1) + 0.5) * dy
    b = _second_derivative_operator(rho(yh), dy, False) - k**2 * np.diag(rho(y))
    rho_h = rho(yh)
    drho = (rho_h[1:] - rho_h[:-1]) / dy
    # C v = sigma^2 B v with B symmetric negative definite: the symmetric-definite problem
    # C v = -sigma^2 (-B) v
    lam = eigh(-g * k**2 * np.diag(drho), -b, eigvals_only=True)
    s2 = -lam
    return float(np.sqrt(s2.max())) if s2.max() > 0 else 0.0
