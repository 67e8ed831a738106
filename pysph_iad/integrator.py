"""Kick-drift-kick leapfrog with a global step (second order, momentum conserving).

v^{n+1/2} = v^n + dt/2 a^n; x^{n+1} = x^n + dt v^{n+1/2}; forces at x^{n+1} with the
predicted v* = v^{n+1/2} + dt/2 a^n (and u likewise), then v^{n+1} = v^{n+1/2} + dt/2 a^{n+1}.
Each step builds a new state, so the state before a failed step survives intact (the driver
writes it as the last good snapshot).
With the solver's evolve = 'energy_only' the particles are held where they are (positions and
velocities copied, not drifted): only u is advanced, by the same predictor-corrector.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from pysph_iad.errors import RuntimeFailure
from pysph_iad.hydro import ForceReport, HydroSolver
from pysph_iad.state import ParticleState


def kdk_step(state: ParticleState, solver: HydroSolver, dt: float) -> tuple[ParticleState, ForceReport]:
    frozen = solver.params.evolve == "energy_only"
    vhalf = state.vel.copy() if frozen else state.vel + (0.5 * dt) * state.acc
    uhalf = state.u + (0.5 * dt) * state.dudt
    new = dataclasses.replace(
        state,
        pos=state.pos.copy() if frozen else solver.domain.wrap(state.pos + dt * vhalf),
        vel=vhalf.copy() if frozen else vhalf + (0.5 * dt) * state.acc,
        u=uhalf + (0.5 * dt) * state.dudt,
        h=state.h.copy(), mass=state.mass.copy(), ids=state.ids.copy(),
        acc=np.zeros_like(state.acc), dudt=np.zeros_like(state.dudt), rho=np.zeros_like(state.rho),
        omega=np.ones_like(state.omega), pressure=np.zeros_like(state.pressure),
        cs=np.zeros_like(state.cs), nneigh=np.zeros_like(state.nneigh),
        iad_fallback=np.zeros_like(state.iad_fallback), phi=np.zeros_like(state.phi),
        forces_valid=False,
        time=state.time + dt, step=state.step + 1,
    )
    report, (vhalf, uhalf) = solver.compute(new, (vhalf, uhalf))
    new.vel = vhalf if frozen else vhalf + (0.5 * dt) * new.acc
    if not solver.barotropic:     # (a barotropic EOS has set u from the new rho)
        new.u = uhalf + (0.5 * dt) * new.dudt
    bad = unphysical(new)
    if bad:  # the final kick comes after the force evaluation's own checks
        raise RuntimeFailure(f"{bad}; the time step may be too long")
    return new, report


def unphysical(state: ParticleState) -> str:
    """Why a state cannot be carried on ('' if it can): non-finite pos, vel, u or h, or u < 0."""
    for name in ("pos", "vel", "u", "h"):
        bad = ~np.isfinite(getattr(state, name)).reshape(state.n, -1).all(axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            return f"{int(bad.sum())} particles have a non-finite {name} (first id {int(state.ids[i])})"
    neg = state.u < 0
    if neg.any():
        i = int(np.flatnonzero(neg)[0])
        return (f"{int(neg.sum())} particles have a negative internal energy after the step "
                f"(first id {int(state.ids[i])}: u={state.u[i]:.3g})")
    return ""
