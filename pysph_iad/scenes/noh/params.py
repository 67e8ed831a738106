"""Parameters of the Noh wall-heating shock (group ``&noh``); the scene is pysph_iad.scenes.noh.

Kept free of numpy and the Fortran extension so that validating a namelist imports it cheaply.
"""
from __future__ import annotations

from dataclasses import dataclass

from pysph_iad.config.namelist import param


@dataclass(frozen=True, kw_only=True)
class NohParams:
    """Cold gas falling onto the centre at uniform speed (Noh 1987)."""
    nside: int = param(100, doc="Lattice points across the diameter 2R (the disc or ball is cut "
                       "from a lattice of nside^d points filling [-R, R]^d).", min=8, max=2048)
    radius: float = param(1.0, doc="Initial radius R of the gas (its edge falls inward: at t it "
                          "is at R - v0 t).", units="code length", min=0, min_exclusive=True)
    rho0: float = param(1.0, doc="Initial density.", units="code density", min=0,
                        min_exclusive=True)
    v0: float = param(1.0, doc="Infall speed (v = -v0 r_hat everywhere at t = 0).",
                      units="code velocity", min=0, min_exclusive=True)
    p0: float = param(1e-6, doc="Initial pressure (cold gas: the exact solution has 0).",
                      units="code pressure", min=0, min_exclusive=True)
    lattice: str = param("close_packed", doc="Initial lattice: 'close_packed' (hexagonal in 2D, "
                         "fcc in 3D) or 'cubic'.", choices=("close_packed", "cubic"))
    r_measure: float = param(0.0, doc="Outer radius of the pre-shock region measured (0: 1.5 "
                             "shock radii); must stay inside the gas at t_end (checked).",
                             units="code length", min=0)
