"""The parameter groups scenes contribute: scene name -> the frozen dataclass of ``&<name>``.

A leaf beside :mod:`pysph_iad.config.namelist`: scene parameter modules register here, the core
schema (:mod:`pysph_iad.config.schema`) reads the names for ``&run scene``, and the loader
(:mod:`pysph_iad.scenes.loader`), which imports the built-in scenes, joins them. Registering reads
nothing compiled, so validating a namelist stays cheap.
"""
from __future__ import annotations

from types import MappingProxyType
from typing import Mapping

from pysph_iad.config.namelist import check_params_class

_PARAMS: dict[str, type] = {}
#: Names no scene may take: the core groups (kept here so that this module imports no schema).
CORE_GROUP_NAMES = frozenset({"run", "domain", "sph", "viscosity", "eos", "timestep", "output",
                              "conduction", "gravity"})


def register_scene_params(name: str, cls: type) -> type:
    """Make ``&name`` the parameter group of scene ``name``; returns ``cls``."""
    if not name.isidentifier() or name != name.lower():
        raise ValueError(f"scene name {name!r} must be a lower-case identifier "
                         "(namelist group names are case-insensitive)")
    if name in CORE_GROUP_NAMES:
        raise ValueError(f"scene name {name!r} clashes with the core group &{name}")
    check_params_class(cls)
    old = _PARAMS.get(name)
    # The same class seen again (a module reload) is fine; two scenes sharing a name is not.
    if old is not None and (old.__module__, old.__qualname__) != (cls.__module__, cls.__qualname__):
        raise ValueError(f"scene {name!r} is already registered with {old.__qualname__}")
    _PARAMS[name] = cls
    return cls


def unregister_scene_params(name: str) -> None:
    """Forget a scene (for tests that register throw-away scenes)."""
    _PARAMS.pop(name, None)


def scene_registry() -> Mapping[str, type]:
    """Read-only view: scene name -> params dataclass."""
    return MappingProxyType(_PARAMS)


def registered_scenes() -> tuple[str, ...]:
    """The registered scene names, sorted."""
    return tuple(sorted(_PARAMS))


def scene_params_class(name: str) -> type:
    """The params dataclass of scene ``name`` (KeyError if none is registered)."""
    return _PARAMS[name]
