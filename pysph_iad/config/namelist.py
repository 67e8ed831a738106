"""The namelist engine: typed, validated keys declared with :func:`param`, parsed from Fortran
namelist text, every problem of an input raised together as ONE :class:`ConfigError`.

A leaf module (it imports nothing of the package but the errors): the core groups
(:mod:`pysph_iad.config.schema`) and every scene's parameter group declare their keys with it, and the
loader (:mod:`pysph_iad.scenes.loader`) joins them. One :func:`param` field per key; its metadata drives
validation, the writer and the README table, so they cannot drift apart.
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
from dataclasses import field
from functools import cache
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, NamedTuple

import f90nml

from pysph_iad.core.errors import ConfigError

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
           problems: _Problems, context: Mapping[str, Any] | None = None) -> Any:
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
    if hasattr(cls, "preset_defaults"):  # a group whose preset key fills the keys left out
        values.update(cls.preset_defaults(values, **(context or {})))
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



def parse_text(text: str, path: str) -> f90nml.Namelist:
    """f90nml's parse of ``text``; a syntax error becomes a ConfigError naming ``path``."""
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # f90nml prints its state on some errors
            return f90nml.Parser().reads(text)
    except Exception as exc:  # f90nml raises ValueError, AssertionError, ... on bad syntax
        raise ConfigError(path, None, None, "namelist syntax error: "
                          + (str(exc) or "unterminated string or malformed value")) from exc


def read_text(path: str | os.PathLike[str]) -> str:
    """A namelist file's text; a missing or unreadable file is a ConfigError."""
    p = os.fspath(path)
    try:
        return Path(p).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(p, None, None, "namelist file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(p, None, None, f"cannot read the namelist file: {exc}") from None


def group_text(group: str, obj: Any) -> str:
    """One group with every key, its doc as a comment (loading it gives ``obj`` back)."""
    specs = _specs(type(obj))
    w = max(len(s.name) for s in specs)
    return "\n".join([f"&{group}", *(
        f"    {s.name:<{w}} = {_show(getattr(obj, s.name))}  ! {s.meta['doc']}"
        for s in specs), "/"])


def group_markdown(group: str, cls: type, note: str = "") -> list[str]:
    """The markdown table of one group's keys, for the namelist reference (docs, `keys`)."""
    doc = (cls.__doc__ or "").strip()
    doc = "" if doc.startswith(cls.__name__ + "(") else doc  # dataclass's generated doc
    out = [f"### `&{group}`{note}", "", *([doc.splitlines()[0], ""] if doc else []),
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
        note = getattr(cls, "preset_note", lambda name: None)(s.name)
        cells = [f"`{s.name}`", _TYPES[s.kind][0] + (f"({s.length})" if s.length else ""),
                 "*required*" if s.default is REQUIRED else note or f"`{_show(s.default)}`",
                 m["units"], " ".join(meaning)]
        out.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    out.append("")
    return out
