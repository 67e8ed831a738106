"""Conserved quantities and health figures of a state, and the per-step time series file."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from pysph_iad.core.state import ParticleState

COLUMNS = ("step", "time", "dt", "dt_criterion", "e_kin", "e_int", "e_pot", "e_tot", "px", "py", "pz",
           "lx", "ly", "lz", "com_x", "com_y", "com_z", "nneigh_min", "nneigh_mean",
           "nneigh_max", "iad_fallback", "wall",
           # particles held at a bound (&sph h_max, omega_min, iad_min_neigh): 0 in a normal run
           "h_max_hits", "omega_min_hits", "iad_min_neigh_hits",
           # particles a tabulated EOS held at its table's edge in rho, T, Ye (0 otherwise)
           "eos_clamp_rho", "eos_clamp_temp", "eos_clamp_ye",
           # particles whose h the neighbour-count floor raised (&sph nb_floor), and those the
           # ceiling lowered (&sph nb_ceiling: a hollow blast centre, an edge next to a shell)
           "nb_floor_hits", "nb_ceiling_hits",
           # the work external terms (the braking force) did on the gas since the start,
           # integrated by the driver (trapezoid over each step of Step.energy_rate), and the
           # budget e_tot - e_work that stays constant (both 0 / e_tot with no external term)
           "e_work", "e_budget")
BOUND_COLUMNS = COLUMNS[-10:-2]
WORK_COLUMNS = COLUMNS[-2:]


def conserved(state: ParticleState, open_: np.ndarray | None = None) -> dict[str, float]:
    """The energies, linear and angular momentum and the centre of mass (a diagnostics row),
    in one serial pass (fortran sph_sums: the same for any thread count). ``open_`` (int8 per
    particle, block steps): the particles inside their step count with their predicted v and
    u at the current time (``pysph_iad.timestepping.blocksteps.open_steps``), with no copy of the state."""
    from pysph_iad.core.extension import _core
    if open_ is None:
        open_ = np.zeros(state.n, dtype=np.int8)
    vel_pred = state.vel_pred if state.has("vel_pred") else state.vel
    u_pred = state.u_pred if state.has("u_pred") else state.u
    s = np.empty(13)
    _core.state_sums(state.mass, state.pos.T, state.vel.T, vel_pred.T, state.u, u_pred,
                     state.phi, open_, s)
    e_kin, e_int, e_pot = float(s[0]), float(s[1]), float(s[2])
    com = s[9:12] / s[12]
    return {"e_kin": e_kin, "e_int": e_int, "e_pot": e_pot, "e_tot": e_kin + e_int + e_pot,
            "px": s[3], "py": s[4], "pz": s[5], "lx": s[6], "ly": s[7], "lz": s[8],
            "com_x": com[0], "com_y": com[1], "com_z": com[2]}


def energies(state: ParticleState, open_: np.ndarray | None = None) -> dict[str, float]:
    """E_kin, E_int, E_pot and their sum (what the energy guard checks every step)."""
    c = conserved(state, open_)
    return {k: c[k] for k in ("e_kin", "e_int", "e_pot", "e_tot")}


class SeriesFile:
    """A CSV time series with a fixed header, one row per step (``step`` is the first column);
    on restart, rows after the restart step are dropped so the file reads as one
    uninterrupted run."""

    def __init__(self, path: Path, columns: tuple[str, ...], restart_step: int | None = None) -> None:
        if columns[0] != "step":
            raise ValueError("the first column of a series file must be 'step'")
        self.path = Path(path)
        self.columns = tuple(columns)
        if restart_step is not None and self.path.exists():
            with self.path.open(newline="") as fh:
                rows = [r for r in csv.DictReader(fh) if int(r["step"]) <= restart_step]
            with self.path.open("w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=self.columns, extrasaction="ignore")
                w.writeheader()
                w.writerows(rows)
        else:
            with self.path.open("w", newline="") as fh:
                csv.writer(fh).writerow(self.columns)

    def write_row(self, row: dict[str, object]) -> None:
        with self.path.open("a", newline="") as fh:
            csv.writer(fh).writerow([_fmt(row[c]) for c in self.columns])


class DiagnosticsFile(SeriesFile):
    """diagnostics.csv: the conserved quantities and health figures of every step."""

    def __init__(self, path: Path, restart_step: int | None = None) -> None:
        super().__init__(path, COLUMNS, restart_step)

    def append(self, state: ParticleState, dt: float, criterion: str, n_fallback: int, wall: float,
               bounds: dict[str, int] | None = None, e_work: float = 0.0,
               sums: dict[str, float] | None = None,
               nneigh: tuple[int, float, int] | None = None) -> dict[str, float]:
        """One row; ``sums``: the state's :func:`conserved` figures if the caller has them,
        ``nneigh``: the neighbour counts' (min, mean, max) likewise (a run across ranks has
        both from every rank, the state only its own)."""
        row: dict[str, object] = {"step": state.step, "time": state.time, "dt": dt, "dt_criterion": criterion}
        row.update(sums if sums is not None else conserved(state))
        if nneigh is None:
            nn = state.nneigh
            nneigh = (int(nn.min()), float(nn.mean()), int(nn.max()))
        row.update(nneigh_min=int(nneigh[0]), nneigh_mean=float(nneigh[1]), nneigh_max=int(nneigh[2]),
                   iad_fallback=n_fallback, wall=wall)
        row.update({c: (bounds or {}).get(c, 0) for c in BOUND_COLUMNS})
        row.update(e_work=float(e_work), e_budget=float(row["e_tot"]) - float(e_work))
        self.write_row(row)
        return row  # type: ignore[return-value]


def read_series(path: Path) -> dict[str, np.ndarray]:
    """A series file's columns as float arrays (text columns as string arrays)."""
    with Path(path).open(newline="") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
        names = reader.fieldnames or []
    out: dict[str, np.ndarray] = {}
    for c in names:
        vals = [r[c] for r in rows]
        try:
            out[c] = np.array(vals, dtype=float)
        except ValueError:
            out[c] = np.array(vals)
    return out


def _fmt(v: object) -> str:
    return repr(float(v)) if isinstance(v, (float, np.floating)) else str(v)


def read_diagnostics(path: Path) -> dict[str, np.ndarray]:
    d = read_series(path)
    if "e_pot" not in d:  # files from before self-gravity had no e_pot column
        d["e_pot"] = np.zeros(d["step"].size)
    for c in BOUND_COLUMNS:     # files from before the bounds
        if c not in d:
            d[c] = np.zeros(d["step"].size)
    if "e_work" not in d:       # files from before the external work was integrated
        d["e_work"] = np.zeros(d["step"].size)
        d["e_budget"] = d["e_tot"].copy()
    d["dt_criterion"] = d["dt_criterion"].astype(str)
    return {c: d[c] for c in COLUMNS}
