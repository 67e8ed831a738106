"""A real, non-editable install: the wheel of this tree in a fresh virtual environment, used from
a folder that is not the source tree. The shipped namelists must come with it (package data)
and the CLI and the studies must find them there.

The wheel is built with this environment's build tools (``pip wheel --no-build-isolation``:
meson-python, meson, ninja, numpy, and gfortran); the fresh venv gets the wheel and its
dependencies through pip's ordinary index. About 30-40 s on 2 cores (most of it pip), so it
is in the default suite; ``-m 'not install'`` leaves it out.
"""
from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = [
    pytest.mark.install,
    pytest.mark.skipif(shutil.which("gfortran") is None, reason="gfortran is needed to build"),
    pytest.mark.skipif(importlib.util.find_spec("mesonpy") is None,
                       reason="meson-python is needed to build (--no-build-isolation)"),
]


def _run(cmd: list, cwd: Path, env: dict | None = None, timeout: float = 600
         ) -> subprocess.CompletedProcess:
    p = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True,
                       timeout=timeout)
    assert p.returncode == 0, f"{cmd}\n--- stdout\n{p.stdout[-3000:]}\n--- stderr\n{p.stderr[-3000:]}"
    return p


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> tuple[Path, Path]:
    """(the fresh venv's python, a working folder outside the source tree)."""
    base = tmp_path_factory.mktemp("install")
    env = dict(os.environ)
    # meson and ninja of this environment (a venv's bin is not on PATH unless activated)
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    env.pop("PYTHONPATH", None)
    wheels = base / "wheels"
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--disable-pip-version-check",
          "--no-build-isolation", "--no-deps", "-w", wheels, f"-Cbuild-dir={base / 'build'}",
          ROOT], cwd=base, env=env)
    (wheel,) = wheels.glob("pysph_iad-*.whl")
    vdir = base / "venv"
    venv.EnvBuilder(with_pip=True, clear=True).create(vdir)
    py = vdir / "bin" / "python"
    _run([py, "-m", "pip", "install", "-q", "--disable-pip-version-check", wheel], cwd=base,
         env=env)
    work = base / "work"
    work.mkdir()
    return py, work


def _cli(py: Path, cwd: Path, *args) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["OMP_NUM_THREADS"] = "1"
    return _run([py, "-m", "pysph_iad", *args], cwd=cwd, env=env, timeout=300)


def test_package_and_inputs_come_from_the_install(installed) -> None:
    py, work = installed
    p = _run([py, "-c", "import importlib.resources as r, pysph_iad, pysph_iad._core;"
              "print(pysph_iad.__file__); print(r.files('pysph_iad') / 'inputs')"], cwd=work)
    pkg, inputs = map(Path, p.stdout.split())
    site = py.parents[1]
    assert site in pkg.parents and ROOT not in pkg.parents, pkg
    assert site in inputs.parents and inputs.is_dir(), inputs
    assert sorted(x.name for x in inputs.glob("*.nml")) == sorted(
        x.name for x in (ROOT / "inputs").glob("*.nml"))


def test_run_a_shipped_scene_by_name(installed) -> None:
    py, work = installed
    p = _cli(py, work, "sedov", "--max-steps", "1", "--output", "by_name", "--threads", "1")
    assert "(shipped)" in p.stdout, p.stdout
    assert (work / "by_name" / "snapshot_0001.hdf5").is_file()
    assert not (work / "output").exists()


def test_run_a_shipped_scene_by_source_tree_path(installed) -> None:
    py, work = installed
    _cli(py, work, "inputs/sedov.nml", "--max-steps", "1", "--output", "by_path", "--quiet")
    assert (work / "by_path" / "snapshot_0001.hdf5").is_file()


def test_list_and_console_script(installed) -> None:
    py, work = installed
    out = _run([py.parent / "pysph-iad", "list"], cwd=work).stdout
    for nml in (ROOT / "inputs").glob("*.nml"):
        assert nml.stem in out, nml.stem


def test_studies_find_the_shipped_namelists(installed) -> None:
    py, work = installed
    p = _run([py, "-c", "from pysph_iad.studies import polytrope, thermal_wave, compare\n"
              "print(polytrope.case_config(1.5, 'std', quick=True).path)\n"
              "print(thermal_wave.case_config('perturbed', 25, 'std', nside=8).path)"], cwd=work)
    site = py.parents[1]
    for line in p.stdout.split():
        assert site in Path(line).parents and Path(line).is_file(), line
