"""Command line: `python -m pysph_iad NAMELIST [options]`, `python -m pysph_iad plot SNAPSHOT`.

NAMELIST is a file, or the name of a shipped one (`sedov`, `polytrope_n1.5`: `python -m pysph_iad
list`), see pysph_iad.config.shipped.resolve_namelist."""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Callable

from pysph_iad.core.errors import PysphError
from pysph_iad.studies import COMMANDS as STUDY_COMMANDS
from pysph_iad.studies import command as study_command

RUN_USAGE = """\
python -m pysph_iad NAMELIST [--set GROUP.KEY=VALUE ...] [--threads N] [--output DIR] [--restart SNAPSHOT [--allow-changes]] [--max-steps K] [--ignore-memory]
                             (NAMELIST: a file, or a shipped scene's name, e.g. sedov)"""


class _Parser(argparse.ArgumentParser):
    """argparse with its error as one line (the usage block is for --help, not for a typo)."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"pysph_iad: error: {message} (--help: the usage)\n")


def _folder(text: str) -> Path:
    """A folder argument: an empty one (which would be the current folder) is refused."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty folder name (give a folder, e.g. runs/sedov)")
    return Path(text)


def _run_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="python -m pysph_iad", usage=USAGE,
        description="Run an SPH scene described by a Fortran namelist (see inputs/ and the documentation in docs/).")
    p.add_argument("namelist", type=Path,
                   help="the scene's namelist file (e.g. inputs/sedov.nml, mine.nml), or the name "
                   "of a shipped one (e.g. sedov; `python -m pysph_iad list` shows them)")
    p.add_argument("--set", action="append", default=[], metavar="GROUP.KEY=VALUE", dest="sets",
                   help="change one namelist key for this run (repeatable; e.g. --set sph.nb=60 "
                   "--set sph.scheme=std); the snapshots store the namelist as run")
    p.add_argument("--threads", type=int, default=None, metavar="N",
                   help="OpenMP threads (default: &run threads, else OMP_NUM_THREADS)")
    p.add_argument("--output", type=_folder, default=None, metavar="DIR",
                   help="output folder (default: &output dir, else output/<scene>)")
    p.add_argument("--restart", type=Path, default=None, metavar="SNAPSHOT",
                   help="continue from this snapshot (a run's own HDF5 output)")
    p.add_argument("--max-steps", type=int, default=None, metavar="K",
                   help="stop after K steps (overrides &run max_steps)")
    p.add_argument("--allow-changes", action="store_true",
                   help="with --restart: go on although the namelist changes keys of the "
                   "snapshot's run beyond its length, time stepping and outputs")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--ignore-memory", action="store_true",
                   help="run even if the estimated memory exceeds the available memory")
    return p


def _list_shipped() -> None:
    from pysph_iad.config.shipped import first_comment, shipped_namelist, shipped_names
    names = shipped_names()
    w = max(map(len, names), default=0)
    for name in names:
        print(f"{name:<{w}}  {first_comment(shipped_namelist(name))}")
    if names:
        print(f"(run one by name from any folder, e.g. python -m pysph_iad "
              f"{'sedov' if 'sedov' in names else names[0]}; the files are in "
              f"{shipped_namelist(names[0]).parent})")


def _plot(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="python -m pysph_iad plot",
                                description="The scene's kernel-rendered slices / projections and the "
                                "radial profiles of a snapshot (PNG), with the exact solution of "
                                "its scene when it has one.")
    p.add_argument("snapshot", type=Path)
    p.add_argument("--output", type=Path, default=None, metavar="DIR")
    p.add_argument("--npix", type=int, default=None, metavar="N", help="pixels across (default 512)")
    a = p.parse_args(argv)
    from pysph_iad.analysis.plots import plot_snapshot
    for png in plot_snapshot(a.snapshot, a.output, npix=a.npix):
        print(png)
    return 0


def _frames(argv: list[str]) -> int:
    from pysph_iad.analysis.pictures import frames_main
    return frames_main(argv)


def _export_yt(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="python -m pysph_iad export-yt",
                                description="Copy a snapshot into the form yt's SWIFT frontend "
                                "opens (scalar header and unit attributes); swiftsimio and "
                                "pynbody open the snapshot itself.")
    p.add_argument("snapshot", type=Path)
    p.add_argument("--output", type=Path, default=None, metavar="FILE",
                   help="default: SNAPSHOT's name with _yt before .hdf5")
    a = p.parse_args(argv)
    from pysph_iad.io.snapshot import export_for_yt
    try:
        print(export_for_yt(a.snapshot, a.output))
    except OSError as exc:
        raise PysphError(f"cannot write the yt copy: {exc}") from None
    return 0


def _list(argv: list[str]) -> int:
    _list_shipped()
    return 0


def _keys(argv: list[str]) -> int:
    from pysph_iad.scenes.loader import keys_markdown
    print(keys_markdown())
    return 0


#: command -> (its main(argv) -> exit code, one line of usage): the built-in commands, then
#: the studies (registered by pysph_iad.studies)
COMMANDS: dict[str, tuple[Callable[[list[str]], int], str]] = {
    "list": (_list, "(the shipped namelists, with their first comment line)"),
    "plot": (_plot, "SNAPSHOT [--output DIR] [--npix N]"),
    "frames": (_frames, "RUN_DIR [--output DIR] [--npix N] [--fps F] [--no-movie]"),
    "keys": (_keys, "(every namelist key, as a markdown table)"),
    "export-yt": (_export_yt, "SNAPSHOT [--output FILE]   (a copy that yt opens)"),
    **{name: (lambda argv, name=name: study_command(name)(argv), usage)
       for name, (_, usage) in STUDY_COMMANDS.items()},
}
#: the first words that are commands, not namelists (no shipped scene may be named so)
SUBCOMMANDS = tuple(COMMANDS)
USAGE = "\n".join([RUN_USAGE, *(f"python -m pysph_iad {name} {usage}"
                                 for name, (_, usage) in COMMANDS.items())])


def _run(argv: list[str]) -> int:
    a = _run_parser().parse_args(argv)
    from pysph_iad.config.shipped import resolve_namelist
    from pysph_iad.scenes.loader import load_config, parse_sets
    path, shipped = resolve_namelist(a.namelist)
    if shipped and not a.quiet:
        print(f"namelist: {path} (shipped)")
    cfg = load_config(path, parse_sets(a.sets) or None)
    ncpu = os.cpu_count() or 1
    if a.threads is not None and not 0 <= a.threads <= 4 * ncpu:
        raise PysphError(f"--threads {a.threads}: must be between 0 (the OpenMP default) and "
                         f"{4 * ncpu} (4 x the {ncpu} cores)")
    if a.max_steps is not None and a.max_steps < 0:
        raise PysphError(f"--max-steps {a.max_steps}: must be >= 0 (0: no limit)")
    from pysph_iad.run.driver import run
    run(cfg, output_dir=a.output, restart=a.restart, threads=a.threads, quiet=a.quiet,
        max_steps=a.max_steps or None, check_memory=not a.ignore_memory,
        allow_changes=a.allow_changes)
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    from pysph_iad.parallel.comm import abort_on_error, launched_size, world
    try:
        if argv and argv[0] in COMMANDS:
            return COMMANDS[argv[0]][0](argv[1:])
        if launched_size() > 1:
            w = world()       # mpirun without mpi4py: one line, before any work
            try:
                return _run(argv)
            except PysphError as exc:
                # raised alike on every rank (the input checks, the run's collective failures):
                # said once
                if w.rank == 0:
                    print(f"pysph_iad: error: {exc}", file=sys.stderr, flush=True)
                return 1
            except Exception as exc:    # anything else on one rank: stop the job, never a hang
                abort_on_error(w, exc)
                raise
        return _run(argv)
    except PysphError as exc:
        print(f"pysph_iad: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # the reader went away (`... keys | head`): no traceback
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    sys.exit(main())
