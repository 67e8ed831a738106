"""Parameters of the Rayleigh-Taylor box (group ``&rayleigh_taylor``); the scene is
pysph_iad.scenes.rayleigh_taylor. Kept free of numpy (validation imports it)."""
from __future__ import annotations

from dataclasses import dataclass

from pysph_iad.config.namelist import param


@dataclass(frozen=True, kw_only=True)
class RayleighTaylorParams:
    """Heavy gas over light in uniform gravity, periodic in x, frozen walls at top and bottom."""
    nside: int = param(64, doc="Particles per unit length in the light gas; the heavy gas has "
                       "sqrt(rho_heavy/rho_light) times more (equal masses).", min=8, max=4096)
    rho_heavy: float = param(2.0, doc="Density of the upper gas.", units="code density",
                             min=0, min_exclusive=True)
    rho_light: float = param(1.0, doc="Density of the lower gas.", units="code density",
                             min=0, min_exclusive=True)
    g: float = param(0.5, doc="Gravitational acceleration (along -y).", units="code acceleration",
                     min=0)
    p_interface: float = param(2.5, doc="Pressure at the interface (the middle of the box); "
                               "hydrostatic above and below.", units="code pressure", min=0,
                               min_exclusive=True)
    delta: float = param(0.025, doc="Width of the interface: rho = rho_l + (rho_h - rho_l) / "
                         "(1 + exp(-(y - y0)/delta)) (0: sharp).", units="code length", min=0)
    amplitude: float = param(0.01, doc="Seed: v_y = amplitude cos(k x) exp(-k abs(y - y0)) and the "
                             "divergence-free v_x = amplitude sin(k x) sign(y - y0) exp(-k abs(y - y0)) "
                             "(0: unseeded, the noise test).", units="code velocity", min=0)
    wavelength: float = param(0.5, doc="Wavelength of the seeded mode (must divide the box "
                              "width).", units="code length", min=0, min_exclusive=True)
    wall_width: float = param(0.0, doc="Thickness of the frozen layers below and above the box "
                              "(0: two kernel supports, 4h, of the wall's gas).",
                              units="code length", min=0)
    fit_start: float = param(1.0, doc="Start of the window over which the growth rate is "
                             "fitted (the linear phase).", units="code time", min=0)
    fit_end: float = param(2.5, doc="End of the fit window (clipped to t_end).",
                           units="code time", min=0, min_exclusive=True)
