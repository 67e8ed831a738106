"""External forces: fields imposed from outside the particle system, each one small class with
its acceleration, the power it exchanges with the gas (so the energy budget closes) and, where
it has one, its time-step limit. Phantom's ``externalforces`` and SWIFT's ``src/potential/``
are the models; a scene lists the ones it needs in its terms.

* :class:`Braking`: the drag F = -k(t) m v of the paper's eq. 23 (k = k0/(P + t) for t <= P,
  0 after), which brings a binary into corotation before it is released.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pysph_iad.state import ParticleState
from pysph_iad.terms.base import Geometry, Term, TimestepLimit


@dataclass
class Braking(Term):
    """dv/dt = -k(t) v with k(t) = k0 / (period + t) while t <= period, 0 after (eq. 23;
    the paper has k0 = 0.1). Acts on the predicted velocity, as the viscosity does. Its time
    step limit, dt <= C / k, keeps the explicit drag stable (it is 0.1/P at most)."""

    k0: float
    period: float
    courant: float = 0.3
    name = "braking"

    def rate(self, t: float) -> float:
        return self.k0 / (self.period + t) if t <= self.period else 0.0

    def apply(self, state: ParticleState, geo: Geometry, t: dict[str, float]) -> None:
        k = self.rate(state.time)
        if k > 0.0:
            state.acc -= k * state.vel_pred

    def limit_timestep(self, state: ParticleState, geo: Geometry,
                       dt_part: np.ndarray) -> TimestepLimit | None:
        k = self.rate(state.time)
        if k <= 0.0:
            return None
        dt = self.courant / k
        if dt < float(dt_part.min()):
            np.minimum(dt_part, dt, out=dt_part)
            return TimestepLimit(dt, self.name, 0)
        np.minimum(dt_part, dt, out=dt_part)
        return None

    def energy_rate(self, state: ParticleState) -> float:
        """dE/dt = -k sum m v.v: the energy the drag removes (negative)."""
        k = self.rate(state.time)
        return -k * float(np.einsum("i,ij,ij->", state.mass, state.vel, state.vel)) if k > 0 else 0.0
