"""Individual (block) time steps: kick-drift-kick per power-of-two bin, with the Saitoh &
Makino (2009) limiter (``&timestep individual = .true.``).

A *block* runs from a time at which every particle is synchronised (the start, an output
time) over a length D (at most ``&timestep dt_max``, and never past the next output time or
t_end). Its time is counted in integer ticks, ``TICKS = 2^LEVELS`` per block, so that every
comparison of times is exact: a particle on level k takes steps of ``TICKS >> k`` ticks
(D / 2^k), its current step running from ``tick0`` to ``tick1`` (fields of the state, so
snapshots and restarts carry them; the block itself goes into the snapshot header).

One substep (:func:`block_substep`), from the block's tick T:

1. the particles whose step starts at T (``tick0 == T``) get their opening half kick,
   v += (t1 - t0)/2 a, u likewise;
2. every particle is drifted to the next tick at which some step ends, T' = min tick1:
   x += (t(T') - t(T)) v (v is each particle's half-step velocity);
3. the active particles (``tick1 == T'``) and, for the neighbours they read, every other
   particle are predicted to t(T'): v* = v + (t - t_mid) a, with t_mid the middle of the
   particle's own step (u likewise), as the global KDK predicts;
4. one partial force evaluation (``Step.compute(partial=True)``) on the tree of the block's
   first substep, refitted to the current positions (``NeighbourSearch.refit``: no sort, no
   permutation; built again when its leaves' padded volumes have grown by
   ``step.TREE_GROW``; its cost in the snapshot header lets a restart replay it): rates and
   step limits for the active particles only; lists, h, rho, Omega and IAD coefficients for them and
   for the *halo*, the inactive particles in their lists (``Step.halo``), so that a pair
   reads its inactive member's geometry at the current positions, solved the same way as
   the active one's; an inactive neighbour's v and u are its predicted ones. Without the
   halo (an inactive neighbour read with the h, rho, Omega and c_ij of its last evaluation,
   drifted, Phantom's and GADGET's practice) the IAD0 pairs lose their balance in time: the
   32^3 Sedov gained 1.5e-3 of E0 by t = 0.1 (docs "Performance": "Time to solution");
5. the active particles get their closing half kick with the new rates, and a new level:
   the smallest k with D/2^k <= dt_limit, where dt_limit is the criteria's limit capped at
   LIMITER (2) times the smallest limit among the particle's neighbours (the limiter, gathered);
   a level may go down at any tick, up only to a level whose step starts at T;
6. the limiter, scattered: an inactive particle b next to an active particle a on a level
   more than two above its own (a step more than 4 times shorter) is *woken*: its step is
   cut to end at the first tick of level k_a - 2 after T, and the opening kick (and the
   drift it has had since tick0) are corrected to the shorter step, as if it had taken that
   step from the start (Saitoh & Makino 2009; Durier & Dalla Vecchia 2012).

When T reaches TICKS every particle is synchronised: the block ends and the state holds
full-step v and u for all, as after a global step. In between, ``state.vel`` and
``state.u`` hold each particle's value at the start of its current step for the particles
that just closed one (``tick0 == T``) and the half-step values for the others;
:func:`synchronised` gives the values at the current time for the diagnostics.

The hydro term, self-gravity and the merger's braking are evaluated on active particles
(gravity: the tree over every particle at its drifted position, walked for the active
targets; the softening correction from the active particles' and the halo's fresh lists,
:mod:`pysph_iad.physics.terms.gravity`); a run with conduction or another external term falls back
to global steps (:func:`unsupported`), with a message. An inactive particle's phi is that
of its last evaluation, so mid-block E_pot is approximate; at a block's end every particle
is active and it is exact.
"""
from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from pysph_iad.core.errors import RuntimeFailure
from pysph_iad.core.extension import _core
from pysph_iad.core.fields import BLOCK_CONTINUITY_FIELDS, BLOCK_FIELDS
from pysph_iad.core.state import ParticleState
from pysph_iad.timestepping.integrator import density_step_problem
from pysph_iad.timestepping.step import ForceReport, Step

#: bins below the block length: steps down to D / 2^LEVELS
LEVELS = 40
TICKS = 1 << LEVELS
#: the limiter, gathered: a particle's step limit at most this factor above the smallest
#: limit among its neighbours (a power of 2; 4 let the 32^3 Sedov drift to |dE|/E0 1.4e-3
#: by t = 0.1, 2 keeps it at the global steps' 8.7e-4: docs "Performance": "Time to solution"); the
#: namelist's &timestep limiter (a run's Block carries its Limiter)
LIMITER = 2.0
#: the limiter, scattered: an inactive neighbour of an active particle more than this many
#: levels above it (a step more than 4 times longer) is woken
_LIMIT_LEVELS = 2


@dataclass(frozen=True)
class Limiter:
    """The limiter's settings (&timestep limiter, limiter_dlnrho): a particle's step limit at
    most ``factor`` times the smallest limit among its neighbours, and 1 times it for a pair
    one of whose particles changes its density by more than ``dlnrho`` over its step
    (|d ln rho/dt| dt_limit > dlnrho: those two take the same level; 0: never)."""
    factor: float = LIMITER
    dlnrho: float = 0.05

    @classmethod
    def from_config(cls, cfg) -> "Limiter":
        return cls(float(cfg.timestep.limiter), float(cfg.timestep.limiter_dlnrho))


@dataclass
class Block:
    """The current block: its start time, length and the tick reached."""
    t_start: float
    length: float
    tick: int = 0
    woken: int = 0          # particles the limiter woke in the last substep
    #: wall seconds, summed over the block's substeps: the partial evaluations and the rest
    #: (kicks, drift, prediction, levels, limiter: the bookkeeping of the block steps)
    t_eval: float = 0.0
    t_book: float = 0.0
    #: the tree the substeps refit (NeighbourSearch.refit): its walk-cost proxy after its
    #: build and the pad it was measured with, in the snapshot so that a restart inside the
    #: block replays the same tree (NeighbourSearch.restore); 0: none (build one)
    tree_cost0: float = 0.0
    tree_pad: float = 0.0
    limiter: Limiter = Limiter()
    #: the drift's unused rho_half/rho_rate arguments with the summation density
    unused: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False, compare=False)

    def time(self, tick) -> float | np.ndarray:
        return self.t_start + self.length * (np.asarray(tick, dtype=np.float64) / TICKS)

    @property
    def now(self) -> float:
        return float(self.time(self.tick))

    @property
    def done(self) -> bool:
        return self.tick >= TICKS

    def meta(self) -> dict[str, object]:
        return {"BlockStart": self.t_start, "BlockLength": self.length, "BlockTick": int(self.tick),
                "BlockTreeCost": self.tree_cost0, "BlockTreePad": self.tree_pad}

    @classmethod
    def from_meta(cls, meta: dict, limiter: Limiter = Limiter()) -> "Block | None":
        if "BlockLength" not in meta or int(meta.get("BlockTick", TICKS)) >= TICKS:
            return None
        return cls(float(meta["BlockStart"]), float(meta["BlockLength"]), int(meta["BlockTick"]),
                   tree_cost0=float(meta.get("BlockTreeCost", 0.0)),
                   tree_pad=float(meta.get("BlockTreePad", 0.0)), limiter=limiter)


def has_bin_state(path) -> bool:
    """Whether a snapshot carries the block steps' per-particle bin state (a run on block
    steps wrote it; a global-step run did not)."""
    import h5py

    from pysph_iad.core.fields import field_spec
    with h5py.File(path, "r") as f:
        return "PartType0" in f and field_spec("tick1").dataset in f["PartType0"]


#: the terms that evaluate the active particles only in a partial evaluation (hydro first)
_ACTIVE_TERMS = ("hydro", "gravity", "braking")


def unsupported(step: Step) -> str:
    """Why this step cannot run on block steps ('' if it can)."""
    names = [t.name for t in step.terms]
    if names[:1] != ["hydro"] or any(n not in _ACTIVE_TERMS for n in names):
        others = [n for n in names if n not in _ACTIVE_TERMS] or ["no hydro term"]
        return (f"individual time steps need the hydro term, alone or with {', '.join(_ACTIVE_TERMS[1:])} "
                f"(this run has {', '.join(others)}, which are evaluated for every particle): "
                f"running on global steps instead")
    grav = step.term("gravity")
    if grav is not None and getattr(grav, "correction", False) and not step.halo:
        return ("individual time steps with the softening correction of self-gravity need the "
                "halo (Step.halo: the neighbours' zeta from fresh lists): running on global steps")
    if step.eos.barotropic:
        return "individual time steps do not support a barotropic EOS yet: running on global steps"
    if step.volume is not None and not step.continuity:
        return ("individual time steps do not support generalised volume elements on the "
                "summation density yet (&sph volume; their estimator is updated for every "
                "particle): running on global steps")
    hydro = step.term("hydro")
    if getattr(hydro, "switched", False):
        return ("individual time steps do not support the viscosity switch yet (&viscosity "
                "switch; its alpha is advanced with one step length): running on global steps")
    return ""


def bin_fields(step: Step) -> tuple[str, ...]:
    """The per-particle bin state a run on block steps carries (and a mid-block restart
    reads): BLOCK_FIELDS, and with continuity density the rate of ln rho of each step."""
    return BLOCK_FIELDS + (BLOCK_CONTINUITY_FIELDS if step.continuity else ())


def _steplen(level: np.ndarray) -> np.ndarray:
    return np.left_shift(np.int64(1), (LEVELS - level).astype(np.int64))


def level_for(dt_limit: np.ndarray, length: float) -> np.ndarray:
    """The smallest level k with length / 2^k <= dt_limit (0 when dt_limit >= length)."""
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        ratio = length / np.maximum(dt_limit, 1e-300)
        k = np.ceil(np.log2(np.maximum(ratio, 1.0)))
    k = np.where(np.isfinite(k), k, LEVELS)
    k = k.astype(np.int64)
    # log2 rounding: make sure length / 2^k <= dt_limit exactly
    k = np.where(length / np.exp2(k.astype(np.float64)) > dt_limit, k + 1, k)
    return np.clip(k, 0, LEVELS).astype(np.int32)


def _pairs(step: Step, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) 0-based for every entry of the current lists (after a partial evaluation: the
    active particles' and the halo's lists)."""
    s = step.search
    nnb = s.nnb[:n].astype(np.int64)
    total = int(nnb.sum())
    if total == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    a = np.repeat(np.arange(n, dtype=np.int64), nnb)
    first = np.cumsum(nnb) - nnb
    within = np.arange(total, dtype=np.int64) - np.repeat(first, nnb)
    b = s.nlist[np.repeat(s.noff[:-1], nnb) + within].astype(np.int64) - 1
    return a, b


def start_block(state: ParticleState, t_start: float, length: float,
                limiter: Limiter = Limiter()) -> Block:
    """A new block from a synchronised state: every particle's level from its step limit."""
    level = level_for(state.dt_limit, length)
    state.level[:] = level
    state.tick0[:] = 0
    state.tick1[:] = _steplen(level)
    return Block(float(t_start), float(length), 0, limiter=limiter)


def begin(state: ParticleState, step: Step, length: float,
          limiter: Limiter = Limiter()) -> Block:
    """A state put on block steps from its time: the bin fields, a full evaluation, every
    particle's step limit with the limiter (:func:`initialise`) and a block of ``length``
    (the driver does the same steps around its restarts and outputs; tests and benchmarks
    that drive :func:`block_substep` themselves start with this)."""
    state.ensure_fields(bin_fields(step))
    step.compute(state)
    initialise(state, step, limiter)
    return start_block(state, state.time, length, limiter)


def open_steps(state: ParticleState, block: Block | None) -> np.ndarray:
    """int8 per particle: 1 for a particle inside its step at the block's tick (its v and u
    at the current time are the predicted ones), 0 for one whose step ends or starts now."""
    if block is None:
        return np.zeros(state.n, dtype=np.int8)
    return (state.tick0 != block.tick).view(np.int8)


@contextmanager
def synchronised(state: ParticleState, block: Block | None):
    """Within it, the state's v and u are every particle's values at the current time (the
    closed value for a particle whose step ends now, the predicted one for the others): for
    the diagnostics. The state's own arrays are put back after."""
    open_ = state.tick0 != block.tick if block is not None else None
    if open_ is None or not open_.any():
        yield state
        return
    vel, u = state.vel, state.u
    state.vel = np.where(open_[:, None], state.vel_pred, vel)
    state.u = np.where(open_, state.u_pred, u)
    try:
        yield state
    finally:
        state.vel, state.u = vel, u


def initialise(state: ParticleState, step: Step, limiter: Limiter = Limiter()) -> None:
    """After the first (full) evaluation of a run on block steps (whose state carried
    BLOCK_FIELDS already): each particle's step limit, with the limiter over its neighbours."""
    state.active[:] = 1
    _new_limits(state, step, np.arange(state.n), limiter)
    if step.cij.shape == (6, state.n) and not np.shares_memory(step.cij, state.cij):
        state.cij[:] = step.cij.T


def _new_limits(state: ParticleState, step: Step, act: np.ndarray, limiter: Limiter) -> None:
    """dt_limit of the active particles (``state.active`` set, ``act`` their 0-based indices):
    their criteria's limit, at most ``limiter.factor`` times the smallest limit among their
    neighbours (an active neighbour's new limit, the others' last), or at most that smallest
    limit where either particle of the pair changes its density by more than
    ``limiter.dlnrho`` over its limit (fortran list_gather_limit: one pass over the active
    particles' lists, none over the others)."""
    if getattr(step, "ranks", None) is not None:    # across ranks: the neighbours' limits
        step.ranks.new_limits(state, act, limiter, _new_limits)    # include the ghosts'
        return
    s = step.search
    if state.has("drhodt"):
        drhodt, dln = state.drhodt, float(limiter.dlnrho)
    else:
        drhodt, dln = state.dt_limit, 0.0        # unread: no pair is strict
    cap = np.empty(state.n)
    _core.list_gather_limit(s.noff, s.nnb, s.nlist, (act + 1).astype(np.int32), state.active,
                            step.dt_part, state.dt_limit, drhodt, state.rho, dln,
                            float(limiter.factor), cap)
    state.dt_limit[act] = np.minimum(step.dt_part[act], cap[act])


def block_substep(state: ParticleState, step: Step, block: Block) -> tuple[ParticleState, ForceReport, float, int]:
    """One substep (see the module doc), in place on ``state`` (the caller copies what it
    must keep: the driver, the block's start); returns the state, the force report, the time
    advanced and the number of active particles. ``block`` advances in place."""
    t_start = time.perf_counter()
    T = block.tick
    new = state          # in place: the driver keeps the block's start for a failure
    new.forces_valid = False
    T1 = int(new.tick1.min())
    if getattr(step, "ranks", None) is not None:      # across ranks: the next end of any step
        T1 = step.ranks.tick_min(T1)
    if T1 <= T:
        raise RuntimeFailure("block steps: a particle's step ends before the current tick")
    dt = float(block.time(T1) - block.time(T))
    # 1.-3. in one pass over the particles (fortran block_drift): the opening kicks of the
    # steps starting now; everyone drifted to the next end of a step, T1; the inactive
    # particles' rho and h drifted with their last drho/dt (GADGET's drift: rho *=
    # exp(drho/dt / rho dt), h *= (rho_old/rho_new)^(1/ndim), c_ij ~ 1/h^2 likewise; the
    # active ones are evaluated afresh below); v and u of everyone predicted to T1 from the
    # middle of its step; active: the steps that end at T1
    d = step.domain
    # continuity density: ln rho by each particle's own kick-drift-kick, as u (in the same
    # pass: a step that opens now takes its rate from the closed rho and drho/dt of its last
    # evaluation, and every particle's rho is its prediction at T1)
    if step.continuity:
        rho_half, rho_rate = new.rho_half, new.rho_rate
    else:
        if block.unused.shape != (2, new.n):
            block.unused = np.zeros((2, new.n))
        rho_half, rho_rate = block.unused
    _core.block_drift(d.ndim, T, T1, block.t_start, block.length, float(TICKS), d.box_lo,
                      d.boxsize, d.periodic, new.tick0, new.tick1, new.pos.T, new.vel.T,
                      new.acc.T, new.u, new.dudt, new.rho, new.drhodt, new.h, new.cij.T,
                      new.vel_pred.T, new.u_pred, new.active, int(step.continuity), rho_half,
                      rho_rate)
    block.tick = T1
    new.time = block.now
    new.step = state.step + 1
    # 4. the partial evaluation (puts the state in tree order)
    t_mid = time.perf_counter()
    t_drift = t_mid - t_start
    # the tree: built at the block's first substep, refitted after (a restart inside the
    # block replays the interrupted run's tree first)
    if T > 0 and step.search.nnode == 0 and block.tree_cost0 > 0.0:
        step.search.restore(new, block.tree_cost0, block.tree_pad)
    report = step.compute(new, predicted=True, partial=True, refit=T > 0)
    block.tree_cost0, block.tree_pad = step.search.tree_cost0, step.search.tree_pad
    t_after = time.perf_counter()
    act = np.flatnonzero(new.active)
    # 5. closing kicks, new limits and levels
    half = 0.5 * (block.time(new.tick1[act]) - block.time(new.tick0[act]))
    new.vel[act] += half[:, None] * new.acc[act]
    new.u[act] += half * new.dudt[act]
    if step.continuity:     # ln rho's closing kick with the new rate (the global KDK's)
        bad = density_step_problem(new, 2.0 * half, act)
        if bad:
            raise RuntimeFailure(f"block steps: {bad}; the time step may be too long")
        new.rho[act] = new.rho_half[act] * np.exp(half * new.drhodt[act] / new.rho[act])
    t_lim = time.perf_counter()
    report.timings["kick"] = t_lim - t_after
    _new_limits(new, step, act, block.limiter)
    want = level_for(new.dt_limit[act], block.length)
    # up (a longer step) only to a level whose steps start at T1: T1 a multiple of its length
    lowest = np.zeros_like(want)
    if T1 < TICKS:
        tz = (T1 & -T1).bit_length() - 1          # T1 = odd * 2^tz: level LEVELS - tz starts here
        lowest[:] = LEVELS - tz
    level = np.maximum(want, lowest)
    new.level[act] = level
    new.tick0[act] = T1
    new.tick1[act] = T1 + _steplen(level) if T1 < TICKS else T1
    block.woken = wake(new, step, block, act) if T1 < TICKS else 0
    t_end = time.perf_counter()
    report.timings["drift"] = t_drift
    report.timings["limiter"] = t_end - t_lim
    block.t_eval += t_after - t_mid
    block.t_book += t_drift + (t_end - t_after)
    return new, report, dt, int(act.size)


def scatter_levels(step: Step, state: ParticleState, act: np.ndarray) -> np.ndarray:
    """For every particle, the lowest level its active neighbours allow it (the largest of
    theirs less two over the active particles' lists; -1 for none)."""
    s = step.search
    need = np.empty(state.n, dtype=np.int32)
    _core.list_scatter_level(s.noff, s.nnb, s.nlist, (act + 1).astype(np.int32), state.level,
                             _LIMIT_LEVELS, need)
    return need


def wake(state: ParticleState, step: Step, block: Block, act: np.ndarray) -> int:
    """The limiter, scattered: inactive neighbours of the active particles on a level more
    than two below theirs get the step of level (theirs - 2), ending at the first tick of
    that level after now; their opening kick and drift are corrected to it. Returns how
    many particles were woken."""
    if getattr(step, "ranks", None) is not None:    # across ranks: the ghosts' needs go home
        need = step.ranks.wake_needs(state, act, scatter_levels)
    else:
        need = scatter_levels(step, state, act)
    T = block.tick
    need[act] = -1            # the active particles' own steps start now: not woken
    woken = np.flatnonzero(need > state.level)
    if woken.size == 0:
        return 0
    k = need[woken].astype(np.int32)
    L = _steplen(k)
    t0 = state.tick0[woken]
    t1_old = state.tick1[woken]
    t1 = t0 + L * ((T - t0) // L + 1)
    t1 = np.minimum(t1, t1_old)
    delta = 0.5 * (block.time(t1) - block.time(t1_old))     # <= 0: the shorter opening kick
    drifted = block.time(T) - block.time(t0)
    dv = delta[:, None] * state.acc[woken]
    state.vel[woken] += dv
    state.u[woken] += delta * state.dudt[woken]
    if step.continuity:      # ln rho's opening kick shortened the same way
        state.rho_half[woken] *= np.exp(delta * state.rho_rate[woken])
    state.pos[woken] = step.domain.wrap(state.pos[woken] + drifted[:, None] * dv)
    state.level[woken] = k
    state.tick1[woken] = t1
    return int(woken.size)
