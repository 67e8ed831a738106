"""Namelist text -> a validated :class:`~pysph_iad.config.schema.Config`: the core groups and the
scene's group joined, every problem reported together, before any work.

The one module that sees both the core schema (:mod:`pysph_iad.config.schema`) and the scenes
(importing :mod:`pysph_iad.scenes` registers the built-in scenes' groups), so that neither of
them imports the other.
"""
from __future__ import annotations

import dataclasses
import os

import f90nml

import pysph_iad.scenes  # noqa: F401  (registers the built-in scenes and their groups)
from pysph_iad.config.groups import scene_registry
from pysph_iad.config.namelist import (
    Overrides,
    _build,
    _did_you_mean,
    _peek,
    _Problems,
    _show,
    _split_groups,
    group_markdown,
    group_text,
    parse_text,
    read_text,
)
from pysph_iad.config.schema import CORE_GROUPS, Config, DomainConfig, RunConfig
from pysph_iad.core.errors import ConfigError
from pysph_iad.geometry.kernel_norms import nb_problem
from pysph_iad.scenes.base import find_scene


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
    # the &sph preset gives the integrated density only to runs that move their particles
    evolve = _peek(RunConfig, "evolve", groups.get("run", {}))
    built = {g: _build(cls, g, groups.get(g, {}), ndim, problems,
                       {"moving": evolve != "energy_only"} if g == "sph" else None)
             for g, cls in CORE_GROUPS.items()}
    registry = scene_registry()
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
    if built["eos"] is not None and built["conduction"] is not None \
            and built["eos"].kind == "polytrope" and built["conduction"].enabled:
        problems.add("conduction", "enabled", "a barotropic EOS (kind = 'polytrope') fixes u by "
                     "rho, so heat cannot be conducted: use kind = 'ideal'")
    if built["gravity"] is not None and built["domain"] is not None \
            and built["gravity"].enabled and any(built["domain"].periodic[:built["domain"].ndim]):
        problems.add("gravity", "enabled", "self-gravity needs an open box: set &domain periodic "
                     "= .false. on every axis")
    if built["sph"] is not None and built["domain"] is not None:
        sph = built["sph"]
        why = nb_problem(sph.kernel, sph.kernel_index, built["domain"].ndim, sph.nb)
        if why:
            problems.add("sph", "nb", why)
    if problems:
        raise problems.error(path)
    cfg = Config(**built, scene=scene, path=path, text=text)
    # the scene's own checks of the other groups (3D only, gravity on, ...): still before any work
    the_scene = find_scene(scene_name)
    for group, key, message in (the_scene.cross_check(cfg) if the_scene is not None else []):
        problems.add(group, key, message)
    if problems:
        raise problems.error(path)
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
    return _from_namelist(parse_text(text, path), path, text, overrides)


def parse_sets(items: list[str]) -> Overrides:
    """``group.key=value`` strings (the command line's ``--set``) as overrides, each value read
    as a namelist value would be (``60``, ``1e-3``, ``.true.``, ``'std'`` or ``std``, ``0, 0, 1``
    for a list). A malformed item raises ConfigError naming it; unknown groups and keys are the
    loader's to name (with its suggestions)."""
    out: dict[str, dict[str, object]] = {}
    for item in items:
        key, eq, text = item.partition("=")
        group, dot, name = key.strip().partition(".")
        if not (eq and dot and group and name and text.strip()):
            raise ConfigError("--set", None, None, f"{item!r}: expected group.key=value "
                              "(e.g. --set sph.nb=60)")
        try:
            value = f90nml.reads(f"&x v = {text} /")["x"]["v"]
        except Exception as exc:          # f90nml's parser raises several kinds
            raise ConfigError("--set", group, name, f"{text!r} is not a namelist value ({exc})") from None
        if value is None:
            raise ConfigError("--set", group, name, f"{text!r} is not a namelist value")
        out.setdefault(group.lower(), {})[name.lower()] = value
    return out


def load_config(path: str | os.PathLike[str], overrides: Overrides | None = None) -> Config:
    """Read and validate a namelist file; ``overrides`` ({group: {key: value}}) win over it."""
    p = os.fspath(path)
    return config_from_text(read_text(p), p, overrides)


def config_to_namelist_text(cfg: Config) -> str:
    """Every key of every group, its doc as a comment; loading the text gives ``cfg`` back."""
    return "\n\n".join(group_text(g, obj) for g, obj in cfg.groups().items()) + "\n"


def keys_markdown() -> str:
    """One markdown table per group (scene groups last): the namelist reference (docs, `keys`)."""
    out: list[str] = []
    for g, cls in [*CORE_GROUPS.items(), *sorted(scene_registry().items())]:
        out += group_markdown(g, cls, "" if g in CORE_GROUPS else f" (only with `scene = '{g}'`)")
    return "\n".join(out)
