"""External forces: fields imposed from outside the particle system, each one small class with
its acceleration, the power it exchanges with the gas (so the energy budget closes) and, where
it has one, its time-step limit. Phantom's ``externalforces`` and SWIFT's ``src/potential/``
are the models; a scene lists the ones it needs in its terms.

* :class:`Braking`: the drag F = -k(t) m v of the paper's eq. 23 (k = k0/(P + t) for t <= P,
  0 after), which brings a binary into corotation before it is released.
* :class:`UniformGravity`: a uniform field g (the Rayleigh-Taylor box), with its work.
* :class:`Frozen`: particles held fixed (wall layers): their acceleration and du/dt zeroed
  once every other term has applied, so they keep their set-up position, zero velocity and u.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pysph_iad.core.state import ParticleState
from pysph_iad.physics.terms.base import Geometry, Term, TimestepLimit


@dataclass
class Braking(Term):
    """dv/dt = -k(t) v with k(t) = k0 / (period + t) while t <= period, 0 after (eq. 23;
    the paper has k0 = 0.1). Acts on the predicted velocity, as the viscosity does. Its time
    step limit, dt <= C / k, keeps the explicit drag stable (it is 0.1/P at most). On block
    time steps it is applied to the active particles only (k at the substep's time), the
    inactive ones keeping the drag of their last evaluation."""

    k0: float
    period: float
    courant: float = 0.3
    name = "braking"

    def rate(self, t: float) -> float:
        return self.k0 / (self.period + t) if t <= self.period else 0.0

    def apply(self, state: ParticleState, geo: Geometry, t: dict[str, float]) -> None:
        k = self.rate(state.time)
        if k <= 0.0:
            return
        if geo.act is not None and geo.act.size < state.n:   # block steps: the active ones
            a = geo.act - 1
            state.acc[a] -= k * state.vel_pred[a]
        else:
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


@dataclass
class UniformGravity(Term):
    """dv/dt = g, uniform and constant (``g`` a 3-vector; the Rayleigh-Taylor scene has
    g = (0, -g, 0)). Its power sum m v.g is returned by ``energy_rate``, so that e_kin + e_int
    minus the integrated work is conserved (its potential, -g.x per unit mass, is not in the
    state's ``phi``: that is the self-gravity's). The hydro term's force criterion takes the
    total acceleration, gravity included, so it needs no time-step limit of its own."""

    g: tuple[float, float, float]
    name = "uniform_gravity"

    def apply(self, state: ParticleState, geo: Geometry, t: dict[str, float]) -> None:
        state.acc += np.asarray(self.g, dtype=np.float64)

    def energy_rate(self, state: ParticleState) -> float:
        """dE/dt = sum m v.g over the moving particles (frozen ones have v = 0)."""
        return float(np.einsum("i,ij,j->", state.mass, state.vel, np.asarray(self.g, dtype=np.float64)))


@dataclass
class Frozen(Term):
    """Particles with ``frozen`` = 1 are held fixed: in ``finish`` (after every term has
    applied, before the time step) their acceleration and du/dt are set to 0, so with zero
    velocity at set-up they keep their position and u for ever. They still take part in the
    density and the pair forces of the others: the usual SPH wall of frozen particles
    (a layer thicker than the kernel's reach). Must be the last term (its ``finish`` after
    the others'). Its particles take no part in the energy budget: they do no work."""

    name = "frozen"
    fields: tuple[str, ...] = ("frozen",)
    moves_particles: bool = False

    def apply(self, state: ParticleState, geo: Geometry, t: dict[str, float]) -> None:
        pass

    def finish(self, state: ParticleState, geo: Geometry, t: dict[str, float]) -> None:
        held = state.frozen != 0
        if held.any():
            state.acc[held] = 0.0
            state.dudt[held] = 0.0
