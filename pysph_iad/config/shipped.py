"""The shipped namelists (the source tree's inputs/, installed as package data pysph_iad/inputs).

Found through importlib.resources, so they are there in any install: a wheel or ``pip install .``
(site-packages/pysph_iad/inputs) as well as meson-python's editable install (whose loader maps
pysph_iad/inputs to the source tree's inputs/, re-read at each import: a namelist added there is
seen at once). Nothing here looks at the working directory except :func:`resolve_namelist`.
"""
from __future__ import annotations

import difflib
import importlib.resources
from importlib.resources.abc import Traversable
from pathlib import Path, PurePath

from pysph_iad.core.errors import PysphError

SUFFIX = ".nml"


def shipped_inputs() -> Traversable:
    """The folder of the shipped namelists (a Path in a regular install; in an editable one a
    Traversable whose files are Paths into the source tree)."""
    return importlib.resources.files("pysph_iad") / "inputs"


def _as_path(t: Traversable) -> Path:
    if isinstance(t, Path):
        return t
    # every install meson-python makes leaves the files on disk; a zipped copy would not
    raise PysphError(f"shipped namelist {t} is not a file on disk (a zipped install?)")


def shipped_names() -> list[str]:
    """The scene names: the stems of the shipped namelists, sorted."""
    try:
        entries = list(shipped_inputs().iterdir())
    except (FileNotFoundError, NotADirectoryError):
        return []
    return sorted(e.name[: -len(SUFFIX)] for e in entries
                  if e.name.endswith(SUFFIX) and e.is_file())


def shipped_namelist(name: str) -> Path:
    """The shipped namelist ``name`` (a stem, e.g. 'sedov', or a file name, 'sedov.nml')."""
    stem = name[: -len(SUFFIX)] if name.endswith(SUFFIX) else name
    if stem in shipped_names():
        return _as_path(shipped_inputs() / (stem + SUFFIX))
    raise PysphError(f"no shipped namelist {name!r}{_did_you_mean(stem)}; {_listing()}")


def shipped_file(*parts: str) -> Path:
    """A file of the shipped inputs by its path below inputs/ (e.g. 'peers', 'sodshock_bcc_3d.nml')."""
    t = shipped_inputs().joinpath(*parts)
    if not t.is_file():
        raise PysphError(f"no shipped input {'/'.join(parts)!r}")
    return _as_path(t)


def first_comment(path: Path) -> str:
    """The namelist's first comment line (its title), without the '!'."""
    for line in path.read_text(encoding="utf-8").splitlines():
        s = line.strip()
        if s.startswith("!"):
            return s.lstrip("!").strip()
        if s:
            break
    return ""


def _listing() -> str:
    names = shipped_names()
    return ("shipped: " + ", ".join(names)) if names else "no shipped namelists found"


def _did_you_mean(name: str) -> str:
    close = difflib.get_close_matches(name, shipped_names(), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _looks_shipped(arg: PurePath) -> str | None:
    """The shipped name an argument stands for when it is no file here: a bare stem ('sedov')
    or the source tree's spelling 'inputs/<name>.nml' (or a bare 'sedov.nml')."""
    parts = arg.parts
    if len(parts) == 1 and not arg.is_absolute():
        return parts[0][: -len(SUFFIX)] if parts[0].endswith(SUFFIX) else parts[0]
    if len(parts) == 2 and parts[0] == "inputs" and parts[1].endswith(SUFFIX):
        return parts[1][: -len(SUFFIX)]
    return None


def resolve_namelist(arg: str | PurePath) -> tuple[Path, bool]:
    """The namelist file a command-line argument names, and whether it is a shipped copy.

    An existing file wins (a relative path is taken from the working directory, as always; a
    folder of the same name, such as an earlier run's ``--output sedov``, does not).
    Otherwise a bare scene name ('sedov', 'polytrope_n1.5', also 'sedov.nml') or
    'inputs/<name>.nml' is the shipped namelist of that name. Anything else is an error that
    lists the shipped names."""
    p = Path(arg)
    if p.is_file():
        return p, False
    name = _looks_shipped(p)
    if name is not None and name in shipped_names():
        return _as_path(shipped_inputs() / (name + SUFFIX)), True
    if p.exists():  # a folder, say: the loader says why it is no namelist
        return p, False
    hint = _did_you_mean(name) if name is not None else ""
    where = "" if p.is_absolute() else f" (relative to {Path.cwd()})"
    raise PysphError(f"{arg}: namelist file not found{where} and no shipped "
                     f"scene of that name{hint}; {_listing()} "
                     "(run one by name: python -m pysph_iad sedov)")
