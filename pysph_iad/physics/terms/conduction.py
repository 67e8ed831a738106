"""Thermal conduction (the paper's eq. 24 for STD, eq. 25 for the IAD schemes;
``fortran/hydro/conduction.f90``) and its diffusion time-step limit dt = C rho c_v h^2 / kappa.

T = u / c_v with the predicted u (the integrator's value at the time of the evaluation);
kappa and c_v are per particle in the Fortran, uniform here (a temperature-dependent kappa
would be computed in :meth:`Conduction.coefficients`). It moves no particle: a step whose only
term it is (``&run evolve = 'energy_only'``) keeps its geometry."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pysph_iad.core.extension import _core
from pysph_iad.core.state import ParticleState
from pysph_iad.physics.terms.base import Geometry, Term, TimestepLimit


@dataclass
class Conduction(Term):
    kappa: float
    c_v: float
    courant: float
    name = "conduction"
    moves_particles = False

    def __post_init__(self) -> None:
        self._kappa = np.zeros(0)
        self._c_v = np.zeros(0)

    @classmethod
    def from_config(cls, cfg) -> "Conduction":
        c = cfg.conduction
        return cls(kappa=c.kappa, c_v=c.c_v, courant=c.courant)

    def coefficients(self, state: ParticleState) -> tuple[np.ndarray, np.ndarray]:
        """Per-particle kappa and c_v."""
        if self._kappa.shape != (state.n,):
            self._kappa = np.full(state.n, float(self.kappa))
            self._c_v = np.full(state.n, float(self.c_v))
        return self._kappa, self._c_v

    def apply(self, state: ParticleState, geo: Geometry, t: dict[str, float]) -> None:
        kappa, c_v = self.coefficients(state)
        s, d = geo.search, geo.domain
        _core.conduction(d.ndim, state.pos.T, state.mass, state.rho, state.h, state.u_pred,
                         c_v, kappa, geo.cij, s.noff, s.nnb, s.nlist, d.boxsize, d.periodic,
                         geo.kernel.table, geo.scheme_id, state.dudt)

    def limit_timestep(self, state: ParticleState, geo: Geometry,
                       dt_part: np.ndarray) -> TimestepLimit | None:
        kappa, c_v = self.coefficients(state)
        dtc, iminc, limited = _core.conduction_timestep(state.rho, geo.search.timestep_h(state), c_v, kappa,
                                                        self.courant, dt_part)
        return TimestepLimit(float(dtc), "conduction", int(iminc) - 1) if limited else None
