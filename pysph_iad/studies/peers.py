"""A peer's test problems run as ours (``python -m pysph_iad peer-suite``): SWIFT's
``examples/HydroTests`` SodShock_BCC_3D and KelvinHelmholtz_2D, their initial conditions written
by SWIFT's own scripts, run by pysph_iad through the IC-file scene (``inputs/peers/*.nml``) in our
three configurations and, with ``--swift``, by SWIFT itself on the same file with its example's
parameters.

    python -m pysph_iad peer-suite --swift-src /path/to/swift [--swift /path/to/swift/binary]
        [--problem sod|kh] [--n 64] [--l2 256] [--work DIR] [--runs default,paper,std]
        [--threads 2] [--json PATH]

Nothing of SWIFT is in this repository: ``--swift-src`` is a SWIFT source tree (a fetched
snapshot); its example folder is copied into ``--work`` and its scripts run there (they need
h5py, swiftsimio and unyt, which our test extra installs).

* ``sod``: ``makeGlass.py -n N`` and ``-n N/2``, then ``makeIC.py``. ``--n`` is the dense
  side's glass (the example's 64: 131,072 + 16,384 particles). Measured at t = 0.2: the mean
  |rho - rho_exact| / rho_left over |x - 1| < 0.5 (the waves of the periodic box's second
  interface at x = 0 do not reach it), with :mod:`pysph_iad.reference.riemann_exact`.
* ``kh``: ``makeIC.py`` with its ``L2`` (particles per side of the thin gas, the example's 256:
  98,304 particles; ``--l2`` rewrites that one line of the copied script and nothing else).
  Measured: the seeded mode's amplitude M(t) (McNally, Lyra & Passy 2012, eqs. 10-13, at the
  layers y = 1/4, 3/4; :func:`pysph_iad.scenes.mode_growth.mode_amplitude`) in every snapshot
  (dt = 0.025 to t = 1), its growth rate fitted over :data:`KH_WINDOW` against the sharp
  interface's linear rate k |dv| sqrt(rho1 rho2) / (rho1 + rho2) = 5.92, and M at t = 1.
"""
from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from pysph_iad.config.shipped import shipped_file

#: our three configurations: the default preset, the paper's iad0, standard SPH
RUNS: dict[str, dict[str, str]] = {"default": {}, "paper": {"preset": "paper"},
                                   "std": {"preset": "paper", "scheme": "std"}}
SOD_T_END, SOD_X0, SOD_WINDOW = 0.2, 1.0, 0.5
#: the KH problem's seeded mode (SWIFT's makeIC: sin(4 pi x) at y = 1/4, 3/4) and its states
KH_K, KH_LAYERS, KH_DV, KH_RHO = 4.0 * np.pi, (0.25, 0.75), 1.0, (2.0, 1.0)
#: the window of the growth fit: from the end of the seed's start-up (its Gaussian envelope
#: reshapes into the layer's eigenmode: M falls from its first value to a minimum at t ~ 0.1)
#: while M stays below a tenth of the shear |dv| (the linear phase; measured at L2 = 64-128:
#: M(0.5) = 0.05-0.08)
KH_WINDOW = (0.1, 0.5)
KH_T_END, KH_DT_SNAP = 1.0, 0.025


def sod_l1(x: np.ndarray, rho: np.ndarray, t: float) -> float:
    """The Sod problem's L1 of the density (module doc) at time ``t``."""
    from pysph_iad.reference.riemann_exact import RiemannSolution
    sol = RiemannSolution(1.0, 0.0, 1.0, 0.125, 0.0, 0.1, gamma=5.0 / 3.0, x0=SOD_X0)
    inside = np.abs(x - SOD_X0) < SOD_WINDOW
    rho_e, _, _ = sol.profile(x[inside], t)
    return float(np.mean(np.abs(rho[inside] - rho_e)) / sol.rho_l)


def kh_linear_rate() -> float:
    """The sharp shear layer's incompressible growth rate k |dv| sqrt(rho1 rho2)/(rho1 + rho2)."""
    r1, r2 = KH_RHO
    return float(KH_K * KH_DV * np.sqrt(r1 * r2) / (r1 + r2))


def kh_amplitude(pos: np.ndarray, vel: np.ndarray, mass: np.ndarray, rho: np.ndarray) -> float:
    """The KH problem's mode amplitude M of one state (module doc)."""
    from pysph_iad.scenes.mode_growth import mode_amplitude
    return mode_amplitude(pos, vel, mass, rho, KH_K, KH_LAYERS)


def kh_growth(t: np.ndarray, amp: np.ndarray) -> dict[str, float]:
    """The fitted rate over :data:`KH_WINDOW`, its ratio to the linear rate, its fit residual,
    M at the first and the last time."""
    from pysph_iad.scenes.mode_growth import fit_rate
    rate, resid = fit_rate(t, amp, *KH_WINDOW)
    return {"rate": rate, "rate_over_linear": rate / kh_linear_rate(), "fit_residual": resid,
            "amplitude_0": float(amp[0]), "amplitude_end": float(amp[-1]), "time_end": float(t[-1]),
            "series_t": [float(x) for x in t], "series_amplitude": [float(x) for x in amp]}


def kh_figure(rows: list[dict], l2: int, path: Path) -> Path:
    """M(t) of every run, the sharp layer's linear rate from M at the window's start, the window."""
    from pysph_iad.scenes.mode_growth import growth_figure
    curves = [(f"{r['code']} {r['run']}: rate {r['rate']:.2f}", np.array(r["series_t"]),
               np.array(r["series_amplitude"])) for r in rows]
    t0 = np.array(rows[0]["series_t"])
    a0 = float(np.interp(KH_WINDOW[0], t0, rows[0]["series_amplitude"])) * np.exp(-kh_linear_rate() * KH_WINDOW[0])
    return growth_figure(curves, [("sharp layer, linear", kh_linear_rate())], a0, KH_WINDOW,
                         f"SWIFT's KelvinHelmholtz_2D, L2 = {l2} ({rows[0]['n']} particles)", path)


def snapshot_series(run_dir: Path, prefix: str, read: Callable[[Path], tuple[float, float]]
                    ) -> tuple[np.ndarray, np.ndarray]:
    """(t, M) over a run's snapshots ``prefix*.hdf5`` in time order; ``read`` gives one file's
    (time, amplitude)."""
    rows = sorted(read(p) for p in Path(run_dir).glob(f"{prefix}*.hdf5"))
    if len(rows) < 3:
        raise SystemExit(f"peer-suite: fewer than 3 snapshots in {run_dir}")
    arr = np.array(rows)
    return arr[:, 0], arr[:, 1]


def _ours_amplitude(path: Path) -> tuple[float, float]:
    from pysph_iad.io.snapshot import read_snapshot
    st, _ = read_snapshot(path)
    return float(st.time), kh_amplitude(st.pos, st.vel, st.mass, st.rho)


def _swift_amplitude(path: Path) -> tuple[float, float]:
    import h5py
    with h5py.File(path, "r") as f:
        g = f["PartType0"]
        t = float(np.ravel(f["Header"].attrs["Time"])[0])
        return t, kh_amplitude(g["Coordinates"][:], g["Velocities"][:], g["Masses"][:], g["Densities"][:])


@dataclass(frozen=True)
class Problem:
    """One of SWIFT's examples: its folder, our namelist, its IC file and parameter file."""
    name: str
    example: str
    namelist: str
    ic_name: str
    yml: str
    snap_prefix: str


PROBLEMS = {
    "sod": Problem("sod", "SodShock_BCC_3D", "peers/sodshock_bcc_3d.nml", "sodShock.hdf5",
                   "sodShock.yml", "sodShock_"),
    "kh": Problem("kh", "KelvinHelmholtz_2D", "peers/kelvin_helmholtz_2d.nml", "kelvinHelmholtz.hdf5",
                  "kelvinHelmholtz.yml", "kelvinHelmholtz_"),
}


def make_ic(problem: Problem, src: Path, work: Path, n: int, l2: int) -> Path:
    """SWIFT's own scripts in a copy of its example folder (for kh, its L2 line set to ``l2``)."""
    if work.exists():
        shutil.rmtree(work)
    shutil.copytree(src / "examples" / "HydroTests" / problem.example, work)
    py = sys.executable
    if problem.name == "sod":
        steps = [["makeGlass.py", "-n", str(n), "-o", "glassCube_64.hdf5"],
                 ["makeGlass.py", "-n", str(n // 2), "-o", "glassCube_32.hdf5"], ["makeIC.py"]]
    else:
        script = work / "makeIC.py"
        text, count = re.subn(r"(?m)^L2 = \d+", f"L2 = {l2}", script.read_text())
        if count != 1:
            raise SystemExit(f"peer-suite: {script} has no single 'L2 = N' line to set")
        script.write_text(text)
        steps = [["makeIC.py"]]
    for args in steps:
        subprocess.run([py, *args], cwd=work, check=True, capture_output=True, text=True)
    return work / problem.ic_name


def ours(problem: Problem, ic: Path, run: str, threads: int, out: Path, reuse: bool = False) -> dict:
    """One of our configurations on the IC file, measured (with ``reuse``, a finished run in
    ``out`` is measured again instead of run: its ``run.json`` holds n, steps and wall)."""
    from pysph_iad.io.snapshot import latest_snapshot, read_snapshot
    from pysph_iad.run.driver import run as run_sph
    from pysph_iad.scenes.loader import load_config
    done = out / "run.json"
    if reuse and done.is_file():
        row = json.loads(done.read_text())
        path = latest_snapshot(out)
        if path is None:
            raise SystemExit(f"peer-suite: {done} without snapshots")
        st, _ = read_snapshot(path)
    else:
        cfg = load_config(shipped_file(*problem.namelist.split("/")),
                          {"ic_file": {"file": str(ic)}, "sph": RUNS[run]})
        t0 = time.perf_counter()
        res = run_sph(cfg, output_dir=out, quiet=True, threads=threads)
        st = res.state
        row = {"code": "pysph_iad", "run": run, "n": st.n, "steps": res.steps,
               "wall": time.perf_counter() - t0, "threads": threads}
        done.write_text(json.dumps(row) + "\n")
    if problem.name == "sod":
        row["l1"] = sod_l1(st.pos[:, 0], st.rho, st.time)
    else:
        row.update(kh_growth(*snapshot_series(out, "snapshot", _ours_amplitude)))
    return row


def swift(problem: Problem, binary: Path, work: Path, threads: int, reuse: bool = False) -> dict:
    """SWIFT on the same file with its example's parameter file (for kh: to our t_end, our
    snapshot interval)."""
    done = work / "swift_run.json"
    if reuse and done.is_file():
        return _swift_measure(problem, work, json.loads(done.read_text()))
    extra = [] if problem.name == "sod" else [
        f"--param=TimeIntegration:time_end:{KH_T_END}", f"--param=Snapshots:delta_time:{KH_DT_SNAP}"]
    t0 = time.perf_counter()
    p = subprocess.run([str(binary), "--hydro", f"--threads={threads}", *extra, problem.yml], cwd=work,
                       capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"swift failed ({p.returncode}): {p.stderr[-800:]}")
    row = {"code": "swift", "run": "sphenix", "steps": None, "wall": wall, "threads": threads}
    done.write_text(json.dumps(row) + "\n")
    return _swift_measure(problem, work, row)


def _swift_measure(problem: Problem, work: Path, row: dict) -> dict:
    import h5py
    snaps = sorted(work.glob(f"{problem.snap_prefix}[0-9]*.hdf5"))
    with h5py.File(snaps[-1], "r") as f:
        t = float(np.ravel(f["Header"].attrs["Time"])[0])
        x = f["PartType0/Coordinates"][:, 0]
        rho = f["PartType0/Densities"][:]
        row["n"] = int(x.shape[0])
    if problem.name == "sod":
        row.update(l1=sod_l1(x, rho, t), time=t)
    else:
        row.update(kh_growth(*snapshot_series(work, problem.snap_prefix, _swift_amplitude)))
    return row


def table(problem: Problem, rows: list[dict], n: int, l2: int) -> str:
    """The printed table of a problem's rows."""
    if problem.name == "sod":
        head = (f"SWIFT SodShock_BCC_3D (makeGlass -n {n}, {rows[0]['n']} particles), t = {SOD_T_END}, "
                f"L1 of rho in |x - 1| < {SOD_WINDOW} against the exact solution:")
        lines = [f"  {r['code']:>10s} {r['run']:>8s}  L1 {r['l1']:.4f}  steps {r['steps'] or '-'!s:>5s}  "
                 f"wall {r['wall']:7.1f} s" for r in rows]
    else:
        head = (f"SWIFT KelvinHelmholtz_2D (L2 = {l2}, {rows[0]['n']} particles), the mode's growth rate over "
                f"t in {list(KH_WINDOW)} against the sharp layer's linear rate {kh_linear_rate():.3f}:")
        lines = [f"  {r['code']:>10s} {r['run']:>8s}  rate {r['rate']:6.3f}  / linear {r['rate_over_linear']:.3f}  "
                 f"M(0) {r['amplitude_0']:.4f}  M({r['time_end']:g}) {r['amplitude_end']:.4f}  "
                 f"steps {r['steps'] or '-'!s:>5s}  wall {r['wall']:7.1f} s" for r in rows]
    return "\n".join([head, *lines])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pysph_iad peer-suite", description=__doc__.splitlines()[0])
    ap.add_argument("--swift-src", type=Path, required=True, help="a SWIFT source tree (fetched snapshot)")
    ap.add_argument("--swift", type=Path, default=None, help="a SWIFT binary built with --hydro")
    ap.add_argument("--problem", choices=sorted(PROBLEMS), default="sod")
    ap.add_argument("--n", type=int, default=64, help="sod: makeGlass -n of the dense side")
    ap.add_argument("--l2", type=int, default=256, help="kh: makeIC's L2 (particles per side, thin gas)")
    ap.add_argument("--work", type=Path, default=None)
    ap.add_argument("--runs", default=",".join(RUNS))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--figure", type=Path, default=None, help="kh: M(t) of every run, as PNG")
    ap.add_argument("--reuse", action="store_true", help="measure the finished runs in --work again "
                    "(their IC file kept) instead of running them")
    a = ap.parse_args(argv)
    problem = PROBLEMS[a.problem]
    bad = [r for r in a.runs.split(",") if r and r not in RUNS]
    if bad:
        ap.error(f"--runs: unknown {bad} (known: {', '.join(RUNS)})")
    if not (a.swift_src / "examples" / "HydroTests" / problem.example).is_dir():
        ap.error(f"--swift-src: {a.swift_src} has no examples/HydroTests/{problem.example}")
    work = a.work or Path(tempfile.mkdtemp(prefix="peer_suite_")) / problem.example
    ic = work / problem.ic_name
    if not (a.reuse and ic.is_file()):
        ic = make_ic(problem, a.swift_src, work, a.n, a.l2)
    rows = []
    for run in filter(None, a.runs.split(",")):
        rows.append(ours(problem, ic, run, a.threads, work / f"pysph_{run}", a.reuse))
        print(rows[-1], flush=True)
    if a.swift is not None:
        rows.append(swift(problem, a.swift, work, a.threads, a.reuse))
        print(rows[-1], flush=True)
    print("\n" + table(problem, rows, a.n, a.l2))
    if a.figure and problem.name == "kh":
        print(f"figure: {kh_figure(rows, a.l2, a.figure)}")
    if a.json:
        a.json.write_text(json.dumps({"problem": problem.name, "n_glass": a.n, "l2": a.l2, "rows": rows},
                                     indent=1) + "\n")
    return 0
