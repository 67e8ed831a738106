"""Study commands: sets of runs with tables and figures (:mod:`pysph_iad.studies.common` holds
what they share).

:data:`COMMANDS` registers them with the command line (``python -m pysph_iad <command>``):
command -> (module, one line of usage). Each module has ``main(argv) -> int``; it is imported
only when its command runs. A new study is a module here and one line in the table.
"""
from __future__ import annotations

import importlib
from typing import Callable

COMMANDS: dict[str, tuple[str, str]] = {
    "compare": ("pysph_iad.studies.compare", "RUN_DIR [RUN_DIR ...] [--output FILE.png]"),
    "thermal-wave-study": ("pysph_iad.studies.thermal_wave",
                           "[--quick] [--nside N] [--nb NB ...] [--reuse] --output DIR"),
    "polytrope-study": ("pysph_iad.studies.polytrope",
                        "[--quick] [--particles N] [--reuse] --output DIR"),
    "accuracy-study": ("pysph_iad.studies.accuracy",
                       "[--quick] [--scenes S ...] [--methods M ...] [--reuse] --output DIR"),
    "snr-study": ("pysph_iad.studies.snr",
                  "[--quick] [--schemes S ...] [--ejecta N] [--reuse] --output DIR"),
    "instability-study": ("pysph_iad.studies.instability",
                          "[--quick] [--reuse] [--scenes noh kelvin_helmholtz rayleigh_taylor] --output DIR"),
    "iad-overhead-study": ("pysph_iad.studies.iad_overhead",
                           "[--quick] [--huge] [--sizes N,...] [--threads 1,2] [--theta03-sizes N,...] [--json F]"),
    "star-balance": ("pysph_iad.studies.star_balance",
                     "NAMELIST [--placement random|stretched] [--set group.key=value ...] [--cache DIR]"),
    "peer-suite": ("pysph_iad.studies.peers",
                   "--swift-src DIR [--swift BIN] [--problem sod|kh] [--n 64] [--l2 256] [--runs ...] [--json F]"),
    "merger-study": ("pysph_iad.studies.merger",
                     "[--quick] [--schemes iad0 std hybrid_gv] [--particles N] [--t-end T] [--reuse] --output DIR"),
}


def command(name: str) -> Callable[[list[str]], int]:
    """The ``main`` of the study command ``name``."""
    return importlib.import_module(COMMANDS[name][0]).main
