"""Parameters of the IC-file scene (group ``&ic_file``); the scene is pysph_iad.scenes.ic_file.

Kept free of numpy and the Fortran extension so that validating a namelist imports it cheaply.
"""
from __future__ import annotations

from dataclasses import dataclass

from pysph_iad.config.namelist import param


@dataclass(frozen=True, kw_only=True)
class IcFileParams:
    """Initial conditions from a GADGET/SWIFT-layout HDF5 file, or one of our snapshots."""
    file: str = param(is_path=True, doc="The HDF5 file: GADGET/SWIFT initial conditions "
                      "(/Header, /PartTypeN/Coordinates, ...) or a snapshot of ours.")
    part_type: int = param(0, min=0, max=5, doc="The particle type read (/PartTypeN): the gas "
                           "is 0.")
    units: str = param("as_is", choices=("as_is", "file"),
                       doc="'as_is': the file's values are taken in the namelist's units; "
                       "'file': converted to cgs with the file's units (SWIFT's /Units U_L, U_M, "
                       "U_t, or GADGET's /Header UnitLength_in_cm, UnitMass_in_g, "
                       "UnitVelocity_in_cm_per_s).")
    u_missing: float = param(-1.0, doc="The specific internal energy given to every particle "
                             "when the file has neither InternalEnergy nor Entropy (< 0: such a "
                             "file is refused).", units="energy / mass")
