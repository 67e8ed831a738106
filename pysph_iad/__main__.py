"""Command line: `python -m pysph_iad NAMELIST [options]`, `python -m pysph_iad plot SNAPSHOT`.

NAMELIST is a file, or the name of a shipped one (`sedov`, `polytrope_n1.5`: `python -m pysph_iad
list`), see pysph_iad.shipped.resolve_namelist."""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from pysph_iad.errors import PysphError

USAGE = """\
python -m pysph_iad NAMELIST [--threads N] [--output DIR] [--restart SNAPSHOT] [--max-steps K]
                             (NAMELIST: a file, or a shipped scene's name, e.g. sedov)
python -m pysph_iad list            (the shipped namelists, with their first comment line)
python -m pysph_iad plot SNAPSHOT [--output DIR]
python -m pysph_iad keys            (every namelist key, as a markdown table)
python -m pysph_iad compare RUN_DIR [RUN_DIR ...] [--output FILE.png]
python -m pysph_iad thermal-wave-study [--quick] [--nside N] [--nb NB ...] --output DIR
python -m pysph_iad polytrope-study [--quick] [--particles N] [--reuse] --output DIR"""


def _run_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m pysph_iad", usage=USAGE,
        description="Run an SPH scene described by a Fortran namelist (see inputs/ and the README).")
    p.add_argument("namelist", type=Path,
                   help="the scene's namelist file (e.g. inputs/sedov.nml, mine.nml), or the name "
                   "of a shipped one (e.g. sedov; `python -m pysph_iad list` shows them)")
    p.add_argument("--threads", type=int, default=None, metavar="N",
                   help="OpenMP threads (default: &run threads, else OMP_NUM_THREADS)")
    p.add_argument("--output", type=Path, default=None, metavar="DIR",
                   help="output folder (default: &output dir, else output/<scene>)")
    p.add_argument("--restart", type=Path, default=None, metavar="SNAPSHOT",
                   help="continue from this snapshot (a run's own HDF5 output)")
    p.add_argument("--max-steps", type=int, default=None, metavar="K",
                   help="stop after K steps (overrides &run max_steps)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


#: the first words that are commands, not namelists (no shipped scene may be named so)
SUBCOMMANDS = ("plot", "compare", "thermal-wave-study", "polytrope-study", "list", "keys")


def _list_shipped() -> None:
    from pysph_iad.shipped import first_comment, shipped_names, shipped_namelist
    names = shipped_names()
    w = max(map(len, names), default=0)
    for name in names:
        print(f"{name:<{w}}  {first_comment(shipped_namelist(name))}")
    if names:
        print(f"(run one by name from any folder, e.g. python -m pysph_iad "
              f"{'sedov' if 'sedov' in names else names[0]}; the files are in "
              f"{shipped_namelist(names[0]).parent})")


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv and argv[0] == "plot":
            p = argparse.ArgumentParser(prog="python -m pysph_iad plot",
                                        description="Density slice and radial profiles of a snapshot (PNG).")
            p.add_argument("snapshot", type=Path)
            p.add_argument("--output", type=Path, default=None, metavar="DIR")
            a = p.parse_args(argv[1:])
            from pysph_iad.plots import plot_snapshot
            for png in plot_snapshot(a.snapshot, a.output):
                print(png)
            return 0
        if argv and argv[0] == "compare":
            from pysph_iad.studies.compare import main as compare_main
            return compare_main(argv[1:])
        if argv and argv[0] == "thermal-wave-study":
            from pysph_iad.studies.thermal_wave import main as study_main
            return study_main(argv[1:])
        if argv and argv[0] == "polytrope-study":
            from pysph_iad.studies.polytrope import main as polytrope_main
            return polytrope_main(argv[1:])
        if argv and argv[0] == "list":
            _list_shipped()
            return 0
        if argv and argv[0] == "keys":
            from pysph_iad.loader import keys_markdown
            print(keys_markdown())
            return 0
        a = _run_parser().parse_args(argv)
        from pysph_iad.loader import load_config
        from pysph_iad.shipped import resolve_namelist
        path, shipped = resolve_namelist(a.namelist)
        if shipped and not a.quiet:
            print(f"namelist: {path} (shipped)")
        cfg = load_config(path)
        if a.threads is not None and a.threads < 0:
            raise PysphError("--threads must be >= 0")
        from pysph_iad.driver import run
        run(cfg, output_dir=a.output, restart=a.restart, threads=a.threads, quiet=a.quiet,
            max_steps=a.max_steps)
    except PysphError as exc:
        print(f"pysph_iad: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # the reader went away (`... keys | head`): no traceback
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
