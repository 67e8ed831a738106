"""Parameters of the Sod shock tube (group ``&sod``); the scene is pysph_iad.scenes.sod.

Kept free of numpy and the Fortran extension so that validating a namelist imports it cheaply.
"""
from __future__ import annotations

from dataclasses import dataclass

from pysph_iad.config.namelist import param


@dataclass(frozen=True, kw_only=True)
class SodParams:
    """Sod's shock tube in 3D on BCC lattices: dense gas for x < 0, thin gas for x > 0."""
    nx: int = param(64, min=8, max=1024, doc="BCC cells per unit length on the dense side (the thin "
                    "side has nx / 2: the density ratio 8 with equal masses); a multiple of 4.")
    rho_left: float = param(1.0, min=0, min_exclusive=True, doc="Density for x < 0.",
                            units="code density")
    p_left: float = param(1.0, min=0, min_exclusive=True, doc="Pressure for x < 0.",
                          units="code pressure")
    p_right: float = param(0.1, min=0, min_exclusive=True, doc="Pressure for x > 0 (the density "
                           "there is rho_left / 8).", units="code pressure")
