"""What the study commands share: a case's config (a shipped namelist with overrides), running
a set of cases into subfolders (reusing finished ones), tables as markdown / CSV / JSON,
figures, and the command line's common options.

A study module (:mod:`pysph_iad.studies.polytrope`, :mod:`pysph_iad.studies.thermal_wave`)
keeps only what is its own: its cases, its table's columns and its figures.
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import io
import json
import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

from pysph_iad.config.schema import Config
from pysph_iad.config.shipped import shipped_namelist
from pysph_iad.core.errors import PysphError
from pysph_iad.scenes.loader import load_config

FIGURE_DPI = 110


def namelist_path(filename: str, inputs: Path | None = None) -> Path:
    """The shipped namelist ``filename`` (wherever the package is installed), or the one in
    the folder ``inputs`` (which must hold it)."""
    if inputs is None:
        return shipped_namelist(filename)
    path = Path(inputs) / filename
    if not path.is_file():
        raise PysphError(f"{path} not found")
    return path


def case_config(filename: str, overrides: Mapping[str, Mapping[str, Any]],
                inputs: Path | None = None) -> Config:
    """A case: the namelist ``filename`` (see :func:`namelist_path`) with ``overrides``
    ({group: {key: value}}; plots are switched off unless the overrides say otherwise)."""
    over = {g: dict(kv) for g, kv in overrides.items()}
    over.setdefault("output", {}).setdefault("plots", False)
    return load_config(namelist_path(filename, inputs), over)


@dataclass
class CaseRun:
    """One finished case: its config and folder, the scene's report, its snapshots, steps
    and wall time (nan when reused)."""

    cfg: Config
    outdir: Path
    report: dict
    snapshots: list[Path] = field(default_factory=list)
    steps: int = 0
    wall: float = math.nan
    reused: bool = False


def finished_state(cfg: Config, outdir: Path, done_file: str | None = None):
    """The last state of a run in ``outdir`` that reached cfg's t_end (and wrote
    ``done_file``, if given), or None."""
    from pysph_iad.io.snapshot import latest_snapshot, read_snapshot

    outdir = Path(outdir)
    if done_file is not None and not (outdir / done_file).is_file():
        return None
    last = latest_snapshot(outdir)
    if last is None:
        return None
    state = read_snapshot(last)[0]
    return state if state.time >= cfg.run.t_end * (1 - 1e-9) else None


def snapshots(outdir: Path, prefix: str = "snapshot") -> list[Path]:
    """The regular snapshots ``<prefix>_NNNN.hdf5`` in ``outdir``, by index."""
    pattern = re.compile(re.escape(prefix) + r"_(\d+)\.hdf5")
    found = [(int(m.group(1)), p) for p in Path(outdir).glob(f"{prefix}_*.hdf5")
             if (m := pattern.fullmatch(p.name))]
    return [p for _, p in sorted(found)]


def run_case(cfg: Config, outdir: Path, threads: int | None = None, reuse: bool = False,
             done_file: str | None = None) -> CaseRun:
    """Run ``cfg`` into ``outdir`` quietly (the scene's report line too: a study prints its
    own). ``reuse``: a run there that already reached t_end (see :func:`finished_state`) is
    not run again but measured again from its files, by the scene's report, so that the
    table follows the current measurement code."""
    from pysph_iad.io.diagnostics import read_diagnostics
    from pysph_iad.run.driver import run
    from pysph_iad.scenes.base import get_scene

    outdir = Path(outdir)
    if reuse:
        state = finished_state(cfg, outdir, done_file)
        if state is not None:
            with contextlib.redirect_stdout(io.StringIO()):
                rep = get_scene(cfg.run.scene).report(cfg, state, outdir)
            steps = int(read_diagnostics(outdir / "diagnostics.csv")["step"][-1])
            return CaseRun(cfg, outdir, dict(rep or {}), snapshots(outdir, cfg.output.prefix), steps,
                           reused=True)
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        res = run(cfg, output_dir=outdir, threads=threads, quiet=True)
    if res.report is None:
        raise PysphError(f"{outdir}: the run stopped before t_end")
    return CaseRun(cfg, outdir, dict(res.report), sorted(set(res.snapshots)), res.steps,
                   time.perf_counter() - t0)


def write_table(outdir: Path, stem: str, rows: list[dict], columns: Iterable[str],
                markdown: str) -> list[Path]:
    """``<stem>.md`` (the text given), ``<stem>.csv`` (the columns of ``rows``) and
    ``<stem>.json`` (``rows``) in ``outdir``; returns the paths, in that order."""
    outdir = Path(outdir)
    md_path, csv_path, json_path = (outdir / f"{stem}.{ext}" for ext in ("md", "csv", "json"))
    md_path.write_text(markdown)
    with csv_path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(columns))
        w.writeheader()
        w.writerows(rows)
    json_path.write_text(json.dumps(rows, indent=2) + "\n")
    return [md_path, csv_path, json_path]


def save_figure(fig: Any, path: Path, dpi: int = FIGURE_DPI) -> Path:
    """Save a :class:`matplotlib.figure.Figure` (Agg; no pyplot state); returns the path."""
    fig.savefig(path, dpi=dpi)
    return Path(path)


def study_parser(prog: str, description: str) -> argparse.ArgumentParser:
    """The parser of a study command with the options every study takes: --output DIR
    (required), --threads N."""
    ap = argparse.ArgumentParser(prog=f"python -m pysph_iad {prog}", description=description)
    ap.add_argument("--output", type=Path, required=True, metavar="DIR")
    ap.add_argument("--threads", type=int, default=None, metavar="N")
    return ap
