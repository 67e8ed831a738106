"""Parameters of the thermal wave (group ``&thermal_wave``); the scene is pysph_iad.scenes.thermal_wave.

Kept free of numpy and the Fortran extension so that validating a namelist imports it cheaply. The
conductivity and heat capacity are those of ``&conduction`` (kappa, c_v): the diffusivity of
eq. 26 is alpha = kappa / (c_v rho0).
"""
from __future__ import annotations

from dataclasses import dataclass

from pysph_iad.config.namelist import param


@dataclass(frozen=True, kw_only=True)
class ThermalWaveParams:
    """A spherical thermal wave (the paper's section 4, eq. 26) through particles at rest."""
    nside: int = param(24, doc="Particles per box side (the paper: 47,707 in all, about 36^3).",
                       min=4, max=256)
    distribution: str = param("lattice", choices=("lattice", "perturbed"),
                              doc="'lattice': a cubic lattice; 'perturbed': the lattice with each "
                              "particle moved in a random direction by up to perturb spacings.")
    perturb: float = param(0.3, doc="Largest displacement, in lattice spacings (uniform in the "
                           "ball of that radius; only with distribution = 'perturbed').", min=0,
                           max=0.5)
    seed: int = param(1, doc="Seed of the random displacements.", min=0)
    mass_iterations: int = param(3, doc="Iterations of m_a <- m_a rho0 / rho_a (summation "
                                 "density with the run's kernel and nb, in a periodic copy of the "
                                 "box) after m_a = rho0 x the particle's cell volume (Voronoi "
                                 "cell when perturbed).", min=0, max=100)
    rho0: float = param(1.0, doc="Density of the medium.", units="g cm^-3", min=0,
                        min_exclusive=True)
    amplitude: float = param(1e5, doc="A of eq. 26, u = A / (4 pi alpha t)^(3/2) exp(-r^2 / (4 "
                             "alpha t)) + u0: it multiplies u (its units are those of the "
                             "integral of u - u0 over volume).", units="erg cm^3 g^-1", min=0)
    u0: float = param(1e3, doc="Specific internal energy of the medium far from the wave.",
                      units="erg g^-1", min=0, min_exclusive=True)
    t0: float = param(0.04, doc="Time of eq. 26 at which the run starts (the run's clock starts "
                      "there, so t_end and dt_snap are times of eq. 26).", units="s", min=0,
                      min_exclusive=True)

