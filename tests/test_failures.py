"""Runtime failures stop the run loudly: a RuntimeFailure naming the problem and the last good
snapshot, which exists, reads back and is finite; no regular snapshot holds garbage."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

import pysph_iad.run.driver as driver
from pysph_iad.core.errors import RuntimeFailure, UnstableRun
from pysph_iad.io.snapshot import read_snapshot
from pysph_iad.physics.eos import EquationOfState
from pysph_iad.scenes.loader import config_from_text
from pysph_iad.timestepping.integrator import kdk_step
from pysph_iad.timestepping.step import Step

NML = """&run scene='sedov' t_end=0.1 {run} /
&sph nb=50 /
&output dt_snap={dt_snap} plots=.false. progress_every=1000 /
&sedov nside=12 /
"""
FLOAT_FIELDS = ("pos", "vel", "mass", "u", "h", "rho", "acc", "dudt", "omega", "pressure", "cs")


def config(run: str = "", dt_snap: float = 0.002):
    return config_from_text(NML.format(run=run, dt_snap=repr(dt_snap)))


def assert_healthy(path: Path):
    """A snapshot that reads back with every field finite and u >= 0, rho > 0."""
    state, meta = read_snapshot(path)
    for name in FLOAT_FIELDS:
        assert np.all(np.isfinite(getattr(state, name))), f"{path.name}: non-finite {name}"
    assert np.all(state.u >= 0), f"{path.name}: negative u"
    assert np.all(state.rho > 0), f"{path.name}: rho <= 0"
    assert state.forces_valid and state.dt > 0
    return state, meta


def assert_stopped_cleanly(exc: pytest.ExceptionInfo, out: Path, *words: str):
    """The message names the problem and the last good file; that file and every regular
    snapshot are healthy, and so is every diagnostics row."""
    msg = str(exc.value)
    for w in words:
        assert w in msg, f"{w!r} not in the failure message: {msg}"
    last_good = out / "snapshot_last_good.hdf5"
    assert str(last_good) in msg, msg
    assert last_good.is_file()
    state, _ = assert_healthy(last_good)
    regular = sorted(p for p in out.glob("snapshot_*.hdf5") if p != last_good)
    assert regular, "not even the initial snapshot was written"
    for p in regular:
        assert_healthy(p)
    assert not list(out.glob(".*tmp*")), "a temporary snapshot file was left behind"
    with (out / "diagnostics.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        for k, v in r.items():
            if k != "dt_criterion":
                assert math.isfinite(float(v)), f"diagnostics step {r['step']}: {k} = {v}"
    # the last good state is the newest one the run accepted, i.e. the last diagnostics row
    assert state.step == int(rows[-1]["step"])
    assert f"step {state.step + 1}" in msg
    return state


def test_nan_internal_energy_in_force_evaluation(tmp_path, monkeypatch) -> None:
    """A NaN u appearing in the predicted state of step 3: the EOS check must catch it."""
    real = EquationOfState.update
    calls = {"n": 0}

    def eos(self, state, u):
        calls["n"] += 1
        if calls["n"] == 4:          # 1: the initial evaluation, 2..: steps 1, 2, 3
            u[7] = np.nan
        return real(self, state, u)

    monkeypatch.setattr(EquationOfState, "update", eos)
    out = tmp_path / "out"
    with pytest.raises(RuntimeFailure) as exc:
        driver.run(config(), output_dir=out, quiet=True, max_steps=10)
    state = assert_stopped_cleanly(exc, out, "NaN", "internal energy")
    assert state.step == 2


@pytest.mark.parametrize("what", ["u_nan", "u_negative", "vel_inf"])
def test_integrator_returning_garbage_is_not_carried_on(tmp_path, monkeypatch, what) -> None:
    """A step that returns an unphysical state without raising (here injected after the real
    step) must stop the run before the state is written or logged anywhere."""
    def bad_step(state, solver, dt):
        new, report = kdk_step(state, solver, dt)
        if new.step == 3:
            if what == "u_nan":
                new.u[11] = np.nan
            elif what == "u_negative":
                new.u[11] = -1e-3
            else:
                new.vel[11, 1] = np.inf
        return new, report

    monkeypatch.setattr(driver, "kdk_step", bad_step)
    out = tmp_path / "out"
    with pytest.raises(RuntimeFailure) as exc:
        # dt_snap small enough that the bad step 3 would be written as a regular snapshot
        driver.run(config(dt_snap=1e-5), output_dir=out, quiet=True, max_steps=10)
    word = {"u_nan": "non-finite u", "u_negative": "negative internal energy",
            "vel_inf": "non-finite vel"}[what]
    state = assert_stopped_cleanly(exc, out, word)
    assert state.step == 2


def test_dt_floor_stops_the_run(tmp_path) -> None:
    out = tmp_path / "out"
    with pytest.raises(RuntimeFailure) as exc:
        driver.run(config("dt_floor=0.5"), output_dir=out, quiet=True, max_steps=5)
    state = assert_stopped_cleanly(exc, out, "dt_floor", "courant")
    assert state.step == 0


def test_dt_floor_ignores_steps_clipped_to_an_output_time(tmp_path) -> None:
    """With dt_snap a hair above the first step, step 2 is a sliver 1e-4 of a step long, only to
    land on the output time: that is no failure, however small dt_floor allows."""
    cfg = config()
    solver = Step.from_config(cfg)
    state = driver.scene_module("sedov").setup(cfg)
    dt0 = solver.compute(state).dt
    cfg = config(f"dt_floor={0.01 * dt0!r}", dt_snap=dt0 * (1 + 1e-4))
    res = driver.run(cfg, output_dir=tmp_path / "out", quiet=True, max_steps=3)
    assert res.steps == 3
    with (tmp_path / "out" / "diagnostics.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert float(rows[2]["dt"]) < 0.01 * dt0 and rows[2]["dt_criterion"] == "output"


def huge_courant(monkeypatch, factor: float = 100.0) -> None:
    """Every step `factor` times too long: the criteria factors scaled in the solver."""
    real = Step.from_config.__func__

    def make(cls, cfg, scene_terms=()):
        s = real(cls, cfg, scene_terms)
        hydro = s.term("hydro")
        hydro.courant, hydro.force, hydro.energy = (factor * hydro.courant, factor * hydro.force,
                                                    factor * hydro.energy)
        return s

    monkeypatch.setattr(Step, "from_config", classmethod(make))


#: what a hundredfold step breaks first: the summation density's u goes negative; the
#: integrated density (the default preset's iad0) keeps rho and u positive whatever the step
#: (ln rho is integrated exactly), so its guard is the step times d ln rho/dt (MAX_DLNRHO)
TOO_LONG = {"paper": "negative internal energy", "continuity_ve": "integrated density"}


def _preset(run: str, preset: str) -> str:
    return NML.format(run=run, dt_snap="{dt_snap}").replace("&sph nb=50", f"&sph nb=50 preset='{preset}'")


@pytest.mark.parametrize("preset", list(TOO_LONG))
def test_kdk_step_with_a_hundredfold_step_raises(preset) -> None:
    cfg = config_from_text(_preset("", preset).format(dt_snap="0.002"))
    solver = Step.from_config(cfg)
    state = driver.scene_module("sedov").setup(cfg)
    state.dt = solver.compute(state).dt
    before = {k: getattr(state, k).copy() for k in FLOAT_FIELDS}
    with pytest.raises(RuntimeFailure, match=TOO_LONG[preset]):
        kdk_step(state, solver, 100.0 * state.dt)
    for k, v in before.items():  # the step builds a new state: the old one is untouched
        assert np.array_equal(getattr(state, k), v), k
    kdk_step(state, solver, state.dt)           # the step the criteria chose is taken


@pytest.mark.parametrize("preset, individual", [("paper", False), ("continuity_ve", False),
                                                ("continuity_ve", True)])
def test_run_with_a_hundredfold_step_leaves_the_last_good_snapshot(tmp_path, monkeypatch, preset,
                                                                   individual) -> None:
    huge_courant(monkeypatch)
    out = tmp_path / "out"
    text = _preset("", preset).format(dt_snap="0.1") + (
        "&timestep individual=.true. /\n" if individual else "&timestep individual=.false. /\n")
    with pytest.raises(RuntimeFailure) as exc:
        driver.run(config_from_text(text), output_dir=out, quiet=True, max_steps=20)
    assert_stopped_cleanly(exc, out, TOO_LONG[preset])


def test_restart_from_last_good_continues_the_numbering(tmp_path, monkeypatch) -> None:
    """After a failure, --restart from the last good file (with a fixed namelist) resumes: its
    snapshots follow the regular ones without a gap or an overwrite."""
    real = kdk_step

    def flaky(state, solver, dt):
        if state.step == 5:
            raise RuntimeFailure("injected failure")
        return real(state, solver, dt)

    out = tmp_path / "out"
    cfg = config(dt_snap=1e-5)  # every step is clipped to an output time: one snapshot each
    monkeypatch.setattr(driver, "kdk_step", flaky)
    with pytest.raises(RuntimeFailure, match="injected failure"):
        driver.run(cfg, output_dir=out, quiet=True, max_steps=10)
    before = sorted(p.name for p in out.glob("snapshot_0*.hdf5"))
    monkeypatch.setattr(driver, "kdk_step", real)
    res = driver.run(cfg, output_dir=out, restart=out / "snapshot_last_good.hdf5", quiet=True,
                     max_steps=2)
    assert res.state.step == 7
    after = sorted(p.name for p in out.glob("snapshot_0*.hdf5"))
    idx = [int(n[9:13]) for n in after]
    assert idx == list(range(len(idx))), after
    assert len(after) == len(before) + 2


# --- the energy guard (&timestep energy_error_max): a step too long for the flow -----------------

def courant_of(monkeypatch, courant: float) -> None:
    """The hydro term's Courant factor set to ``courant`` (the namelist allows at most 1); the
    force and energy criteria as configured."""
    real = Step.from_config.__func__

    def make(cls, cfg, scene_terms=()):
        s = real(cls, cfg, scene_terms)
        s.term("hydro").courant = courant
        return s

    monkeypatch.setattr(Step, "from_config", classmethod(make))


def energy_errors(out: Path) -> np.ndarray:
    """|E - E0| / E0 of every diagnostics row (Sedov: no external work, E_pot = 0)."""
    with (out / "diagnostics.csv").open(newline="") as fh:
        e = np.array([float(r["e_tot"]) for r in csv.DictReader(fh)])
    return np.abs(e - e[0]) / abs(e[0])


def guarded(bound: float, dt_snap: float = 0.1):
    return config_from_text(NML.format(run="", dt_snap=repr(dt_snap)),
                            overrides={"timestep": {"energy_error_max": bound}})


def test_courant_three_without_the_guard_is_garbage_with_every_field_finite(tmp_path, monkeypatch) -> None:
    """What the guard is for: at courant = 3 the small Sedov gains half its energy (the force
    criterion, not the Courant one, then sets most steps) while every field stays finite and
    u > 0, so the NaN / u < 0 checks never fire (measured: 9% at step 6, 54% at t = 0.1)."""
    courant_of(monkeypatch, 3.0)
    out = tmp_path / "out"
    res = driver.run(guarded(0.0), output_dir=out, quiet=True)
    assert res.state.time == pytest.approx(0.1)
    assert energy_errors(out)[-1] > 0.3
    assert_healthy(res.snapshots[-1])


def test_courant_three_is_stopped_as_unstable(tmp_path, monkeypatch, capsys) -> None:
    courant_of(monkeypatch, 3.0)
    out = tmp_path / "out"
    with pytest.raises(UnstableRun) as exc:
        driver.run(guarded(0.05), output_dir=out, quiet=True)
    state = assert_stopped_cleanly(exc, out, "unstable", "energy_error_max = 0.05", "courant")
    err = energy_errors(out)
    # the last good state is within the bound, and early: long before t_end, a few steps in
    assert err[-1] <= 0.05 and state.time < 0.05 and 2 <= state.step <= 10
    refused = float(str(exc.value).split("reached ")[1].split()[0])
    assert refused > 0.05
    # the command line says it in one line
    assert driver.main_run(guarded(0.05), output_dir=tmp_path / "out2", quiet=True) == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pysph_iad: error: run stopped"), lines
    assert "unstable" in lines[0]


def test_normal_courant_is_not_stopped_and_a_restart_keeps_the_reference(tmp_path) -> None:
    """The same scene at the configured courant runs to t_end within 2e-3 of its energy (the
    default bound 0.05 is far off); a restart takes the guard's reference energy from the
    snapshot (the run's start), not from the restart state."""
    cfg = config(dt_snap=0.05)
    assert cfg.timestep.energy_error_max == 0.05
    out = tmp_path / "out"
    res = driver.run(cfg, output_dir=out, quiet=True)
    assert res.state.time == pytest.approx(0.1)
    assert 0 < energy_errors(out).max() < 2e-3
    ref = read_snapshot(out / "snapshot_0000.hdf5")[1].meta["EnergyReference"]
    assert read_snapshot(out / "snapshot_0002.hdf5")[1].meta["EnergyReference"] == ref
    res = driver.run(cfg, output_dir=tmp_path / "re", restart=out / "snapshot_0001.hdf5",
                     quiet=True, max_steps=1)
    assert read_snapshot(res.snapshots[-1])[1].meta["EnergyReference"] == ref
    assert res.snapshots[-1].name == "snapshot_0002.hdf5"


def test_command_line_names_the_bound_in_one_line(tmp_path, capsys) -> None:
    """Through `python -m pysph_iad NAMELIST`: a bound below the scheme's own error (1e-6; the
    12^3 blast's first step errs by ~4e-4) stops the run at its first step, in one line."""
    from pysph_iad.cli.main import main
    nml = tmp_path / "tight.nml"
    nml.write_text(NML.format(run="", dt_snap="0.1").replace("&sph", "&timestep energy_error_max=1e-6 /\n&sph"))
    assert main([str(nml), "--output", str(tmp_path / "out"), "--quiet"]) == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "energy_error_max = 1e-06" in lines[0] and "step 1 " in lines[0], lines
    state, _ = assert_healthy(tmp_path / "out" / "snapshot_last_good.hdf5")
    assert state.step == 0


def test_guard_takes_its_reference_after_the_first_evaluation(tmp_path) -> None:
    """A self-gravitating set-up that has not been evaluated (no relaxation: phi = 0 until the
    first force evaluation) must not be judged against E0 without E_pot: the guard starts
    from the evaluated state (scripts/compare_builds.py's shrunk polytrope, which the guard
    once stopped at step 1 with a spurious error of 1.99)."""
    import re

    from pysph_iad.io.diagnostics import read_diagnostics
    text = (Path(__file__).resolve().parents[1] / "inputs" / "polytrope_n1.5.nml").read_text()
    text = re.sub(r"(?m)^(\s*particles\s*=\s*)\S+", r"\g<1>400", text)
    text = re.sub(r"(?m)^(\s*relax\s*=\s*)\S+", r"\g<1>'none'", text)
    text = text.replace("&output", "&output\n  plots = .false.")
    out = tmp_path / "out"
    res = driver.run(config_from_text(text), output_dir=out, quiet=True, max_steps=3)
    assert res.steps == 3
    d = read_diagnostics(out / "diagnostics.csv")
    assert d["e_pot"][0] < 0
    ref = read_snapshot(res.snapshots[-1])[1].meta["EnergyReference"]
    assert ref == pytest.approx(d["e_tot"][0], rel=1e-12)
