"""Restart equivalence: a run restarted from one of its snapshots reaches bit-identically the
state of the uninterrupted run (same thread count), and its diagnostics.csv reads as one run."""
from __future__ import annotations

import csv
import shutil
from pathlib import Path

import numpy as np
import pytest

from pysph_iad.io.diagnostics import COLUMNS
from pysph_iad.io.snapshot import latest_snapshot, read_snapshot
from pysph_iad.run.driver import run
from pysph_iad.scenes.loader import config_from_text

NML_3D = """&run scene='sedov' t_end=0.1 /
&sph nb=50 scheme='{scheme}' /
&output dt_snap=0.003 plots=.false. progress_every=1000 /
&sedov nside=12 /
"""
NML_2D = """&run scene='sedov' t_end=0.1 /
&domain ndim=2 box_lo=-0.5,-0.5 box_hi=0.5,0.5 periodic=.true.,.true. /
&sph nb=40 scheme='{scheme}' /
&output dt_snap=0.0005 plots=.false. progress_every=1000 /
&sedov nside=24 /
"""
FIELDS = ("pos", "vel", "u", "h", "rho", "acc", "dudt", "ids", "mass", "omega", "pressure", "cs")
K = 30          # steps of the whole run
THREADS = 2


def intermediate(snapshots: list[Path]) -> list[Path]:
    """The regular snapshots strictly between the first and the last step."""
    out = [p for p in snapshots if 0 < read_snapshot(p)[0].step < K]
    assert len(out) >= 2, "too few snapshots to test a restart: lower dt_snap"
    return out


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        assert tuple(reader.fieldnames) == COLUMNS
        return list(reader)


def assert_same_state(a, b) -> None:
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype, name
        assert np.array_equal(x, y), f"{name} differs after the restart (max |diff| " \
            f"{np.max(np.abs(x.astype(float) - y.astype(float))):.3g})"
    assert a.time == b.time
    assert a.step == b.step
    assert a.dt == b.dt


def assert_same_diagnostics(full: Path, restarted: Path) -> None:
    ra, rb = rows(full), rows(restarted)
    steps_b = [int(r["step"]) for r in rb]
    assert steps_b == sorted(set(steps_b)), "a step appears twice (or out of order) after the restart"
    steps_a = [int(r["step"]) for r in ra]
    assert steps_b == steps_a == list(range(K + 1))
    for x, y in zip(ra, rb):
        x.pop("wall"), y.pop("wall")
        assert x == y, f"diagnostics differ at step {x['step']}"


def restart_matches(cfg, tmp_path: Path, pick: str = "first"):
    """K steps of ``cfg`` in tmp_path/full, then a copy of that folder restarted from one of
    its intermediate snapshots (``pick``: 'first' or 'middle') and run to step K: asserts
    that the restarted run ends in the same state with the same diagnostics rows. Returns
    (the full run, the state restarted from, the restarted run)."""
    full = run(cfg, output_dir=tmp_path / "full", threads=THREADS, quiet=True, max_steps=K)
    rdir = tmp_path / "restarted"
    shutil.copytree(tmp_path / "full", rdir)
    mid = intermediate(full.snapshots)
    snap = rdir / mid[0 if pick == "first" else len(mid) // 2].name
    start, _ = read_snapshot(snap)
    res = run(cfg, output_dir=rdir, restart=snap, threads=THREADS, quiet=True, max_steps=K - start.step)
    assert_same_state(full.state, res.state)
    assert_same_diagnostics(tmp_path / "full" / "diagnostics.csv", rdir / "diagnostics.csv")
    return full, start, res


@pytest.fixture(scope="module")
def full_3d(tmp_path_factory):
    out = tmp_path_factory.mktemp("full3d")
    cfg = config_from_text(NML_3D.format(scheme="iad0"))
    res = run(cfg, output_dir=out, threads=THREADS, quiet=True, max_steps=K)
    assert res.steps == K and res.state.step == K
    # several regular snapshots (t = k dt_snap) plus the initial and the final one
    return cfg, out, res


@pytest.mark.parametrize("which", ["first", "last"])
def test_restart_from_intermediate_snapshot_3d(full_3d, tmp_path, which) -> None:
    cfg, full_dir, full = full_3d
    # restart inside a copy of the finished run's folder: diagnostics rows after the restart
    # step must be dropped and rewritten, not duplicated
    rdir = tmp_path / "restarted"
    shutil.copytree(full_dir, rdir)
    mid = intermediate(full.snapshots)
    snap = rdir / mid[0 if which == "first" else -1].name
    start, _ = read_snapshot(snap)
    assert 0 < start.step < K and start.forces_valid
    res = run(cfg, output_dir=rdir, restart=snap, threads=THREADS, quiet=True,
              max_steps=K - start.step)
    assert res.steps == K - start.step
    assert_same_state(full.state, res.state)
    final, _ = read_snapshot(res.snapshots[-1])
    assert_same_state(full.state, final)
    assert_same_diagnostics(full_dir / "diagnostics.csv", rdir / "diagnostics.csv")


def test_interrupted_then_restarted_3d(full_3d, tmp_path) -> None:
    """The queue-limit case: the run stops after S steps (off an output time), and is continued
    from its latest snapshot in the same folder."""
    cfg, full_dir, full = full_3d
    out = tmp_path / "run"
    on_output = {read_snapshot(p)[0].step for p in full.snapshots}
    s = next(k for k in range(K // 3, K) if k not in on_output)  # a step off the output times
    first = run(cfg, output_dir=out, threads=THREADS, quiet=True, max_steps=s)
    assert first.state.step == s
    snap = latest_snapshot(out, cfg.output.prefix)
    assert read_snapshot(snap)[0].step == s
    res = run(cfg, output_dir=out, restart=snap, threads=THREADS, quiet=True, max_steps=K - s)
    assert_same_state(full.state, res.state)
    assert_same_diagnostics(full_dir / "diagnostics.csv", out / "diagnostics.csv")
    # the restart carries on the numbering: no snapshot index is written twice with two states
    names = [p.name for p in first.snapshots + res.snapshots]
    assert len(names) == len(set(names))


def test_restart_2d(tmp_path) -> None:
    cfg = config_from_text(NML_2D.format(scheme="hybrid"))
    _, start, _ = restart_matches(cfg, tmp_path, "middle")
    assert 0 < start.step < K


def test_restart_with_the_viscosity_switch(tmp_path) -> None:
    """&viscosity switch = 'cullen_dehnen': the per-particle alpha (evolved, in the snapshot)
    carries the switch's whole state, so the restart is bit-exact, alpha and its sources
    included."""
    text = NML_3D.format(scheme="iad0") + ("&viscosity switch='cullen_dehnen' direction='radial' "
                                           "beta_scaling=.true. /\n")
    cfg = config_from_text(text)
    full, start, res = restart_matches(cfg, tmp_path, "middle")
    assert full.state.alpha.max() > 0.5          # the switch acted
    assert 0 < start.step < K and start.has("alpha")
    for name in ("alpha", "alpha_loc", "alpha_rate", "divv", "ddivvdt"):
        assert np.array_equal(getattr(full.state, name), getattr(res.state, name)), name
