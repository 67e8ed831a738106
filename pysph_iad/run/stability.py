"""The run's energy guard: a run whose time step is too long for the flow goes unstable
without (at first) producing NaN or u < 0 -- a 3D Sedov blast at ten times its Courant
factor gains 9% of its energy in five steps and 50% by t_end, every field finite -- so the
driver checks, after every accepted step, that the energy budget still closes:

    err = |E - E_0 - W| / S_0,   E = E_kin + E_int + E_pot,   S_0 = (E_kin + E_int + |E_pot|)_0,

E_0 and S_0 at the run's start (carried over a restart in the snapshot's metadata), W the
work the external terms did (their ``energy_rate``, trapezoidal in time; 0 for a closed
system). Past ``&timestep energy_error_max`` the step is refused and the run stops with
:class:`~pysph_iad.core.errors.UnstableRun`, the state before it written as the last good
snapshot. The shipped scenes conserve energy to 1e-3 or better (docs "Where methods
fail"), so the default 0.05 stops only a run that is already wrong by far more than any
scheme's error; 0 switches the guard off.

The per-step growth of max |a| h / c^2 was considered and not used: in a blast's cold
ambient c is ~0, so that figure is 1e3-1e5 in a healthy run and no fixed bound separates it
from an unstable one.
"""
from __future__ import annotations

from dataclasses import dataclass

from pysph_iad.core.state import ParticleState
from pysph_iad.io.diagnostics import energies

#: snapshot metadata keys of the guard's reference (a restart carries on from them)
META_KEYS = ("EnergyReference", "EnergyScale", "ExternalWork")


@dataclass
class EnergyGuard:
    bound: float        # 0: off
    e0: float           # total energy at the start of the run
    scale: float        # E_kin + E_int + |E_pot| at the start (never 0 for a gas with u > 0)
    work: float = 0.0   # the external terms' work since the start
    power: float = 0.0  # their power in the last accepted state
    last: float = 0.0   # the error of the last accepted state

    @classmethod
    def start(cls, bound: float, state: ParticleState, power: float,
              meta: dict | None = None, sums: dict[str, float] | None = None) -> "EnergyGuard":
        """The guard of a run starting from ``state`` (its reference from ``meta``, a
        restart's snapshot metadata, when that has one)."""
        meta = meta or {}
        if all(k in meta for k in META_KEYS):
            return cls(bound, float(meta["EnergyReference"]), float(meta["EnergyScale"]),
                       float(meta["ExternalWork"]), power)
        c = sums if sums is not None else energies(state)
        scale = c["e_kin"] + c["e_int"] + abs(c["e_pot"])
        return cls(bound, c["e_tot"], scale if scale > 0 else 1.0, 0.0, power)

    def error(self, state: ParticleState, power: float, dt: float,
              e_tot: float | None = None) -> tuple[float, float]:
        """(relative energy error, external work) of ``state``, a step dt after the last one
        (``e_tot``: its total energy, if the caller has it)."""
        work = self.work + 0.5 * (self.power + power) * dt
        if e_tot is None:
            e_tot = energies(state)["e_tot"]
        return abs(e_tot - self.e0 - work) / self.scale, work

    def check(self, state: ParticleState, power: float, dt: float,
              e_tot: float | None = None) -> str:
        """'' and the state accepted, or why it is refused (the error past the bound)."""
        err, work = self.error(state, power, dt, e_tot)
        if self.bound > 0 and not err <= self.bound:
            return (f"the integration is unstable: the energy budget error |E - E0 - W| / S0 "
                    f"reached {err:.3g} (previous step {self.last:.3g}), past &timestep energy_error_max = "
                    f"{self.bound:g}; the time step is too long for the flow: lower &timestep "
                    f"courant, force or energy")
        self.work, self.power, self.last = work, power, err
        return ""

    def meta(self) -> dict[str, float]:
        return dict(zip(META_KEYS, (self.e0, self.scale, self.work)))
