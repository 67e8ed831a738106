"""Parameters of the Sedov-Taylor blast wave (group ``&sedov``); the scene is pysph_iad.scenes.sedov.

Kept free of numpy and the Fortran extension so that validating a namelist imports it cheaply.
"""
from __future__ import annotations

from dataclasses import dataclass

from pysph_iad.config.namelist import param


@dataclass(frozen=True, kw_only=True)
class SedovParams:
    """A point explosion in a uniform, cold medium."""
    nside: int = param(32, doc="Particles per box side.", min=4, max=512)
    rho0: float = param(1.0, doc="Ambient density.", units="code density",
                        min=0, min_exclusive=True)
    e_blast: float = param(1.0, doc="Energy of the explosion.", units="code energy",
                           min=0, min_exclusive=True)
    p_ambient: float = param(1e-5, doc="Ambient pressure.", units="code pressure", min=0)
    deposit: str = param("kernel", doc="How the blast energy is spread: weighted by the run's "
                         "kernel or by a gaussian over r_deposit, or 'phantom': Phantom's "
                         "setup_sedov profile, u proportional to the M4 kernel W(r, h_s) with h_s "
                         "= 2.4 lattice spacings (2 hfact dx, hfact = 1.2), so over r < 4.8 "
                         "spacings at every resolution (r_deposit unused).",
                         choices=("kernel", "gaussian", "phantom"))
    r_deposit: float = param(0.0, doc="Radius over which the energy is deposited (0: two "
                             "smoothing lengths of the central particle).", units="code length",
                             min=0)
    lattice: str = param("cubic", doc="Initial particle lattice.",
                         choices=("cubic", "close_packed"))
    perturb: float = param(0.0, doc="Random displacement of the particles, as a fraction of the "
                           "lattice spacing.", min=0, max=0.5)
    # >= 0: numpy's generators refuse negative seeds, so catch it here rather than mid set-up.
    seed: int = param(1, doc="Seed of the random perturbation.", min=0)

