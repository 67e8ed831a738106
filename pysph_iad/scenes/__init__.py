"""Scene registry: maps a scene name to the params dataclass of its namelist group ``&<name>``.

Only the *params* modules are imported here. The set-up modules (which build particles and need
numpy and the Fortran extension) are imported by the driver when a scene actually runs, so that
reading and validating a namelist stays cheap and needs nothing compiled.
"""
from __future__ import annotations

from types import MappingProxyType
from typing import Mapping

_PARAMS: dict[str, type] = {}


def register_scene_params(name: str, cls: type) -> type:
    """Make ``&name`` the parameter group of scene ``name``; returns ``cls``."""
    # Imported here: pysph_iad.config imports this package lazily, and params modules import it.
    from pysph_iad.config import CORE_GROUPS, check_params_class

    if not name.isidentifier() or name != name.lower():
        raise ValueError(f"scene name {name!r} must be a lower-case identifier "
                         "(namelist group names are case-insensitive)")
    if name in CORE_GROUPS:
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


# Last, so the functions above exist when the params modules call back into this package.
from pysph_iad.scenes import sedov_params  # noqa: E402,F401
from pysph_iad.scenes import thermal_wave_params  # noqa: E402,F401
from pysph_iad.scenes import polytrope_params  # noqa: E402,F401
