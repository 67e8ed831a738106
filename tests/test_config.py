"""Namelist configuration: parsing, defaults, round trip, and one readable error per bad input."""
from __future__ import annotations

import ast
import dataclasses
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from pysph_iad.config.namelist import param
from pysph_iad.config.schema import CORE_GROUPS, DomainConfig, RunConfig
from pysph_iad.core.errors import ConfigError
from pysph_iad.scenes import (
    register_scene_params,
    registered_scenes,
    scene_params_class,
    scene_registry,
    unregister_scene_params,
)
from pysph_iad.scenes.loader import config_from_text, config_to_namelist_text, keys_markdown, load_config
from pysph_iad.scenes.sedov.params import SedovParams

#: the built-in scenes (registered on import), and the names a bad &run scene is told of (with
#: this module's own test scene)
_BUILTIN = tuple(sorted(registered_scenes()))
_ONE_OF = ", ".join(repr(n) for n in sorted({*_BUILTIN, "pathscene"}))


@dataclass(frozen=True, kw_only=True)
class PathSceneParams:
    """A test-only scene with a key naming a file that must exist."""
    initial_snapshot: str = param("", doc="Snapshot to start from (empty: none).", is_path=True)
    level: int = param(1, doc="A test integer.", min=0)


@pytest.fixture(autouse=True)
def path_scene():
    """Register the test-only scene for each test, and leave the registry as it was."""
    register_scene_params("pathscene", PathSceneParams)
    yield
    unregister_scene_params("pathscene")


RUN = "&run scene = 'sedov', t_end = 0.1 /\n"

FULL = """! every group, every value away from its default
&run
    scene = 'sedov', t_end = 2.5, max_steps = 100, dt_floor = 1d-10, threads = 4
/
&domain ndim = 2, box_lo = -1.0, -2.0, box_hi = 1.0, 2.0, periodic = .false., T /
&sph
    kernel = 'm4', kernel_index = 6, nb = 57.5, scheme = 'hybrid', beta0 = 0.5,
    iad_cond_min = 0.01, h_tol = 1e-6, ntab = 5000
/
&viscosity alpha = 0.5, beta = 1.0 /
&eos kind = 'ideal', gamma = 1.4 /
&timestep courant = 0.2, force = 0.1, energy = 0.15, dt_max = 0.01 /
&output dir = 'runs/it''s', dt_snap = 0.5, prefix = 'snap', plots = .false., progress_every = 3 /
&sedov
    nside = 16, rho0 = 2.0, e_blast = 3.0, p_ambient = 0.0, deposit = 'gaussian',
    r_deposit = 0.05, lattice = 'close_packed', perturb = 0.1, seed = 7
/
"""


def test_full_namelist_parses_every_value(tmp_path: Path) -> None:
    f = tmp_path / "full.nml"
    f.write_text(FULL)
    cfg = load_config(f)
    assert cfg.path == str(f) and cfg.text == FULL
    assert cfg.run == RunConfig(scene="sedov", t_end=2.5, max_steps=100, dt_floor=1e-10,
                                threads=4)
    # 2D lists are padded with the third default value
    assert cfg.domain == DomainConfig(ndim=2, box_lo=(-1.0, -2.0, -0.5), box_hi=(1.0, 2.0, 0.5),
                                      periodic=(False, True, True))
    assert cfg.sph.kernel == "m4" and cfg.sph.scheme == "hybrid" and cfg.sph.ntab == 5000
    assert isinstance(cfg.sph.kernel_index, float) and cfg.sph.kernel_index == 6.0
    assert cfg.eos.gamma == 1.4 and cfg.timestep.dt_max == 0.01
    assert cfg.output.dir == "runs/it's" and cfg.output.plots is False
    assert cfg.output_dir == Path("runs/it's") and cfg.dt_snap == 0.5
    assert cfg.scene == SedovParams(nside=16, rho0=2.0, e_blast=3.0, p_ambient=0.0,
                                    deposit="gaussian", r_deposit=0.05, lattice="close_packed",
                                    perturb=0.1, seed=7)


def test_round_trip_through_namelist_text(tmp_path: Path) -> None:
    cfg = config_from_text(FULL)
    text = config_to_namelist_text(cfg)
    again = config_from_text(text)
    assert again == cfg                                # path/text are not compared
    assert config_to_namelist_text(again) == text      # the writer is deterministic
    f = tmp_path / "written.nml"
    f.write_text(text)
    assert load_config(f) == cfg
    # every key of every group is written, the scene group included
    for group, obj in cfg.groups().items():
        assert f"&{group}" in text
        for fld in dataclasses.fields(obj):
            assert f"    {fld.name} " in text


def test_defaults() -> None:
    cfg = config_from_text(RUN)
    assert cfg.run == RunConfig(scene="sedov", t_end=0.1)
    assert (cfg.run.max_steps, cfg.run.dt_floor, cfg.run.threads) == (0, 1e-12, 0)
    assert cfg.domain == DomainConfig()
    assert cfg.domain.ndim == 3 and cfg.domain.box_lo == (-0.5, -0.5, -0.5)
    assert cfg.domain.box_hi == (0.5, 0.5, 0.5) and cfg.domain.periodic == (True, True, True)
    s = cfg.sph
    assert (s.kernel, s.kernel_index, s.nb, s.scheme) == ("sinc", 5.0, 100.0, "iad0")
    assert (s.beta0, s.iad_cond_min, s.h_tol, s.ntab) == (0.9, 1e-3, 1e-5, 20000)
    assert (cfg.viscosity.alpha, cfg.viscosity.beta) == (1.0, 2.0)
    assert cfg.eos.kind == "ideal" and cfg.eos.gamma == pytest.approx(5 / 3)
    t = cfg.timestep
    assert (t.courant, t.force, t.energy, t.dt_max) == (0.3, 0.25, 0.3, 0.0)
    o = cfg.output
    assert (o.dir, o.dt_snap, o.prefix, o.plots, o.progress_every) == ("", 0.0, "snapshot",
                                                                       True, 10)
    assert cfg.output_dir == Path("output") / "sedov"
    assert cfg.dt_snap == pytest.approx(0.01)            # 0 means t_end/10
    assert cfg.scene == SedovParams()
    sp = cfg.scene
    assert (sp.nside, sp.rho0, sp.e_blast, sp.p_ambient, sp.deposit) == (32, 1.0, 1.0, 1e-5,
                                                                         "kernel")
    assert (sp.r_deposit, sp.lattice, sp.perturb, sp.seed) == (0.0, "cubic", 0.0, 1)


def test_config_is_frozen() -> None:
    cfg = config_from_text(RUN)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.sph.nb = 3.0  # type: ignore[misc]


def test_names_are_case_insensitive_and_integers_are_reals() -> None:
    cfg = config_from_text("&RUN Scene = 'Sedov', T_END = 1 /\n&SPH Kernel = 'M4' /")
    assert cfg.run.scene == "sedov" and cfg.sph.kernel == "m4"
    assert isinstance(cfg.run.t_end, float) and cfg.run.t_end == 1.0


def test_overrides_are_applied_and_validated() -> None:
    cfg = config_from_text(RUN, overrides={"output": {"dir": "x"}, "SPH": {"NB": 50}})
    assert cfg.output.dir == "x" and cfg.output_dir == Path("x") and cfg.sph.nb == 50.0
    with pytest.raises(ConfigError, match=r"<string>: &sph nb: expected a real number, got the "
                                          r"string 'lots' \(value from an override\)"):
        config_from_text(RUN, overrides={"sph": {"nb": "lots"}})
    with pytest.raises(ConfigError, match=r"&output dirr: unknown key; did you mean 'dir'\?"):
        config_from_text(RUN, overrides={"output": {"dirr": "x"}})


def test_load_config_with_overrides(tmp_path: Path) -> None:
    f = tmp_path / "a.nml"
    f.write_text("&run scene = 'sedov' /")  # t_end supplied by the override
    assert load_config(f, overrides={"run": {"t_end": 3.0}}).run.t_end == 3.0


def test_all_problems_are_reported_together() -> None:
    text = RUN + "&sph nb = 2, kernel = 'gauss' /\n&eos gamma = 1 /\n&bogus x = 1 /"
    with pytest.raises(ConfigError) as info:
        config_from_text(text, "many.nml")
    lines = str(info.value).splitlines()
    assert len(lines) == 4 and all(line.startswith("many.nml: &") for line in lines)
    assert [(p.group, p.key) for p in info.value.problems] == [   # type: ignore[attr-defined]
        ("sph", "kernel"), ("sph", "nb"), ("eos", "gamma"), ("bogus", None)]
    assert (info.value.group, info.value.key) == ("sph", "kernel")   # the first problem


def test_relative_paths_resolve_against_the_working_directory(tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch
                                                              ) -> None:
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "snap.h5").write_text("")
    (tmp_path / "inputs").mkdir()
    nml = tmp_path / "inputs" / "p.nml"
    nml.write_text("&run scene = 'pathscene', t_end = 1 /\n"
                   "&pathscene initial_snapshot = 'data/snap.h5' /")
    monkeypatch.chdir(tmp_path)
    assert load_config(nml).scene.initial_snapshot == "data/snap.h5"
    monkeypatch.chdir(tmp_path / "inputs")  # next to the namelist is NOT where it is looked for
    with pytest.raises(ConfigError, match=r"&pathscene initial_snapshot: file 'data/snap.h5'"):
        load_config(nml)


# (id, namelist text or None for "no such file", group, key, expected message fragment)
BAD = [
    ("unknown-group", RUN + "&sphh nb = 50 /", "sphh", None,
     "unknown group; did you mean 'sph'?"),
    ("unknown-group-no-match", RUN + "&zzz a = 1 /", "zzz", None,
     "unknown group; valid groups: run, domain, sph"),
    ("unknown-key", RUN + "&sph nbb = 50 /", "sph", "nbb", "unknown key; did you mean 'nb'?"),
    ("unknown-scene-key", RUN + "&sedov nsid = 8 /", "sedov", "nsid",
     "unknown key; did you mean 'nside'?"),
    ("str-for-float", RUN + "&sph nb = '50' /", "sph", "nb",
     "expected a real number, got the string '50'"),
    ("float-for-int", RUN + "&sph ntab = 20000.0 /", "sph", "ntab",
     "expected an integer, got the real 20000.0 (write 20000)"),
    ("nonintegral-int", RUN + "&sedov nside = 32.5 /", "sedov", "nside",
     "expected an integer, got the real 32.5"),
    ("bool-for-float", RUN + "&viscosity alpha = .true. /", "viscosity", "alpha",
     "expected a real number, got the logical .true."),
    ("bool-for-int", "&run scene = 'sedov', t_end = 1, max_steps = T /", "run", "max_steps",
     "expected an integer, got the logical .true."),
    ("int-for-bool", RUN + "&output plots = 1 /", "output", "plots",
     "expected a logical (.true. or .false.), got the integer 1"),
    ("number-for-str", RUN + "&output prefix = 3 /", "output", "prefix",
     "expected a string, got the integer 3"),
    ("no-value", RUN + "&sph nb = /", "sph", "nb", "expected a real number, got no value"),
    ("list-for-scalar", RUN + "&sph nb = 50, 60 /", "sph", "nb",
     "expected a real number, got a list of 2 values"),
    ("out-of-range-excl", RUN + "&sph nb = 4 /", "sph", "nb",
     "4.0 is out of range: need 4 < nb <= 1000"),
    ("out-of-range-max", RUN + "&sedov nside = 1024 /", "sedov", "nside",
     "1024 is out of range: need 4 <= nside <= 512"),
    ("out-of-range-zero", RUN + "&timestep courant = 0 /", "timestep", "courant",
     "0.0 is out of range: need 0 < courant <= 1"),
    ("out-of-range-open", RUN + "&sph iad_cond_min = 1 /", "sph", "iad_cond_min",
     "1.0 is out of range: need 0 < iad_cond_min < 1"),
    ("out-of-range-t_end", "&run scene = 'sedov', t_end = -1 /", "run", "t_end",
     "-1.0 is out of range: need t_end > 0"),
    ("not-finite", RUN + "&eos gamma = nan /", "eos", "gamma", "nan is not a finite number"),
    ("bad-choice", RUN + "&sph kernel = 'gauss' /", "sph", "kernel",
     "'gauss' is not one of 'sinc', 'm4'"),
    ("bad-choice-suggest", RUN + "&sph scheme = 'iad' /", "sph", "scheme",
     "did you mean 'iad0'?"),
    ("bad-ndim", RUN + "&domain ndim = 1 /", "domain", "ndim", "1 is not one of 2, 3"),
    ("unknown-scene", "&run scene = 'sedovv', t_end = 1 /", "run", "scene",
     f"'sedovv' is not one of {_ONE_OF}; did you mean 'sedov'?"),
    ("missing-scene", "&run t_end = 1 /", "run", "scene",
     f"required key is missing (one of {_ONE_OF})"),
    ("missing-t_end", "&run scene = 'sedov' /", "run", "t_end", "required key is missing"),
    ("nonexistent-path", "&run scene = 'pathscene', t_end = 1 /\n"
     "&pathscene initial_snapshot = 'no/such/snap.h5' /", "pathscene", "initial_snapshot",
     "file 'no/such/snap.h5' does not exist"),
    ("other-scene-group", "&run scene = 'pathscene', t_end = 1 /\n&sedov nside = 8 /", "sedov",
     None, "group belongs to scene 'sedov' and is only valid with &run scene = 'sedov', not "
     "'pathscene'"),
    ("box-hi-le-lo", RUN + "&domain box_lo = 0, 0, 0, box_hi = 1, 0, 1 /", "domain", "box_hi",
     "must exceed box_lo in every dimension: box_hi(2) = 0.0 <= box_lo(2) = 0.0"),
    ("box-hi-le-lo-2d", RUN + "&domain ndim = 2, box_lo = 0, 0, box_hi = 1, -1 /", "domain",
     "box_hi", "box_hi(2) = -1.0 <= box_lo(2) = 0.0"),
    ("list-too-short-3d", RUN + "&domain box_lo = 0, 0 /", "domain", "box_lo",
     "expected 3 values, got 2"),
    ("list-too-short-2d", RUN + "&domain ndim = 2, periodic = T /", "domain", "periodic",
     "expected a list of 3 logicals, got the logical .true."),
    ("list-too-long", RUN + "&domain box_hi = 1, 1, 1, 1 /", "domain", "box_hi",
     "expected 3 values, got 4"),
    ("list-too-short-ndim2", RUN + "&domain ndim = 2, box_lo(1) = 0.1 /", "domain", "box_lo",
     "expected 3 values (or 2, one per dimension), got 1"),
    ("scalar-for-list", RUN + "&domain box_lo = 0.0 /", "domain", "box_lo",
     "expected a list of 3 reals, got the real 0.0"),
    ("bad-list-element", RUN + "&domain box_hi = 1, 'a', 1 /", "domain", "box_hi",
     "element 2: expected a real number, got the string 'a'"),
    ("indexed-assignment", RUN + "&domain box_lo(2) = 0.1 /", "domain", "box_lo",
     "indexed assignment not starting at 1 is not supported"),
    ("repeated-group", RUN + "&sph nb = 50 /\n&sph nb = 60 /", "sph", None,
     "group appears more than once"),
    ("syntax-no-terminator", "&run scene = 'sedov', t_end = 1", None, None,
     "namelist syntax error"),
    ("syntax-unterminated-string", "&run scene = 'sedov, t_end = 1 /", None, None,
     "namelist syntax error"),
    ("empty-file", "", None, None, "no namelist group found"),
    ("missing-file", None, None, None, "namelist file not found"),
]


@pytest.mark.parametrize("text, group, key, fragment", [b[1:] for b in BAD],
                         ids=[b[0] for b in BAD])
def test_bad_input_is_one_readable_error(tmp_path: Path, text: str | None, group: str | None,
                                         key: str | None, fragment: str,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "bad.nml"
    if text is not None:
        f.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_config(f)
    err, msg = info.value, str(info.value)
    where = f"{f}: " + (f"&{group} {key}: " if key else f"&{group}: " if group else "")
    assert msg.startswith(where), msg          # names the file, the group and the key
    assert fragment in msg, msg
    assert (err.path, err.group, err.key) == (str(f), group, key)
    assert len(msg.splitlines()) == 1, msg    # exactly one problem, not a cascade
    assert capsys.readouterr().out == ""      # f90nml's parser chatter is swallowed


def test_missing_run_group_reports_both_required_keys() -> None:
    with pytest.raises(ConfigError) as info:
        config_from_text("&sph nb = 50 /", "x.nml")
    assert str(info.value).splitlines() == [
        f"x.nml: &run scene: required key is missing (one of {_ONE_OF})",
        "x.nml: &run t_end: required key is missing"]


def test_keys_markdown_covers_every_field() -> None:
    md = keys_markdown()
    groups = {**CORE_GROUPS, **scene_registry()}
    assert "sedov" in groups and "pathscene" in groups
    for name, cls in groups.items():
        section = md.split(f"### `&{name}`", 1)[1].split("### ", 1)[0]
        assert "| key | type | default | units | meaning |" in section
        for fld in dataclasses.fields(cls):
            assert fld.metadata["doc"].strip(), f"{name}.{fld.name} has no doc"
            row = next(r for r in section.splitlines() if r.startswith(f"| `{fld.name}` |"))
            assert fld.metadata["doc"] in row
    assert "| `t_end` | real | *required* | code time | Time at which the run stops. " \
           "Range: `t_end > 0`. |" in md
    assert "| `box_lo` | real(3) | `-0.5, -0.5, -0.5` | code length |" in md
    assert "One of `'sinc'`, `'m4'`." in md
    assert "Must name an existing file" in md


def test_param_requires_a_doc() -> None:
    with pytest.raises(ValueError, match="doc"):
        param(1, doc="  ")


def test_scene_registry() -> None:
    assert "sedov" in registered_scenes() and scene_params_class("sedov") is SedovParams
    register_scene_params("sedov", SedovParams)  # registering the same class again is harmless
    with pytest.raises(ValueError, match="already registered"):
        register_scene_params("sedov", PathSceneParams)
    with pytest.raises(ValueError, match="clashes with the core group"):
        register_scene_params("sph", PathSceneParams)
    with pytest.raises(ValueError, match="lower-case identifier"):
        register_scene_params("Sedov2", PathSceneParams)

    @dataclass(frozen=True)
    class NoParam:
        x: int = 1

    with pytest.raises(TypeError, match="param"):
        register_scene_params("noparam", NoParam)
    assert "noparam" not in registered_scenes()


def test_config_module_does_not_import_scene_setups() -> None:
    # Reading a config must not load set-up code (numpy, Fortran): only the params modules. A
    # fresh interpreter, since other tests in the session may import the set-ups themselves.
    code = ("import sys; from pysph_iad.scenes.loader import config_from_text; "
            "config_from_text(\"&run scene='sedov', t_end=1 /\"); "
            "print([m for m in sys.modules if m.startswith(('pysph_iad', 'numpy'))])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[1]).stdout
    loaded = set(ast.literal_eval(out))
    # the scene objects (pysph_iad.scenes.<name>) and their params, not their implementations
    assert loaded == {"pysph_iad", "pysph_iad.core.version", "pysph_iad.core.errors",
                      "pysph_iad.core", "pysph_iad.config", "pysph_iad.geometry",   # the layers' packages (docstrings only)
                      "pysph_iad.config.namelist", "pysph_iad.config.groups",
                      "pysph_iad.config.schema", "pysph_iad.scenes.loader", "pysph_iad.scenes",
                      "pysph_iad.geometry.kernel_norms",    # the &sph nb check: plain math, no numpy
                      "pysph_iad.scenes.base", "pysph_iad.scenes.sedov",
                      "pysph_iad.scenes.sedov.params", "pysph_iad.scenes.thermal_wave",
                      "pysph_iad.scenes.thermal_wave.params", "pysph_iad.scenes.polytrope",
                      "pysph_iad.scenes.polytrope.params",
                      "pysph_iad.scenes.growth_scene",      # the 2D growth scenes' shared class
                      *(f"pysph_iad.scenes.{name}{sub}" for name in _BUILTIN for sub in ("", ".params"))}


def _imports(path: Path) -> set[str]:
    """Every module a file imports (at any depth of its code), as absolute names."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}: relative import (the package uses absolute ones)"
            names |= {node.module or ""} | {f"{node.module}.{a.name}" for a in node.names}
    return names


def test_namelist_engine_is_a_leaf_and_config_and_scenes_do_not_import_each_other() -> None:
    pkg = Path(__file__).resolve().parents[1] / "pysph_iad"
    ours = lambda p: {m for m in _imports(p) if m.startswith("pysph_iad")}  # noqa: E731
    assert ours(pkg / "config" / "namelist.py") <= {"pysph_iad.core.errors", "pysph_iad.core.errors.ConfigError"}
    assert not any(m.startswith("pysph_iad.scenes") or m.startswith("pysph_iad.scenes.loader")
                   for m in ours(pkg / "config" / "schema.py"))
    # scenes may name the Config type, but never the loader that imports them
    for path in (p for p in (pkg / "scenes").rglob("*.py") if p.name != "loader.py"):
        bad = {m for m in ours(path) if m.startswith("pysph_iad.scenes.loader")}
        assert not bad, f"{path.name} imports {bad}"
    params = sorted((pkg / "scenes").rglob("params.py"))
    assert len(params) >= 3
    for path in params:  # parameter groups: the engine only
        assert ours(path) <= {"pysph_iad.config.namelist", "pysph_iad.config.namelist.param"}, path
    # a scene package (what validation imports) names only the protocol and its params at
    # module level (the protocol may be a shared Scene subclass such as growth_scene's); its
    # implementation is imported inside the methods
    for path in sorted((pkg / "scenes").glob("*/__init__.py")):
        top = ast.parse(path.read_text()).body
        mods = {n.module for n in top if isinstance(n, ast.ImportFrom)}
        mods |= {a.name for n in top if isinstance(n, ast.Import) for a in n.names}
        assert {m for m in mods if m.startswith("pysph_iad")} <= {
            "pysph_iad.scenes.base", "pysph_iad.scenes.growth_scene",
            f"pysph_iad.scenes.{path.parent.name}.params"}, path


def test_overrides_are_in_the_kept_text(tmp_path: Path) -> None:
    # snapshots store cfg.text: with overrides it must describe what actually ran
    f = tmp_path / "o.nml"
    f.write_text("&run scene = 'sedov', t_end = 0.1 /\n&sph scheme = 'iad0' /\n")
    cfg = load_config(f, {"sph": {"scheme": "std"}})
    assert "overridden: &sph scheme = 'std'" in cfg.text
    again = config_from_text(cfg.text)
    assert again.sph.scheme == "std" and again == cfg
