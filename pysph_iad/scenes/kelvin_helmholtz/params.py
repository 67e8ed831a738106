"""Parameters of the Kelvin-Helmholtz shear layer (group ``&kelvin_helmholtz``); the scene is
pysph_iad.scenes.kelvin_helmholtz. Kept free of numpy (validation imports it)."""
from __future__ import annotations

from dataclasses import dataclass

from pysph_iad.config.namelist import param


@dataclass(frozen=True, kw_only=True)
class KelvinHelmholtzParams:
    """A periodic box with a dense band moving against the outer gas (McNally et al. 2012)."""
    nside: int = param(64, doc="Particles per unit length in the outer (rho1) gas; the band "
                       "(rho2) has sqrt(rho2/rho1) times more (equal masses).", min=8, max=4096)
    rho1: float = param(1.0, doc="Density of the outer gas (y < 1/4 and y > 3/4 of the box).",
                        units="code density", min=0, min_exclusive=True)
    rho2: float = param(2.0, doc="Density of the band (1/4 < y < 3/4 of the box).",
                        units="code density", min=0, min_exclusive=True)
    v1: float = param(0.5, doc="x velocity of the outer gas.", units="code velocity")
    v2: float = param(-0.5, doc="x velocity of the band.", units="code velocity")
    delta: float = param(0.025, doc="Width of the smoothed layers (McNally's exponential "
                         "profile of rho and v_x; 0: sharp).", units="code length", min=0)
    pressure: float = param(2.5, doc="Uniform initial pressure.", units="code pressure",
                            min=0, min_exclusive=True)
    amplitude: float = param(0.01, doc="Seed v_y = amplitude sin(2 pi x / wavelength) "
                             "(0: unseeded, the noise test).", units="code velocity", min=0)
    wavelength: float = param(0.5, doc="Wavelength of the seeded mode (must divide the box "
                              "width).", units="code length", min=0, min_exclusive=True)
    fit_start: float = param(0.3, doc="Start of the window over which the growth rate is "
                             "fitted (the linear phase).", units="code time", min=0)
    fit_end: float = param(1.0, doc="End of the fit window (clipped to t_end).",
                           units="code time", min=0, min_exclusive=True)
