"""The force-term interface.

A step (:class:`pysph_iad.timestepping.step.Step`) first computes the geometry every term may read (tree
order, neighbour lists, h, rho, Omega, the IAD coefficients) and the EOS, then calls each of
its terms in order. A term:

* ``fields``: the particle fields it needs beyond the base set (allocated in every state the
  step sees, so they are in snapshots and restarts too);
* ``moves_particles``: whether it accelerates the particles (a step with no such term keeps
  them where they are, and their geometry is computed once);
* ``sets_rates``: True for a term that assigns acc and du/dt instead of adding to them (the
  hydro term's pair loop writes them whole); it must then come first;
* ``apply(state, geo, t)``: adds its acceleration to ``state.acc`` and its heating rate to
  ``state.dudt``; ``t`` gathers wall-clock timings by phase name;
* ``limit_timestep(state, geo, dt_part)``: lowers the per-particle step ``dt_part`` to its
  own limit; returns a :class:`TimestepLimit` when that limit now sets the global minimum,
  else None;
* ``energy_rate(state)``: the rate at which it takes energy out of (or puts into) the
  system, for an external force whose work must close the energy budget (0 for the
  conservative internal terms, whose energy is in the state);
* ``initialise(state, new)``: give the fields in ``new`` (its fields the state did not carry
  yet, just allocated) their starting values;
* ``finish(state, geo, t)``: after every term has applied (the total acceleration known),
  before the time step: what a term derives from the evaluation's result (the viscosity
  switch's sources);
* ``advance(state, dt)``: called by the integrator once the step of length dt is complete,
  for per-particle quantities the term evolves itself (the switch's alpha).

Phantom's ``externalforces`` and SWIFT's ``src/potential/`` are the models.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from pysph_iad.core.state import ParticleState
from pysph_iad.geometry.kernels import Kernel
from pysph_iad.geometry.neighbours import Domain, NeighbourSearch


@dataclass
class Geometry:
    """What the step computed before the terms: the search (tree, lists), the kernel, the
    domain, the IAD coefficients (6, N) of the run's gradient scheme and its id."""

    kernel: Kernel
    domain: Domain
    search: NeighbourSearch
    cij: np.ndarray
    scheme_id: int
    #: generalised volume elements (``&sph volume``): None for standard volumes, else the
    #: step's :class:`pysph_iad.timestepping.step.VolumeElements` and the estimator X of this evaluation
    volume: "object | None" = None
    xv: np.ndarray | None = None
    #: the particles this evaluation updates (1-based, int32; every particle with global time
    #: steps): with block steps only the active ones get new rates and a new step limit, the
    #: others keep what they hold
    act: np.ndarray | None = None
    #: the particles whose geometry (list, h, rho, Omega) this evaluation solved (1-based
    #: int32; None: every particle): with block steps the active ones and their halo
    geo_act: np.ndarray | None = None
    #: continuity density (``&sph density = 'continuity'``): the pressure terms pair as
    #: m_b (P_a G_a + P_b G_b)/(rho_a rho_b), so that drho_a/dt = rho_a sum_b (m_b/rho_b)
    #: v_ab . G_a and du_a/dt = (P_a/rho_a^2) drho_a/dt (``terms/hydro.py``)
    continuity: bool = False
    #: continuity density with ``&sph continuity_diffusion`` or ``continuity_relaxation``:
    #: their part of drho/dt (set by the hydro term, every particle; zero for the inactive
    #: ones), which is no pair divergence: its change of the softened E_pot has no force to
    #: pay for it, and the gravity term returns it to u (energy exact)
    extra_drhodt: np.ndarray | None = None
    #: the active particles' lists are still the step's supersets (the IAD0 matrix was summed
    #: in the h solve, ``Step.fused_tau``, so no IAD pass shrank them): the first term, one
    #: with ``filters_lists``, shrinks them in its pair loop and sets this False
    filter_lists: bool = False
    #: a run across ranks: the ghosts' refresher (``refresh_array(state, a)`` sets the ghost
    #: rows of a per-particle array from their owners'), for a term that sums over the
    #: neighbours a quantity it has just computed for its own particles; None on one rank
    halo: "object | None" = None

    def continuity_x(self, state) -> np.ndarray:
        """The continuity form's pair weights X (``Step.continuity_x``): m/rho with standard
        volumes, the frozen estimator with generalised ones."""
        return state.mass / state.rho if self.volume is None else self.xv

    def active(self, n: int) -> np.ndarray:
        if self.act is None:
            return np.arange(1, n + 1, dtype=np.int32)
        return self.act


@dataclass(frozen=True)
class TimestepLimit:
    dt: float
    criterion: str
    particle: int   # 0-based index (in the state's current order) of the limiting particle


class Term(ABC):
    """Base class of the force terms (see the module doc)."""

    name: ClassVar[str] = "term"
    phase: ClassVar[str] = ""          # its key in the step's timings (default: the name)
    fields: tuple[str, ...] = ()
    moves_particles: bool = True
    sets_rates: bool = False
    #: its pair loop can shrink superset lists to the exact ones as it goes
    #: (``Geometry.filter_lists``): the step then needs no IAD pass over the lists
    filters_lists: bool = False

    @abstractmethod
    def apply(self, state: ParticleState, geo: Geometry, t: dict[str, float]) -> None:
        """Add this term's acceleration to ``state.acc`` and heating to ``state.dudt``."""

    def limit_timestep(self, state: ParticleState, geo: Geometry,
                       dt_part: np.ndarray) -> TimestepLimit | None:
        return None

    def energy_rate(self, state: ParticleState) -> float:
        return 0.0

    def initialise(self, state: ParticleState, new: tuple[str, ...]) -> None:
        """Starting values of the term's fields that were just allocated (names in ``new``)."""

    def finish(self, state: ParticleState, geo: Geometry, t: dict[str, float]) -> None:
        """After every term has applied, before the time step."""

    def advance(self, state: ParticleState, dt: float) -> None:
        """The integrator's step of length dt is complete (the state at its end)."""
