"""Exceptions the user is meant to read: each says what went wrong and where."""
from __future__ import annotations


class PysphError(Exception):
    """Base class of every error pysph_iad raises on purpose."""


class ConfigError(PysphError):
    """A namelist that cannot be run: names the file, the group and the key."""

    def __init__(self, path: str, group: str | None, key: str | None, message: str) -> None:
        where = str(path)
        if group is not None:
            where += f": &{group}"
            if key is not None:
                where += f" {key}"
        super().__init__(f"{where}: {message}")
        self.path = path
        self.group = group
        self.key = key


class SnapshotError(PysphError):
    """A snapshot that is missing, truncated or not one of ours."""


class RuntimeFailure(PysphError):
    """The run reached a state it must not continue from (NaN, negative density, dt collapse)."""


class UnstableRun(RuntimeFailure):
    """The integration went unstable (the energy budget no longer closes: a time step too long
    for the flow); the run stops before writing the state that shows it."""
