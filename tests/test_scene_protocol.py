"""The scene protocol (pysph_iad.scenes.base): a throw-away scene registered here runs through
the driver end to end, its cross_check stops a bad namelist at load time, and `plot` and
`compare` overlay its exact solution and table its metrics with no scene-specific code."""
from __future__ import annotations

import ast
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from pysph_iad.analysis.plots import plot_snapshot
from pysph_iad.config.namelist import param
from pysph_iad.core import fields
from pysph_iad.core.errors import ConfigError
from pysph_iad.io.diagnostics import read_series
from pysph_iad.io.snapshot import read_snapshot
from pysph_iad.run.driver import run
from pysph_iad.scenes import ExactSolution, Metric, Scene, get_scene, register_scene, unregister_scene
from pysph_iad.scenes.loader import config_from_text, load_config
from pysph_iad.studies.compare import compare

PKG = Path(__file__).resolve().parents[1] / "pysph_iad"
TAG = fields.declare(fields.Field("blob_tag", np.int32, (), "evolved", "BlobTag",
                                  doc="test-only: 1 for particles in the central blob"))


@dataclass(frozen=True, kw_only=True)
class BlobParams:
    """Test-only: a uniform periodic lattice, slightly stirred."""
    nside: int = param(8, doc="Particles per side.", min=4)
    rho0: float = param(1.0, doc="Density.", min=0, min_exclusive=True)
    stir: float = param(1e-3, doc="Velocity amplitude.", min=0)


class Blob(Scene):
    name = "blob"
    params = BlobParams
    fields = ("blob_tag",)
    monitor_columns = ("rho_mean",)
    metrics = (Metric("rho_error", "rho error", "{:.3e}", legend="err {:.1e}"),)
    calls: list[str] = []

    def cross_check(self, cfg):
        self.calls.append("cross_check")
        if cfg.sph.scheme == "std":
            return [("sph", "scheme", "the blob scene wants an IAD scheme")]
        return []

    def setup(self, cfg, outdir=None):
        from pysph_iad.core.state import ParticleState
        from pysph_iad.geometry.kernels import eta_from_nb
        from pysph_iad.scenes.ics.lattice import cubic

        p = cfg.scene
        lo, hi = np.array(cfg.domain.box_lo), np.array(cfg.domain.box_hi)
        pos = cubic(3, p.nside, lo, hi)
        n = pos.shape[0]
        vel = p.stir * np.random.default_rng(1).normal(size=(n, 3))
        st = ParticleState(pos=pos, vel=vel, mass=np.full(n, p.rho0 * np.prod(hi - lo) / n),
                           u=np.ones(n), h=np.full(n, eta_from_nb(cfg.sph.nb, 3) / p.nside),
                           ids=np.arange(1, n + 1), extra_fields=self.fields)
        st.blob_tag[:] = (np.linalg.norm(pos, axis=1) < 0.25).astype(np.int32)
        return st

    def monitor(self, cfg, state):
        return {"rho_mean": float(state.rho.mean())}

    def measure(self, cfg, state):
        return {"rho_error": float(np.abs(state.rho / cfg.scene.rho0 - 1).mean())}

    def report(self, cfg, state, outdir):
        res = self.measure(cfg, state) | {"tagged": int(state.blob_tag.sum())}
        (Path(outdir) / "blob.json").write_text(json.dumps(res))
        return res

    def exact(self, cfg, t):
        rho0 = cfg.scene.rho0
        return ExactSolution("uniform blob", lambda r: {"density": np.full_like(r, rho0)},
                             marks=(("blob R", 0.25),))

    def figures(self, cfg, state, outdir):
        fig = Figure(figsize=(3, 3))
        fig.add_subplot().hist(state.rho, bins=20)
        path = Path(outdir) / "blob_rho.png"
        fig.savefig(path)
        return [path]


NML = """&run scene = 'blob', t_end = 0.02 /
&sph nb = 40, scheme = '{scheme}' /
&output dt_snap = 0.01, plots = {plots}, progress_every = 1000 /
&blob nside = 8 /
"""


@pytest.fixture
def blob():
    scene = register_scene(Blob())
    Blob.calls.clear()
    yield scene
    unregister_scene("blob")


def test_registered_scene_is_found_and_forgotten(blob) -> None:
    assert get_scene("blob") is blob
    unregister_scene("blob")
    with pytest.raises(KeyError, match="no scene 'blob'"):
        get_scene("blob")
    with pytest.raises(ConfigError, match="&run scene"):
        config_from_text(NML.format(scheme="iad0", plots=".false."))
    register_scene(blob)
    with pytest.raises(ValueError, match="already registered"):
        register_scene(type("Other", (Blob,), {})())


def test_cross_check_is_one_config_error_at_load_time(blob, tmp_path: Path) -> None:
    f = tmp_path / "bad.nml"
    f.write_text(NML.format(scheme="std", plots=".false."))
    with pytest.raises(ConfigError) as err:
        load_config(f)
    assert str(err.value).startswith(f"{f}: &sph scheme: the blob scene wants an IAD scheme")
    assert (err.value.path, err.value.group, err.value.key) == (str(f), "sph", "scheme")
    assert Blob.calls == ["cross_check"] and not list(tmp_path.glob("*.hdf5"))
    # an override is named as such
    with pytest.raises(ConfigError, match=r"wants an IAD scheme \(value from an override\)"):
        load_config(_ok(tmp_path), {"sph": {"scheme": "std"}})


def _ok(tmp_path: Path) -> Path:
    f = tmp_path / "ok.nml"
    f.write_text(NML.format(scheme="iad0", plots=".false."))
    return f


def test_throwaway_scene_runs_end_to_end(blob, tmp_path: Path) -> None:
    cfg = config_from_text(NML.format(scheme="iad0", plots=".true."), "<blob>")
    res = run(cfg, output_dir=tmp_path, quiet=True)
    # setup -> fields carried -> monitor every step -> report at t_end -> figures with plots
    assert res.state.has("blob_tag") and res.report["tagged"] == int(res.state.blob_tag.sum()) > 0
    assert json.loads((tmp_path / "blob.json").read_text())["tagged"] == res.report["tagged"]
    series = read_series(tmp_path / "scene_diagnostics.csv")
    assert series["step"].size == res.steps + 1 and np.all(series["rho_mean"] > 0)
    assert (tmp_path / "blob_rho.png").is_file() and (tmp_path / "diagnostics.png").is_file()
    state, _ = read_snapshot(res.snapshots[-1], ("blob_tag",))
    assert np.array_equal(np.sort(state.blob_tag), np.sort(res.state.blob_tag))
    # and a restart requires and carries the scene's field
    again = run(cfg, output_dir=tmp_path / "re", quiet=True, restart=res.snapshots[1])
    assert again.state.has("blob_tag") and again.report["tagged"] == res.report["tagged"]


def test_plot_and_compare_use_the_scenes_exact_and_metrics(blob, tmp_path: Path) -> None:
    dirs = []
    for scheme in ("iad0", "iad0_vector"):
        cfg = config_from_text(NML.format(scheme=scheme, plots=".false."), f"<{scheme}>")
        dirs.append(run(cfg, output_dir=tmp_path / scheme, quiet=True).output_dir)
    snap = sorted(dirs[0].glob("snapshot_0*.hdf5"))[-1]
    forced = plot_snapshot(snap, tmp_path / "forced", exact="blob")[-1].read_bytes()
    auto = plot_snapshot(snap, tmp_path / "auto")[-1].read_bytes()
    without = plot_snapshot(snap, tmp_path / "none", exact=None)[-1].read_bytes()
    assert forced == auto != without
    with pytest.raises(ValueError, match="the scene is 'blob', not 'sedov'"):
        plot_snapshot(snap, tmp_path / "x", exact="sedov")
    png, table = compare(dirs, tmp_path / "cmp.png")
    head, _, *rows = table.splitlines()
    assert head == "| run | scheme | N | steps | wall s | rho error | max abs(dE)/E0 |"
    assert len(rows) == 2 and all(float(r.split("|")[6]) < 0.1 for r in rows)
    assert png.is_file()


def _code_strings_and_imports(path: Path) -> tuple[set[str], list[str]]:
    """The modules a file imports, and its string constants that are not docstrings."""
    tree = ast.parse(path.read_text())
    docs = {id(n.body[0].value) for n in ast.walk(tree)
            if isinstance(n, (ast.Module, ast.FunctionDef, ast.ClassDef)) and n.body
            and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
    mods: set[str] = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.Import):
            mods |= {a.name for a in n.names}
        elif isinstance(n, ast.ImportFrom):
            mods |= {n.module or ""} | {f"{n.module}.{a.name}" for a in n.names}
    strings = [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
               and isinstance(n.value, str) and id(n) not in docs]
    return mods, strings


@pytest.mark.parametrize("module, strings_too", [("analysis/plots.py", True), ("studies/compare.py", True),
                                                ("run/driver.py", True), ("cli/main.py", False)])
def test_generic_modules_know_no_scene(module: str, strings_too: bool) -> None:
    """No import of a scene or its reference solution; in plots and compare not even a
    scene's name in the code (``__main__`` names the shipped 'sedov' as the example to run)."""
    mods, strings = _code_strings_and_imports(PKG / module)
    builtin = ("sedov", "thermal_wave", "polytrope", "lane_emden")
    bad = {m for m in mods if any(b in m for b in builtin)}
    assert not bad, f"{module} imports {bad}"
    if strings_too:
        assert not [s for s in strings if any(b in s.lower() for b in builtin)], module
