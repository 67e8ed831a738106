"""The analytic ejecta model of the supernova-remnant scene (eqs. 19-21) and the expansion
estimates, in plain Python (no numpy: the loader's cross_check uses it).

Ejecta (Dwarkadas & Chevalier 1998, the paper's eqs. 19-21): rho(v, t) = A exp(-v/v_e) t^-3,
homologous v = r/t, with A = 7.67e6 g cm^-3 s^3 (M/M_Ch)^(5/2) E51^(-3/2) and v_e = 2.44e8
cm/s E51^(1/2) (M/M_Ch)^(-1/2), M_Ch = 1.4 Msun (with these constants 8 pi A v_e^3 = 1.41
Msun and 48 pi A v_e^5 = 1.00e51 erg: the profile's mass and kinetic energy to infinity). Cut
at R_ej (x = R_ej/(v_e t0)), it holds M(<R) = 8 pi A v_e^3 [1 - e^-x (1 + x + x^2/2)] and
E_kin(<R) = 48 pi A v_e^5 [1 - e^-x sum_{k<=4} x^k/k!]: at the paper's R_ej = 1 pc, t0 = 2e9
s, x = 6.32, i.e. 95% of the mass and 75% of the energy.

Expansion: the Sedov-Taylor radius R_ST = xi (E t^2/rho)^(1/5) (xi = 1.15167 for gamma =
5/3), with t the age from the explosion and E the ejecta's energy. For a remnant of ejecta
with mass it is an upper bound of the forward shock at every age (Truelove & McKee 1999: it
lags behind in the ejecta-dominated phase and approaches it from below), hence the box check.
"""
from __future__ import annotations

import math

PC = 3.0857e18           # cm
YR = 3.15576e7           # s (Julian year)
MSUN = 1.989e33          # g (the value of pysph_iad.reference.lane_emden)
M_CH = 1.4 * MSUN        # the unit of eqs. 20-21
K_B = 1.380649e-16       # erg/K
M_P = 1.67262192e-24     # g
XI_ST = 1.15167          # Sedov-Taylor constant, gamma = 5/3, 3D (tests check it)


def profile_constants(ejecta_mass_msun: float, e51: float) -> tuple[float, float]:
    """(A [g cm^-3 s^3], v_e [cm/s]) of eqs. 20-21."""
    q = ejecta_mass_msun * MSUN / M_CH
    return 7.67e6 * q ** 2.5 * e51 ** -1.5, 2.44e8 * math.sqrt(e51) / math.sqrt(q)


def _tail(x: float, kmax: int) -> float:
    """e^-x sum_{k<=kmax} x^k/k!: the fraction of int_0^inf y^kmax e^-y dy beyond x."""
    return math.exp(-x) * sum(x ** k / math.factorial(k) for k in range(kmax + 1))


def ejecta_totals(ejecta_mass_msun: float, e51: float, t0: float, r_ej_cm: float) -> dict:
    """Mass and kinetic energy of the profile cut at r_ej (and to infinity), at t0."""
    a, ve = profile_constants(ejecta_mass_msun, e51)
    x = r_ej_cm / (ve * t0)
    m_inf, e_inf = 8.0 * math.pi * a * ve ** 3, 48.0 * math.pi * a * ve ** 5
    return {"A": a, "v_e": ve, "x_edge": x, "mass_inf": m_inf, "ekin_inf": e_inf,
            "mass": m_inf * (1.0 - _tail(x, 2)), "ekin": e_inf * (1.0 - _tail(x, 4)),
            "rho_edge": a * math.exp(-x) / t0 ** 3}


def internal_energy(temperature: float, mu: float, gamma: float) -> float:
    """Specific internal energy of an ideal gas, k T / ((gamma - 1) mu m_p)."""
    return K_B * temperature / ((gamma - 1.0) * mu * M_P)


def sedov_radius(energy: float, rho: float, age: float) -> float:
    return XI_ST * (energy * age ** 2 / rho) ** 0.2


def ambient_cell(p, gamma: float = 5.0 / 3.0) -> dict:
    """The ambient bcc lattice the set-up will build for &snr ``p`` (before rounding to whole
    cells): the ejecta particle mass, the ambient one, the cubic cell side (2 points per cell)
    and the mean spacing."""
    tot = ejecta_totals(p.ejecta_mass, p.e51, p.t0, p.r_ej * PC)
    m_ej = tot["mass"] / p.ejecta_particles
    m_am = p.mass_ratio * m_ej
    cell = (2.0 * m_am / p.rho_ambient) ** (1.0 / 3.0)
    return {"m_ej": m_ej, "m_am": m_am, "cell": cell, "spacing": cell / 2.0 ** (1.0 / 3.0),
            **tot}


def particle_counts(cfg) -> tuple[int, int]:
    """(ejecta, ambient) particle numbers the set-up will make, without building them: the
    ejecta count requested ('stretched' differs by less than one lattice shell), and the bcc
    lattice of whole cells per box side (as remnant.bcc_lattice rounds them) less the points
    the sphere of R_ej (+ ambient_gap spacings) removes, estimated by its volume (the surface's
    lattice points make the estimate differ from the set-up by ~0.1%)."""
    p, d = cfg.scene, cfg.domain
    lat = ambient_cell(p)
    ext = [d.box_hi[k] - d.box_lo[k] for k in range(3)]
    nc = [max(1, round(e / lat["cell"])) for e in ext]
    cells = nc[0] * nc[1] * nc[2]
    m_am = p.rho_ambient * ext[0] * ext[1] * ext[2] / (2.0 * cells)
    spacing = (m_am / p.rho_ambient) ** (1.0 / 3.0)
    r_cut = p.r_ej * PC + p.ambient_gap * spacing
    inside = 4.0 * math.pi / 3.0 * r_cut ** 3 * p.rho_ambient / m_am
    return int(p.ejecta_particles), max(0, int(round(2 * cells - inside)))


def box_problems(cfg) -> list[tuple[str, str | None, str]]:
    """The set-up check: the forward shock (its Sedov-Taylor upper bound at t0 + t_end, times
    box_margin, plus one ambient smoothing length, the width SPH spreads it over) must stay
    inside the box, and so must the ejecta (plus one h)."""
    p, d = cfg.scene, cfg.domain
    out: list[tuple[str, str | None, str]] = []
    half = min(0.5 * (d.box_hi[k] - d.box_lo[k]) for k in range(3))
    lat = ambient_cell(p)
    u_ej = internal_energy(p.t_ejecta, p.mu, cfg.eos.gamma)
    energy = lat["ekin"] + lat["mass"] * u_ej
    r_fs = sedov_radius(energy, p.rho_ambient, p.t0 + cfg.run.t_end)
    eta = (3.0 * cfg.sph.nb / (32.0 * math.pi)) ** (1.0 / 3.0)
    h_am = eta * (lat["m_am"] / p.rho_ambient) ** (1.0 / 3.0)
    need = p.box_margin * r_fs + h_am
    if p.r_ej * PC + h_am >= half:
        out.append(("snr", "r_ej", f"the ejecta ({p.r_ej:g} pc) do not fit in the box "
                    f"(half-side {half / PC:.3g} pc)"))
    elif need > half:
        out.append(("run", "t_end", f"the forward shock may reach the box edge by t_end = "
                    f"{cfg.run.t_end:.4g} s ({cfg.run.t_end / YR:.4g} yr): its Sedov-Taylor "
                    f"radius at the age t0 + t_end is {r_fs / PC:.3g} pc, and {p.box_margin:g} "
                    f"x that + h = {need / PC:.3g} pc exceeds the box half-side "
                    f"{half / PC:.3g} pc: enlarge the &domain box or shorten t_end"))
    return out
