"""The run's own edges: each a one-line message, a non-zero exit, no traceback, nothing
half-written (output folders, memory, command-line values, a killed writer's temporaries)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

TINY = """&run scene='sedov' t_end=0.05 /
&sph nb=30 /
&output dt_snap=0.01 plots=.false. /
&sedov nside={nside} /
"""


def cli(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pysph_iad", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def refused(p: subprocess.CompletedProcess, *words: str) -> str:
    assert p.returncode != 0, p.stdout
    assert "Traceback" not in p.stderr, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pysph_iad: error:"), p.stderr
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def nml(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.nml"
    path.write_text(TINY.format(nside=8))
    return path


@pytest.mark.parametrize("where", ["under_file", "proc"])
def test_unwritable_output_folder(tmp_path: Path, nml: Path, where: str) -> None:
    if where == "under_file":
        (tmp_path / "plain").write_text("x")
        out = tmp_path / "plain" / "run"
    else:
        out = Path("/proc/pysph_iad_test/run")
    refused(cli(tmp_path, nml, "--output", out, "--max-steps", "1"),
            "output folder", "cannot be created or written")


def test_read_only_output_folder(tmp_path: Path, nml: Path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    # root ignores permission bits; a read-only bind mount is not available either
    ro.chmod(0o500)
    try:
        probe = ro / "probe"
        try:
            probe.write_text("x")
            probe.unlink()
            pytest.skip("this user can write into a read-only folder (root)")
        except OSError:
            pass
        refused(cli(tmp_path, nml, "--output", ro, "--max-steps", "1"), "cannot be created")
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o700)


def test_unwritable_folder_in_process(tmp_path: Path, nml: Path) -> None:
    """The check itself, for a folder the test can make unwritable whoever runs it."""
    from pysph_iad.core.errors import PysphError
    from pysph_iad.run.edges import check_output_dir
    (tmp_path / "f").write_text("")
    with pytest.raises(PysphError, match="cannot be created or written"):
        check_output_dir(tmp_path / "f" / "sub")


def test_scene_too_large_is_refused_up_front(tmp_path: Path) -> None:
    path = tmp_path / "huge.nml"
    path.write_text(TINY.format(nside=512))
    line = refused(cli(tmp_path, path, "--output", tmp_path / "out"),
                   "GiB", "134217728 particles", "--ignore-memory")
    assert not (tmp_path / "out").exists(), line


def test_memory_estimate_uses_the_benchmark() -> None:
    from pysph_iad.run.edges import estimate_bytes
    assert estimate_bytes(10**6, 100) == pytest.approx(1125e6)   # iad0, 32^3 peak B/particle


@pytest.mark.parametrize("args, words", [
    (("--max-steps", "-1"), ("--max-steps -1", ">= 0")),
    (("--threads", "100000"), ("--threads 100000", "cores")),
    (("--threads", "-2"), ("--threads -2",)),
])
def test_command_line_values_are_validated(tmp_path: Path, nml: Path, args, words) -> None:
    refused(cli(tmp_path, nml, "--output", tmp_path / "out", *args), *words)
    assert not (tmp_path / "out").exists()


def test_killed_writers_temporaries_are_removed(tmp_path: Path, nml: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = out / f".snapshot_0003.hdf5.tmp-{dead.pid}"
    stale.write_bytes(b"half a file")
    p = cli(tmp_path, nml, "--output", out, "--max-steps", "1")
    assert p.returncode == 0, p.stderr
    assert not stale.exists()
    assert "left by a killed snapshot writer" in p.stdout
    assert not list(out.glob(".*tmp-*"))


def test_immutable_output_folder(tmp_path: Path, nml: Path) -> None:
    """chattr +i stops even root; skipped where the filesystem or the user cannot set it."""
    import shutil
    imm = tmp_path / "immutable"
    imm.mkdir()
    if shutil.which("chattr") is None or subprocess.run(["chattr", "+i", str(imm)],
                                                        capture_output=True).returncode:
        pytest.skip("chattr +i is not available here")
    try:
        refused(cli(tmp_path, nml, "--output", imm, "--max-steps", "1"),
                "output folder", "Operation not permitted")
        assert list(imm.iterdir()) == []
    finally:
        subprocess.run(["chattr", "-i", str(imm)], check=False)


@pytest.mark.parametrize("args, words", [
    (("--output", ""), ("--output", "empty folder")),
    (("--frobnicate",), ("unrecognized arguments", "--frobnicate")),
])
def test_command_line_errors_are_one_line(tmp_path: Path, nml: Path, args, words) -> None:
    """An empty --output (which would be the current folder) and a typo: one line, not the
    usage block, and nothing written where the run was started."""
    before = sorted(tmp_path.iterdir())
    refused(cli(tmp_path, nml, *args), *words)
    assert sorted(tmp_path.iterdir()) == before


def test_restart_refuses_a_namelist_that_changes_the_run(tmp_path: Path, nml: Path) -> None:
    """--restart with a namelist whose physics or method keys differ from the snapshot's
    stored namelist: refused with the list of differences, before any work; --allow-changes
    goes on (and says so); a restart at t_end: refused, nothing written. A longer t_end and
    other outputs are a continuation, not a change."""
    out = tmp_path / "out"
    p = cli(tmp_path, nml, "--output", out, "--quiet")
    assert p.returncode == 0, p.stderr
    snaps = sorted(out.glob("snapshot_0*.hdf5"))
    first, last = snaps[1], snaps[-1]
    changed = tmp_path / "changed.nml"
    changed.write_text(TINY.format(nside=8).replace("&sph nb=30 /", "&sph nb=30 scheme='std' /\n"
                                                    "&eos gamma=1.4 /"))
    line = refused(cli(tmp_path, changed, "--output", out, "--restart", first, "--quiet"),
                   "--restart", "&sph scheme: 'iad0' -> 'std'", "&eos gamma", "--allow-changes")
    assert "t_end" not in line
    assert sorted(out.glob("snapshot_0*.hdf5")) == snaps          # nothing written
    p = cli(tmp_path, changed, "--output", tmp_path / "out3", "--restart", first, "--allow-changes")
    assert p.returncode == 0, p.stderr
    assert "changed settings" in p.stdout and "&sph scheme" in p.stdout
    refused(cli(tmp_path, nml, "--output", out, "--restart", last, "--quiet"),
            "t_end", "nothing to do")
    longer = tmp_path / "longer.nml"
    longer.write_text(TINY.format(nside=8).replace("t_end=0.05", "t_end=0.06")
                      .replace("dt_snap=0.01", "dt_snap=0.005"))
    p = cli(tmp_path, longer, "--output", tmp_path / "out2", "--restart", last, "--quiet")
    assert p.returncode == 0, p.stderr


def test_set_changes_a_key_for_one_run(tmp_path: Path, nml: Path) -> None:
    """--set group.key=value (repeatable) changes namelist keys for one run, values read as a
    namelist's (a bare or quoted string, a logical, a number); the snapshots store the namelist
    as it ran (the overrides named in its first lines); an unknown key is refused by name with
    the loader's suggestion, a malformed item in one line; nothing is written for either."""
    from pysph_iad.io.snapshot import read_snapshot
    out = tmp_path / "out"
    p = cli(tmp_path, nml, "--output", out, "--quiet", "--set", "sph.scheme=std",
            "--set", "sph.nb=40", "--set", "output.plots=.false.")
    assert p.returncode == 0, p.stderr
    _, meta = read_snapshot(sorted(out.glob("snapshot_0*.hdf5"))[0])
    assert "! overridden: &sph scheme = 'std'" in meta.namelist_text
    assert "! overridden: &sph nb = 40" in meta.namelist_text
    refused(cli(tmp_path, nml, "--output", tmp_path / "o2", "--set", "sph.nbb=60"),
            "&sph nbb", "did you mean 'nb'")
    refused(cli(tmp_path, nml, "--output", tmp_path / "o2", "--set", "nb60"), "--set", "group.key=value")
    assert not (tmp_path / "o2").exists()
