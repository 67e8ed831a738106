"""Parameters of the supernova remnant (group ``&snr``); the scene is pysph_iad.scenes.snr.

Kept free of numpy and the Fortran extension so that validating a namelist imports it cheaply.
"""
from __future__ import annotations

from dataclasses import dataclass

from pysph_iad.config.namelist import param


@dataclass(frozen=True, kw_only=True)
class SnrParams:
    """A Type Ia supernova remnant in a uniform medium, no gravity, cgs (the paper's section 3.1).

    Exponential ejecta (eqs. 19-21) expanding homologously into a uniform ambient medium (a
    bcc lattice filling the &domain box, the ejecta sphere cut out). The run's time starts at
    0 when the ejecta are t0 old (their age is t0 + t)."""
    ejecta_particles: int = param(4000, doc="Number of equal-mass ejecta particles (the paper: "
                                  "257,776; 'stretched': N differs by < one lattice shell).",
                                  min=100, max=100000000)
    mass_ratio: float = param(2.3, doc="Particle mass of the ambient medium over that of the "
                              "ejecta, m_AM/m_ej (the paper quotes 2.3; its particle counts in a "
                              "10 pc box give 4.7). It sets the bcc lattice's cell, rounded to "
                              "whole cells per box side; the achieved ratio is reported.",
                              min=0.01, max=100.0)
    ejecta_mass: float = param(1.4, doc="Ejecta mass M_ej of eqs. 20-21 (the profile's mass "
                               "integrated to infinity; M_Ch = 1.4 Msun is their unit).",
                               units="Msun", min=0, min_exclusive=True)
    e51: float = param(1.0, doc="Explosion energy E51 of eqs. 20-21 (the profile's kinetic "
                       "energy integrated to infinity).", units="1e51 erg", min=0,
                       min_exclusive=True)
    t0: float = param(2.0e9, doc="Age of the ejecta at the start (eq. 19; v = r/t0).",
                      units="s", min=0, min_exclusive=True)
    r_ej: float = param(1.0, doc="Outer radius of the ejecta (the profile is cut there).",
                        units="pc", min=0, min_exclusive=True)
    rho_ambient: float = param(2.0e-24, doc="Density of the ambient medium.", units="g cm^-3",
                               min=0, min_exclusive=True)
    t_ambient: float = param(1.0e4, doc="Temperature of the ambient medium (ideal gas, mu).",
                             units="K", min=0, min_exclusive=True)
    t_ejecta: float = param(1.0e4, doc="Temperature of the ejecta at the start.", units="K",
                            min=0, min_exclusive=True)
    mu: float = param(0.6, doc="Mean molecular weight of both media (u = k T / ((gamma - 1) mu "
                      "m_p)).", min=0, min_exclusive=True)
    ejecta_placement: str = param("random", choices=("random", "stretched"),
                                  doc="'random': radii drawn from the ejecta's mass profile, "
                                  "random directions, then relaxed tangentially (the paper's "
                                  "models A, B); 'stretched': a close-packed lattice stretched "
                                  "radially to the mass profile (Herant 1992; the paper's models C).")
    relax: str = param("tangential", choices=("tangential", "none"),
                       doc="Relaxation of the random ejecta before the run (a stretched lattice "
                       "is not relaxed): 'tangential', damped motion "
                       "under their own SPH pressure forces with the radial components removed "
                       "(radii, hence the mass profile, kept exactly), or 'none'.")
    relax_tol: float = param(0.05, doc="Stop the relaxation when the rms tangential acceleration "
                             "falls below this fraction of the rms pressure scale cs^2/h.",
                             min=0, min_exclusive=True, max=1)
    relax_max_steps: int = param(100, doc="Largest number of relaxation steps.", min=1,
                                 max=1000000)
    ambient_gap: float = param(0.0, doc="The ambient lattice keeps its points at r >= R_ej + "
                               "ambient_gap x its mean spacing (m_AM/rho_AM)^(1/3): 0 cuts it at "
                               "the ejecta's edge, where a lattice point can sit next to an edge "
                               "ejecta particle that flies into it at 15,000 km/s (the paper "
                               "scale's first step, see the docs' scene page); 0.5 leaves half a spacing "
                               "between the two sets.", min=0, max=5)
    perturb_mode: int = param(12, doc="Mode number m of the radial-velocity perturbation of eq. "
                              "22, dv_r = delta (1 - exp(-(r/R_ej)^2)) cos(m theta), theta the "
                              "polar angle (applied to the ejecta).", min=0, max=1000)
    perturb_delta: float = param(500.0, doc="Amplitude delta of eq. 22 (the paper's models B: "
                                 "500; 0: no perturbation, its models A and C).", units="km/s", min=0)
    seed: int = param(1, doc="Seed of the random placement (and of the lattice's rotation).", min=0)
    mix_threshold: float = param(0.1, doc="Mixing layer: the radial range about the contact "
                                 "where the shell-mean ejecta and ambient mass fractions both "
                                 "exceed this.", min=0,
                                 min_exclusive=True, max=0.5)
    box_margin: float = param(1.0, doc="Set-up check: the box's half-side must exceed this times "
                              "the Sedov-Taylor radius of the forward shock at t_end (an upper "
                              "bound of the remnant's), plus one ambient smoothing length.",
                              min=1.0)
