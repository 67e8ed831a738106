"""Run configuration: frozen, typed dataclasses built from a Fortran namelist, checked up front.

One dataclass per group, one :func:`param` field per key; its metadata drives validation, the
writer and the README table, so they cannot drift apart. All problems are raised together as ONE
:class:`ConfigError` (one per line) before any work: a typo should cost a second, not a queue slot.
"""
from __future__ import annotations

import contextlib
import dataclasses
import difflib
import io
import math
import numbers
import os
import typing
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, NamedTuple

import f90nml

from pysph_iad.errors import ConfigError

REQUIRED: Any = dataclasses.MISSING  # the default of a key the namelist must give
Overrides = Mapping[str, Mapping[str, Any]]  # {group: {key: value}}, e.g. from the command line


def param(default: Any = REQUIRED, *, doc: str, units: str = "", min: float | None = None,
          max: float | None = None, min_exclusive: bool = False, max_exclusive: bool = False,
          choices: tuple[Any, ...] | Callable[[], tuple[Any, ...]] | None = None,
          length: int | None = None, per_dim: bool = False, is_path: bool = False) -> Any:
    """A config key: its default plus what validation and the docs need to know. ``choices`` may
    be a callable (filled at import time, like the scene names); a ``per_dim`` list may be given
    with ndim values (padded from the default); ``is_path`` keys must name an existing file."""
    if not doc.strip():
        raise ValueError("every config key needs a doc: it is the README's only description")
    if isinstance(default, list):
        default = tuple(default)  # frozen dataclasses need immutable (hashable) defaults
    return field(default=default, metadata=dict(
        doc=doc.strip(), units=units, min=min, max=max, min_exclusive=min_exclusive,
        max_exclusive=max_exclusive, choices=choices, length=length, per_dim=per_dim,
        is_path=is_path))


def _registry() -> Mapping[str, type]:
    # Imported here, not at the top: the scene params modules import param() from this module.
    from pysph_iad.scenes import scene_registry
    return scene_registry()


_T = "code time"


# kw_only: required keys need not come first, so fields keep the order the README shows.
@dataclass(frozen=True, kw_only=True)
class RunConfig:
    """What to simulate and when to stop."""
    scene: str = param(doc="Scene to set up; its parameters go in the group named after it.",
                       choices=lambda: tuple(sorted(_registry())))
    t_end: float = param(doc="Time at which the run stops.", units=_T, min=0, min_exclusive=True)
    max_steps: int = param(0, doc="Stop after this many steps (0: no limit).", min=0)
    dt_floor: float = param(1e-12, doc="A step below this stops the run as a failure.", units=_T,
                            min=0, min_exclusive=True)
    threads: int = param(0, doc="OpenMP threads (0: the OpenMP default).", min=0)
    evolve: str = param("full", choices=("full", "energy_only"),
                        doc="What evolves: 'full' hydrodynamics, or 'energy_only': particles held "
                        "at rest, no hydro forces, u changed by conduction alone (needs "
                        "&conduction enabled).")


@dataclass(frozen=True, kw_only=True)
class DomainConfig:
    """The simulation box."""
    ndim: int = param(3, doc="Number of spatial dimensions.", choices=(2, 3))
    box_lo: tuple[float, float, float] = param((-0.5, -0.5, -0.5), units="code length",
        doc="Lower corner of the box (the third value is ignored in 2D).", per_dim=True)
    box_hi: tuple[float, float, float] = param((0.5, 0.5, 0.5), units="code length",
        doc="Upper corner of the box; must exceed box_lo in every dimension.", per_dim=True)
    periodic: tuple[bool, bool, bool] = param((True, True, True), per_dim=True,
                                              doc="Whether each axis is periodic.")

    def cross_check(self) -> list[tuple[str, str]]:
        """Problems involving several keys, as (key, message); only the first ndim axes count."""
        bad = [i for i in range(self.ndim) if not self.box_hi[i] > self.box_lo[i]]
        return [("box_hi", "must exceed box_lo in every dimension: " + "; ".join(
            f"box_hi({i + 1}) = {self.box_hi[i]!r} <= box_lo({i + 1}) = {self.box_lo[i]!r}"
            for i in bad))] if bad else []


@dataclass(frozen=True, kw_only=True)
class SphConfig:
    """Kernel, gradient scheme and smoothing-length solve."""
    kernel: str = param("sinc", choices=("sinc", "m4"),
                        doc="Smoothing kernel: 'sinc' (sinc^n family) or 'm4' (cubic B-spline).")
    kernel_index: float = param(5.0, doc="Index n of the sinc kernel (unused by 'm4').", min=2,
                                max=12)
    nb: float = param(100.0, doc="Target number of neighbours, which sets h.", min=4,
                      min_exclusive=True, max=1000)
    scheme: str = param("iad0", choices=("std", "iad0", "iad0_vector", "hybrid"),
                        doc="Gradient scheme: 'std' (kernel gradients), 'iad0' (integral "
                        "approach), 'iad0_vector' (IAD0, vector form) or 'hybrid'.")
    beta0: float = param(0.9, doc="Parameter of the 'hybrid' scheme (unused by the others).", min=0)
    iad_cond_min: float = param(1e-3, min=0, min_exclusive=True, max=1, max_exclusive=True,
        doc="Smallest eigenvalue of the normalised IAD matrix tau below which a particle falls "
        "back to the vector scheme.")
    h_tol: float = param(1e-5, doc="Relative tolerance of the Newton-Raphson solve for h.", min=0,
                         min_exclusive=True, max=0.1)
    ntab: int = param(20000, doc="Number of points of the kernel table.", min=1000, max=1000000)


@dataclass(frozen=True, kw_only=True)
class ViscosityConfig:
    """Artificial viscosity."""
    alpha: float = param(1.0, doc="Linear artificial-viscosity coefficient.", min=0)
    beta: float = param(2.0, doc="Quadratic artificial-viscosity coefficient.", min=0)


@dataclass(frozen=True, kw_only=True)
class EosConfig:
    """Equation of state."""
    kind: str = param("ideal", choices=("ideal", "polytrope"),
                      doc="Equation of state: 'ideal' gas, P = (gamma - 1) rho u (u evolves); "
                      "'polytrope', P = K rho^gamma with K = k_polytrope (barotropic: u = P/((gamma - 1) rho) follows "
                      "rho, and viscous heating is not kept).")
    gamma: float = param(5.0 / 3.0, doc="Adiabatic index.", min=1, min_exclusive=True)
    k_polytrope: float = param(0.0, doc="Polytropic constant K of kind = 'polytrope' (unused by 'ideal').",
                     units="P / rho^gamma", min=0)

    def cross_check(self) -> list[tuple[str, str]]:
        if self.kind == "polytrope" and not self.k_polytrope > 0:
            return [("k_polytrope", "must be > 0 when kind = 'polytrope' (the pressure is K rho^gamma)")]
        return []


@dataclass(frozen=True, kw_only=True)
class TimestepConfig:
    """Time-step criteria (the step is the smallest of them)."""
    courant: float = param(0.3, doc="Courant factor of the signal-velocity criterion.", min=0,
                           min_exclusive=True, max=1)
    force: float = param(0.25, doc="Safety factor of the acceleration criterion.", min=0,
                         min_exclusive=True, max=1)
    energy: float = param(0.3, doc="Safety factor of the internal-energy criterion.", min=0,
                          min_exclusive=True, max=1)
    dt_max: float = param(0.0, doc="Largest step allowed (0: no maximum).", units=_T, min=0)


@dataclass(frozen=True, kw_only=True)
class ConductionConfig:
    """Thermal conduction (the paper's eqs. 24-25), off unless a scene asks for it."""
    enabled: bool = param(False, doc="Whether heat is conducted: du_a/dt += sum_b m_b/(rho_a "
                          "rho_b) (kappa_a + kappa_b)(T_a - T_b) r_ab.G_ab/r_ab^2, G_ab the "
                          "&sph scheme's gradient.")
    kappa: float = param(0.0, doc="Thermal conductivity kappa (uniform).",
                         units="erg s^-1 cm^-1 K^-1", min=0)
    c_v: float = param(1.0, doc="Specific heat capacity; the temperature is T = u / c_v.",
                       units="erg g^-1 K^-1", min=0, min_exclusive=True)
    courant: float = param(0.08, doc="Safety factor C of the diffusion step dt = C rho c_v h^2 / "
                           "kappa (measured stability limit: about 0.16).", min=0,
                           min_exclusive=True, max=0.15)

    def cross_check(self) -> list[tuple[str, str]]:
        if self.enabled and self.kappa <= 0:
            return [("kappa", "must be > 0 when enabled = .true. (kappa = 0 conducts nothing)")]
        return []


@dataclass(frozen=True, kw_only=True)
class GravityConfig:
    """Self-gravity by a Barnes-Hut octree (fortran/gravity.f90), off unless a scene asks."""
    enabled: bool = param(False, doc="Whether the particles attract each other (open boxes only: "
                          "there are no periodic images of gravity).")
    gconst: float = param(6.674e-8, doc="Gravitational constant G.", units="cm^3 g^-1 s^-2", min=0,
                     min_exclusive=True)
    theta: float = param(0.5, doc="Opening angle of the tree walk (smaller: more accurate, "
                         "slower).", min=0, min_exclusive=True, max=1.5)
    quadrupole: bool = param(True, doc="Whether tree nodes carry quadrupole moments (else "
                             "monopoles only).")
    correction: bool = param(True, doc="Whether to add the Price & Monaghan (2007) term that "
                             "makes the h-adaptive softening conservative.")


@dataclass(frozen=True, kw_only=True)
class OutputConfig:
    """Snapshots, plots and progress output."""
    dir: str = param("", doc="Output directory (empty: output/<scene>).")
    dt_snap: float = param(0.0, doc="Time between snapshots (0: t_end/10).", units=_T, min=0)
    prefix: str = param("snapshot", doc="File-name prefix of the snapshots.")
    plots: bool = param(True, doc="Whether to make plots.")
    progress_every: int = param(10, doc="Print a progress line every this many steps.", min=1)


#: The groups every run has, in the order they are written.
CORE_GROUPS: Mapping[str, type] = {
    "run": RunConfig, "domain": DomainConfig, "sph": SphConfig, "viscosity": ViscosityConfig,
    "eos": EosConfig, "timestep": TimestepConfig, "output": OutputConfig,
    "conduction": ConductionConfig, "gravity": GravityConfig}


@dataclass(frozen=True)
class Config:
    """A validated run configuration; ``path`` and ``text`` (where it came from) aren't compared."""
    run: RunConfig
    domain: DomainConfig
    sph: SphConfig
    viscosity: ViscosityConfig
    eos: EosConfig
    timestep: TimestepConfig
    output: OutputConfig
    conduction: ConductionConfig
    gravity: GravityConfig
    scene: Any  # the params dataclass registered for run.scene
    path: str = field(default="<string>", compare=False)
    text: str = field(default="", compare=False, repr=False)  # as read, before any overrides

    @property
    def output_dir(self) -> Path:
        """The output directory (relative ones are relative to the working directory)."""
        return Path(self.output.dir) if self.output.dir else Path("output") / self.run.scene

    @property
    def dt_snap(self) -> float:
        """Time between snapshots, with 0 resolved to t_end/10."""
        return self.output.dt_snap if self.output.dt_snap > 0 else self.run.t_end / 10

    def groups(self) -> dict[str, Any]:
        """Group name -> its dataclass instance, the scene group last."""
        return {**{g: getattr(self, g) for g in CORE_GROUPS}, self.run.scene: self.scene}


class ConfigProblem(NamedTuple):
    """One problem of an input; a ConfigError from here lists them all in ``problems``."""
    group: str | None
    key: str | None
    message: str


class _Invalid(Exception):
    """One key's value is unusable; caught per key so that every problem gets reported."""


class _Spec(NamedTuple):
    name: str
    kind: type                 # element type for lists
    length: int | None         # None: a scalar
    default: Any
    meta: Mapping[str, Any]


# type -> (README name, "expected ..." phrase, plural)
_TYPES = {float: ("real", "a real number", "reals"), int: ("integer", "an integer", "integers"),
          bool: ("logical", "a logical (.true. or .false.)", "logicals"),
          str: ("string", "a string", "strings")}


@cache
def _specs(cls: type) -> tuple[_Spec, ...]:
    """The fields of a group dataclass; raises TypeError (at import time) for unusable ones."""
    if not (dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen):  # type: ignore
        raise TypeError(f"{cls!r} must be a frozen dataclass")
    hints, specs = typing.get_type_hints(cls), []
    for f in dataclasses.fields(cls):
        if "doc" not in f.metadata:
            raise TypeError(f"{cls.__name__}.{f.name}: declare config fields with param()")
        kind, length = hints[f.name], None
        if typing.get_origin(kind) is tuple:
            args = typing.get_args(kind)
            kind, length = args[0], f.metadata["length"] or (None if ... in args else len(args))
            if length is None:
                raise TypeError(f"{cls.__name__}.{f.name}: give param(length=...)")
        if kind not in _TYPES:
            raise TypeError(f"{cls.__name__}.{f.name}: unsupported config type {kind!r}")
        specs.append(_Spec(f.name, kind, length, f.default, f.metadata))
    return tuple(specs)


check_params_class = _specs  # what the scene registry calls to vet a params class


def _show(v: Any) -> str:
    """A value in namelist syntax: how messages quote it, and what the writer emits."""
    if isinstance(v, bool):
        return ".true." if v else ".false."
    if isinstance(v, str):
        return "'" + v.replace("'", "''") + "'"
    if isinstance(v, (list, tuple)):
        return ", ".join(_show(x) for x in v)
    if isinstance(v, numbers.Integral):
        return str(int(v))
    return repr(float(v)) if isinstance(v, numbers.Real) else repr(v)


def _describe(v: Any) -> str:
    if isinstance(v, (list, tuple)):
        return f"a list of {len(v)} values ({_show(v)})"
    kinds = ((bool, "the logical"), (str, "the string"), (numbers.Integral, "the integer"),
             (numbers.Real, "the real"), (Mapping, "a derived-type value"),
             (type(None), "no value"))
    name = next((n for t, n in kinds if isinstance(v, t)), "the value")
    return name if isinstance(v, (Mapping, type(None))) else f"{name} {_show(v)}"


def _did_you_mean(word: str, candidates: Iterable[Any]) -> str:
    close = difflib.get_close_matches(word, [c for c in candidates if isinstance(c, str)], n=1)
    return f"; did you mean '{close[0]}'?" if close else ""


def _choices(meta: Mapping[str, Any]) -> tuple[Any, ...] | None:
    return meta["choices"]() if callable(meta["choices"]) else meta["choices"]


def _range_text(m: Mapping[str, Any], name: str) -> str:
    lo, hi, lo_x = m["min"], m["max"], m["min_exclusive"]
    hi_op = "<" if m["max_exclusive"] else "<="
    if lo is not None and hi is not None:
        return f"{lo} {'<' if lo_x else '<='} {name} {hi_op} {hi}"
    if lo is not None:
        return f"{name} {'>' if lo_x else '>='} {lo}"
    return f"{name} {hi_op} {hi}" if hi is not None else ""


def _scalar(kind: type, v: Any) -> Any:
    if kind is bool or kind is str:
        ok = isinstance(v, kind)
    elif isinstance(v, bool):
        ok = False  # .true. is not 1: a logical is never a number
    elif kind is int:
        ok = isinstance(v, numbers.Integral)  # 32.0 is refused too: the namelist is typed
    else:
        ok = isinstance(v, numbers.Real)  # an integer is a fine real (t_end = 1)
    if not ok:
        integral = kind is int and isinstance(v, float) and v.is_integer()
        hint = f" (write {int(v)})" if integral else ""
        raise _Invalid(f"expected {_TYPES[kind][1]}, got {_describe(v)}{hint}")
    return kind(v)


def _check_value(spec: _Spec, v: Any) -> Any:
    m = spec.meta
    if isinstance(v, float) and not math.isfinite(v):
        raise _Invalid(f"{_show(v)} is not a finite number")
    lo, hi = m["min"], m["max"]
    if ((lo is not None and (v <= lo if m["min_exclusive"] else v < lo))
            or (hi is not None and (v >= hi if m["max_exclusive"] else v > hi))):
        raise _Invalid(f"{_show(v)} is out of range: need {_range_text(m, spec.name)}")
    choices = _choices(m)
    if choices is not None:
        if isinstance(v, str):  # Fortran names are case-insensitive; keep the canonical spelling
            v = next((c for c in choices if c.lower() == v.lower()), v)
        if v not in choices:
            raise _Invalid(f"{_show(v)} is not one of {', '.join(map(_show, choices))}"
                           + (_did_you_mean(v, choices) if isinstance(v, str) else ""))
    if m["is_path"] and v and not Path(v).exists():
        raise _Invalid(f"file {_show(v)} does not exist (relative paths are taken from the "
                       f"working directory, {os.getcwd()})")
    return v


def _coerce(spec: _Spec, raw: Any, ndim: int | None) -> Any:
    if spec.length is None:
        return _check_value(spec, _scalar(spec.kind, raw))
    n = spec.length
    if not isinstance(raw, (list, tuple)):
        raise _Invalid(f"expected a list of {n} {_TYPES[spec.kind][2]}, got {_describe(raw)}")
    allowed = {n}
    if spec.meta["per_dim"] and spec.default is not REQUIRED:
        allowed |= {ndim} if ndim is not None else {2, 3}  # a bad ndim is reported elsewhere
    if len(raw) not in allowed:
        short = sorted(a for a in allowed if a < n)
        raise _Invalid(f"expected {n} values" + (f" (or {short[0]}, one per dimension)"
                                                 if short else "") + f", got {len(raw)}")
    values = []
    for i, x in enumerate(raw, 1):
        try:
            values.append(_check_value(spec, _scalar(spec.kind, x)))
        except _Invalid as exc:
            raise _Invalid(f"element {i}: {exc}") from None
    return tuple(values) + tuple(spec.default[len(values):])  # pad a 2D list to 3


class _Problems(list[ConfigProblem]):
    overridden: set[tuple[str, str]]  # (group, key) pairs given by an override

    def add(self, group: str | None, key: str | None, message: str) -> None:
        suffix = " (value from an override)" if (group, key) in self.overridden else ""
        self.append(ConfigProblem(group, key, message + suffix))

    def error(self, path: str) -> ConfigError:
        """One error: the first problem as ConfigError formats it, then one line per other."""
        lines = [self[0].message] + [str(ConfigError(path, *p)) for p in self[1:]]
        err = ConfigError(path, self[0].group, self[0].key, "\n".join(lines))
        err.problems = tuple(self)  # type: ignore[attr-defined]
        return err


def _build(cls: type, group: str, raw: Mapping[str, Any], ndim: int | None,
           problems: _Problems) -> Any:
    """The group's dataclass, or None after adding its problems."""
    specs = _specs(cls)
    names = [s.name for s in specs]
    for key in raw:
        if key not in names:
            problems.add(group, key, "unknown key" + (
                _did_you_mean(key, names) or f"; valid keys: {', '.join(names)}"))
    values, ok = {}, True
    for s in specs:
        if s.name in raw:
            try:
                values[s.name] = _coerce(s, raw[s.name], ndim)
            except _Invalid as exc:
                problems.add(group, s.name, str(exc))
                ok = False
        elif s.default is REQUIRED:  # (a missing key with a default gets it from the dataclass)
            ch = _choices(s.meta)
            problems.add(group, s.name, "required key is missing"
                         + (f" (one of {', '.join(map(_show, ch))})" if ch else ""))
            ok = False
    if not ok:
        return None
    obj = cls(**values)
    cross = getattr(obj, "cross_check", lambda: [])()
    for key, message in cross:
        problems.add(group, key, message)
    return None if cross else obj


def _peek(cls: type, name: str, raw: Mapping[str, Any]) -> Any:
    """A key's value if valid, else None; needed before its group is built (which reports it)."""
    spec = next(s for s in _specs(cls) if s.name == name)
    try:
        return _coerce(spec, raw[name], None) if name in raw else (
            None if spec.default is REQUIRED else spec.default)
    except _Invalid:
        return None


def _split_groups(nml: f90nml.Namelist, problems: _Problems) -> dict[str, dict[str, Any]]:
    groups: dict[str, dict[str, Any]] = {}
    for gname, gvars in nml.items():
        g = gname.lower()
        if g in groups:  # a Fortran READ would see only the first: refuse rather than guess
            problems.add(g, None, "group appears more than once; merge them into one")
            continue
        starts, groups[g] = getattr(gvars, "start_index", {}), {}
        for k, v in gvars.items():
            if any(i != 1 for i in starts.get(k.lower(), [1])):  # f90nml would shift the list
                problems.add(g, k.lower(), "indexed assignment not starting at 1 is not "
                             "supported; give the whole list")
            else:
                groups[g][k.lower()] = v
    return groups


def _from_namelist(nml: f90nml.Namelist, path: str, text: str,
                   overrides: Overrides | None) -> Config:
    problems = _Problems()
    problems.overridden = {(g.lower(), k.lower()) for g, kv in (overrides or {}).items()
                           for k in kv}
    if not nml and not overrides:  # not a namelist at all: the missing-key cascade would be noise
        raise ConfigError(path, None, None, "no namelist group found (expected &run ... /)")
    groups = _split_groups(nml, problems)
    for g, kv in (overrides or {}).items():
        groups.setdefault(g.lower(), {}).update({k.lower(): v for k, v in kv.items()})
    ndim = _peek(DomainConfig, "ndim", groups.get("domain", {}))
    scene_name = _peek(RunConfig, "scene", groups.get("run", {}))
    built = {g: _build(cls, g, groups.get(g, {}), ndim, problems)
             for g, cls in CORE_GROUPS.items()}
    registry = _registry()
    for g in groups:
        if g in CORE_GROUPS or g == scene_name:
            continue
        if g in registry:
            problems.add(g, None, f"group belongs to scene '{g}' and is only valid with &run "
                         f"scene = '{g}'" + (f", not '{scene_name}'" if scene_name else ""))
        else:
            valid = [*CORE_GROUPS, *([scene_name] if scene_name else [])]
            problems.add(g, None, "unknown group" + (_did_you_mean(g, [*valid, *registry])
                                                     or f"; valid groups: {', '.join(valid)}"))
    scene = (_build(registry[scene_name], scene_name, groups.get(scene_name, {}), ndim, problems)
             if scene_name else None)
    if built["run"] is not None and built["conduction"] is not None \
            and built["run"].evolve == "energy_only" and not built["conduction"].enabled:
        problems.add("run", "evolve", "'energy_only' evolves u by conduction alone: set "
                     "&conduction enabled = .true. (and kappa > 0)")
    if built["gravity"] is not None and built["domain"] is not None \
            and built["gravity"].enabled and any(built["domain"].periodic[:built["domain"].ndim]):
        problems.add("gravity", "enabled", "self-gravity needs an open box: set &domain periodic "
                     "= .false. on every axis")
    if problems:
        raise problems.error(path)
    cfg = Config(**built, scene=scene, path=path, text=text)
    if overrides:
        # the text kept (snapshots store it) must be what runs: the overridden values
        # included, so regenerate it rather than keep the file's
        note = "".join(f"! overridden: &{g} {k} = {_show(v)}\n"
                       for g, kv in overrides.items() for k, v in kv.items())
        cfg = dataclasses.replace(cfg, text=f"! from {path}\n{note}\n" + config_to_namelist_text(cfg))
    return cfg


def config_from_text(text: str, path: str = "<string>",
                     overrides: Overrides | None = None) -> Config:
    """Parse and validate namelist text; ``path`` only names it in error messages."""
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # f90nml prints its state on some errors
            nml = f90nml.Parser().reads(text)
    except Exception as exc:  # f90nml raises ValueError, AssertionError, ... on bad syntax
        raise ConfigError(path, None, None, "namelist syntax error: "
                          + (str(exc) or "unterminated string or malformed value")) from exc
    return _from_namelist(nml, path, text, overrides)


def load_config(path: str | os.PathLike[str], overrides: Overrides | None = None) -> Config:
    """Read and validate a namelist file; ``overrides`` ({group: {key: value}}) win over it."""
    p = os.fspath(path)
    try:
        text = Path(p).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(p, None, None, "namelist file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(p, None, None, f"cannot read the namelist file: {exc}") from None
    return config_from_text(text, p, overrides)


def config_to_namelist_text(cfg: Config) -> str:
    """Every key of every group, its doc as a comment; loading the text gives ``cfg`` back."""
    blocks = []
    for group, obj in cfg.groups().items():
        specs = _specs(type(obj))
        w = max(len(s.name) for s in specs)
        blocks.append("\n".join([f"&{group}", *(
            f"    {s.name:<{w}} = {_show(getattr(obj, s.name))}  ! {s.meta['doc']}"
            for s in specs), "/"]))
    return "\n\n".join(blocks) + "\n"


def keys_markdown() -> str:
    """One markdown table per group (scene groups last), for the README."""
    out: list[str] = []
    for g, cls in [*CORE_GROUPS.items(), *sorted(_registry().items())]:
        note = "" if g in CORE_GROUPS else f" (only with `scene = '{g}'`)"
        doc = (cls.__doc__ or "").strip()
        doc = "" if doc.startswith(cls.__name__ + "(") else doc  # dataclass's generated doc
        out += [f"### `&{g}`{note}", "", *([doc.splitlines()[0], ""] if doc else []),
                "| key | type | default | units | meaning |", "|---|---|---|---|---|"]
        for s in _specs(cls):
            m, ch = s.meta, _choices(s.meta)
            meaning = [m["doc"]]
            if m["min"] is not None or m["max"] is not None:
                meaning.append(f"Range: `{_range_text(m, s.name)}`.")
            if ch:
                meaning.append("One of " + ", ".join(f"`{_show(c)}`" for c in ch) + ".")
            if m["per_dim"]:
                meaning.append("A list of ndim values is padded with the default.")
            if m["is_path"]:
                meaning.append("Must name an existing file (relative to the working directory).")
            cells = [f"`{s.name}`", _TYPES[s.kind][0] + (f"({s.length})" if s.length else ""),
                     "*required*" if s.default is REQUIRED else f"`{_show(s.default)}`",
                     m["units"], " ".join(meaning)]
            out.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
        out.append("")
    return "\n".join(out)
