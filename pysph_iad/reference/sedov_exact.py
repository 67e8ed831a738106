"""Exact Sedov-Taylor point-blast solution, from our own integration of the similarity ODEs.

Problem: energy ``E`` released at t = 0 at the origin of a cold (p = 0), static gas of uniform
density ``rho0`` and adiabatic index ``gamma``; ``ndim`` = 1 (planar), 2 (cylindrical) or
3 (spherical).  The shock radius is ``R(t) = xi0 * (E t^2 / rho0)**(1/(ndim+2))``.

Similarity variables (lam = r/R, Rdot = dR/dt = delta R/t, delta = 2/(ndim+2))::

    rho = rho0 g(lam),   v = Rdot lam F(lam),   p = rho0 Rdot^2 h(lam)

Strong-shock Rankine-Hugoniot values at lam = 1: F = 2/(gamma+1), g = (gamma+1)/(gamma-1),
h = 2/(gamma+1).  With x = ln(lam) and W = lam^2 g/h (inverse squared sound speed in shock
units) the Euler equations become, with n = ndim,

    dlng/dx = L(F, W) = [W (n F/2 + (n-1) F (F-1)) - n/(F-1)] / (gamma - W (F-1)^2)
    dlnh/dx = n/(F-1) + gamma L
    dF/dx   = -n F - (F-1) L

The centre (lam -> 0) is a saddle point (F -> 1/gamma, W -> 0) of the (F, W) system: integrating
the full system inward from the shock amplifies round-off like lam^-n and the solution blows up
before the centre.  We therefore replace W by Sedov's exact energy first integral (zero energy
flux through every surface lam = const, i.e. e (F-1) + h F = 0 with e the scaled energy
density), which gives W(F) = 2 (gamma F - 1) / ((gamma-1) F^2 (1-F)).  The remaining scalar
ODE for F is *stable* integrated inward, and ln g, ln h are mere quadratures.  Integrating in
x = ln(lam) makes the centre regular: there dlng/dx -> n/(gamma-1) (rho ~ r^(n/(gamma-1)) -> 0),
dlnh/dx -> 0 (p -> finite central pressure) and F -> 1/gamma (v -> 2 r / ((n+2) gamma t)).

For uniform ambient density (omega = 0) the solution is of Kamm & Timmes' "standard" type
(the vacuum type needs omega > 2(gamma-1)/(2 gamma + n - 2) > 0), except for ndim = 3 with
gamma >= 7 (their omega_1 <= 0), which we reject with ValueError.  We also guard numerically:
a sonic point (denominator of L reaching 0) or a failure to reach the centre fixed point
raises ValueError instead of returning a wrong profile.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["SedovSolution"]

# Surface measure of the "sphere" of radius r is SIGMA[n] r^(n-1): in 1D the blast is symmetric
# about x = 0 and both half-lines are counted (energy per unit area of the whole slab).
_SIGMA = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}
_LAM_MIN = 1e-9  # innermost tabulated lam; below it the centre asymptotics are exact to ~lam^n


class SedovSolution:
    """Self-similar Sedov-Taylor blast wave in a uniform, cold medium.

    Energy convention: ``E = alpha * rho0 * R^(ndim+2) / t^2`` where ``E`` is the total energy
    (kinetic + thermal) inside the shock, integrated with dV = 4 pi r^2 dr (ndim=3),
    2 pi r dr (ndim=2, energy per unit length) and 2 dr (ndim=1, energy per unit area of the
    full slab, both sides of x = 0).  Hence ``xi0 = alpha**(-1/(ndim+2))``.  For ndim = 2, 3
    ``alpha`` equals Kamm & Timmes' (2007) alpha; for ndim = 1 they integrate dV = dr (one side)
    so their alpha is ``alpha / 2``.

    Attributes:
        gamma, ndim, rho0, energy: the problem parameters.
        alpha: energy integral constant in the convention above.
        xi0: dimensionless shock position, ``R(t) = xi0 (E t^2/rho0)^(1/(ndim+2))``.
        central_pressure_ratio: p(r=0) / p(post-shock), finite for every standard case.
    """

    def __init__(self, gamma: float, ndim: int, rho0: float = 1.0, energy: float = 1.0) -> None:
        if ndim not in (1, 2, 3):
            raise ValueError(f"ndim must be 1, 2 or 3, got {ndim!r}")
        if not (math.isfinite(gamma) and gamma > 1.0):
            raise ValueError(f"gamma must be a finite number > 1, got {gamma!r}")
        if not (rho0 > 0.0 and energy > 0.0 and math.isfinite(rho0) and math.isfinite(energy)):
            raise ValueError(f"rho0 and energy must be finite and > 0, got {rho0!r}, {energy!r}")
        if ndim == 3 and gamma >= 7.0:
            # Kamm & Timmes' omega_1 = (7 - gamma)/(gamma + 1) <= omega = 0: at gamma = 7 the
            # velocity is exactly linear (F = const) and above it the flow never reaches a
            # regular centre (hollow, vacuum-like core).  Not the standard solution.
            raise ValueError(f"ndim=3 needs gamma < 7 for the standard Sedov solution, got {gamma}")
        self.gamma = float(gamma)
        self.ndim = int(ndim)
        self.rho0 = float(rho0)
        self.energy = float(energy)
        self._delta = 2.0 / (ndim + 2)
        self._integrate()
        self.xi0: float = self.alpha ** (-1.0 / (ndim + 2))

    # ------------------------------------------------------------------ similarity ODEs
    def _w_of_f(self, f: float) -> float:
        """Sedov's energy first integral: W = lam^2 g/h as a function of F."""
        g = self.gamma
        return 2.0 * (g * f - 1.0) / ((g - 1.0) * f * f * (1.0 - f))

    def _rhs(self, x: float, y: np.ndarray) -> list[float]:
        """d/dx of (F, ln g, ln h, J_E, J_M), x = ln lam.  J_* accumulate the energy and mass
        integrals (scaled) so alpha comes from the same high-order integration as the profile."""
        gam, n = self.gamma, self.ndim
        f, lng, lnh = y[0], y[1], y[2]
        # Do NOT clip W >= 0 near the centre: its linear dependence on (F - 1/gamma) is what
        # makes the inward integration stable (with W = 0 the fixed point repels inward).
        w = self._w_of_f(f)
        den = gam - w * (f - 1.0) ** 2
        lg = (w * (n * f / 2.0 + (n - 1) * f * (f - 1.0)) - n / (f - 1.0)) / den
        dlnh = n / (f - 1.0) + gam * lg
        lam = math.exp(x)
        g, h = math.exp(lng), math.exp(lnh)
        lam_n = lam**n
        e_density = 0.5 * g * (lam * f) ** 2 + h / (gam - 1.0)  # in units of rho0 Rdot^2
        return [-n * f - (f - 1.0) * lg, lg, dlnh, e_density * lam_n, g * lam_n]

    def _sonic(self, x: float, y: np.ndarray) -> float:
        """Event: denominator of dlng/dx -> 0 (sonic point; no standard solution there)."""
        return self.gamma - self._w_of_f(y[0]) * (y[0] - 1.0) ** 2 - 1e-10

    _sonic.terminal = True  # type: ignore[attr-defined]

    def _integrate(self) -> None:
        gam, n = self.gamma, self.ndim
        # Table of lam: logarithmic towards the centre (power-law density), uniform in the bulk,
        # geometric towards the shock (for gamma -> 1 nearly all mass sits in a thin shell).
        lam = np.unique(np.concatenate([
            np.geomspace(_LAM_MIN, 1.0, 3000),
            np.linspace(_LAM_MIN, 1.0, 6001),
            1.0 - np.geomspace(1e-12, 0.5, 3000),
        ]))
        lam = lam[(lam >= _LAM_MIN) & (lam <= 1.0)]
        x_eval = np.log(lam)[::-1]  # solve_ivp wants t_eval ordered along the integration
        f_s = 2.0 / (gam + 1.0)
        y0 = [f_s, math.log((gam + 1.0) / (gam - 1.0)), math.log(2.0 / (gam + 1.0)), 0.0, 0.0]
        sol = solve_ivp(self._rhs, (0.0, x_eval[-1]), y0, method="DOP853", t_eval=x_eval,
                        events=self._sonic, rtol=1e-12, atol=1e-14)
        if sol.status != 0 or sol.t.size != x_eval.size:
            raise ValueError(
                f"Sedov similarity ODE did not reach the centre for gamma={gam}, ndim={n} "
                f"({sol.message}); this is not a standard (non-vacuum) Sedov solution")
        f, lng, lnh, j_e, j_m = sol.y
        if not (np.all(np.isfinite(sol.y)) and abs(f[-1] * gam - 1.0) < 1e-6):
            raise ValueError(
                f"Sedov solution for gamma={gam}, ndim={n} does not approach the regular centre "
                f"(F={f[-1]:.6g}, expected 1/gamma); vacuum-type solutions are not supported")
        # lam is ascending; the solver arrays are descending in lam, hence the [::-1].
        f, g, h = f[::-1], np.exp(lng[::-1]), np.exp(lnh[::-1])
        # Scaled integrals over 0 <= lam <= 1; add the analytic tail below _LAM_MIN where
        # e -> h_c/(gamma-1) and g ~ 0 (kinetic and mass tails are smaller by g ~ lam^(n/(g-1))).
        tail_e = h[0] / (gam - 1.0) * _LAM_MIN**n / n
        i_energy = -j_e[-1] + tail_e
        i_mass = -j_m[-1]
        self.alpha: float = _SIGMA[n] * self._delta**2 * i_energy
        # Self-checks kept for the tests: mass integral should equal 1/n (rho0 * volume) and the
        # quadratures must keep satisfying the energy first integral they were derived with
        # (absolute error in W, in units of its shock value: W -> 0 at the centre, where its
        # relative error is meaningless because gamma F - 1 is pure round-off).
        self._mass_integral = i_mass
        w_shock = self._w_of_f(2.0 / (gam + 1.0))
        self._first_integral_error = float(np.max(np.abs(
            lam**2 * g / h - self._w_of_f(f))) / w_shock)
        self.central_pressure_ratio: float = float(h[0] / h[-1])
        # Interpolation tables; lam = 0 is appended with the exact centre limits.
        self._lam = np.concatenate([[0.0], lam])
        self._g = np.concatenate([[0.0], g])
        self._u = np.concatenate([[0.0], lam * f])  # v / Rdot
        self._h = np.concatenate([[h[0]], h])
        # Pin the shock values exactly to the Rankine-Hugoniot jump (removes exp/log round-off).
        self._g[-1] = (gam + 1.0) / (gam - 1.0)
        self._u[-1] = 2.0 / (gam + 1.0)
        self._h[-1] = 2.0 / (gam + 1.0)

    # ------------------------------------------------------------------ public API
    def shock_radius(self, t: float) -> float:
        """Shock radius ``R(t) = xi0 (E t^2 / rho0)^(1/(ndim+2))`` for t >= 0."""
        if t < 0.0:
            raise ValueError(f"time must be >= 0, got {t!r}")
        return self.xi0 * (self.energy * t * t / self.rho0) ** (1.0 / (self.ndim + 2))

    def shock_velocity(self, t: float) -> float:
        """dR/dt = 2 R / ((ndim+2) t) for t > 0."""
        if t <= 0.0:
            raise ValueError(f"time must be > 0, got {t!r}")
        return self._delta * self.shock_radius(t) / t

    def post_shock_density(self) -> float:
        """Strong-shock density just behind the front, ``rho0 (gamma+1)/(gamma-1)``."""
        return self.rho0 * (self.gamma + 1.0) / (self.gamma - 1.0)

    def profile(self, r: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Density, radial velocity and pressure at distances ``r`` from the blast centre.

        Args:
            r: radii (any shape).  |r| is used, so 1D coordinates x may be negative; the
               velocity returned is the component pointing away from the centre.
            t: time since the explosion, > 0.

        Returns:
            ``(rho, v_radial, pressure)`` with the shape of ``r``.  Points with |r| > R(t) get
            the ambient state (rho0, 0, 0); |r| <= R(t) get the post-shock solution, with the
            Rankine-Hugoniot values exactly at r = R.
        """
        rs = self.shock_radius(t)
        vs = self.shock_velocity(t)
        lam = np.abs(np.asarray(r, dtype=float)) / rs
        # np.interp is linear on a ~1.2e4-point table (fast for 1e6 points, errors ~1e-6); the
        # table ends at lam = 1 with the jump values, and `right=` supplies the ambient state.
        rho = self.rho0 * np.interp(lam, self._lam, self._g, right=1.0)
        vel = vs * np.interp(lam, self._lam, self._u, right=0.0)
        prs = (self.rho0 * vs * vs) * np.interp(lam, self._lam, self._h, right=0.0)
        return rho, vel, prs
