"""Parameters of the equilibrium polytrope (group ``&polytrope``); the scene is pysph_iad.scenes.polytrope.

Kept free of numpy and the Fortran extension so that validating a namelist imports it cheaply.
"""
from __future__ import annotations

from dataclasses import dataclass

from pysph_iad.config.namelist import param


@dataclass(frozen=True, kw_only=True)
class PolytropeParams:
    """A self-gravitating Lane-Emden polytrope (the paper's section 3.2, Table 2, Figs. 7-9):
    particles placed by its density profile, relaxed non-radially, then evolved freely."""
    index: float = param(1.5, doc="Polytropic index n (0 < n < 5).", min=0, min_exclusive=True,
                         max=5, max_exclusive=True)
    mass: float = param(0.6, doc="Mass of the star.", units="Msun", min=0, min_exclusive=True)
    radius: float = param(8e8, doc="Radius of the star.", units="cm", min=0, min_exclusive=True)
    particles: int = param(5000, doc="Number of equal-mass particles (the paper: 2e4).", min=100,
                           max=100000000)
    placement: str = param("random", choices=("random", "stretched"),
                           doc="'random': radii drawn from m(r), isotropic directions (the "
                           "paper's way); 'stretched': a close-packed lattice stretched radially "
                           "to m(r) (Herant 1992; N then differs from `particles` by < 1 shell).")
    seed: int = param(1, doc="Seed of the random placement (and of the lattice's rotation).", min=0)
    relax: str = param("tangential_free", choices=("tangential", "free", "tangential_free", "none"),
                       doc="Relaxation before the free evolution: 'tangential', damped motion "
                       "with the radial components removed (the paper's non-radial relaxation: "
                       "radii, hence the mass profile, and the model's u(r) kept exactly); "
                       "'free', damped motion in every direction, each particle's u on its "
                       "model adiabat (the star settles into the SPH equilibrium); "
                       "'tangential_free', both in turn (the default: a star in equilibrium); or 'none'.")
    relax_tol: float = param(0.02, doc="Stop a relaxation stage when the rms (tangential) "
                             "acceleration falls below this fraction of the rms pressure scale "
                             "cs^2/h.", min=0,
                             min_exclusive=True, max=1)
    relax_free_tol: float = param(2e-3, doc="The same for the 'free' stage, where the force "
                                  "left is the radial imbalance (a fraction of gravity, which is "
                                  "~h/R of the pressure scale: hence the smaller default).",
                                  min=0, min_exclusive=True, max=1)
    relax_max_steps: int = param(300, doc="Largest number of relaxation steps per stage (the "
                                 "relaxed star records whether relax_tol was reached).", min=1,
                                 max=1000000)
    relaxed_star: str = param("", is_path=True,
                              doc="Start from this relaxed-star snapshot (a relaxed_star.hdf5 "
                              "written by an earlier run) instead of placing and relaxing the "
                              "particles; its star must match index, mass and radius.")
    n_centre: int = param(20, doc="Particles nearest the centre of mass averaged for the "
                          "central density.", min=1, max=100000)
    surface_fraction: float = param(0.01, doc="Outermost fraction of the particles whose mean "
                                    "radius measures the surface radius.", min=0,
                                    min_exclusive=True, max=0.5)

