"""Lane-Emden polytropes from our own integration, in cgs, for the equilibrium-star scenes.

The Lane-Emden equation of index n,

    theta'' + (2/xi) theta' + theta^n = 0,   theta(0) = 1, theta'(0) = 0,

gives a polytrope P = K rho^(1+1/n) as rho = rho_c theta^n, P = P_c theta^(n+1), r = alpha xi with
alpha^2 = (n+1) P_c / (4 pi G rho_c^2).  The star's surface is the first zero xi_1 of theta, and
its mass M = 4 pi alpha^3 rho_c omega_n with omega_n = -xi_1^2 theta'(xi_1); hence, for given
M and R, alpha = R/xi_1 and rho_c/rho_mean = xi_1^3 / (3 omega_n).

Numerics: xi = 0 is a regular singular point, so we start from the power series at xi_0 = 1e-3
(truncation error ~xi_0^8 ~ 1e-24) and integrate with DOP853 at rtol 1e-13 up to the event
theta = 0.  For non-integer n, theta^n is undefined for theta < 0, which the integrator's trial
steps do reach just past the surface: we use max(theta, 0)^n, the continuous extension (the
solution is unaffected up to the zero, and the event is located on the dense output).
The solution is then tabulated and served by cubic Hermite interpolants built from values *and*
exact derivatives (theta' and d(-xi^2 theta')/dxi = xi^2 theta^n), which are vectorised and
accurate to ~1e-12 on the default table.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline

__all__ = ["LaneEmdenSolution", "solve_lane_emden", "Polytrope", "G_CGS", "MSUN_CGS"]

G_CGS = 6.674e-8      # gravitational constant [cm^3 g^-1 s^-2]
MSUN_CGS = 1.989e33   # solar mass [g], the value the paper's numbers are consistent with
_XI0 = 1e-3           # where the series start hands over to the integrator


def _series(n: float, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """theta and theta' from the series 1 - xi^2/6 + n xi^4/120 - n(8n-5) xi^6/15120."""
    c6 = n * (8.0 * n - 5.0) / 15120.0
    theta = 1.0 - xi**2 / 6.0 + n * xi**4 / 120.0 - c6 * xi**6
    dtheta = -xi / 3.0 + n * xi**3 / 30.0 - 6.0 * c6 * xi**5
    return theta, dtheta


@dataclass(frozen=True)
class LaneEmdenSolution:
    """theta(xi) of index n on [0, xi_1], with the classical constants.

    Attributes:
        n: polytropic index.
        xi_1: first zero of theta (dimensionless radius of the star).
        dtheta_1: theta'(xi_1) (< 0).
        xi, theta, dtheta: the table the interpolants are built on (xi ascending, xi[-1] = xi_1).
    """

    n: float
    xi_1: float
    dtheta_1: float
    xi: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray

    @property
    def omega(self) -> float:
        """-xi_1^2 theta'(xi_1): the dimensionless mass, M = 4 pi alpha^3 rho_c omega."""
        return -self.xi_1**2 * self.dtheta_1

    @property
    def density_contrast(self) -> float:
        """rho_c / rho_mean = xi_1^3 / (3 omega)."""
        return self.xi_1**3 / (3.0 * self.omega)


def solve_lane_emden(n: float, ntab: int = 4000, rtol: float = 1e-13,
                     atol: float = 1e-15) -> LaneEmdenSolution:
    """Integrate the Lane-Emden equation of index 0 <= n < 5 to its first zero.

    ``n = 0`` (uniform sphere) is accepted too: it is the analytic check of the integrator.
    ``ntab`` uniform table nodes are used, plus nodes clustered geometrically at the surface,
    where theta^n is not smooth for n < 1 and where the stellar-radius diagnostics look.
    """
    n = float(n)
    if not (math.isfinite(n) and 0.0 <= n < 5.0):
        raise ValueError(f"the Lane-Emden index must satisfy 0 <= n < 5 (finite radius), got {n!r}")

    def rhs(xi: float, y: np.ndarray) -> list[float]:
        th, dth = y
        # max(theta, 0)^n: continuous extension past the surface for non-integer n (and n = 0,
        # where 0^0 = 1 keeps the uniform-sphere equation exact on both sides of the zero).
        return [dth, -max(th, 0.0) ** n - 2.0 * dth / xi]

    def surface(xi: float, y: np.ndarray) -> float:
        return y[0]

    surface.terminal = True   # type: ignore[attr-defined]
    surface.direction = -1    # type: ignore[attr-defined]

    th0, dth0 = _series(n, np.array(_XI0))
    # xi_1 grows without bound as n -> 5 (~170 at n = 4.9); 1e9 is only a backstop.
    sol = solve_ivp(rhs, (_XI0, 1e9), [float(th0), float(dth0)], method="DOP853",
                    events=surface, dense_output=True, rtol=rtol, atol=atol)
    if sol.status != 1 or len(sol.t_events[0]) == 0:
        raise ValueError(f"Lane-Emden integration for n={n} did not reach theta = 0 ({sol.message})")
    xi_1 = float(sol.t_events[0][0])
    dtheta_1 = float(sol.y_events[0][0][1])

    xi = np.unique(np.concatenate([
        np.linspace(0.0, xi_1, ntab + 1),
        xi_1 * (1.0 - np.geomspace(1e-9, 2e-2, 300)),
        np.geomspace(_XI0 / 100.0, 0.05 * xi_1, 200),   # m ~ r^3 near the centre: relative accuracy
    ]))
    xi = xi[(xi >= 0.0) & (xi <= xi_1)]
    theta = np.empty_like(xi)
    dtheta = np.empty_like(xi)
    inner = xi < _XI0
    theta[inner], dtheta[inner] = _series(n, xi[inner])
    theta[~inner], dtheta[~inner] = sol.sol(xi[~inner])
    theta[-1], dtheta[-1] = 0.0, dtheta_1   # pin the surface exactly (dense output: ~1e-16)
    for a in (xi, theta, dtheta):
        a.flags.writeable = False
    return LaneEmdenSolution(n, xi_1, dtheta_1, xi, theta, dtheta)


class Polytrope:
    """A Lane-Emden polytrope of index n with given total mass and radius, in cgs.

    All profile methods take radii r [cm] of any shape (r >= 0) and return arrays of that shape;
    beyond the surface (r > R) they give the vacuum values rho = P = 0, m = M.

    Attributes:
        n, mass, radius, G: the parameters (M in g, R in cm).
        le: the underlying LaneEmdenSolution (xi_1, omega = -xi_1^2 theta'(xi_1), ...).
        alpha: length scale R/xi_1 [cm].
        rho_c, rho_mean: central and mean density [g/cm^3].
        p_c: central pressure [dyn/cm^2].
    """

    def __init__(self, n: float, mass: float, radius: float, G: float = G_CGS) -> None:
        if not (mass > 0.0 and radius > 0.0 and G > 0.0
                and all(math.isfinite(v) for v in (mass, radius, G))):
            raise ValueError(f"mass, radius and G must be finite and > 0, got {mass!r}, {radius!r}, {G!r}")
        self.le = solve_lane_emden(n)
        self.n = self.le.n
        self.mass, self.radius, self.G = float(mass), float(radius), float(G)
        self.alpha = self.radius / self.le.xi_1
        self.rho_mean = self.mass / (4.0 / 3.0 * math.pi * self.radius**3)
        self.rho_c = self.rho_mean * self.le.density_contrast
        # alpha^2 = (n+1) P_c / (4 pi G rho_c^2): valid for n = 0 too, where K is undefined.
        self.p_c = 4.0 * math.pi * self.G * self.alpha**2 * self.rho_c**2 / (self.n + 1.0)
        le = self.le
        self._theta = CubicHermiteSpline(le.xi, le.theta, le.dtheta)
        # mu(xi) = -xi^2 theta', d mu / d xi = xi^2 theta^n: m(r) = M mu / omega.
        theta_pos = np.maximum(le.theta, 0.0)
        self._mu = CubicHermiteSpline(le.xi, -le.xi**2 * le.dtheta, le.xi**2 * theta_pos**self.n)

    # ------------------------------------------------------------------ constants
    @property
    def xi_1(self) -> float:
        return self.le.xi_1

    @property
    def omega(self) -> float:
        """-xi_1^2 theta'(xi_1)."""
        return self.le.omega

    @property
    def K(self) -> float:
        """Polytropic constant of P = K rho^(1+1/n) (cgs); undefined for n = 0."""
        if self.n == 0.0:
            raise ValueError("n = 0 (incompressible) has no polytropic constant K")
        return self.p_c / self.rho_c ** (1.0 + 1.0 / self.n)

    # ------------------------------------------------------------------ profiles
    def _xi(self, r: np.ndarray | float) -> np.ndarray:
        r = np.asarray(r, dtype=float)
        if np.any(r < 0.0):
            raise ValueError("radii must be >= 0")
        return np.minimum(r / self.alpha, self.le.xi_1)

    def theta(self, r: np.ndarray | float) -> np.ndarray:
        """Lane-Emden theta at radius r (0 at and beyond the surface)."""
        # Clip: the Hermite cubic may dip below 0 by round-off next to the zero.
        th = np.maximum(self._theta(self._xi(r)), 0.0)
        return np.where(np.asarray(r) >= self.radius, 0.0, th)

    def density(self, r: np.ndarray | float) -> np.ndarray:
        """rho(r) = rho_c theta^n [g/cm^3]."""
        th = self.theta(r)
        rho = self.rho_c * th**self.n
        # n = 0: 0^0 = 1 would make the vacuum outside dense; mask explicitly.
        return np.where(np.asarray(r) >= self.radius, 0.0, rho)

    def pressure(self, r: np.ndarray | float) -> np.ndarray:
        """P(r) = P_c theta^(n+1) [dyn/cm^2]."""
        return self.p_c * self.theta(r) ** (self.n + 1.0)

    def enclosed_mass(self, r: np.ndarray | float) -> np.ndarray:
        """m(r) = M (-xi^2 theta'(xi)) / omega [g]; exactly M at and beyond R."""
        xi = self._xi(r)
        m = self.mass * self._mu(xi) / self.le.omega
        return np.where(np.asarray(r) >= self.radius, self.mass, np.clip(m, 0.0, self.mass))

    def gravity(self, r: np.ndarray | float) -> np.ndarray:
        """Radial gravitational acceleration g(r) = -G m(r)/r^2 (0 at the centre)."""
        r = np.asarray(r, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            g = -self.G * self.enclosed_mass(r) / r**2
        return np.where(r > 0.0, g, 0.0)

    def specific_internal_energy(self, r: np.ndarray | float, gamma: float | None = None) -> np.ndarray:
        """u = P / ((gamma - 1) rho) [erg/g]; gamma defaults to the adiabatic 1 + 1/n.

        P/rho = (P_c/rho_c) theta, so u is evaluated without the 0/0 at the surface."""
        gam = self._gamma(gamma)
        return self.p_c / self.rho_c * self.theta(r) / (gam - 1.0)

    # ------------------------------------------------------------------ energies
    def _gamma(self, gamma: float | None) -> float:
        if gamma is None:
            if self.n == 0.0:
                raise ValueError("n = 0 has no adiabatic gamma; pass gamma explicitly")
            return 1.0 + 1.0 / self.n
        if not gamma > 1.0:
            raise ValueError(f"gamma must be > 1, got {gamma!r}")
        return float(gamma)

    def gravitational_energy(self) -> float:
        """W = -3/(5-n) G M^2 / R [erg]."""
        return -3.0 / (5.0 - self.n) * self.G * self.mass**2 / self.radius

    def internal_energy(self, gamma: float | None = None) -> float:
        """Total internal energy U = int P dV / (gamma - 1) [erg].

        In hydrostatic equilibrium the virial theorem gives 3 int P dV = -W, so
        U = -W / (3 (gamma - 1)); for gamma = 1 + 1/n, U = n G M^2 / ((5-n) R) and E = W + U =
        -(3 - n)/(5 - n) G M^2/R (bound for n < 3)."""
        return -self.gravitational_energy() / (3.0 * (self._gamma(gamma) - 1.0))

    def radius_of_mass(self, m: np.ndarray | float) -> np.ndarray:
        """Inverse of enclosed_mass: the radius enclosing mass m, 0 <= m <= M (vectorised).

        Bisection on the interpolant (60 halvings: round-off level) rather than Newton,
        because dm/dr -> 0 at the surface for n > 0 and Newton would diverge there."""
        m = np.asarray(m, dtype=float)
        if np.any((m < 0.0) | (m > self.mass)):
            raise ValueError("enclosed masses must lie in [0, M]")
        lo = np.zeros_like(m)
        hi = np.full_like(m, self.radius)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            below = self.enclosed_mass(mid) < m
            lo = np.where(below, mid, lo)
            hi = np.where(below, hi, mid)
        # m = M exactly is the surface (the interpolant reaches M to round-off slightly inside).
        return np.where(m == self.mass, self.radius, 0.5 * (lo + hi))

    def __repr__(self) -> str:
        return (f"Polytrope(n={self.n}, mass={self.mass:.6g}, radius={self.radius:.6g}, "
                f"rho_c={self.rho_c:.6g}, xi_1={self.xi_1:.6f})")
