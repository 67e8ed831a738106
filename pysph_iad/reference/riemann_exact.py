"""The exact solution of the Riemann problem of an ideal gas (Toro, "Riemann Solvers and
Numerical Methods for Fluid Dynamics", 3rd ed., ch. 4): two constant states meeting at x0 at
t = 0, their star-region pressure by Newton's method on the pressure function, and the
sampled profiles rho, v, P (and u = P/((gamma - 1) rho)) at any x and t > 0.

Only numpy; tested against Toro's Table 4.2 (p*, u* of his five tests) and against the
conservation of mass, momentum and energy over a closed interval (tests/test_sod.py).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RiemannSolution:
    """Left state (rho_l, v_l, p_l) for x < x0, right (rho_r, v_r, p_r) for x > x0, ratio of
    specific heats gamma."""

    rho_l: float
    v_l: float
    p_l: float
    rho_r: float
    v_r: float
    p_r: float
    gamma: float = 1.4
    x0: float = 0.0

    def _f(self, p: float, rho: float, pk: float) -> tuple[float, float]:
        """Toro's pressure function f_K(p) and its derivative for one side."""
        g = self.gamma
        c = np.sqrt(g * pk / rho)
        if p > pk:                      # shock
            a, b = 2.0 / ((g + 1.0) * rho), (g - 1.0) / (g + 1.0) * pk
            q = np.sqrt(a / (p + b))
            return (p - pk) * q, q * (1.0 - 0.5 * (p - pk) / (p + b))
        # rarefaction
        r = (p / pk) ** ((g - 1.0) / (2.0 * g))
        return 2.0 * c / (g - 1.0) * (r - 1.0), (p / pk) ** (-(g + 1.0) / (2.0 * g)) / (rho * c)

    def star(self) -> tuple[float, float]:
        """(p*, v*) of the star region."""
        g = self.gamma
        cl, cr = np.sqrt(g * self.p_l / self.rho_l), np.sqrt(g * self.p_r / self.rho_r)
        if 2.0 * (cl + cr) / (g - 1.0) <= self.v_r - self.v_l:
            raise ValueError("the Riemann problem makes a vacuum (the states separate)")
        # the two-rarefaction guess (Toro 4.46), then Newton
        z = (g - 1.0) / (2.0 * g)
        p = ((cl + cr - 0.5 * (g - 1.0) * (self.v_r - self.v_l))
             / (cl / self.p_l ** z + cr / self.p_r ** z)) ** (1.0 / z)
        p = max(p, 1e-12 * min(self.p_l, self.p_r))
        for _ in range(100):
            fl, dl = self._f(p, self.rho_l, self.p_l)
            fr, dr = self._f(p, self.rho_r, self.p_r)
            new = p - (fl + fr + self.v_r - self.v_l) / (dl + dr)
            new = max(new, 1e-12 * p)
            if abs(new - p) <= 1e-14 * (new + p):
                p = new
                break
            p = new
        fl, _ = self._f(p, self.rho_l, self.p_l)
        fr, _ = self._f(p, self.rho_r, self.p_r)
        return float(p), float(0.5 * (self.v_l + self.v_r) + 0.5 * (fr - fl))

    def profile(self, x, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """rho, v, P at positions x (any shape) and time t > 0."""
        if not t > 0.0:
            raise ValueError(f"t = {t}: the Riemann solution is sampled at t > 0")
        g = self.gamma
        ps, vs = self.star()
        s = (np.asarray(x, dtype=float) - self.x0) / t
        rho, v, p = np.empty_like(s), np.empty_like(s), np.empty_like(s)
        gm, gp = (g - 1.0) / (g + 1.0), 2.0 / (g + 1.0)
        for side in ("l", "r"):
            sign = -1.0 if side == "l" else 1.0
            rk, vk, pk = (self.rho_l, self.v_l, self.p_l) if side == "l" else (self.rho_r, self.v_r, self.p_r)
            ck = np.sqrt(g * pk / rk)
            mask = s <= vs if side == "l" else s > vs
            ss = s[mask]
            r_out, v_out, p_out = np.full(ss.shape, rk), np.full(ss.shape, vk), np.full(ss.shape, pk)
            if ps > pk:                   # a shock on this side
                rho_star = rk * (ps / pk + gm) / (gm * ps / pk + 1.0)
                speed = vk + sign * ck * np.sqrt((g + 1.0) / (2.0 * g) * ps / pk + (g - 1.0) / (2.0 * g))
                inside = sign * ss < sign * speed
                r_out[inside], v_out[inside], p_out[inside] = rho_star, vs, ps
            else:                          # a rarefaction
                rho_star = rk * (ps / pk) ** (1.0 / g)
                c_star = ck * (ps / pk) ** ((g - 1.0) / (2.0 * g))
                head, tail = vk + sign * ck, vs + sign * c_star
                star = sign * ss < sign * tail
                fan = (sign * ss >= sign * tail) & (sign * ss < sign * head)
                r_out[star], v_out[star], p_out[star] = rho_star, vs, ps
                w = ss[fan]
                base = gp - sign * gm / ck * (vk - w)
                r_out[fan] = rk * base ** (2.0 / (g - 1.0))
                v_out[fan] = gp * (-sign * ck + (g - 1.0) / 2.0 * vk + w)
                p_out[fan] = pk * base ** (2.0 * g / (g - 1.0))
            rho[mask], v[mask], p[mask] = r_out, v_out, p_out
        return rho, v, p
