"""Every per-particle field, declared once: name, dtype, per-particle shape, role, snapshot
dataset name, units.

The state (:mod:`pysph_iad.core.state`) allocates from these declarations, permutes every field it
holds into tree order, and copies them between steps; snapshots write and read them
(:mod:`pysph_iad.io.snapshot`), restarts require the ones whose role says so, and the
integrator's predicted values are fields like any other. A physics term or a scene that needs a
new per-particle quantity (a star tag, a colour, T, Ye) declares it here-or-in-its-own-module in
one line with :func:`declare` and lists its name in its ``fields``; it is then allocated,
reordered, written and restarted with no more code (SWIFT's ``hydro_io.h`` and Phantom's
``part.f90`` labels are the models).

Roles:

* ``evolved``: what the equations advance or what identifies a particle (positions,
  velocities, u, masses, ids): always written, and a restart needs it.
* ``restart``: computed by a force evaluation, but an exact restart needs it (h, rho, Omega,
  the accelerations, du/dt, P: the last step's values start the next one bit for bit).
* ``derived``: computed by a force evaluation, written for the user, not needed to restart.
* ``scratch``: lives only within a step (the integrator's predicted values): never written.
"""
from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np

ROLES = ("evolved", "restart", "derived", "scratch")


@dataclass(frozen=True)
class Field:
    """One per-particle array. ``shape`` is per particle (``()`` or ``(3,)``); ``dataset`` is
    its name in a snapshot's ``/PartType0`` (SWIFT's names where they exist, the GADGET
    ones as ``aliases``; None for scratch fields); ``disk_dtype`` its type there when it differs (ids are unsigned on disk);
    ``fill`` the value a new array starts with; ``units`` its dimension in words."""

    name: str
    dtype: type
    shape: tuple[int, ...]
    role: str
    dataset: str | None
    units: str = ""
    fill: float = 0.0
    disk_dtype: type | None = None
    doc: str = ""
    #: for a computed field: the next evaluation starts from its last value (h: the guess of
    #: the density solve), so a new step keeps it instead of resetting it to ``fill``
    kept: bool = False
    #: its dimension as exponents of SWIFT's base units (U_L, U_M, U_t, U_I, U_T): written as
    #: the per-dataset unit attributes swiftsimio, yt and pynbody read (``units`` in words)
    dims: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    #: other names of the same dataset (HDF5 hard links: no copy), e.g. the GADGET name of a
    #: dataset written under SWIFT's name; the reader also accepts them (older files)
    aliases: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.role not in ROLES:
            raise ValueError(f"field {self.name!r}: role {self.role!r} is not one of {ROLES}")
        if (self.dataset is None) != (self.role == "scratch"):
            raise ValueError(f"field {self.name!r}: scratch fields (and only they) have no dataset")

    @property
    def required(self) -> bool:
        """Whether an exact restart cannot do without it."""
        return self.role in ("evolved", "restart")

    @property
    def written(self) -> bool:
        return self.role != "scratch"

    @property
    def computed(self) -> bool:
        """Whether a force evaluation computes it afresh (a new step resets it to ``fill``)."""
        return self.role in ("restart", "derived") and not self.kept

    def allocate(self, n: int) -> np.ndarray:
        return np.full((n, *self.shape), self.fill, dtype=self.dtype)


_FIELDS: dict[str, Field] = {}


def declare(f: Field) -> Field:
    """Add a field to the catalogue (the same declaration seen again is fine: a module
    reload); two different fields may not share a name or a dataset."""
    old = _FIELDS.get(f.name)
    if old is not None and old != f:
        raise ValueError(f"field {f.name!r} is already declared differently: {old}")
    names = {f.dataset, *f.aliases} - {None}
    clash = [g.name for g in _FIELDS.values() if g.name != f.name
             and names & {g.dataset, *g.aliases}]
    if clash:
        raise ValueError(f"field {f.name!r}: dataset {f.dataset!r} is already {clash[0]!r}'s")
    _FIELDS[f.name] = f
    return f


def field_spec(name: str) -> Field:
    try:
        return _FIELDS[name]
    except KeyError:
        raise KeyError(f"no particle field {name!r} is declared (pysph_iad.core.fields.declare)") from None


def catalogue() -> Mapping[str, Field]:
    """Read-only view of every declared field."""
    return MappingProxyType(_FIELDS)


def by_dataset(dataset: str) -> Field | None:
    """The field stored under ``dataset`` (its name or one of its aliases)."""
    return next((f for f in _FIELDS.values() if dataset == f.dataset or dataset in f.aliases), None)


_V, _S = (3,), ()
# unit exponents (U_L, U_M, U_t, U_I, U_T) of the dimensions the fields have
LENGTH, MASS, VELOCITY = (1, 0, 0, 0, 0), (0, 1, 0, 0, 0), (1, 0, -1, 0, 0)
ACCELERATION, DENSITY = (1, 0, -2, 0, 0), (-3, 1, 0, 0, 0)
SPECIFIC_ENERGY, SPECIFIC_POWER = (2, 0, -2, 0, 0), (2, 0, -3, 0, 0)
PRESSURE = (-1, 1, -2, 0, 0)
TEMPERATURE = (0, 0, 0, 0, 1)
#: The fields every state has, in the order snapshots list them.
BASE_FIELDS: tuple[str, ...] = tuple(declare(f).name for f in (
    Field("pos", np.float64, _V, "evolved", "Coordinates", "length", dims=LENGTH, doc="coordinates (z = 0 in 2D)"),
    Field("vel", np.float64, _V, "evolved", "Velocities", "length / time", dims=VELOCITY, doc="velocities"),
    Field("mass", np.float64, _S, "evolved", "Masses", "mass", dims=MASS, doc="particle masses"),
    Field("rho", np.float64, _S, "restart", "Densities", "mass / length^3", dims=DENSITY,
          aliases=("Density",), doc="SPH density"),
    Field("u", np.float64, _S, "evolved", "InternalEnergies", "energy / mass",
          dims=SPECIFIC_ENERGY, aliases=("InternalEnergy",),
          doc="specific internal energy"),
    Field("h", np.float64, _S, "restart", "SmoothingLengths", "length", kept=True,
          dims=LENGTH, aliases=("SmoothingLength",),
          doc="smoothing length"),
    Field("ids", np.int64, _S, "evolved", "ParticleIDs", "", disk_dtype=np.uint64,
          doc="particle identifiers (unsigned on disk, as GADGET and SWIFT store them)"),
    Field("pressure", np.float64, _S, "restart", "Pressures", "mass / (length time^2)",
          dims=PRESSURE, aliases=("Pressure",), doc="pressure"),
    Field("acc", np.float64, _V, "restart", "Accelerations", "length / time^2", dims=ACCELERATION,
          doc="total acceleration of the last force evaluation"),
    Field("dudt", np.float64, _S, "restart", "InternalEnergyRate", "energy / (mass time)",
          dims=SPECIFIC_POWER,
          doc="du/dt of the last force evaluation"),
    Field("omega", np.float64, _S, "restart", "Omega", "", fill=1.0,
          doc="grad-h term Omega = 1 - dh/drho sum m dW/dh"),
    Field("cs", np.float64, _S, "derived", "SoundSpeeds", "length / time", dims=VELOCITY,
          aliases=("SoundSpeed",), doc="sound speed"),
    Field("nneigh", np.int32, _S, "derived", "NeighbourNumber", "", doc="neighbours within 2h"),
    Field("iad_fallback", np.int32, _S, "derived", "IADFallback", "",
          doc="1 where the IAD matrix was too ill-conditioned and the vector scheme was used"),
    Field("phi", np.float64, _S, "derived", "Potentials", "length^2 / time^2", dims=SPECIFIC_ENERGY,
          doc="gravitational potential per unit mass (SWIFT's name; 0 without self-gravity)"),
    # the integrator's predicted values at the new time, where the forces are evaluated
    Field("vel_pred", np.float64, _V, "scratch", None, "length / time",
          doc="velocity predicted to the time of the force evaluation"),
    Field("u_pred", np.float64, _S, "scratch", None, "energy / mass",
          doc="internal energy predicted to the time of the force evaluation"),
))
#: What a new state needs from its maker; everything else starts at its fill value.
GIVEN_FIELDS = ("pos", "vel", "mass", "u", "h", "ids")
#: The fields of a tabulated EOS (``&eos kind = 'table'``): a run carries them only then. Ye is
#: advected with the particle (no source term here) and a restart needs it; T is the last
#: inversion's result and the next one's first guess (kept across steps, and restarted so that
#: a restart's first inversion starts from the same guess).
EOS_TABLE_FIELDS: tuple[str, ...] = tuple(declare(f).name for f in (
    Field("ye", np.float64, _S, "evolved", "ElectronFractions", "",
          doc="electron fraction Ye (tabulated EOS only; set from &eos ye_init at set-up)"),
    Field("temp", np.float64, _S, "restart", "Temperatures", "K", kept=True, dims=TEMPERATURE,
          doc="temperature from the tabulated EOS's u -> T inversion (0: not yet computed)"),
))
#: The fields of the artificial-viscosity switch (``&viscosity switch = 'cullen_dehnen'``): a run
#: carries them only then. alpha is evolved with the step (the integrator updates it from
#: alpha_loc and the decay rate of the evaluation at the step's end, so a snapshot holds the
#: alpha the next step uses: nothing else is needed for an exact restart); the others are the
#: switch's sources from the last evaluation.
AV_SWITCH_FIELDS: tuple[str, ...] = tuple(declare(f).name for f in (
    Field("alpha", np.float64, _S, "evolved", "ViscosityParameters", "",
          doc="per-particle artificial-viscosity alpha (SWIFT's name; the switch's)"),
    Field("alpha_loc", np.float64, _S, "derived", "ViscosityAlphaLocal", "",
          doc="the switch's local alpha from the rate of compression"),
    Field("alpha_rate", np.float64, _S, "derived", "ViscosityDecayRates", "1 / time",
          dims=(0, 0, -1, 0, 0), doc="1/tau = decay v_sig / h, the rate alpha decays at"),
    Field("divv", np.float64, _S, "derived", "VelocityDivergences", "1 / time",
          dims=(0, 0, -1, 0, 0), doc="div v with the run's gradient scheme"),
    Field("ddivvdt", np.float64, _S, "derived", "VelocityDivergenceRates", "1 / time^2",
          dims=(0, 0, -2, 0, 0), doc="d(div v)/dt = div a - (grad v):(grad v)^T"),
))
#: The field of generalised volume elements (``&sph volume = 'generalised'``): a run carries
#: it only then. V = X/k = m/rho of the last evaluation; the next one takes its estimator from
#: it (X = V^p), so it is kept across steps (not reset) and a restart needs it to be bit-exact.
#: 0 (the fill) means "no previous density": the evaluation then starts from a standard pass.
VOLUME_FIELDS: tuple[str, ...] = tuple(declare(f).name for f in (
    Field("volume", np.float64, _S, "restart", "Volumes", "length^3", kept=True,
          dims=(3, 0, 0, 0, 0),
          doc="volume element V = m/rho of the last evaluation (generalised volumes only; the "
          "next evaluation's estimator X = V^p)"),
    Field("volume_x", np.float64, _S, "restart", "VolumeEstimators", "length^(3p)", kept=True,
          doc="estimator X of volume_estimator = 'initial_volume_power' (generalised volumes): "
          "(m/rho_std)^p of the particle's first evaluation (a relaxed star: the relaxation's "
          "last X), then a per-particle constant"),
))
#: Continuity density (``&sph density = 'continuity'``): rho is integrated with the scheme's
#: own drho/dt (the ``drhodt`` field of the block steps, declared below, carries the last
#: rate), ``rho_half`` is the integrator's half-step value, ``rho_sum`` the summation density
#: at the evaluation's h (what the particles' own kernel sum gives: the drift of the two).
CONTINUITY_FIELDS: tuple[str, ...] = tuple(declare(f).name for f in (
    Field("rho_sum", np.float64, _S, "derived", "SummationDensities", "mass / length^3",
          dims=DENSITY, doc="continuity density: the kernel-summation density at the particle's h "
          "(the drift of the integrated rho from it)"),
    Field("rho_half", np.float64, _S, "restart", "HalfStepDensities", "mass / length^3",
          dims=DENSITY, kept=True,
          doc="continuity density: the integrator's half-step density (block steps: the value "
          "after the opening kick of the particle's current step)"),
)) + ("drhodt",)
#: Continuity density on block steps: the rate of ln rho each particle's current step was
#: opened with (its predictions within the step, rho = rho_half exp((t - t_mid) rate), read it).
BLOCK_CONTINUITY_FIELDS: tuple[str, ...] = tuple(declare(f).name for f in (
    Field("rho_rate", np.float64, _S, "restart", "DensityLogRates", "1 / time",
          dims=(0.0, 0.0, -1.0, 0.0, 0.0), kept=True,
          doc="continuity density on block steps: d ln rho/dt of the particle's current step "
          "(its opening kick's)"),
))
#: The block (individual) time steps' bookkeeping (``&timestep individual``): a run carries
#: them only then. A particle's current step runs from tick ``tick0`` to ``tick1`` of the
#: block (a power-of-two subdivision of the block's length, :mod:`pysph_iad.timestepping.blocksteps`);
#: ``dt_limit`` is its last step limit, ``cij`` its IAD coefficients of its last evaluation
#: (an inactive neighbour's are read, not recomputed); ``active`` marks the particles of the
#: current evaluation.
BLOCK_FIELDS: tuple[str, ...] = tuple(declare(f).name for f in (
    Field("tick0", np.int64, _S, "restart", "BlockStepStart", "",
          doc="block steps: the tick at which the particle's current step started"),
    Field("tick1", np.int64, _S, "restart", "BlockStepEnd", "",
          doc="block steps: the tick at which the particle's current step ends"),
    Field("level", np.int32, _S, "restart", "BlockStepLevel", "",
          doc="block steps: the bin (step = block length / 2^level)"),
    Field("dt_limit", np.float64, _S, "restart", "TimeStepLimit", "time", dims=(0, 0, 1, 0, 0),
          doc="block steps: the particle's step limit at its last evaluation (criteria and limiter)"),
    Field("cij", np.float64, (6,), "restart", "IADCoefficients", "1 / length^2",
          dims=(-2, 0, 0, 0, 0), doc="block steps: the IAD coefficients c (xx yy zz xy xz yz) of the "
          "particle's last evaluation"),
    Field("drhodt", np.float64, _S, "restart", "DensityRate", "mass / (length^3 time)",
          dims=(-3, 1, -1, 0, 0), doc="drho/dt of the last evaluation (block steps predict an "
          "inactive particle's rho and h with it; continuity density integrates rho with it)"),
    Field("active", np.int8, _S, "scratch", None, "",
          doc="block steps: 1 for the particles updated by the current evaluation"),
))
#: The supernova-remnant scene's material tag (``pysph_iad.scenes.snr``): which population a
#: particle started in. It identifies the particle, so it is evolved (carried and required on
#: restart), never computed.
SNR_FIELDS: tuple[str, ...] = tuple(declare(f).name for f in (
    Field("origin", np.int8, _S, "evolved", "Origin", "",
          doc="supernova remnant: 0 ambient medium, 1 ejecta"),
))
#: Particles held fixed (``frozen`` = 1): the boundary layers of a scene with walls (the
#: Rayleigh-Taylor box's top and bottom), each with its set-up position, zero velocity and
#: constant u; the :class:`pysph_iad.physics.terms.external.Frozen` term zeroes their rates.
FROZEN_FIELDS: tuple[str, ...] = tuple(declare(f).name for f in (
    Field("frozen", np.int8, _S, "evolved", "FrozenFlags", "",
          doc="1 for a particle held fixed (a wall layer), 0 for the gas"),
))
#: The star tag of a multi-star scene (the white-dwarf merger, ``&run scene = 'wd_merger'``):
#: which star a particle came from (1, 2; 0 untagged). Evolved: it identifies the particle, so
#: snapshots and restarts carry it.
STAR_FIELDS: tuple[str, ...] = tuple(declare(f).name for f in (
    Field("star", np.int8, _S, "evolved", "StarID", "",
          doc="the star the particle came from (1 or 2; 0: untagged)"),
))
