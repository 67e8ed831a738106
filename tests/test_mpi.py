"""Runs across MPI ranks (``mpirun -n R python -m pysph_iad NAMELIST``): the same particles on
any rank count, restarts on another rank count, and the bad inputs' messages.

The runs are small (16^3 Sedov to a few dozen steps) and oversubscribed (2 cores here); mpirun
comes from Open MPI's wheel in the venv (the test extra). Matching is by particle id; the
tolerances are the issue's: density 1e-8 relative, positions 1e-9 of the box. Measured: the
sums differ only in their order (each rank's tree), so the particles agree to ~1e-15 (not bit
for bit: the neighbour lists come in another order)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pysph_iad.io.snapshot import read_snapshot

ROOT = Path(__file__).resolve().parents[1]
MPIRUN = Path(sys.executable).with_name("mpirun")

pytestmark = pytest.mark.skipif(not MPIRUN.exists() and shutil.which("mpirun") is None,
                                reason="no mpirun (pip install .[mpi])")

SEDOV = """&run
  scene = 'sedov'
  t_end = {t_end}
/
&domain
  ndim = 3
  box_lo = -0.5, -0.5, -0.5
  box_hi = 0.5, 0.5, 0.5
  periodic = .true., .true., .true.
/
&sph
  nb = 100.0
  preset = '{preset}'
/
&timestep
  individual = .false.
/
&output
  dt_snap = 0.004
  plots = .false.
/
&sedov
  nside = 16
/
"""


def _env() -> dict[str, str]:
    env = dict(os.environ, OMP_NUM_THREADS="1", OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    env.pop("PYSPH_IAD_TRACEBACK", None)
    return env


def _mpirun(n: int, *args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    exe = str(MPIRUN) if MPIRUN.exists() else "mpirun"
    cmd = [exe, "-n", str(n), "--oversubscribe", sys.executable, "-m", "pysph_iad", *args]
    return subprocess.run(cmd, capture_output=True, text=True, env=_env(), timeout=timeout, cwd=ROOT)


def _serial(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pysph_iad", *args], capture_output=True,
                          text=True, env=_env(), timeout=240, cwd=ROOT)


def _same(a_path: Path, b_path: Path, box: float = 1.0) -> tuple[float, float]:
    """(max relative density difference, max position difference / box) matched by id."""
    a, _ = read_snapshot(a_path)
    b, _ = read_snapshot(b_path)
    assert a.n == b.n and abs(a.time - b.time) <= 1e-12 * max(1.0, abs(a.time))
    ia, ib = np.argsort(a.ids), np.argsort(b.ids)
    assert np.array_equal(a.ids[ia], b.ids[ib])
    drho = float(np.max(np.abs(a.rho[ia] - b.rho[ib]) / a.rho[ia]))
    dpos = float(np.max(np.abs(a.pos[ia] - b.pos[ib]))) / box
    return drho, dpos


@pytest.fixture(scope="module")
def one_rank(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("mpi1")
    nml = d / "sedov.nml"
    nml.write_text(SEDOV.format(t_end=0.008, preset="continuity_ve"))
    r = _serial(str(nml), "--output", str(d / "out"))
    assert r.returncode == 0, r.stderr
    return d


@pytest.mark.parametrize("ranks", [2, 3, 4])
def test_sedov_same_particles_on_any_rank_count(one_rank: Path, ranks: int, tmp_path: Path) -> None:
    """2 and 4 ranks, and 3 (which divides no lattice: the cut is along the curve, by work);
    4 share the 2 cores here."""
    r = _mpirun(ranks, str(one_rank / "sedov.nml"), "--output", str(tmp_path / "out"))
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"{ranks} MPI ranks: 4096 particles" in r.stdout
    assert "global steps" in r.stdout or "individual" not in r.stdout
    for snap in ("snapshot_0001.hdf5", "snapshot_0002.hdf5"):
        drho, dpos = _same(one_rank / "out" / snap, tmp_path / "out" / snap)
        assert drho < 1e-8 and dpos < 1e-9, (snap, drho, dpos)
    # the file the ranks wrote in turn is the one-rank file: the same datasets, header and
    # restart data, and the readers open it
    import h5py
    with h5py.File(one_rank / "out" / "snapshot_0002.hdf5") as f1, \
            h5py.File(tmp_path / "out" / "snapshot_0002.hdf5") as f2:
        assert sorted(f1["PartType0"]) == sorted(f2["PartType0"])
        for key in ("NumPart_ThisFile", "BoxSize", "BoxOrigin", "Time"):
            assert np.array_equal(f1["Header"].attrs[key], f2["Header"].attrs[key]), key
        assert dict(f1["Restart"].attrs)["Step"] == dict(f2["Restart"].attrs)["Step"]
    if ranks == 2:
        import swiftsimio
        data = swiftsimio.load(str(tmp_path / "out" / "snapshot_0002.hdf5"))
        assert data.gas.densities.shape == (4096,)
    serial = (one_rank / "out" / "diagnostics.csv").read_text().splitlines()
    split = (tmp_path / "out" / "diagnostics.csv").read_text().splitlines()
    assert len(serial) == len(split)          # the same steps, each row written once


def test_block_steps_same_particles_on_two_ranks(tmp_path: Path) -> None:
    """Block (individual) time steps across ranks: the limiter's gathered limits and woken
    neighbours cross the ranks (the ghosts' limits, levels and flags refreshed; a ghost's
    need sent home), the next tick is the minimum over the ranks: the 2-rank run takes the
    same substeps and gives the same particles."""
    nml = tmp_path / "sedov_blocks.nml"
    nml.write_text(SEDOV.format(t_end=0.008, preset="continuity_ve").replace(
        "individual = .false.", "individual = .true."))
    r = _serial(str(nml), "--output", str(tmp_path / "one"))
    assert r.returncode == 0, r.stderr
    r = _mpirun(2, str(nml), "--output", str(tmp_path / "two"))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "global steps" not in r.stdout
    for snap in ("snapshot_0001.hdf5", "snapshot_0002.hdf5"):
        drho, dpos = _same(tmp_path / "one" / snap, tmp_path / "two" / snap)
        assert drho < 1e-8 and dpos < 1e-9, (snap, drho, dpos)
    d1 = (tmp_path / "one" / "diagnostics.csv").read_text().splitlines()
    d2 = (tmp_path / "two" / "diagnostics.csv").read_text().splitlines()
    assert len(d1) == len(d2) > 12        # the same substeps
    assert [r.split(",")[3] for r in d1] == [r.split(",")[3] for r in d2]   # block:<active>


def test_restart_on_another_rank_count(one_rank: Path, tmp_path: Path) -> None:
    """A 2-rank run's snapshot restarted on 3 ranks reaches the uninterrupted run's end."""
    nml = one_rank / "sedov.nml"
    first = tmp_path / "first"
    short = tmp_path / "short.nml"
    short.write_text(SEDOV.format(t_end=0.004, preset="continuity_ve"))
    r = _mpirun(2, str(short), "--output", str(first))
    assert r.returncode == 0, r.stdout + r.stderr
    r = _mpirun(3, str(nml), "--output", str(first), "--restart", str(first / "snapshot_0001.hdf5"),
                "--allow-changes")
    assert r.returncode == 0, r.stdout + r.stderr
    drho, dpos = _same(one_rank / "out" / "snapshot_0002.hdf5", first / "snapshot_0002.hdf5")
    assert drho < 1e-8 and dpos < 1e-9, (drho, dpos)


#: the shipped n = 3/2 star, small and unrelaxed, to t = 0.5 s
POLYTROPE = ((ROOT / "inputs" / "polytrope_n1.5.nml").read_text()
             .replace("t_end = 100.0", "t_end = 0.5").replace("dt_snap = 10.0", "dt_snap = 0.25")
             .replace("particles = 5000", "particles = 1200")
             .replace("relax = 'tangential_free'", "relax = 'none'"))


def test_polytrope_same_particles_on_two_ranks(tmp_path: Path) -> None:
    """Self-gravity through the locally essential tree (and the softening correction's zeta
    on the ghosts): the 2-rank star is the 1-rank star to round-off. (At this size the cells
    the opening test accepts for the other rank are few; tests/test_let.py checks the
    exported far field against direct summation where most of the mass goes as cells.)"""
    nml = tmp_path / "poly.nml"
    nml.write_text(POLYTROPE)
    assert "t_end = 0.5" in POLYTROPE and "particles = 1200" in POLYTROPE and "'none'" in POLYTROPE
    plots = ("--set", "output.plots=.false.")
    r = _serial(str(nml), "--output", str(tmp_path / "one"), *plots)
    assert r.returncode == 0, r.stderr
    r = _mpirun(2, str(nml), "--output", str(tmp_path / "two"), *plots)
    assert r.returncode == 0, r.stdout + r.stderr
    for snap in ("snapshot_0001.hdf5", "snapshot_0002.hdf5"):
        drho, dpos = _same(tmp_path / "one" / snap, tmp_path / "two" / snap, box=8.0e9)
        assert drho < 1e-8 and dpos < 1e-9, (snap, drho, dpos)
    d1 = (tmp_path / "one" / "diagnostics.csv").read_text().splitlines()
    d2 = (tmp_path / "two" / "diagnostics.csv").read_text().splitlines()
    assert len(d1) == len(d2)
    e1 = float(d1[-1].split(",")[7])
    e2 = float(d2[-1].split(",")[7])
    assert abs(e1 - e2) <= 1e-10 * abs(e1)     # e_tot: the reduced sums


def test_mpirun_without_mpi4py_says_so(tmp_path: Path) -> None:
    code = ("import sys; sys.modules['mpi4py'] = None; from pysph_iad.cli.main import main; "
            "sys.exit(main(['inputs/sedov.nml', '--output', sys.argv[1]]))")
    env = dict(_env(), OMPI_COMM_WORLD_SIZE="2")
    r = subprocess.run([sys.executable, "-c", code, str(tmp_path / "o")], capture_output=True,
                       text=True, env=env, timeout=60, cwd=ROOT)
    assert r.returncode == 1
    assert "mpi4py cannot be imported" in r.stderr and "pip install .[mpi]" in r.stderr
    assert not (tmp_path / "o").exists()       # before any work


def test_more_ranks_than_particles_is_refused_before_the_set_up(tmp_path: Path) -> None:
    """The scene's particle count is known from the namelist: refused before any work (no
    set-up, no output folder). (The scenes' smallest sizes are 64+ particles: the rank count
    is a stand-in world of 100 ranks, not 100 processes.)"""
    from pysph_iad.core.errors import PysphError
    from pysph_iad.run.distributed import DistributedRun
    from pysph_iad.scenes.loader import config_from_text

    class Big:
        rank, size = 0, 100
    cfg = config_from_text(SEDOV.format(t_end=0.008, preset="continuity_ve").replace(
        "nside = 16", "nside = 4"), "tiny.nml")
    run = DistributedRun.__new__(DistributedRun)
    run.cfg, run.w, run.outdir = cfg, Big(), tmp_path / "o"
    with pytest.raises(PysphError, match="100 MPI ranks for 64 particles: each rank needs"):
        run.execute()
    assert not run.outdir.exists()


def test_more_ranks_than_particles_is_refused() -> None:
    from pysph_iad.core.errors import PysphError
    from pysph_iad.run.distributed import DistributedRun

    class Big:       # the collectives DistributedRun._distribute calls, for 100 ranks
        rank, size = 0, 100

        def bcast(self, v):
            return v

    run = DistributedRun.__new__(DistributedRun)
    run.w = Big()

    class S:
        n = 64
    with pytest.raises(PysphError, match="100 MPI ranks for 64 particles"):
        run._distribute(S())


FAULT = """
import sys
from pysph_iad.parallel.comm import world
from pysph_iad.timestepping.step import Step
w = world()
calls = {"n": 0}
orig = Step._eos
KIND = sys.argv[1]


def faulty(self, state, t):
    # rank 1 alone meets a failure in its 4th evaluation, mid-way through it (after the h
    # solve's exchange, before the IAD pass's): the other rank is then inside a collective
    calls["n"] += 1
    if w.rank == 1 and calls["n"] == 4:
        if KIND == "runtime":
            from pysph_iad.core.errors import RuntimeFailure
            raise RuntimeFailure("injected failure on one rank")
        raise ValueError("injected bug on one rank")
    return orig(self, state, t)


import pysph_iad.run.distributed as dist
sums = dist.conserved


def faulty_sums(state, open_=None):
    # outside any evaluation (the diagnostics' sums): rank 1 alone
    calls["n"] += 1
    if w.rank == 1 and calls["n"] == 9:
        raise OSError("injected fault outside the evaluations")
    return sums(state, open_)


if KIND == "outside":
    dist.conserved = faulty_sums
else:
    Step._eos = faulty
from pysph_iad.cli.main import main
sys.exit(main(sys.argv[2:]))
"""


@pytest.mark.parametrize("kind", ["runtime", "bug", "outside"])
def test_a_failure_on_one_rank_stops_every_rank(tmp_path: Path, kind: str) -> None:
    """A failure on one rank inside an evaluation (a RuntimeFailure: an h solve, an
    unphysical state; or any other exception) is heard by every rank at the next collective
    point: all write the last good state together and stop with that rank's message, once.
    Anything outside the evaluations' protocol (a full disk) aborts the job with its rank's
    message. Never a hang (the timeout)."""
    nml = tmp_path / "sedov.nml"
    nml.write_text(SEDOV.format(t_end=0.008, preset="continuity_ve"))
    script = tmp_path / "fault.py"
    script.write_text(FAULT)
    exe = str(MPIRUN) if MPIRUN.exists() else "mpirun"
    r = subprocess.run([exe, "-n", "2", "--oversubscribe", sys.executable, str(script), kind,
                        str(nml), "--output", str(tmp_path / "out")], capture_output=True,
                       text=True, env=_env(), timeout=180, cwd=ROOT)
    assert r.returncode != 0
    if kind in ("runtime", "bug"):
        assert r.stderr.count("pysph_iad: error: run stopped") == 1, r.stderr
        what = ("injected failure on one rank" if kind == "runtime"
                else "ValueError: injected bug on one rank")
        assert f"rank 1: {what}" in r.stderr, r.stderr
        good, _ = read_snapshot(tmp_path / "out" / "snapshot_last_good.hdf5")
        assert good.n == 4096 and good.step == 2          # every rank's particles, step 2
    else:
        assert "error on rank 1 of 2: OSError: injected fault outside the evaluations" in r.stderr


def test_kelvin_helmholtz_2d_with_the_switch_on_two_ranks(tmp_path: Path) -> None:
    """2D (keys on the square's curve), the Cullen & Dehnen switch (its alpha started at
    alpha_min on every rank; the accelerations it reads refreshed on the ghosts): the 2-rank
    layers are the 1-rank layers to round-off after 3 steps."""
    nml = (ROOT / "inputs" / "kelvin_helmholtz.nml").read_text().replace("nside = 64", "nside = 32")
    (tmp_path / "kh.nml").write_text(nml)
    args = (str(tmp_path / "kh.nml"), "--max-steps", "3", "--set", "output.plots=.false.")
    r = _serial(*args, "--output", str(tmp_path / "one"))
    assert r.returncode == 0, r.stderr
    r = _mpirun(2, *args, "--output", str(tmp_path / "two"))
    assert r.returncode == 0, r.stdout + r.stderr
    snap = sorted(p.name for p in (tmp_path / "one").glob("snapshot_*.hdf5"))[-1]
    drho, dpos = _same(tmp_path / "one" / snap, tmp_path / "two" / snap)
    assert drho < 1e-8 and dpos < 1e-9, (drho, dpos)
