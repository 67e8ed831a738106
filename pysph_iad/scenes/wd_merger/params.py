"""Parameters of the white-dwarf merger (group ``&wd_merger``); the scene is
pysph_iad.scenes.wd_merger.

Kept free of numpy and the Fortran extension so that validating a namelist imports it cheaply.
"""
from __future__ import annotations

from dataclasses import dataclass

from pysph_iad.config.namelist import param


@dataclass(frozen=True, kw_only=True)
class WdMergerParams:
    """Two twin relaxed polytropes braked into coalescence (the paper's section 3.3, Figs. 10-14):
    a circular orbit in rigid rotation, the braking force of eq. 23 for a time P, then free."""
    index: float = param(1.5, doc="Polytropic index n of each star (0 < n < 5).", min=0,
                         min_exclusive=True, max=5, max_exclusive=True)
    mass: float = param(0.6, doc="Mass of each star.", units="Msun", min=0, min_exclusive=True)
    radius: float = param(8e8, doc="Radius R_s of each star (the Lane-Emden model's).",
                          units="cm", min=0, min_exclusive=True)
    particles: int = param(2000, doc="Equal-mass particles per star (the paper: 2e4).",
                           min=100, max=100000000)
    separation: float = param(3.0, doc="Initial distance between the stars' centres, in units "
                              "of R_s (the paper: each star 1.5 R_s from the centre of mass, "
                              "3 R_s); below 2 the stars overlap and the run is refused.",
                              min=0, min_exclusive=True)
    braking_k0: float = param(0.1, doc="k0 of the braking force F = -k(t) m v, k = k0/(P + t) "
                              "for t <= P, 0 after (eq. 23; the paper: 0.1); 0 switches it off.",
                              min=0)
    braking_period: float = param(29.3, doc="P of the braking law: how long it acts (the "
                                  "paper's 29.3 s, half the Keplerian period of the initial "
                                  "orbit; see the docs' scene page); 0: the Keplerian period 2 pi "
                                  "sqrt(a^3 / (G M_tot)) of the initial orbit.", units="s",
                                  min=0)
    relaxed_star: str = param("", doc="The relaxed star both stars are copies of (an HDF5 "
                              "snapshot written by the polytrope scene or by an earlier merger "
                              "run). When the file does not exist it is built and relaxed with "
                              "this run's scheme and gravity and saved there first; empty: "
                              "built afresh into <output>/relaxed_star.hdf5. {scheme} and "
                              "{particles} in the name become the run's method (the &sph "
                              "scheme, with _gv, _cd or _cve when its volumes are generalised, "
                              "its density integrated, or both) and the particles per star. Its star must match index, mass, radius "
                              "and gamma.")
    placement: str = param("random", choices=("random", "stretched"),
                           doc="Placement of a star built here (as &polytrope placement).")
    seed: int = param(1, doc="Seed of a star built here; the second star is the first one "
                      "turned by 180 degrees about z (a mirror-symmetric binary).", min=0)
    relax: str = param("tangential_free", choices=("tangential", "free", "tangential_free", "none"),
                       doc="Relaxation of a star built here (as &polytrope relax).")
    relax_tol: float = param(0.02, doc="As &polytrope relax_tol.", min=0, min_exclusive=True, max=1)
    relax_free_tol: float = param(2e-3, doc="As &polytrope relax_free_tol.", min=0,
                                  min_exclusive=True, max=1)
    relax_max_steps: int = param(300, doc="As &polytrope relax_max_steps.", min=1, max=1000000)
    core_mass: float = param(0.9, doc="The merged core of the mixing number and of the "
                             "Omega(m) figure: the innermost core_mass about the density "
                             "maximum.", units="Msun", min=0, min_exclusive=True)
    coalescence_separation: float = param(0.5, doc="The stars count as coalesced once the "
                                          "distance of their centres falls below this "
                                          "(units of R_s).", min=0, min_exclusive=True)
