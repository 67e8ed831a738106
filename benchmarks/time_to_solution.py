"""Time to solution: the Sedov blast (3D) to t = 0.1, pysph_iad against Phantom (and
optionally SWIFT) on the same work, one run after the other.

    .venv/bin/python benchmarks/time_to_solution.py --phantom /path/to/phantom_build
        [--swift /path/to/swift] [--sizes 24,32,48,64] [--runs default,paper,std]
        [--threads 2] [--repeat K] [--json PATH] [--plot PATH] [--no-ours]
    .venv/bin/python benchmarks/time_to_solution.py --from-json benchmarks/results/time_to_solution.json
        [--plot examples/time_to_solution.png]      # only redraws the chart

"The same work" means: the same cubic lattice of nside^3 equal-mass particles in the periodic
box [-0.5, 0.5]^3, the same initial condition (rho0 = 1, E = 1 spread as Phantom's setup_sedov
does, an M4 kernel profile over r < 4.8 spacings, which our ``&sedov deposit = 'phantom'``
reproduces), the same end time t = 0.1, on the same machine with the same thread count, the
codes run one after the other (never side by side).

Our runs start from the shipped ``inputs/sedov.nml`` (its text, with nside set; it ships
deposit = 'phantom', dt_snap = 0.02 kept, plots off), in three configurations (``--runs``):
``default`` as shipped (preset 'continuity_ve', scheme iad0), ``paper`` (preset 'paper': the
paper's iad0) and ``std`` (scheme 'std' at preset 'paper').

The peers are not part of this repository and this script never builds them: the user builds
them from their public sources in a scratch folder outside the repository and passes
``--phantom DIR`` (a folder holding ``phantom`` and ``phantomsetup`` built with
``SETUP=sedov``) and ``--swift PATH`` (a SWIFT binary built with ``--with-hydro=sphenix
--disable-mpi --with-kernel=cubic-spline``). Each size gets fresh run folders in a temporary
directory. The peers run at their own settings: Phantom at its sedov defaults (``sedov.setup``
with the lattice size, cubic lattice, then ``phantomsetup sedov``: M4 kernel, hfact 1.2,
Cullen-Dehnen viscosity switch, conductivity alphau = 1, individual time steps, dtmax 0.005),
timed as ``./phantom sedov.in``; SWIFT from our initial state written as its HDF5 initial
conditions (SPHENIX, cubic spline, 48 neighbours, CFL 0.1, the parameters of its
SedovBlast_3D example with dt_max 5e-3), timed as ``swift --hydro --limiter --threads=N``.

Measured per run: wall (perf_counter) and CPU seconds (process_time for ours, RUSAGE_CHILDREN
for the peers), steps (our substeps), particle updates (single-particle force evaluations;
Phantom: the particles moved per step, SWIFT: its gas updates), and, all with OUR metric
(``pysph_iad.scenes.sedov.measure``, the peers' outputs put into a ParticleState with their own
density and pressure): the L1 density error within 1.5 shock radii, the shock-radius error,
max |dE|/E0 at the outputs (multiples of 0.02) and over every row of the energy series, the
largest neighbour count (ours only), the median P/P_exact of the particles inside 0.5 R_shock
and the hot-centre entropy ratio (``hot_centre_entropy``). Then the ratios of each of ours to
Phantom (and SWIFT) measured in the same repetition. ``--json`` stores every row with the
machine (processor, cpu count, load averages before and after each run), the date and the git
commit; ``--plot`` draws L1 against wall time (log-log), one line per code and preset.
On a shared machine the CPU time is the steadier figure.
"""
from __future__ import annotations

import argparse
import contextlib
import datetime
import io
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

import peers  # noqa: E402
from peers import PeerRun, PeerSnapshot  # noqa: E402

if TYPE_CHECKING:
    from pysph_iad.config.schema import Config
    from pysph_iad.core.state import ParticleState

NAMELIST = ROOT / "inputs" / "sedov.nml"
DEFAULT_JSON = ROOT / "benchmarks" / "results" / "time_to_solution.json"
DEFAULT_PLOT = ROOT / "examples" / "time_to_solution.png"

#: our configurations: the text replacements on the shipped namelist (beyond the common ones)
RUNS: dict[str, tuple[tuple[str, str], ...]] = {
    "default": (),
    "paper": (("preset = 'continuity_ve'", "preset = 'paper'"),),
    "std": (("preset = 'continuity_ve'", "preset = 'paper'"), ("scheme = 'iad0'", "scheme = 'std'")),
}
#: the entropy of the initially hottest particles: how many
HOT_COUNT = 20


# --- one measurement ---------------------------------------------------------------------------

@dataclass
class Row:
    """One timed run and its figures (None: not available for that code)."""
    code: str                 # 'pysph_iad', 'phantom', 'swift'
    preset: str               # our configuration ('' for the peers)
    nside: int
    repeat: int
    wall: float
    cpu: float
    steps: int | None
    updates: int | None
    l1: float
    rs_err: float
    de_out: float | None      # max |dE|/E0 at the outputs
    de_all: float | None      # ... over every row of the energy series
    nn_max: float | None
    p_ratio: float            # median P/P_exact inside 0.5 R_shock
    s_hot: float              # hot-centre entropy ratio
    load_before: list[float] = field(default_factory=list)
    load_after: list[float] = field(default_factory=list)

    @property
    def label(self) -> str:
        return f"{self.code}/{self.preset}" if self.preset else self.code


def _replace_once(text: str, old: str, new: str) -> str:
    if text.count(old) != 1:
        raise SystemExit(f"{NAMELIST}: expected exactly one '{old}' (found {text.count(old)}); "
                         "the benchmark edits the shipped namelist's text")
    return text.replace(old, new)


def namelist_text(nside: int, run: str) -> str:
    """The shipped Sedov namelist at nside^3 with Phantom's deposit, plots off, ``run``'s keys."""
    text = NAMELIST.read_text()
    text = _replace_once(text, "nside = 32", f"nside = {nside}")
    if "deposit = 'phantom'" not in text:      # the shipped namelist's own, checked
        raise SystemExit("time_to_solution: inputs/sedov.nml no longer ships deposit = 'phantom' "
                         "(Phantom's initial condition, the same work as the peers')")
    text = _replace_once(text, "dt_snap = 0.02", "dt_snap = 0.02\n  plots = .false.")
    for old, new in RUNS[run]:
        text = _replace_once(text, old, new)
    return text


def config(nside: int, run: str = "default") -> Config:
    from pysph_iad.scenes.loader import config_from_text
    return config_from_text(namelist_text(nside, run), f"<sedov {run} {nside}^3>")


def bubble(cfg: Config, start: ParticleState, state: ParticleState) -> tuple[float, float]:
    """Median P/P_exact over the particles inside 0.5 R_shock, and the hot-centre entropy."""
    from pysph_iad.reference.sedov_exact import SedovSolution
    from pysph_iad.scenes.sedov.blast import hot_centre_entropy

    gamma = cfg.eos.gamma
    sol = SedovSolution(gamma, 3, rho0=cfg.scene.rho0, energy=cfg.scene.e_blast)
    centre = 0.5 * (np.array(cfg.domain.box_lo) + np.array(cfg.domain.box_hi))
    r = np.linalg.norm(state.pos - centre, axis=1)
    inside = r < 0.5 * sol.shock_radius(state.time)
    _, _, p_exact = sol.profile(r[inside], state.time)
    p_ratio = float(np.median(state.pressure[inside] / p_exact))
    s_hot = hot_centre_entropy(start, state, gamma, HOT_COUNT)["entropy_hot_ratio"]
    return p_ratio, float(s_hot)


def to_state(snap: PeerSnapshot) -> ParticleState:
    """A peer's output as our ParticleState, with the peer's own rho and P."""
    from pysph_iad.core.state import ParticleState
    state = ParticleState(pos=snap.pos, vel=snap.vel, mass=snap.mass, u=snap.u, h=snap.h,
                          ids=snap.ids, time=snap.time)
    state.rho = snap.rho
    state.pressure = snap.pressure
    return state


def figures(cfg: Config, start: ParticleState, end: ParticleState) -> dict[str, float]:
    """L1, shock-radius error and the bubble figures of ``end`` (ParticleStates)."""
    from pysph_iad.scenes.sedov import measure
    if abs(end.time - cfg.run.t_end) > 1e-6:
        raise RuntimeError(f"the last output is at t = {end.time:g}, not t_end = {cfg.run.t_end:g}")
    m = measure(cfg, end)
    p_ratio, s_hot = bubble(cfg, start, end)
    return {"l1": m["l1_density"], "rs_err": m["shock_radius_error"], "p_ratio": p_ratio, "s_hot": s_hot}


def measure_ours(nside: int, run: str, threads: int, repeat: int) -> Row:
    # the modules a run imports, before the clock starts (scipy, through the scene's exact
    # solution, and the extension: 0.8 s in a new interpreter, which every run after the
    # first would not pay; the peers' own start-up, a compiled binary's, is in their wall)
    import pysph_iad.lib  # noqa: F401
    import pysph_iad.scenes.sedov.blast  # noqa: F401
    from pysph_iad.io.diagnostics import read_diagnostics
    from pysph_iad.io.snapshot import read_snapshot, snapshot_name
    from pysph_iad.run.driver import run as run_sph

    cfg = config(nside, run)
    with tempfile.TemporaryDirectory(prefix=f"tts_{run}_{nside}_") as tmp:
        out = Path(tmp)
        load0 = os.getloadavg()
        said = io.StringIO()
        with contextlib.redirect_stdout(said):  # the scene's end-of-run report prints even when quiet
            t0, c0 = time.perf_counter(), time.process_time()
            res = run_sph(cfg, output_dir=out, quiet=True, threads=threads)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        for line in said.getvalue().splitlines():
            if line.strip() and not line.startswith("Sedov at t="):
                print(f"  [{run} {nside}^3] {line}")
        load1 = os.getloadavg()
        diag = read_diagnostics(out / "diagnostics.csv")
        start = read_snapshot(snapshot_name(out, cfg.output.prefix, 0))[0]
        fig = figures(cfg, start, res.state)
    de_out, de_all = peers.energy_errors(diag["time"], diag["e_tot"], cfg.dt_snap)
    return Row(code="pysph_iad", preset=run, nside=nside, repeat=repeat, wall=wall, cpu=cpu,
               steps=int(res.steps), updates=int(res.updates), de_out=de_out, de_all=de_all,
               nn_max=float(np.max(diag["nneigh_max"])), load_before=list(load0),
               load_after=list(load1), **fig)


def peer_row(code: str, nside: int, repeat: int, done: PeerRun, start: PeerSnapshot,
             end: PeerSnapshot, energy: tuple[np.ndarray, np.ndarray],
             loads: tuple[tuple[float, ...], tuple[float, ...]]) -> Row:
    cfg = config(nside)
    de_out, de_all = peers.energy_errors(*energy, cfg.dt_snap)
    return Row(code=code, preset="", nside=nside, repeat=repeat, wall=done.wall, cpu=done.cpu,
               steps=done.steps, updates=done.updates, de_out=de_out, de_all=de_all, nn_max=None,
               load_before=list(loads[0]), load_after=list(loads[1]),
               **figures(cfg, to_state(start), to_state(end)))


def measure_phantom(binaries: Path, nside: int, threads: int, repeat: int) -> Row:
    cfg = config(nside)
    with tempfile.TemporaryDirectory(prefix=f"tts_phantom_{nside}_") as tmp:
        load0 = os.getloadavg()
        done = peers.run_phantom(binaries, Path(tmp) / "run", nside, cfg.run.t_end, threads)
        load1 = os.getloadavg()
        start, end, energy = peers.phantom_outputs(done.folder)
        return peer_row("phantom", nside, repeat, done, start, end, energy, (load0, load1))


def measure_swift(binary: Path, nside: int, threads: int, repeat: int) -> Row:
    from pysph_iad.scenes.sedov.blast import setup

    cfg = config(nside)
    with tempfile.TemporaryDirectory(prefix=f"tts_swift_{nside}_") as tmp:
        folder = Path(tmp)
        ic = setup(cfg)
        peers.write_swift_ic(folder / "sedov.hdf5", ic.pos, ic.vel, ic.mass, ic.u, ic.ids,
                             spacing=1.0 / nside)
        load0 = os.getloadavg()
        done = peers.run_swift(binary, folder, cfg.run.t_end, cfg.dt_snap, threads)
        load1 = os.getloadavg()
        start, end, energy = peers.swift_outputs(folder, cfg.run.t_end, cfg.dt_snap)
        return peer_row("swift", nside, repeat, done, start, end, energy, (load0, load1))


# --- printing -----------------------------------------------------------------------------------

HEADER = (f"{'run':18s} {'N':>6s} {'wall s':>8s} {'cpu s':>8s} {'steps':>6s} {'updates':>10s} "
          f"{'(xN)':>7s} {'L1':>7s} {'R_s err':>8s} {'|dE|/E0 out / all':>19s} {'nn max':>7s} "
          f"{'P/P_ex':>7s} {'S_hot':>6s}")


def _opt(value: float | int | None, fmt: str, width: int) -> str:
    return f"{'-':>{width}s}" if value is None else f"{value:{width}{fmt}}"


def row_line(r: Row) -> str:
    n = r.nside ** 3
    per_n = None if r.updates is None else r.updates / n
    de = (f"{_opt(r.de_out, '.1e', 8)} / {_opt(r.de_all, '.1e', 8)}")
    return (f"{r.label:18s} {str(r.nside) + '^3':>6s} {r.wall:8.1f} {r.cpu:8.1f} {_opt(r.steps, 'd', 6)} "
            f"{_opt(r.updates, 'd', 10)} {_opt(per_n, '.1f', 7)} {r.l1:7.4f} {r.rs_err:8.2%} "
            f"{de:>19s} {_opt(r.nn_max, '.0f', 7)} {r.p_ratio:7.3f} {r.s_hot:6.3f}")


def ratio_lines(ours: list[Row], others: list[Row]) -> list[str]:
    lines = []
    for o in ours:
        parts = [f"{o.label} / {p.code}: wall {o.wall / p.wall:.2f}, cpu {o.cpu / p.cpu:.2f}" for p in others]
        if parts:
            lines.append("  " + ";  ".join(parts))
    return lines


# --- machine, JSON, chart --------------------------------------------------------------------

def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def git_commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def machine() -> dict[str, object]:
    return {"processor": platform.processor(), "cpu_model": cpu_model(), "cpu_count": os.cpu_count(),
            "platform": platform.platform(), "python": platform.python_version()}


def write_json(path: Path, rows: list[Row], meta: dict[str, object]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({**meta, "rows": [{**asdict(r), "label": r.label} for r in rows]},
                               indent=1) + "\n")


def plot(data: dict, path: Path) -> None:
    """L1 against wall seconds (log-log), a line per code/preset through its sizes (the
    median over repetitions), each point labelled with its nside."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = data["rows"]
    labels = list(dict.fromkeys(r["label"] for r in rows))
    peer_style = {"phantom": ("k", "s"), "swift": ("0.55", "^")}
    colours = iter(plt.rcParams["axes.prop_cycle"].by_key()["color"])
    fig, ax = plt.subplots(figsize=(7, 5))
    for label in labels:
        mine = [r for r in rows if r["label"] == label]
        sizes = sorted({r["nside"] for r in mine})
        wall = [float(np.median([r["wall"] for r in mine if r["nside"] == s])) for s in sizes]
        l1 = [float(np.median([r["l1"] for r in mine if r["nside"] == s])) for s in sizes]
        colour, marker = peer_style[label] if label in peer_style else (next(colours), "o")
        ax.plot(wall, l1, marker=marker, color=colour, label=label)
        for s, x, y in zip(sizes, wall, l1):
            ax.annotate(f"{s}", (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8,
                        color=colour)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time to t = 0.1 [s]")
    ax.set_ylabel("L1 density error (of the post-shock density)")
    m = data.get("machine", {})
    ax.set_title(f"Sedov 3D, nside^3 particles: {m.get('cpu_model', '?')}\n"
                 f"({m.get('cpu_count', '?')} CPUs), {data.get('threads', '?')} threads", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


# --- main ------------------------------------------------------------------------------------------

def parse_args() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="24,32", help="nside values, comma-separated (default 24,32)")
    ap.add_argument("--runs", default=",".join(RUNS), help=f"our configurations ({', '.join(RUNS)})")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--phantom", type=Path, default=None,
                    help="folder holding Phantom's phantom and phantomsetup (SETUP=sedov)")
    ap.add_argument("--swift", type=Path, default=None, help="SWIFT binary (SPHENIX, cubic spline)")
    ap.add_argument("--repeat", type=int, default=1, help="alternate ours and the peers K times")
    ap.add_argument("--no-ours", action="store_true", help="only the peers (for testing)")
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON)
    ap.add_argument("--plot", type=Path, default=DEFAULT_PLOT)
    ap.add_argument("--from-json", type=Path, default=None, help="only redraw the chart from this JSON")
    args = ap.parse_args()
    try:
        args.sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
    except ValueError:
        ap.error(f"--sizes: not a comma-separated list of integers: {args.sizes!r}")
    args.runs = [] if args.no_ours else [s.strip() for s in args.runs.split(",") if s.strip()]
    unknown = [r for r in args.runs if r not in RUNS]
    if unknown:
        ap.error(f"--runs: unknown {', '.join(unknown)} (known: {', '.join(RUNS)})")
    if args.repeat < 1 or args.threads < 1:
        ap.error("--repeat and --threads must be >= 1")
    return args


def main() -> None:
    args = parse_args()
    if args.from_json is not None:
        plot(json.loads(args.from_json.read_text()), args.plot)
        print(f"chart: {args.plot}")
        return
    if args.phantom is not None:
        peers.check_phantom(args.phantom)
    if args.swift is not None:
        peers.check_swift(args.swift)
    if not args.runs and args.phantom is None and args.swift is None:
        raise SystemExit("nothing to run: --no-ours without --phantom or --swift")
    for nside in args.sizes:      # a namelist that no longer matches fails here, before any run
        for run in args.runs or ["default"]:
            config(nside, run)

    meta: dict[str, object] = {
        "date": datetime.datetime.now().isoformat(timespec="seconds"), "commit": git_commit(),
        "machine": machine(), "threads": args.threads, "t_end": 0.1, "sizes": args.sizes,
        "runs": args.runs, "phantom": str(args.phantom) if args.phantom else None,
        "swift": str(args.swift) if args.swift else None, "command": sys.argv}
    print(f"Sedov 3D to t = 0.1 on {meta['machine']['cpu_model']} ({os.cpu_count()} CPUs), "  # type: ignore[index]
          f"{args.threads} threads, commit {str(meta['commit'])[:10]}")
    rows: list[Row] = []
    for nside in args.sizes:
        for k in range(args.repeat):
            ours: list[Row] = []
            others: list[Row] = []
            print(f"\n{nside}^3" + (f", repetition {k + 1}/{args.repeat}" if args.repeat > 1 else ""))
            print(HEADER)
            jobs: list[Callable[[], Row]] = [
                lambda run=run: measure_ours(nside, run, args.threads, k) for run in args.runs]
            if args.phantom is not None:
                jobs.append(lambda: measure_phantom(args.phantom, nside, args.threads, k))
            if args.swift is not None:
                jobs.append(lambda: measure_swift(args.swift, nside, args.threads, k))
            for job in jobs:
                r = job()
                (ours if r.code == "pysph_iad" else others).append(r)
                rows.append(r)
                print(row_line(r), flush=True)
                write_json(args.json, rows, meta)
            for line in ratio_lines(ours, others):
                print(line)
    print(f"\nJSON: {args.json}")
    plot(json.loads(args.json.read_text()), args.plot)
    print(f"chart: {args.plot}")


if __name__ == "__main__":
    main()
