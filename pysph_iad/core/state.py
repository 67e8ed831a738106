"""The particle state the Python side owns and passes to the Fortran kernels.

A state holds one array per declared field (:mod:`pysph_iad.core.fields`): the base fields every
run has plus those its physics terms and its scene ask for, and the scalars of the run (time,
step, the next dt). Per-particle vectors are C-ordered ``(N, 3)`` arrays (z = 0 in 2D): their
transpose is the Fortran-ordered ``(3, N)`` array the kernels take, so nothing is copied on the
f2py boundary. Fields are attributes (``state.rho``); assigning one checks its shape and dtype.
"""
from __future__ import annotations

from typing import Any, Iterable

import numpy as np

from pysph_iad.core.fields import BASE_FIELDS, GIVEN_FIELDS, field_spec

#: Arrays a snapshot must hold for an exact restart (name in the state -> dtype).
RESTART_FIELDS: dict[str, type] = {n: field_spec(n).dtype for n in BASE_FIELDS
                                   if field_spec(n).required}
_SCALARS = ("time", "step", "dt", "forces_valid")


class ParticleState:
    """Everything that evolves, plus the derived fields of the last force evaluation.

    ``ParticleState(pos=, vel=, mass=, u=, h=, ids=, [other fields=], time=, step=, dt=,
    forces_valid=, extra_fields=())``: the six given fields are required, any other declared
    field may be given, and the rest start at their fill value. ``extra_fields`` names fields
    beyond the base set (a scene's tags, a term's output) to carry."""

    pos: np.ndarray            # (N, 3) coordinates
    vel: np.ndarray            # (N, 3) velocities
    mass: np.ndarray           # (N,)
    u: np.ndarray              # (N,) specific internal energy
    h: np.ndarray              # (N,) smoothing length
    ids: np.ndarray            # (N,) int64 particle identifiers
    acc: np.ndarray
    dudt: np.ndarray
    rho: np.ndarray
    omega: np.ndarray
    pressure: np.ndarray
    cs: np.ndarray
    nneigh: np.ndarray
    iad_fallback: np.ndarray
    phi: np.ndarray            # gravitational potential
    vel_pred: np.ndarray       # the integrator's predicted velocity and energy
    u_pred: np.ndarray
    time: float
    step: int
    dt: float                  # the step the integrator will take next (0: not yet known)
    forces_valid: bool         # acc/dudt belong to the current pos/vel/u

    def __init__(self, *, time: float = 0.0, step: int = 0, dt: float = 0.0,
                 forces_valid: bool = False, extra_fields: Iterable[str] = (),
                 **arrays: np.ndarray | None) -> None:
        missing = [g for g in GIVEN_FIELDS if arrays.get(g) is None]
        if missing:
            raise TypeError(f"ParticleState needs {', '.join(missing)}")
        object.__setattr__(self, "_arrays", {})
        object.__setattr__(self, "n", int(np.shape(arrays["pos"])[0]))
        names = list(dict.fromkeys([*BASE_FIELDS, *extra_fields, *arrays]))
        for name in names:
            value = arrays.get(name)
            self._set(name, field_spec(name).allocate(self.n) if value is None else value)
        self.time, self.step, self.dt, self.forces_valid = float(time), int(step), float(dt), bool(forces_valid)

    # --- fields ---------------------------------------------------------------------------
    def _set(self, name: str, value: Any) -> None:
        f = field_spec(name)
        arr = np.ascontiguousarray(value, dtype=f.dtype)
        if arr.shape != (self.n, *f.shape):
            raise ValueError(f"ParticleState.{name} has shape {arr.shape}, expected {(self.n, *f.shape)}")
        self._arrays[name] = arr

    def __getattr__(self, name: str) -> np.ndarray:
        if "_arrays" not in self.__dict__:      # being unpickled (sent to another rank)
            raise AttributeError(name)
        try:
            return self.__dict__["_arrays"][name]
        except KeyError:
            raise AttributeError(f"the state has no field {name!r} (fields: {', '.join(self.field_names)})") from None

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _SCALARS:
            object.__setattr__(self, name, value)
        elif name in self._arrays:
            self._set(name, value)
        else:
            raise AttributeError(f"the state has no field {name!r}: declare it in pysph_iad.core.fields "
                                 "and carry it with extra_fields / ensure_fields")

    @property
    def field_names(self) -> tuple[str, ...]:
        return tuple(self._arrays)

    def has(self, name: str) -> bool:
        return name in self._arrays

    def arrays(self) -> dict[str, np.ndarray]:
        """Field name -> array (the state's own arrays, not copies)."""
        return dict(self._arrays)

    def ensure_fields(self, names: Iterable[str]) -> None:
        """Carry these fields too (allocated at their fill value where missing)."""
        for name in names:
            if name not in self._arrays:
                self._set(name, field_spec(name).allocate(self.n))

    # --- whole-state operations -----------------------------------------------------------
    def permute(self, order: np.ndarray) -> None:
        """Reorder every field: particle i becomes old particle order[i] (0-based)."""
        for name, arr in self._arrays.items():
            self._arrays[name] = np.ascontiguousarray(arr[order])

    def copy(self) -> "ParticleState":
        return self.replace()

    def replace(self, **changes: Any) -> "ParticleState":
        """A new state: every array copied, the given fields and scalars replaced."""
        scalars = {k: changes.pop(k, getattr(self, k)) for k in _SCALARS}
        arrays = {k: (changes.pop(k) if k in changes else v.copy()) for k, v in self._arrays.items()}
        if changes:
            arrays.update(changes)
        return ParticleState(**scalars, **arrays)

    def subset(self, index: np.ndarray) -> "ParticleState":
        """The particles at ``index`` (an index array or a boolean mask), every field copied."""
        arrays = {k: np.ascontiguousarray(v[index]) for k, v in self._arrays.items()}
        return ParticleState(**{k: getattr(self, k) for k in _SCALARS}, **arrays)

    def __repr__(self) -> str:
        return (f"ParticleState(n={self.n}, time={self.time:g}, step={self.step}, "
                f"fields={list(self._arrays)})")
