"""The run loop: set-up or restart, steps, snapshots, diagnostics, progress, final report."""
from __future__ import annotations

import dataclasses
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pysph_iad.config.schema import Config
from pysph_iad.core.errors import PysphError, RuntimeFailure, UnstableRun
from pysph_iad.core.state import ParticleState
from pysph_iad.io.diagnostics import DiagnosticsFile, SeriesFile, conserved
from pysph_iad.io.snapshot import read_snapshot, snapshot_name, write_snapshot
from pysph_iad.physics.eos import CLAMP_KEYS
from pysph_iad.run.edges import check_memory, check_output_dir, remove_stale_temporaries
from pysph_iad.run.stability import EnergyGuard
from pysph_iad.scenes.base import Scene, get_scene, step_for
from pysph_iad.scenes.loader import config_from_text, config_to_namelist_text
from pysph_iad.timestepping import blocksteps
from pysph_iad.timestepping.blocksteps import Block, block_substep, start_block, synchronised
from pysph_iad.timestepping.integrator import kdk_step, unphysical
from pysph_iad.timestepping.step import set_threads


def scene_for(name: str) -> Scene:
    """The registered scene ``name`` (:mod:`pysph_iad.scenes.base`: setup, fields, monitor,
    report, figures)."""
    return get_scene(name)


#: (the name of :func:`scene_for` before scenes were objects; it returns the Scene)
scene_module = scene_for


class SceneMonitor:
    """The scene's own per-step series (``scene_diagnostics.csv``), for scenes that declare
    ``monitor_columns`` (their ``monitor(cfg, state)`` gives the row); a no-op for the others."""

    def __init__(self, cfg: Config, series: SeriesFile | None, fn) -> None:
        self.cfg, self.series, self.fn = cfg, series, fn

    @classmethod
    def open(cls, cfg: Config, outdir: Path, restart_step: int | None = None) -> "SceneMonitor":
        scene = scene_for(cfg.run.scene)
        if not scene.monitor_columns:
            return cls(cfg, None, None)
        cols = ("step", "time") + tuple(scene.monitor_columns)
        series = SeriesFile(outdir / "scene_diagnostics.csv", cols, restart_step)
        first = None
        if restart_step is not None:   # the scene's reference values (Lz0) from the first row
            import csv
            with series.path.open(newline="") as fh:
                first = next(csv.DictReader(fh), None)
        scene.monitor_reset(cfg, first)
        return cls(cfg, series, scene.monitor)

    def append(self, state: ParticleState) -> None:
        if self.series is not None:
            row = {"step": state.step, "time": state.time}
            row.update(self.fn(self.cfg, state))
            self.series.write_row(row)


@dataclass
class RunResult:
    state: ParticleState
    output_dir: Path
    snapshots: list[Path]
    report: dict | None
    steps: int
    wall: float
    #: particle updates (force evaluations of one particle): N per global step, the active
    #: particles' count per substep of the block steps
    updates: int = 0
    #: block steps: wall seconds in the partial evaluations and in the bookkeeping around them
    t_eval: float = 0.0
    t_book: float = 0.0


#: what a restart may change from the snapshot's namelist: the run's length and step limits,
#: the time integration's criteria and the outputs (every other key sets the equations, the
#: method or the scene, which a restart would silently switch: refused unless allowed)
RESTART_MAY_CHANGE = {"run": ("t_end", "max_steps", "dt_floor", "threads"), "timestep": None,
                      "output": None}


def restart_changes(cfg: Config, snapshot_text: str) -> list[str]:
    """'&group key: snapshot value -> namelist value' for every key that differs between the
    snapshot's stored namelist and ``cfg`` outside RESTART_MAY_CHANGE (an unreadable stored
    text: one line saying so)."""
    if not snapshot_text.strip():
        return []
    try:
        old = config_from_text(snapshot_text, "<the snapshot's namelist>")
    except PysphError as exc:
        return [f"the snapshot's stored namelist no longer loads ({exc})"]
    out: list[str] = []
    new_groups, old_groups = cfg.groups(), old.groups()
    for g in sorted(set(new_groups) | set(old_groups)):
        free = RESTART_MAY_CHANGE.get(g, ())
        if free is None:
            continue
        a, b = old_groups.get(g), new_groups.get(g)
        if a is None or b is None:
            out.append(f"&{g}: only in the {'namelist' if a is None else 'snapshot'}")
            continue
        for f in dataclasses.fields(b):
            if f.name in free:
                continue
            va, vb = getattr(a, f.name), getattr(b, f.name)
            if va != vb:
                out.append(f"&{g} {f.name}: {va!r} -> {vb!r}")
    return out


class Run:
    def __init__(self, cfg: Config, output_dir: Path | None = None, quiet: bool = False,
                 check_memory: bool = True, allow_changes: bool = False) -> None:
        self.cfg = cfg
        self.check_memory = check_memory
        self.allow_changes = allow_changes
        self.outdir = Path(output_dir) if output_dir is not None else cfg.output_dir
        self.quiet = quiet
        self.step = step_for(cfg)
        self.scene = scene_for(cfg.run.scene)
        self.snapshots: list[Path] = []
        self.written_step: int | None = None  # step of the newest regular snapshot
        self.criterion = "courant"            # what limits state.dt (stored in snapshots)
        self.namelist_text = cfg.text or config_to_namelist_text(cfg)
        why = blocksteps.unsupported(self.step) if cfg.timestep.individual else ""
        self.individual = cfg.timestep.individual and not why
        self.fallback_note = why
        self.limiter = blocksteps.Limiter.from_config(cfg)
        self.block: Block | None = None      # block steps: the current block (None: synchronised)
        #: block steps: (state, tick) a failure inside the current block writes as the last good
        self.last_good: tuple[ParticleState, int] | None = None
        self.updates = 0
        self._clamp_warned = 0              # the table's clamped count last warned about
        self.t_eval = self.t_book = 0.0     # block steps: evaluation and bookkeeping seconds
        self.guard: EnergyGuard | None = None  # the energy budget check (set when the run starts)

    @property
    def work(self) -> float:
        """The work the external terms (Step.energy_rate: the braking force, an external
        field) did on the gas since the start, by the trapezoid rule over each step: the
        energy guard's integral (in diagnostics' e_work and, as ExternalWork, in every
        snapshot, so that a restart carries it on)."""
        return self.guard.work if self.guard is not None else 0.0

    def log(self, msg: str) -> None:
        if not self.quiet:
            print(msg, flush=True)

    def write(self, state: ParticleState, index: int, name: Path | None = None) -> Path:
        d = self.cfg.domain
        path = name or snapshot_name(self.outdir, self.cfg.output.prefix, index)
        write_snapshot(path, state, ndim=d.ndim, box_lo=d.box_lo, box_hi=d.box_hi, periodic=d.periodic,
                       namelist_text=self.namelist_text,
                       meta={"SnapshotIndex": index, "Scheme": self.cfg.sph.scheme,
                             "Method": self.cfg.sph.method_label, "Scene": self.cfg.run.scene,
                             "DtCriterion": self.criterion,
                             **(self.guard.meta() if self.guard is not None else {}),
                             **(self.block.meta() if self.individual and self.block is not None else {})},
                       turns=getattr(self, "_turns", None))
        self.snapshots.append(Path(path))
        if name is None:
            self.written_step = state.step
        return Path(path)

    def execute(self, restart: Path | None = None, max_steps: int | None = None) -> RunResult:
        cfg = self.cfg
        # the start state first: a missing or broken restart file must not leave an empty
        # output folder behind
        if restart is None and self.check_memory:
            check_memory(cfg)
        from_global = False
        if restart is not None:
            # a snapshot of a global-step run (or an older one) has no bin state: block steps
            # then start afresh from it (a new block at its time) instead of asking for it
            from_global = self.individual and not blocksteps.has_bin_state(restart)
            block_fields = blocksteps.bin_fields(self.step) if self.individual and not from_global else ()
            state, meta = self._read_restart(restart, (*self.step.fields, *self.scene.fields,
                                                         *(f for f in block_fields if f != "active")))
            changes = restart_changes(cfg, meta.namelist_text)
            if changes and not self.allow_changes:
                raise PysphError(
                    f"--restart {restart}: the namelist changes what the snapshot's run computes ("
                    + "; ".join(changes) + "); restart with the namelist it was written with, "
                    "or pass --allow-changes to go on with the new settings")
            if changes:
                self.log(f"restart with changed settings (--allow-changes): {'; '.join(changes)}")
            if state.time >= cfg.run.t_end * (1.0 - 1e-12):
                raise PysphError(f"--restart {restart}: the snapshot is at t = {state.time:.6g}, at "
                                 f"or past &run t_end = {cfg.run.t_end:.6g}: nothing to do, nothing "
                                 "written (raise t_end to go on)")
            if self.check_memory:
                check_memory(cfg, state.n)
        check_output_dir(self.outdir)            # before any work: a clear line, not a traceback
        for stale in remove_stale_temporaries(self.outdir):
            self.log(f"removed {stale.name}, left by a killed snapshot writer")
        if restart is not None:
            snap_index = int(meta.meta.get("SnapshotIndex", 0)) + 1
            self.criterion = str(meta.meta.get("DtCriterion", "courant"))
            if self.individual:
                state.ensure_fields(blocksteps.bin_fields(self.step))
                self.block = Block.from_meta(meta.meta, self.limiter)
                if from_global:
                    if self.step.continuity:   # the integrated rho as the snapshot has it
                        state.vel_pred[:] = state.vel
                        state.u_pred[:] = state.u
                        report = self.step.compute(state, predicted=True)
                    else:
                        report = self.step.compute(state)
                    blocksteps.initialise(state, self.step, self.limiter)
                    state.dt = report.dt
                    self.log(f"{restart.name} has no block-step state (a global-step run): "
                             f"block steps start afresh at t = {state.time:.6g}")
            self.outdir.mkdir(parents=True, exist_ok=True)
            diag, monitor = self._series(state.step)
            self.log(f"restarting from {restart} at step {state.step}, t = {state.time:.6g}")
        else:
            state = self._set_up()
            state.ensure_fields(self.scene.fields)
            if self.individual:
                state.ensure_fields(blocksteps.bin_fields(self.step))
            snap_index = 0
            self.outdir.mkdir(parents=True, exist_ok=True)
            diag, monitor = self._series(None)
        state = self._distribute(state)
        if 2.0 * self._max(state.h) >= 0.5 * np.min([self.step.domain.boxsize[k] for k in range(cfg.domain.ndim)
                                                if self.step.domain.periodic[k]] or [np.inf]):
            raise RuntimeFailure("the initial smoothing length is too large for the periodic box "
                                 "(need 2h < L/2): use more particles or fewer neighbours")
        if self.fallback_note:
            self.log(self.fallback_note)
        self.guard = None

        def start_guard() -> EnergyGuard:
            # after the evaluation that gives phi (a set-up that did not evaluate has none)
            return EnergyGuard.start(cfg.timestep.energy_error_max, state, self.step.energy_rate(state),
                                     meta.meta if restart is not None else None,
                                     sums=self._sums(state))
        t_wall0 = time.perf_counter()
        if not state.forces_valid:
            report = self.step.compute(state)
            if self.individual:
                blocksteps.initialise(state, self.step, self.limiter)
            state.dt = report.dt
            self.criterion = report.dt_criterion
            self.guard = start_guard()
            diag.append(state, state.dt, self.criterion, report.n_fallback, 0.0, _bounds(report),
                        self.work, sums=self._sums(state), nneigh=_nneigh(report))
            self._monitor(monitor, state)
            self.write(state, snap_index)
            snap_index += 1
        if self.guard is None:
            self.guard = start_guard()
        dt_snap = cfg.dt_snap
        t_end = cfg.run.t_end
        limit = max_steps if max_steps is not None else (cfg.run.max_steps or None)
        # output times are k * dt_snap for integer k: counted, not accumulated, so that a
        # restarted run clips its steps to exactly the same times as the uninterrupted one
        k_snap = math.floor(state.time / dt_snap + 1e-9) + 1
        next_snap = k_snap * dt_snap
        steps = 0
        t_start = state.time
        while state.time < t_end * (1 - 1e-12) and (limit is None or steps < limit):
            # dt_floor judges the physical step: a step shortened only to land on an output
            # time (or t_end) may be arbitrarily small without anything being wrong
            state = self._rebalance(state, steps)
            if self.individual:
                state, steps, snap_index, k_snap, next_snap = self._substep(
                    state, diag, monitor, steps, snap_index, k_snap, next_snap, t_wall0, t_start)
                continue
            if not (state.dt >= cfg.run.dt_floor):
                self.fail(state, snap_index, f"the time step {state.dt:.3g} (set by the "
                          f"{self.criterion} criterion) is below dt_floor = {cfg.run.dt_floor:.3g}")
            dt, why = state.dt, self.criterion
            if 0 < cfg.timestep.dt_max < dt:
                dt, why = cfg.timestep.dt_max, "dt_max"
            if next_snap - state.time < dt:
                dt, why = next_snap - state.time, "output"
            if t_end - state.time < dt:
                dt, why = t_end - state.time, "t_end"
            try:
                new, report = kdk_step(state, self.step, dt)
            except RuntimeFailure as exc:
                self.fail(state, snap_index, str(exc))
            bad = self._agree(unphysical(new))
            if bad:
                self.fail(state, snap_index, bad)
            self._eos_clamps(new, report, lambda why: self.fail(state, snap_index, why))
            sums = self._sums(new)
            unstable = self.guard.check(new, self.step.energy_rate(new), dt, sums["e_tot"])
            if unstable:
                self.fail(state, snap_index, unstable, UnstableRun)
            new.dt = report.dt
            state = new
            steps += 1
            self.updates += self._total(state.n)
            self.criterion = report.dt_criterion
            wall = time.perf_counter() - t_wall0
            diag.append(state, dt, why, report.n_fallback, wall, _bounds(report), self.work,
                        sums=sums, nneigh=_nneigh(report))
            self._monitor(monitor, state)
            if state.time >= next_snap * (1 - 1e-12) or state.time >= t_end * (1 - 1e-12):
                self.write(state, snap_index)
                snap_index += 1
                k_snap += 1
                next_snap = k_snap * dt_snap
            if steps % cfg.output.progress_every == 0:
                done = (state.time - t_start) / max(t_end - t_start, 1e-300)
                eta = wall * (1 - done) / done if done > 0 else float("nan")
                self.log(f"step {state.step:6d}  t = {state.time:.5g} / {t_end:.4g}  dt = {dt:.3e} "
                         f"({why})  wall {duration(wall)}  ETA {duration(eta)}  "
                         f"nb {report.nneigh_mean:.1f}  IAD fall-backs {report.n_fallback}")
        wall = time.perf_counter() - t_wall0
        if self.written_step != state.step:  # stopped off an output time (max_steps)
            self.write(state, snap_index)
        self.log(f"done: {steps} steps, t = {state.time:.6g}, {duration(wall).strip()} wall, "
                 f"output in {self.outdir}")
        result = self._finish(state, t_end)
        if self.block is not None:
            self.t_eval += self.block.t_eval
            self.t_book += self.block.t_book
            self.block.t_eval = self.block.t_book = 0.0
        return RunResult(state, self.outdir, self.snapshots, result, steps, wall, self.updates,
                         self.t_eval, self.t_book)

    def _finish(self, state: ParticleState, t_end: float) -> dict | None:
        """The scene's report (at t_end) and the run's figures."""
        cfg = self.cfg
        result = None
        if state.time >= t_end * (1 - 1e-9):
            result = self.scene.report(cfg, state, self.outdir)
        if cfg.output.plots:
            from pysph_iad.analysis.plots import plot_run
            for png in [*plot_run(self.outdir, cfg, state),
                        *self.scene.figures(cfg, state, self.outdir)]:
                self.log(f"plot: {png}")
        return result

    # --- what a run across ranks does otherwise (pysph_iad.run.distributed) -----------------
    def _set_up(self) -> ParticleState:
        return self.scene.setup(self.cfg, self.outdir)

    def _read_restart(self, restart: Path, fields: tuple[str, ...]):
        return read_snapshot(restart, fields)

    def _distribute(self, state: ParticleState) -> ParticleState:
        return state

    def _series(self, restart_step: int | None):
        diag = DiagnosticsFile(self.outdir / "diagnostics.csv", restart_step=restart_step)
        return diag, SceneMonitor.open(self.cfg, self.outdir, restart_step=restart_step)

    def _monitor(self, monitor: SceneMonitor, state: ParticleState) -> None:
        monitor.append(state)

    def _sums(self, state: ParticleState, open_=None) -> dict[str, float]:
        return conserved(state, open_)

    def _agree(self, bad: str) -> str:
        return bad

    def _max(self, values: np.ndarray) -> float:
        return float(values.max())

    def _total(self, n: int) -> int:
        return n

    def _min(self, value: float) -> float:
        return value

    def _rebalance(self, state: ParticleState, steps: int) -> ParticleState:
        return state

    def _substep(self, state, diag, monitor, steps, snap_index, k_snap, next_snap, t_wall0, t_start):
        """One substep of the block steps (:mod:`pysph_iad.timestepping.blocksteps`); a new block starts
        where the last one ended, as long as dt_max allows and up to the next output time."""
        cfg = self.cfg
        t_end = cfg.run.t_end
        if self.block is None or self.block.done:
            length, why = next_snap - state.time, "output"
            if t_end - state.time < length:
                length, why = t_end - state.time, "t_end"
            if 0 < cfg.timestep.dt_max < length:
                length, why = cfg.timestep.dt_max, "dt_max"
            if self.block is not None:
                self.t_eval += self.block.t_eval
                self.t_book += self.block.t_book
            self.block = start_block(state, state.time, length, self.limiter)
            self.last_good = None
        block = self.block
        if self.last_good is None:
            # the state a failure inside this block leaves behind: its start (or where a
            # restart entered it), copied once per block; the substeps then work in place
            self.last_good = (state.copy(), block.tick)
        good, good_tick = self.last_good

        def fail(why: str, kind: type[RuntimeFailure] = RuntimeFailure) -> None:
            block.tick = good_tick
            self.fail(good, snap_index, why, kind)
        try:
            new, report, dt, nact = block_substep(state, self.step, block)
        except RuntimeFailure as exc:
            fail(str(exc))
        bad = self._agree(unphysical(new))
        if bad:
            fail(bad)
        self._eos_clamps(new, report, fail)
        # the conserved quantities once, with the particles inside their steps counted at
        # their predicted v and u (blocksteps.open_steps; no copy of the state)
        open_ = blocksteps.open_steps(new, block)
        sums = self._sums(new, open_)
        unstable = self.guard.check(new, self._power(new, block), dt, sums["e_tot"])
        if unstable:
            fail(unstable, UnstableRun)
        dt_min = self._min(float(np.min(new.dt_limit[new.active != 0])) if nact else np.inf)
        nact = self._total(nact)        # (every rank's: a run across ranks)
        if nact == 0:
            dt_min = dt
        if not (dt_min >= cfg.run.dt_floor):
            fail(f"the time step {dt_min:.3g} (set by the {report.dt_criterion} "
                 f"criterion) is below dt_floor = {cfg.run.dt_floor:.3g}")
        if block.done:
            new.time = block.t_start + block.length
        new.dt = dt
        state = new
        steps += 1
        self.criterion = report.dt_criterion
        self.updates += nact
        wall = time.perf_counter() - t_wall0
        diag.append(state, dt, f"block:{nact}", report.n_fallback, wall, _bounds(report), self.work,
                    sums=sums, nneigh=_nneigh(report))
        self._monitor(monitor, state)
        if block.done and (state.time >= next_snap * (1 - 1e-12) or state.time >= t_end * (1 - 1e-12)):
            self.write(state, snap_index)
            snap_index += 1
            k_snap += 1
            next_snap = k_snap * cfg.dt_snap
        if steps % cfg.output.progress_every == 0:
            done = (state.time - t_start) / max(t_end - t_start, 1e-300)
            eta = wall * (1 - done) / done if done > 0 else float("nan")
            self.log(f"step {state.step:6d}  t = {state.time:.5g} / {t_end:.4g}  dt = {dt:.3e} "
                     f"(active {nact} of {self._total(state.n)})  wall {duration(wall)}  ETA {duration(eta)}  "
                     f"nb {report.nneigh_mean:.1f}  IAD fall-backs {report.n_fallback}")
        return state, steps, snap_index, k_snap, next_snap

    def _power(self, state: ParticleState, block: Block) -> float:
        """The external terms' power in the synchronised state (0 with none: no copy)."""
        if not self.step.has_energy_rate:
            return 0.0
        with synchronised(state, block) as now:
            return self.step.energy_rate(now)

    def _eos_clamps(self, state: ParticleState, report, fail) -> None:
        """The EOS table's clamping (``report``'s counts per axis): a warning line on stderr
        when it starts and each time the count doubles, with the worst excursion beyond the
        table in rho and Ye; ``fail(why)`` past &eos clamp_max_fraction of the particles."""
        counts = {k: int(getattr(report, k, 0)) for k in CLAMP_KEYS}
        worst = max(counts.values())
        if worst == 0:
            return
        table = self.step.eos.table
        parts = []
        if counts["eos_clamp_rho"]:
            text = f"rho {counts['eos_clamp_rho']}"
            if table is not None:
                lr = np.log10(state.rho)
                over = max(float(lr.max() - table.logrho.max()), float(table.logrho.min() - lr.min()), 0.0)
                text += (f" (worst {over:.3g} dex beyond the table's log10 rho "
                         f"{table.logrho.min():.3g} .. {table.logrho.max():.3g})")
            parts.append(text)
        if counts["eos_clamp_temp"]:
            parts.append(f"T {counts['eos_clamp_temp']} (u beyond the table's energies at their rho, Ye)")
        if counts["eos_clamp_ye"]:
            text = f"Ye {counts['eos_clamp_ye']}"
            if table is not None and state.has("ye"):
                over = max(float(state.ye.max() - table.ye.max()), float(table.ye.min() - state.ye.min()), 0.0)
                text += f" (worst {over:.3g} beyond Ye {table.ye.min():.3g} .. {table.ye.max():.3g})"
            parts.append(text)
        what = f"the EOS table clamps {worst} of {state.n} particles to its edge at t = {state.time:.6g}: " \
            + "; ".join(parts)
        limit = self.cfg.eos.clamp_max_fraction
        if worst > limit * state.n:
            fail(f"{what}: more than &eos clamp_max_fraction = {limit:g} of the particles; the states "
                 f"have left the table (a wider table, or another set-up)")
        if worst >= 2 * self._clamp_warned:
            self._clamp_warned = worst
            print(f"pysph_iad: warning: {what}", file=sys.stderr, flush=True)

    def fail(self, state: ParticleState, index: int, why: str,
             kind: type[RuntimeFailure] = RuntimeFailure) -> None:
        path = self.outdir / f"{self.cfg.output.prefix}_last_good.hdf5"
        # SnapshotIndex is that of the newest regular snapshot, so that a restart from this
        # file carries on the numbering without a gap
        self.write(state, max(index - 1, 0), path)
        raise kind(f"run stopped: step {state.step + 1} (from t = {state.time:.6g}) failed: "
                             f"{why}. The last good state (step {state.step}) is in {path}; "
                             f"to go on from it once the cause is fixed, run with --restart {path}")


def _nneigh(report) -> tuple[int, float, int]:
    return (report.nneigh_min, report.nneigh_mean, report.nneigh_max)


def _bounds(report) -> dict[str, int]:
    return {k: getattr(report, k, 0) for k in ("h_max_hits", "omega_min_hits", "iad_min_neigh_hits",
                                              "eos_clamp_rho", "eos_clamp_temp", "eos_clamp_ye",
                                              "nb_floor_hits", "nb_ceiling_hits")}


def duration(seconds: float) -> str:
    """A wall-clock span for the progress line: '12.3 s', '4 min 05 s', '2 h 07 min'."""
    if not math.isfinite(seconds):
        return "    ? s"
    if seconds < 60:
        return f"{seconds:5.1f} s"
    if seconds < 3600:
        m, s = divmod(int(round(seconds)), 60)
        return f"{m} min {s:02d} s"
    h, m = divmod(int(round(seconds)) // 60, 60)
    return f"{h} h {m:02d} min"


def run(cfg: Config, output_dir: Path | None = None, restart: Path | None = None,
        threads: int | None = None, quiet: bool = False, max_steps: int | None = None,
        check_memory: bool = True, allow_changes: bool = False) -> RunResult:
    """One run; across MPI ranks when ``mpirun`` started more than one
    (:mod:`pysph_iad.run.distributed`)."""
    from pysph_iad.parallel.comm import world
    w = world()
    nthreads = threads if threads is not None else cfg.run.threads
    if w.size > 1:
        from pysph_iad.run.distributed import DistributedRun, threads_per_rank
        nthreads = threads_per_rank(nthreads)
        set_threads(nthreads)
        return DistributedRun(cfg, w, output_dir, quiet, check_memory,
                              allow_changes).execute(restart, max_steps)
    set_threads(nthreads)
    return Run(cfg, output_dir, quiet, check_memory, allow_changes).execute(restart, max_steps)


def main_run(cfg: Config, **kw) -> int:
    try:
        run(cfg, **kw)
    except PysphError as exc:
        print(f"pysph_iad: error: {exc}", file=sys.stderr)
        return 1
    return 0
