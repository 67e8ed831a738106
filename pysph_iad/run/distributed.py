"""A run across MPI ranks: the same run loop (:class:`pysph_iad.run.driver.Run`), each rank
holding the particles of its stretch of the Peano-Hilbert curve.

What changes, and where (nothing below this layer knows of ranks but
:mod:`pysph_iad.parallel`, and the step only of a hook that refreshes its ghosts):

* **the step** (:class:`DistributedStep`): every evaluation attaches the ghosts (the other ranks'
  particles within reach of this rank's, every field they carry), evaluates the rank's own
  particles as a partial evaluation (``state.active``), and refreshes the ghosts at the
  solver's phase seams: h, rho, Omega (and the volumes, the kernel-sum density) after the h
  solve; the IAD coefficients after the IAD pass; the accelerations before the terms'
  ``finish`` when the viscosity switch reads them. The reach is the lists' 2 SLACK h times a
  margin (``HALO_MARGIN``) for the h solve's growth; a solve that grows some h past it is
  evaluated again with a wider one (the same on every rank). The time step is the minimum
  over the ranks; the counts of the report are summed.
* **the decomposition**: rank 0 sets the scene up (or reads the restart) and deals the
  particles out along the curve; the cut is placed again, by each rank's particles' neighbour
  counts, whenever the measured work per rank (wall seconds of the evaluation) is imbalanced
  past ``REBALANCE_THRESHOLD`` (checked every ``REBALANCE_EVERY`` steps), and particles migrate
  with every field.
* **outputs**: the conserved sums, the external power and the bounds' counts are reduced;
  snapshots are written in turn into the one file (``write_snapshot``'s ``turns``: the
  one-rank file, which the readers and a restart on any rank count open as before); the
  scene's monitor and report read the state gathered on rank 0; rank 0 prints and writes the
  csv files.
* **failures**: a failure on any rank stops every rank with its message
  (:meth:`pysph_iad.parallel.comm.MPIWorld.sync`), after the last good state is written.
* **self-gravity**: the tree part through the locally essential tree
  (:mod:`pysph_iad.parallel.gravity`), the softening correction with its zeta refreshed on the
  ghosts.
* **block time steps**: the substep's evaluation takes the ghosts the active particles'
  pairs reach; the next tick and the limiter's gathered and scattered parts cross the ranks
  (``Step.ranks``: :meth:`DistributedStep.tick_min`, ``new_limits``, ``wake_needs``). With the
  solved halo (the softening correction's) they fall back to global steps, said.
"""
from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

from pysph_iad.core.errors import PysphError, RuntimeFailure
from pysph_iad.core.state import ParticleState
from pysph_iad.geometry.neighbours import SLACK
from pysph_iad.io.diagnostics import conserved
from pysph_iad.parallel.comm import RankFailure, Serial
from pysph_iad.parallel.decompose import REBALANCE_THRESHOLD
from pysph_iad.parallel.gravity import DistributedGravity
from pysph_iad.parallel.halo import Halo, gather_to_root, rebalance, scatter_from_root, work_imbalance
from pysph_iad.run.driver import Run
from pysph_iad.timestepping.step import ForceReport, Step

#: the ghosts' reach over the lists' 2 SLACK h: room for the h solve to grow any h by 15%
#: before the evaluation must be repeated with a wider halo (which it is, on every rank)
HALO_MARGIN = 1.15
#: how often (steps) the run measures the ranks' work and cuts the curve again if needed
REBALANCE_EVERY = 8

_GEOMETRY = ("h", "rho", "omega", "rho_sum", "nneigh", "volume", "volume_x", "iad_fallback")


class _Regrow(Exception):
    """Some rank's h grew past the halo's margin: evaluate again with a wider one."""


class DistributedStep:
    """A :class:`Step` whose evaluations span the ranks (the module doc); every other
    attribute is the step's own."""

    def __init__(self, step: Step, w: Serial) -> None:
        if step.term("gravity") is not None:     # its tree part through the LET
            step = step.with_terms([DistributedGravity.from_term(t, w) if t.name == "gravity" else t
                                    for t in step.terms])
        self.inner, self.w = step, w
        self.halo = Halo(w)
        self.margin = HALO_MARGIN
        self.retries = 0
        self.last_work = 0.0       # this rank's seconds of work in its last evaluation (its wall
        #                            there less what it spent in the exchanges and waiting)
        self.t_comm = 0.0          # seconds in the exchanges (and waiting at them) since the start
        self.t_eval = 0.0          # seconds in the evaluations since the start
        self.t_comm_eval = 0.0     # of t_comm, the seconds inside the evaluations
        self.evaluations = 0
        self.ghosts = 0            # ghosts attached, summed over the evaluations
        self.bytes = 0             # bytes this rank sent, summed over the evaluations
        self.work_imbalance: list[float] = []    # measured at each rebalance check
        self.rebalances = 0
        self.work_since = 0.0      # this rank's work since the last rebalance check
        self._h0 = np.zeros(0)
        self.full: ParticleState | None = None   # the last evaluation's own + ghost particles
        self.own_rows = np.zeros(0, dtype=np.int64)  # the state's rows in it (state row i)
        step.halo_hook = self
        self.ranks = self          # what the block steps ask of the other ranks (below)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    # --- the hook the step calls at its seams ---------------------------------------------
    def _sync(self, payload: Any = None) -> list[Any]:
        t0 = time.perf_counter()
        out = self.w.sync("", payload)
        self.t_comm += time.perf_counter() - t0
        return out

    def refresh(self, state: ParticleState, names) -> None:
        names = tuple(n for n in names if state.has(n))
        self._sync()
        t0 = time.perf_counter()
        self.halo.refresh(state, names)
        self.t_comm += time.perf_counter() - t0

    def refresh_array(self, state: ParticleState, values: np.ndarray) -> None:
        self._sync()
        t0 = time.perf_counter()
        self.halo.refresh_array(state, values)
        self.t_comm += time.perf_counter() - t0

    def _own(self, state: ParticleState) -> np.ndarray:
        return state.halo_slot < self.halo.nlocal

    def geometry(self, state: ParticleState, hratio: float) -> float:
        loc = state.active == 1        # (the rank's particles solved in this evaluation)
        grow = float(np.max(state.h[loc] / self._h0[state.halo_slot[loc]])) if loc.any() else 1.0
        got = self._sync((hratio, grow))
        if max(g for _, g in got) > self.margin:
            raise _Regrow()
        self.refresh(state, _GEOMETRY)
        return max(r for r, _ in got)

    def any_rank(self, flag: bool) -> bool:
        """Whether ``flag`` holds on any rank (a decision every rank must take alike)."""
        return any(self._sync(bool(flag)))

    def coefficients(self, state: ParticleState) -> None:
        self.refresh(state, ("cij",))

    def accelerations(self, state: ParticleState) -> None:
        hydro = self.inner.term("hydro")
        ghost = ~self._own(state)
        if hydro is not None and getattr(hydro, "switched", False):
            self.refresh(state, ("acc",))
            state.alpha_loc[ghost] = 0.0     # finish sets the own particles' (below: dt)
        # the ghosts' rows of the step limit must not be below their owners' values: their
        # viscous signal is the owner's to count (the per-particle criterion reads mumax)
        if hydro is not None and getattr(hydro, "mumax", np.zeros(0)).shape == (state.n,):
            hydro.mumax[ghost] = 0.0

    # --- the evaluation ---------------------------------------------------------------------
    def compute(self, state: ParticleState, predicted: bool = False, partial: bool = False,
                refit: bool = False) -> ForceReport:
        t_start = time.perf_counter()
        comm0 = self.t_comm
        self._sync()          # a rank that failed before its evaluation says so here
        d = self.inner.domain
        # fields new to the state start as the step starts them (alpha at alpha_min, the EOS's
        # own): here, on the rank's particles, before the ghosts carry them
        inner = self.inner
        new_eos = tuple(f for f in inner.eos.fields if not state.has(f))
        new_terms = tuple(f for f in inner.fields if not state.has(f))
        state.ensure_fields(tuple(inner.fields) + ("walk_count",))
        inner.eos.initialise(state, new_eos)
        for term in inner.terms:
            term.initialise(state, new_terms)
        carried = set(state.field_names)
        while True:        # (the evaluation works on the attached copy: state is untouched)
            t0 = time.perf_counter()
            reach = (2.0 * SLACK * self.margin) * state.h
            # block steps: the ghosts the active particles' pairs reach (they alone are summed
            # this substep, and the limiter reads their lists alone)
            full = self.halo.attach(state, reach, d.boxsize, d.periodic, d.ndim,
                                    need=(state.active != 0) if partial else None)
            self.t_comm += time.perf_counter() - t0
            full.ensure_fields(("cij",))     # the ghosts read their owners' IAD coefficients
            if partial:         # block steps: the rank's active particles (block_drift's flags)
                full.active[:state.n] = state.active
            self._h0 = full.h.copy()
            self.inner.search.seed_counts(full.walk_count)
            try:
                report = self.inner.compute(full, predicted=predicted, partial=True, sort=True)
            except _Regrow:
                self.margin *= 1.5
                self.retries += 1
                continue
            except RankFailure:
                raise
            except RuntimeFailure as exc:     # said at the next collective point every rank meets
                self.w.sync(str(exc))
                raise
            except Exception as exc:          # (a bug: its type said too)
                self.w.sync(f"{type(exc).__name__}: {exc}")
                raise
            self._sync()
            break
        s = self.inner.search
        if s.walk_counts.shape == (full.n,):
            full.walk_count[:] = s.walk_counts      # (the tree's order: the state's)
        loc = self._own(full)
        self.full, self.own_rows = full, np.flatnonzero(loc)
        for name in full.field_names:
            if name == "halo_slot" or (name in ("cij", "active") and name not in carried):
                continue
            if not state.has(name):
                state.ensure_fields((name,))
            setattr(state, name, getattr(full, name)[loc])
        state.forces_valid = True
        out = self._report(state, report)
        wall = time.perf_counter() - t_start
        self.last_work = wall - (self.t_comm - comm0)
        self.work_since += self.last_work
        self.t_comm_eval += self.t_comm - comm0
        self.t_eval += wall
        self.evaluations += 1
        self.ghosts += self.halo.nghost
        grav = self.inner.term("gravity")
        self.bytes += self.halo.bytes_sent + int(getattr(grav, "bytes_sent", 0))
        return out

    def _report(self, state: ParticleState, r: ForceReport) -> ForceReport:
        """The evaluation's report over every rank: dt the smallest (with its criterion),
        the counts summed, the neighbour counts of every rank's own particles."""
        nn = state.nneigh
        hits = self.inner.bound_hits(state)     # h and Omega at their bounds: the own particles
        mine = (r.dt, r.dt_criterion, int(nn.min()) if state.n else 1 << 30,
                int(nn.max()) if state.n else 0, float(nn.sum()), state.n,
                np.array([r.n_fallback, r.pairs, hits["h_max_hits"], hits["omega_min_hits"],
                          r.iad_min_neigh_hits, r.nb_floor_hits, r.nb_ceiling_hits,
                          r.eos_clamp_rho, r.eos_clamp_temp, r.eos_clamp_ye], dtype=np.int64))
        got = self._sync(mine)
        best = min(got, key=lambda g: g[0])
        counts = np.sum([g[6] for g in got], axis=0)
        ntot = sum(g[5] for g in got)
        return ForceReport(dt=best[0], dt_criterion=best[1], n_fallback=int(counts[0]),
                           nneigh_min=min(g[2] for g in got), nneigh_max=max(g[3] for g in got),
                           nneigh_mean=sum(g[4] for g in got) / max(ntot, 1), pairs=int(counts[1]),
                           timings=r.timings, h_max_hits=int(counts[2]),
                           omega_min_hits=int(counts[3]), iad_min_neigh_hits=int(counts[4]),
                           nb_floor_hits=int(counts[5]), nb_ceiling_hits=int(counts[6]),
                           eos_clamp_rho=int(counts[7]), eos_clamp_temp=int(counts[8]),
                           eos_clamp_ye=int(counts[9]))

    # --- what the block steps ask of the other ranks (blocksteps: step.ranks) ----------------
    def tick_min(self, tick: int) -> int:
        """The next end of a step on any rank."""
        return int(self.w.allreduce(int(tick), "min"))

    def new_limits(self, state: ParticleState, act: np.ndarray, limiter, fn) -> None:
        """The limiter, gathered (``fn``: blocksteps' own, run on the last evaluation's own and
        ghost particles): every rank's new limits, levels and flags reach the ghosts first."""
        full, rows = self.full, self.own_rows
        names = [k for k in ("dt_limit", "active", "rho", "drhodt") if state.has(k)]
        for k in names:
            getattr(full, k)[rows] = getattr(state, k)
        dt_part = self.inner.dt_part
        self.refresh(full, names)
        self.refresh_array(full, dt_part)
        fn(full, self.inner, rows[act], limiter)
        state.dt_limit[act] = full.dt_limit[rows[act]]

    def wake_needs(self, state: ParticleState, act: np.ndarray, fn) -> np.ndarray:
        """The limiter, scattered: the lowest level the active particles of every rank allow
        each of this rank's particles (``fn``: blocksteps.scatter_levels on the own and ghost
        particles; a ghost's need goes back to its owner, which keeps the largest)."""
        full, rows = self.full, self.own_rows
        full.level[rows] = state.level
        self.refresh(full, ("level",))
        need = fn(self.inner, full, rows[act])
        self._sync()
        by_slot = self.halo.reverse_max(full, need)
        return by_slot[full.halo_slot[rows]]

    def energy_rate(self, state: ParticleState) -> float:
        return float(self.w.allreduce(float(self.inner.energy_rate(state))))

    # --- the run's collective helpers ------------------------------------------------------
    def sums(self, state: ParticleState, open_=None) -> dict[str, float]:
        """:func:`conserved` over every rank (sums of the per-rank sums; the centre of mass
        from the summed mass moments)."""
        c = conserved(state, open_)
        m = float(state.mass.sum())
        com = np.array([c["com_x"], c["com_y"], c["com_z"]]) * m
        keys = ("e_kin", "e_int", "e_pot", "px", "py", "pz", "lx", "ly", "lz")
        vec = np.array([c[k] for k in keys] + list(com) + [m])
        tot = self.w.allreduce(vec, "sum")
        out = {k: float(v) for k, v in zip(keys, tot[:9])}
        out["e_tot"] = out["e_kin"] + out["e_int"] + out["e_pot"]
        mtot = tot[12] if tot[12] > 0 else 1.0
        out.update(com_x=float(tot[9] / mtot), com_y=float(tot[10] / mtot), com_z=float(tot[11] / mtot))
        return out

    def rebalance(self, state: ParticleState, steps: int) -> ParticleState:
        """Every REBALANCE_EVERY steps: cut the curve again if the ranks' measured work is
        imbalanced past REBALANCE_THRESHOLD (particles migrate with every field)."""
        if steps % REBALANCE_EVERY:
            return state
        imb = work_imbalance(self.w, self.work_since)     # over the steps since the last check
        self.work_since = 0.0
        self.work_imbalance.append(imb)
        if imb <= REBALANCE_THRESHOLD:
            return state
        self.rebalances += 1
        work = state.nneigh.astype(np.float64) + 1.0
        if state.has("level"):      # block steps: a particle's pairs are summed 2^level times a block
            work *= np.exp2(state.level.astype(np.float64))
        return rebalance(self.w, state, work, self.inner.domain)


class _Quiet:
    """The csv writers of the ranks other than 0: they write nothing."""

    def append(self, *args: Any, **kw: Any) -> None:
        return None

    def write_row(self, *args: Any, **kw: Any) -> None:
        return None


class DistributedRun(Run):
    """:class:`Run` across the ranks of ``w`` (the module doc): the same loop, its collective
    points filled in."""

    def __init__(self, cfg, w: Serial, output_dir=None, quiet: bool = False,
                 check_memory: bool = True, allow_changes: bool = False) -> None:
        super().__init__(cfg, output_dir, quiet or w.rank != 0, check_memory, allow_changes)
        self.w = w
        if self.individual and self.step.halo:
            self.individual = False
            self.fallback_note = (f"block time steps with the solved halo (&timestep halo; the "
                                  f"softening correction's) across MPI ranks are not implemented "
                                  f"yet: the {w.size} ranks run on global steps")
        grav = self.step.term("gravity")
        if grav is not None and getattr(grav, "shared_tree", False):
            note = ("&gravity tree = 'shared' is not used across MPI ranks: the gravity walks its "
                    "own octree over each rank's particles and those the other ranks send")
            self.fallback_note = f"{self.fallback_note}; {note}" if self.fallback_note else note
        self.step = DistributedStep(self.step, w)

    def _enough(self, n: int | None) -> None:
        if n is not None and n < self.w.size:
            raise PysphError(f"{self.w.size} MPI ranks for {n} particles: each rank needs at "
                             f"least one particle (run on at most {n} ranks)")

    def execute(self, restart=None, max_steps=None):
        from pysph_iad.run.edges import particle_number
        if restart is None:       # before any work, where the namelist says N
            self._enough(particle_number(self.cfg))
        result = super().execute(restart, max_steps)
        self.rank_report(result)
        return result

    def rank_report(self, result) -> dict:
        """Per-rank figures of the run (rank 0 prints them and writes ``ranks.json`` in the
        output folder): evaluations' seconds, the exchanges' share, the measured imbalance,
        ghosts and bytes per evaluation."""
        st = self.step
        ev = max(st.evaluations, 1)
        mine = {"rank": self.w.rank, "particles": result.state.n, "t_eval": st.t_eval,
                "t_comm": st.t_comm, "t_comm_eval": st.t_comm_eval,
                "ghosts_per_eval": st.ghosts / ev,
                "bytes_per_eval": st.bytes / ev, "evaluations": st.evaluations}
        grav = st.inner.term("gravity")
        if grav is not None:        # the last evaluation's locally essential tree
            mine.update(let_cells=grav.n_cells, let_particles=grav.n_particles,
                        let_bytes=grav.bytes_sent)
        ranks = self.w.allgather(mine)
        # the exchanges outside the evaluations (the block steps' limiter) count in both terms
        work = np.array([r["t_eval"] - r["t_comm_eval"] for r in ranks])
        span = [r["t_eval"] + r["t_comm"] - r["t_comm_eval"] for r in ranks]
        out = {"ranks": ranks, "nranks": self.w.size, "steps": result.steps, "wall": result.wall,
               "comm_share_max": max(r["t_comm"] / s for r, s in zip(ranks, span) if s > 0),
               "imbalance": float(work.max() / work.mean() - 1.0) if work.mean() > 0 else 0.0,
               "rebalances": st.rebalances, "halo_retries": st.retries,
               "imbalance_checks": st.work_imbalance}
        if self.w.rank == 0:
            import json
            (self.outdir / "ranks.json").write_text(json.dumps(out, indent=1) + "\n")
            self.log(f"ranks: {self.w.size}; exchanges {100 * out['comm_share_max']:.1f}% of the "
                     f"evaluations' and limiter's wall (the largest rank's share); work imbalance "
                     f"{100 * out['imbalance']:.1f}%; ghosts per rank "
                     f"{np.mean([r['ghosts_per_eval'] for r in ranks]):.0f}; "
                     f"{np.mean([r['bytes_per_eval'] for r in ranks]) / 1e6:.2f} MB sent per rank "
                     f"per evaluation; {st.rebalances} rebalances")
        return out

    # --- the start ---------------------------------------------------------------------
    def _from_root(self, make) -> Any:
        """``make()`` on rank 0; its failure raised on every rank (no rank left waiting)."""
        err, out = "", None
        if self.w.rank == 0:
            try:
                out = make()
            except PysphError as exc:
                err = str(exc)
        err = self.w.bcast(err)
        if err:
            raise PysphError(err)
        return out

    def _empty_like(self, state: ParticleState | None) -> ParticleState:
        like = self.w.bcast(None if state is None else
                            (state.subset(np.zeros(0, dtype=np.int64)).arrays(),
                             (state.time, state.step, state.dt, state.forces_valid)))
        if self.w.rank == 0:
            return state
        arrays, (t, k, dt, fv) = like
        return ParticleState(time=t, step=k, dt=dt, forces_valid=fv, **arrays)

    def _set_up(self) -> ParticleState:
        return self._empty_like(self._from_root(super()._set_up))

    def _read_restart(self, restart, fields):
        got = self._from_root(lambda: super(DistributedRun, self)._read_restart(restart, fields))
        meta = self.w.bcast(got[1] if got is not None else None)
        return self._empty_like(got[0] if got is not None else None), meta

    def _distribute(self, state: ParticleState) -> ParticleState:
        w = self.w
        n = w.bcast(state.n)
        self._enough(n)        # (a restart's, or a scene that counts only at its set-up)
        local = scatter_from_root(w, state, self.step.inner.domain)
        counts = w.allgather(local.n)
        self.log(f"{w.size} MPI ranks: {n} particles cut along the Peano-Hilbert curve, "
                 f"{min(counts)} to {max(counts)} per rank")
        return local

    # --- the outputs -------------------------------------------------------------------
    def _series(self, restart_step):
        if self.w.rank == 0:
            return super()._series(restart_step)
        return _Quiet(), _Quiet()

    def _monitor(self, monitor, state: ParticleState) -> None:
        if not self.scene.monitor_columns:
            return
        full = gather_to_root(self.w, state)
        if self.w.rank == 0:
            monitor.append(full)

    def write(self, state: ParticleState, index: int, name=None):
        """Every rank's particles into the one file, written in turn (``write_snapshot``'s
        ``turns``): rank 0 the header and the datasets' shape, each rank its rows."""
        self._turns = self.w
        try:
            return super().write(state, index, name)
        finally:
            self._turns = None

    def _finish(self, state: ParticleState, t_end: float):
        full = gather_to_root(self.w, state)
        result = super()._finish(full, t_end) if self.w.rank == 0 else None
        return self.w.bcast(result)

    # --- the collective figures ----------------------------------------------------------
    def _sums(self, state: ParticleState, open_=None):
        return self.step.sums(state, open_)

    def _agree(self, bad: str) -> str:
        try:
            got = self.w.sync("", bad)
        except RankFailure as exc:
            return str(exc)
        return next((f"rank {r}: {b}" for r, b in enumerate(got) if b), "")

    def _max(self, values: np.ndarray) -> float:
        return float(self.w.allreduce(float(values.max()) if values.size else -np.inf, "max"))

    def _total(self, n: int) -> int:
        return int(self.w.allreduce(int(n)))

    def _min(self, value: float) -> float:
        return float(self.w.allreduce(float(value), "min"))

    def _rebalance(self, state: ParticleState, steps: int) -> ParticleState:
        return self.step.rebalance(state, steps)

    def fail(self, state, index, why, kind=RuntimeFailure):
        exc = sys.exc_info()[1]
        if isinstance(exc, RuntimeFailure) and not isinstance(exc, RankFailure):
            try:                    # a failure of this rank alone: every rank hears of it
                self.w.sync(why)
            except RankFailure as got:
                why = str(got)
        super().fail(state, index, why, kind)


def threads_per_rank(threads: int) -> int:
    """The OpenMP threads of each rank: as asked (``--threads``, &run threads, OMP_NUM_THREADS),
    else the node's cores shared among the ranks the launcher put on it (Open MPI's
    OMPI_COMM_WORLD_LOCAL_SIZE), so that R ranks on a node do not start R x cores threads."""
    import os
    if threads or os.environ.get("OMP_NUM_THREADS"):
        return threads
    local = os.environ.get("OMPI_COMM_WORLD_LOCAL_SIZE") or os.environ.get("MPI_LOCALNRANKS") or "1"
    return max(1, (os.cpu_count() or 1) // max(1, int(local) if local.isdigit() else 1))
