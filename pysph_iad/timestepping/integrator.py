"""Kick-drift-kick leapfrog with a global step (second order, momentum conserving).

v^{n+1/2} = v^n + dt/2 a^n; x^{n+1} = x^n + dt v^{n+1/2}; forces at x^{n+1} with the
predicted v* = v^{n+1/2} + dt/2 a^n (and u likewise), then v^{n+1} = v^{n+1/2} + dt/2 a^{n+1}.
During the step ``state.vel`` and ``state.u`` hold the half-step values and
``state.vel_pred``/``state.u_pred`` the predicted ones the forces are evaluated with: all
fields of the state, so they follow the tree-order permutation with everything else.
Each step builds a new state, so the state before a failed step survives intact (the driver
writes it as the last good snapshot).
With continuity density (``&sph density = 'continuity'``) ln rho is advanced by the same
kick-drift-kick as u, with the drho/dt each evaluation returns (``state.rho_half`` holds the
half-step value).
When no term of the step moves the particles (conduction alone), they are held where they
are (positions and velocities copied, not drifted): only u is advanced, by the same
predictor-corrector.
"""
from __future__ import annotations

import numpy as np

from pysph_iad.core.errors import RuntimeFailure
from pysph_iad.core.fields import field_spec
from pysph_iad.core.state import ParticleState
from pysph_iad.timestepping.step import ForceReport, Step

#: the largest dt |d ln rho/dt| a step may take with the integrated density (&sph density =
#: 'continuity'): ln rho is integrated exactly (rho stays positive, and u with it, so the
#: negative-u check cannot see a step that is far too long), so the rate times the step is
#: what says so. Sound steps take at most 0.11 (Sedov 16^3) and 0.07 (Noh 2D) on the shipped
#: criteria at global steps (scripts/step_census.py dlnrho):
#: a Courant-limited step moves rho by about C; a hundredfold step moved it by e^57.
MAX_DLNRHO = 0.5


def density_step_problem(state: ParticleState, dt: float | np.ndarray,
                         which: np.ndarray | None = None) -> str:
    """Why the integrated density cannot take this step ('' if it can): particles (``which``,
    default all) with dt |d ln rho/dt| above MAX_DLNRHO."""
    sel = slice(None) if which is None else which
    x = np.abs(dt * state.drhodt[sel] / state.rho[sel])
    if np.all(x <= MAX_DLNRHO):       # NaN counts as bad
        return ""
    bad = ~(x <= MAX_DLNRHO)
    i = int(np.argmax(np.where(bad, np.nan_to_num(x, nan=np.inf), -1.0)))
    pid = state.ids[sel][i]
    return (f"{int(bad.sum())} particles would change their integrated density by more than "
            f"e^{MAX_DLNRHO:g} in one step (worst: id {int(pid)}, dt |d ln rho/dt| = {x[i]:.3g})")


def kdk_step(state: ParticleState, step: Step, dt: float) -> tuple[ParticleState, ForceReport]:
    moving = step.moves_particles
    if step.continuity and moving:   # before any work: the old rate already says so
        bad = density_step_problem(state, dt)
        if bad:
            raise RuntimeFailure(f"{bad}; the time step may be too long")
    vhalf = state.vel + (0.5 * dt) * state.acc if moving else state.vel.copy()
    uhalf = state.u + (0.5 * dt) * state.dudt
    new = state.replace(
        pos=step.domain.wrap(state.pos + dt * vhalf) if moving else state.pos.copy(),
        vel=vhalf,
        vel_pred=vhalf + (0.5 * dt) * state.acc if moving else vhalf.copy(),
        u=uhalf,
        u_pred=uhalf + (0.5 * dt) * state.dudt,
        time=state.time + dt, step=state.step + 1, forces_valid=False,
    )
    for name in new.field_names:   # what the evaluation computes starts afresh
        spec = field_spec(name)
        if spec.computed:
            getattr(new, name)[:] = spec.fill
    continuity = step.continuity and moving
    if continuity:
        # ln rho by the same kick-drift-kick as u: half a step with the old rate, predicted
        # with it to the end, then the second half with the new one (rho stays positive)
        half = np.exp((0.5 * dt) * state.drhodt / state.rho)
        new.ensure_fields(("rho_half",))       # scratch: not in a snapshot a run restarts from
        new.rho_half[:] = state.rho * half
        new.rho[:] = new.rho_half * half
    report = step.compute(new, predicted=True)
    if continuity:
        bad = density_step_problem(new, dt)
        if bad:
            raise RuntimeFailure(f"{bad}; the time step may be too long")
        new.rho = new.rho_half * np.exp((0.5 * dt) * new.drhodt / new.rho)
    if moving:
        new.vel = new.vel + (0.5 * dt) * new.acc
    if step.eos.barotropic:       # the EOS has set u from the new rho
        if continuity:            # the closing kick moved rho: u, P and c of that rho
            step.eos.update(new, new.u_pred)
        new.u = new.u_pred
    else:
        new.u = new.u + (0.5 * dt) * new.dudt
    step.advance(new, dt)         # what the terms evolve themselves (the viscosity switch's alpha)
    bad = unphysical(new)
    if bad:  # the final kick comes after the force evaluation's own checks
        raise RuntimeFailure(f"{bad}; the time step may be too long")
    return new, report


def unphysical(state: ParticleState) -> str:
    """Why a state cannot be carried on ('' if it can): non-finite pos, vel, u, h or rho, or u < 0."""
    for name in ("pos", "vel", "u", "h", "rho"):
        if np.isfinite(np.sum(getattr(state, name))):
            continue         # a finite sum has no NaN or inf term: the exact check only if not
        bad = ~np.isfinite(getattr(state, name)).reshape(state.n, -1).all(axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            return f"{int(bad.sum())} particles have a non-finite {name} (first id {int(state.ids[i])})"
    if state.u.min() >= 0:
        return ""
    neg = state.u < 0
    if neg.any():
        i = int(np.flatnonzero(neg)[0])
        return (f"{int(neg.sum())} particles have a negative internal energy after the step "
                f"(first id {int(state.ids[i])}: u={state.u[i]:.3g})")
    return ""
