"""The command line, as a user meets it: `python -m pysph_iad ...` in a fresh process."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from pysph_iad.io.snapshot import read_snapshot

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TINY = """&run scene='sedov' t_end=0.05 /
&sph nb=30 /
&output dt_snap=0.001 plots={plots} progress_every=1 /
&sedov nside=8 /
"""


def cli(cwd: Path, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pysph_iad", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


def no_traceback(p: subprocess.CompletedProcess) -> None:
    assert "Traceback" not in p.stderr and "Traceback" not in p.stdout, p.stderr


def assert_pngs(paths: list[Path]) -> None:
    assert paths
    for png in paths:
        assert png.is_file(), png
        assert png.read_bytes()[:8] == PNG_MAGIC, png
        assert png.stat().st_size > 5000, png


def test_help(tmp_path) -> None:
    p = cli(tmp_path, "--help")
    assert p.returncode == 0, p.stderr
    for opt in ("--threads", "--output", "--restart", "--max-steps", "plot", "keys"):
        assert opt in p.stdout, opt
    assert not list(tmp_path.iterdir())


def test_unknown_key_fails_before_any_work(tmp_path) -> None:
    nml = tmp_path / "bad.nml"
    nml.write_text(TINY.format(plots=".false.").replace("nb=30", "nb=30 shceme='iad0'"))
    p = cli(tmp_path, nml, "--output", "out")
    assert p.returncode == 1
    no_traceback(p)
    err = p.stderr
    assert "bad.nml" in err and "&sph" in err and "shceme" in err, err
    assert "did you mean 'scheme'" in err, err
    # nothing was created: neither the --output folder nor the default one
    assert sorted(x.name for x in tmp_path.iterdir()) == ["bad.nml"]
    # same without --output: the default output/<scene> must not appear either
    p = cli(tmp_path, nml)
    assert p.returncode == 1
    assert sorted(x.name for x in tmp_path.iterdir()) == ["bad.nml"]


def test_missing_namelist(tmp_path) -> None:
    p = cli(tmp_path, "nope.nml")
    assert p.returncode == 1
    no_traceback(p)
    assert "nope.nml" in p.stderr and "not found" in p.stderr, p.stderr
    assert not list(tmp_path.iterdir())


def test_missing_restart_snapshot(tmp_path) -> None:
    nml = tmp_path / "tiny.nml"
    nml.write_text(TINY.format(plots=".false."))
    p = cli(tmp_path, nml, "--restart", "gone.hdf5", "--output", "out")
    assert p.returncode == 1
    no_traceback(p)
    assert "gone.hdf5" in p.stderr and "does not exist" in p.stderr, p.stderr
    assert not (tmp_path / "out").exists()


def test_negative_threads(tmp_path) -> None:
    nml = tmp_path / "tiny.nml"
    nml.write_text(TINY.format(plots=".false."))
    p = cli(tmp_path, nml, "--threads", "-1", "--output", "out")
    assert p.returncode == 1
    no_traceback(p)
    assert "--threads" in p.stderr
    assert not (tmp_path / "out").exists()


def test_runtime_failure_exit_code(tmp_path) -> None:
    """A run that fails (here: dt_floor) exits 1 with the message and the last good file."""
    nml = tmp_path / "tiny.nml"
    nml.write_text(TINY.format(plots=".false.").replace("t_end=0.05", "t_end=0.05 dt_floor=1.0"))
    p = cli(tmp_path, nml, "--output", "out", "--threads", "1")
    assert p.returncode == 1
    no_traceback(p)
    assert "dt_floor" in p.stderr and "snapshot_last_good.hdf5" in p.stderr, p.stderr
    assert (tmp_path / "out" / "snapshot_last_good.hdf5").is_file()


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    nml = d / "tiny.nml"
    nml.write_text(TINY.format(plots=".true."))
    p = cli(d, nml, "--threads", "1", "--output", "run", "--max-steps", "3")
    return d, p


def test_tiny_run(tiny_run) -> None:
    d, p = tiny_run
    assert p.returncode == 0, p.stderr
    no_traceback(p)
    out = d / "run"
    lines = p.stdout.splitlines()
    progress = [ln for ln in lines if ln.startswith("step")]
    assert len(progress) == 3, p.stdout  # progress_every = 1, --max-steps 3
    pat = re.compile(r"^step +(\d+)  t = \S+ / 0\.05  dt = \S+ \(\w+\)  wall +\S+ s  ETA .*s  "
                     r"nb [\d.]+  IAD fall-backs \d+$")
    for k, ln in enumerate(progress, 1):
        assert pat.match(ln), ln
        assert int(pat.match(ln).group(1)) == k
    assert any(ln.startswith("done: 3 steps") for ln in lines), p.stdout
    snaps = sorted(out.glob("snapshot_*.hdf5"))
    assert len(snaps) >= 2
    final, _ = read_snapshot(snaps[-1])
    assert final.step == 3
    assert (out / "diagnostics.csv").read_text().count("\n") == 1 + 4  # header, steps 0..3
    pngs = sorted(out.glob("*.png"))
    assert "diagnostics.png" in {x.name for x in pngs}
    assert_pngs(pngs)
    assert len([ln for ln in lines if ln.startswith("plot: ")]) == len(pngs)
    assert p.stderr.strip() == "", p.stderr  # no warnings, no f2py copy reports


def test_plot_subcommand(tiny_run, tmp_path) -> None:
    d, _ = tiny_run
    snap = sorted((d / "run").glob("snapshot_*.hdf5"))[-1]
    p = cli(tmp_path, "plot", snap, "--output", "figs")
    assert p.returncode == 0, p.stderr
    no_traceback(p)
    pngs = sorted((tmp_path / "figs").glob("*.png"))
    assert_pngs(pngs)
    assert {(tmp_path / x).resolve() for x in p.stdout.split()} == {x.resolve() for x in pngs}


def test_plot_missing_snapshot(tmp_path) -> None:
    p = cli(tmp_path, "plot", "gone.hdf5")
    assert p.returncode == 1
    no_traceback(p)
    assert "gone.hdf5" in p.stderr


def test_keys(tmp_path) -> None:
    p = cli(tmp_path, "keys")
    assert p.returncode == 0, p.stderr
    out = p.stdout
    assert "| key | type | default | units | meaning |" in out
    for g in ("run", "domain", "sph", "viscosity", "eos", "timestep", "output", "sedov"):
        assert f"### `&{g}`" in out, g
    assert "| `dt_floor` |" in out and "| `scheme` |" in out


def test_progress_durations() -> None:
    from pysph_iad.run.driver import duration
    assert duration(0.04) == "  0.0 s"
    assert duration(59.94) == " 59.9 s"
    assert duration(125.4) == "2 min 05 s"
    assert duration(7385.0) == "2 h 03 min"
    assert duration(float("nan")) == "    ? s"


def test_keys_into_a_closed_pipe(tmp_path) -> None:
    """`python -m pysph_iad keys | head`: the reader is gone before the table is written."""
    p = subprocess.Popen([sys.executable, "-m", "pysph_iad", "keys"], cwd=tmp_path,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    p.stdout.close()  # before the child has even imported the package
    err = p.stderr.read()
    p.wait(timeout=60)
    assert "Traceback" not in err and "BrokenPipe" not in err, err


# --- shipped namelists: found by name or as inputs/<name>.nml from any folder ---------------

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted(x.stem for x in (ROOT / "inputs").glob("*.nml"))


def test_shipped_names_are_the_source_trees_inputs() -> None:
    from pysph_iad.config.shipped import shipped_namelist, shipped_names
    assert shipped_names() == SHIPPED
    for name in SHIPPED:
        assert shipped_namelist(name).read_text() == (ROOT / "inputs" / f"{name}.nml").read_text()
        assert shipped_namelist(f"{name}.nml") == shipped_namelist(name)


def test_no_scene_name_shadows_a_subcommand() -> None:
    from pysph_iad.cli.main import SUBCOMMANDS
    assert not set(SHIPPED) & set(SUBCOMMANDS)
    assert not {s for s in SHIPPED if s.startswith("-")}


@pytest.mark.parametrize("arg", ["sedov", "sedov.nml", "inputs/sedov.nml", "polytrope_n1.5",
                                 "inputs/thermal_wave_perturbed.nml"])
def test_resolve_a_shipped_namelist_from_another_folder(arg, tmp_path, monkeypatch) -> None:
    from pysph_iad.config.shipped import resolve_namelist, shipped_namelist
    monkeypatch.chdir(tmp_path)
    path, shipped = resolve_namelist(arg)
    assert shipped and path == shipped_namelist(Path(arg).name)
    assert path.is_absolute() and path.is_file()


def test_a_file_in_the_working_directory_wins(tmp_path, monkeypatch) -> None:
    from pysph_iad.config.shipped import resolve_namelist
    monkeypatch.chdir(tmp_path)
    (tmp_path / "inputs").mkdir()
    (tmp_path / "inputs" / "sedov.nml").write_text(TINY.format(plots=".false."))
    (tmp_path / "sedov.nml").write_text(TINY.format(plots=".false."))
    assert resolve_namelist("inputs/sedov.nml") == (Path("inputs/sedov.nml"), False)
    assert resolve_namelist("sedov.nml") == (Path("sedov.nml"), False)
    # a folder is no namelist: an earlier run's `--output sedov` does not hide the scene
    (tmp_path / "sedov").mkdir()
    assert resolve_namelist("sedov")[1]


@pytest.mark.parametrize("arg", ["sedv", "inputs/nope.nml", "elsewhere/sedov.nml",
                                 "inputs/sub/sedov.nml", "/no/such/sedov.nml"])
def test_resolve_unknown_names_lists_the_shipped_ones(arg, tmp_path, monkeypatch) -> None:
    from pysph_iad.config.shipped import resolve_namelist
    from pysph_iad.core.errors import PysphError
    monkeypatch.chdir(tmp_path)
    with pytest.raises(PysphError) as e:
        resolve_namelist(arg)
    msg = str(e.value)
    assert arg in msg and "not found" in msg and all(s in msg for s in SHIPPED), msg
    assert ("did you mean 'sedov'" in msg) == (arg == "sedv"), msg


def test_unknown_scene_name_on_the_command_line(tmp_path) -> None:
    p = cli(tmp_path, "sedv", "--output", "out")
    assert p.returncode == 1
    no_traceback(p)
    assert "did you mean 'sedov'" in p.stderr and "polytrope_n2.5" in p.stderr, p.stderr
    assert p.stderr.count("\n") == 1, p.stderr  # one line
    assert not list(tmp_path.iterdir())


def test_list(tmp_path) -> None:
    p = cli(tmp_path, "list")
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert [ln.split()[0] for ln in lines[:len(SHIPPED)]] == SHIPPED
    assert "Sedov-Taylor point blast, 3D" in p.stdout
    assert not list(tmp_path.iterdir())


def test_run_a_shipped_scene_by_name_from_another_folder(tmp_path) -> None:
    p = cli(tmp_path, "sedov", "--max-steps", "1", "--threads", "1", "--output", "out")
    assert p.returncode == 0, p.stderr
    no_traceback(p)
    assert p.stdout.splitlines()[0].startswith("namelist: ") and "(shipped)" in p.stdout
    assert (tmp_path / "out" / "snapshot_0001.hdf5").is_file()


def test_studies_need_no_source_tree_working_directory(tmp_path, monkeypatch) -> None:
    from pysph_iad.config.shipped import shipped_namelist
    from pysph_iad.studies import polytrope, thermal_wave
    monkeypatch.chdir(tmp_path)
    cfg = polytrope.case_config(2.5, "std", quick=True)
    assert Path(cfg.path) == shipped_namelist("polytrope_n2.5") and cfg.scene.particles == 1000
    cfg = thermal_wave.case_config("lattice", 25, "iad0", nside=8)
    assert Path(cfg.path) == shipped_namelist("thermal_wave") and cfg.sph.nb == 25
