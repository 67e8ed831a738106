"""Damped relaxation of a particle set towards equilibrium (before a star is evolved freely).

The set-ups of :mod:`pysph_iad.scenes.ics.stellar_setup` put every particle at the right radius but leave
particle-scale noise in the angular arrangement.  Section 3.2 of the paper removes it by a
*non-radial* relaxation: the particles move under the SPH forces with the radial components of
velocity and acceleration removed, so each stays at its distance from the centre (and the
radial mass profile, exact by construction, is kept) while the noise is damped away.  A *free*
damped relaxation (all components) is offered too, for the final settling into hydrostatic
equilibrium of the discretised star.

The forces come from a callable, so this module needs no hydro solver: the star scenes pass a
wrapper around the SPH (+ gravity) force evaluation; the tests use synthetic fields.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from pysph_iad.core.state import ParticleState

__all__ = ["RelaxationResult", "relax", "residual", "solver_accelerations"]

Accelerations = Callable[[ParticleState], np.ndarray]
SoundSpeed = Callable[[ParticleState], np.ndarray]


@dataclass
class RelaxationResult:
    """The relaxed state (a copy: the input is untouched), whether the residual reached the
    tolerance, the number of steps, the last residual and its history (one value per step)."""

    state: ParticleState
    converged: bool
    steps: int
    residual: float
    history: list[float] = field(default_factory=list)


def _norm_m(x: np.ndarray, m: np.ndarray) -> float:
    """Mass-weighted rms: sqrt(sum m x^2 / sum m) of a per-particle magnitude."""
    return math.sqrt(float(np.sum(m * x * x) / np.sum(m)))


def residual(state: ParticleState, acc: np.ndarray, cs: np.ndarray, kind: str = "acceleration") -> float:
    """Stopping residuals (dimensionless).

    ``"acceleration"``: ||a|| / ||cs^2/h||, the mass-weighted rms of the (projected)
    acceleration over that of the pressure-acceleration scale of one smoothing length, i.e.
    the force imbalance as a fraction of the pressure forces it results from.
    ``"velocity"``: ||v|| / ||cs||, an rms Mach number (sqrt(2 E_kin / sum m cs^2)).

    Global rms values rather than a per-particle maximum because cs -> 0 at a star's surface:
    a max of |a| h/cs^2 would be set by the outermost particle alone and never converge."""
    m = state.mass
    if kind == "acceleration":
        scale = _norm_m(cs * cs / state.h, m)
        return _norm_m(np.linalg.norm(acc, axis=1), m) / scale if scale > 0 else math.inf
    if kind == "velocity":
        scale = _norm_m(cs, m)
        return _norm_m(np.linalg.norm(state.vel, axis=1), m) / scale if scale > 0 else math.inf
    raise ValueError(f"residual must be 'acceleration' or 'velocity', got {kind!r}")


def _tangential(vec: np.ndarray, rhat: np.ndarray) -> np.ndarray:
    """vec minus its component along the unit vectors rhat (rows)."""
    return vec - np.einsum("ij,ij->i", vec, rhat)[:, None] * rhat


def relax(state: ParticleState, accelerations: Accelerations, *, mode: str = "tangential",
          sound_speed: float | np.ndarray | SoundSpeed | None = None,
          centre: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 0.0),
          damping_time: float | None = None, courant: float = 0.3, dt: float | None = None,
          tol: float = 1e-3, residual_kind: str = "acceleration", min_steps: int = 5,
          max_steps: int = 10000,
          after_step: Callable[[ParticleState], None] | None = None) -> RelaxationResult:
    """Damped evolution until the residual falls below ``tol`` (or ``max_steps``).

    Each step: a <- accelerations(state) (projected tangentially in ``mode="tangential"``),
    v <- v exp(-dt/tau) + dt a (projected), x <- x + dt v; in tangential mode each particle is
    then put back on its sphere |x - centre| = r_i (the straight drift would raise r at second
    order in dt).  Velocities and accelerations are thus purely tangential and the radii exact.
    A particle at the centre itself (stretched lattices have one) has no tangent plane and is
    held fixed.  Internal energies are not evolved (the set-up's u(r) stays consistent with the
    fixed radii); ``after_step(state)`` may reset them, e.g. on an adiabat, in free mode.

    Args:
        accelerations: state -> (N, 3) accelerations at the state's positions.  It may update
            state.h / state.cs as an SPH solver does.
        sound_speed: per-particle sound speed for the time step and residual: a number, an
            array, a callable of the state, or None to use ``state.cs`` after each force call.
        damping_time: tau of the velocity damping; default the median h/cs at the start,
            which damps the particle-scale modes the set-ups leave within a few oscillations.
        courant: dt = courant * min(h/cs, sqrt(h/|a|)) unless ``dt`` is given.
        residual_kind: "acceleration" or "velocity" (see :func:`residual`).
    """
    if mode not in ("tangential", "free"):
        raise ValueError(f"mode must be 'tangential' or 'free', got {mode!r}")
    # Copy every array: a solver called by `accelerations` may write h, rho, cs... in place.
    st = state.copy()
    c = np.asarray(centre, dtype=float).reshape(1, 3)
    rel = st.pos - c
    r_fixed = np.linalg.norm(rel, axis=1)
    movable = r_fixed > 0.0
    rhat = np.zeros_like(rel)
    rhat[movable] = rel[movable] / r_fixed[movable, None]
    tangential = mode == "tangential"
    if tangential:
        st.vel = _tangential(st.vel, rhat)
        st.vel[~movable] = 0.0

    def cs_of(s: ParticleState) -> np.ndarray:
        if sound_speed is None:
            return np.asarray(s.cs, dtype=float)
        if callable(sound_speed):
            return np.asarray(sound_speed(s), dtype=float)
        return np.broadcast_to(np.asarray(sound_speed, dtype=float), (s.n,))

    history: list[float] = []
    tau = damping_time
    res = math.inf
    for step in range(1, max_steps + 1):
        a = np.asarray(accelerations(st), dtype=float)
        if tangential:
            a = _tangential(a, rhat)
            a[~movable] = 0.0
        st.acc = a
        cs = cs_of(st)
        res = residual(st, a, cs, residual_kind)
        history.append(res)
        if res < tol and step > min_steps:
            return RelaxationResult(st, True, step - 1, res, history)
        if dt is None:
            with np.errstate(divide="ignore"):
                amag = np.linalg.norm(a, axis=1)
                dt_i = np.minimum(st.h / cs, np.sqrt(st.h / amag))
            step_dt = courant * float(np.min(dt_i))
            if not math.isfinite(step_dt) or step_dt <= 0.0:
                raise ValueError("no finite time step: give sound_speed > 0 or dt")
        else:
            step_dt = float(dt)
        if tau is None:
            with np.errstate(divide="ignore"):
                tau = float(np.median(st.h / cs))
            if not (math.isfinite(tau) and tau > 0.0):
                raise ValueError("cannot derive a damping time: give damping_time")
        st.vel = st.vel * math.exp(-step_dt / tau) + step_dt * a
        if tangential:
            st.vel = _tangential(st.vel, rhat)
        st.pos = st.pos + step_dt * st.vel
        if tangential:
            rel = st.pos - c
            rn = np.linalg.norm(rel, axis=1)
            rhat[movable] = rel[movable] / rn[movable, None]
            st.pos[movable] = c + rhat[movable] * r_fixed[movable, None]
            st.pos[~movable] = c                  # exactly at the centre
            st.vel = _tangential(st.vel, rhat)   # new tangent planes
        st.forces_valid = False
        if after_step is not None:
            after_step(st)
    return RelaxationResult(st, False, max_steps, res, history)


def solver_accelerations(step) -> Accelerations:
    """``accelerations(state)`` for :func:`relax` from an SPH solver step
    (:class:`pysph_iad.timestepping.step.Step`, any terms, no gravity needed): the step puts the particles in
    tree order, so it works on a copy and the accelerations come back in the caller's order
    (matched by particle id, any unique ids); the state's h, rho and cs are updated likewise,
    so the next solve starts from them and the time step and residual use them."""
    def acc(st: ParticleState) -> np.ndarray:
        tmp = st.copy()
        step.compute(tmp)
        order = np.argsort(tmp.ids, kind="stable")
        where = np.searchsorted(tmp.ids, st.ids, sorter=order)
        back = order[where]                     # tmp index of each of st's particles
        for name in ("h", "rho", "cs", "omega"):
            if st.has(name) and tmp.has(name):
                getattr(st, name)[:] = getattr(tmp, name)[back]
        return np.array(tmp.acc[back])
    return acc
