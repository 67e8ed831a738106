"""Side-by-side comparison of runs of one scene with different schemes: the question the code
exists to answer (which is more accurate, at what cost).

`python -m pysph_iad compare RUN_DIR [RUN_DIR ...] --output FILE.png` reads each run's newest
snapshot and diagnostics and draws the radial profile of the scene's quantity (its
``profile``: Sedov's density, the thermal wave's u) of every run against the scene's exact
solution (its ``exact``, when it has one), the relative energy error against time, and prints
a table: scheme, N, steps, wall time, the scene's ``metrics`` (from its ``measure``: Sedov's L1
and shock-radius error), |dE|/E0. Nothing here knows a particular scene.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from pysph_iad.analysis.plots import exact_for, radial_fields
from pysph_iad.core.errors import PysphError
from pysph_iad.io.diagnostics import read_diagnostics
from pysph_iad.io.snapshot import latest_snapshot, read_snapshot
from pysph_iad.scenes.base import Scene, find_scene
from pysph_iad.scenes.loader import config_from_text


def summarise(run_dir: Path) -> dict:
    snap = latest_snapshot(run_dir)
    if snap is None:
        raise PysphError(f"{run_dir}: no snapshot found")
    state, meta = read_snapshot(snap)
    cfg = config_from_text(meta.namelist_text, str(snap))
    diag = read_diagnostics(run_dir / "diagnostics.csv")
    e = diag["e_tot"]
    scene = find_scene(cfg.run.scene) or Scene()
    out = {"dir": run_dir, "state": state, "cfg": cfg, "diag": diag, "scene": scene,
           "scheme": cfg.sph.method_label, "n": state.n, "steps": int(diag["step"][-1]),
           "wall": float(diag["wall"][-1]), "energy_drift": float(np.max(np.abs(e - e[0])) / abs(e[0]))}
    if scene.metrics:
        out.update(scene.measure(cfg, state))
    return out


def compare(run_dirs: list[Path], out_png: Path) -> tuple[Path, str]:
    runs = [summarise(Path(d)) for d in run_dirs]
    first = runs[0]
    scene = first["scene"]
    quantity = scene.profile
    fig = Figure(figsize=(11, 4.5))
    ax_rho, ax_e = fig.subplots(1, 2)
    for r in runs:
        st, cfg = r["state"], r["cfg"]
        rad, values = radial_fields(st, cfg.domain.ndim, cfg.domain.box_lo, cfg.domain.box_hi)
        edges = np.linspace(0.0, rad.max(), 120)
        idx = np.digitize(rad, edges) - 1
        cnt = np.bincount(idx, minlength=edges.size)[: edges.size - 1]
        tot = np.bincount(idx, weights=values[quantity], minlength=edges.size)[: edges.size - 1]
        ok = cnt > 0
        label = f"{r['scheme']} (N={r['n']})" + "".join(
            ", " + m.legend.format(r[m.key]) for m in r["scene"].metrics if m.legend and m.key in r)
        ax_rho.plot(0.5 * (edges[1:] + edges[:-1])[ok], tot[ok] / cnt[ok], label=label)
        d = r["diag"]
        ax_e.plot(d["time"], (d["e_tot"] - d["e_tot"][0]) / abs(d["e_tot"][0]), label=r["scheme"])
    try:
        exact = exact_for(first["cfg"], first["state"].time)
    except ValueError:
        exact = None
    if exact is not None:
        t = first["state"].time
        cfg = first["cfg"]
        if exact.radius is not None:
            rr = np.linspace(1e-4, 1.5 * exact.radius, 800)
        else:
            rad, _ = radial_fields(first["state"], cfg.domain.ndim, cfg.domain.box_lo, cfg.domain.box_hi)
            rr = np.linspace(1e-4 * rad.max(), rad.max(), 800)
        prof = exact.profiles(rr)
        if quantity in prof:
            ax_rho.plot(rr, prof[quantity], "k--", label=exact.label)
    ax_rho.set_xlabel("r (distance from the box centre)")
    ax_rho.set_ylabel(f"{quantity} (binned mean)")
    ax_rho.set_title(f"t = {first['state'].time:.4g}")
    ax_rho.legend(fontsize=8)
    ax_e.set_xlabel("time")
    ax_e.set_ylabel("(E - E0) / |E0|")
    ax_e.set_title("total energy error")
    ax_e.legend(fontsize=8)
    fig.tight_layout()
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    metrics = scene.metrics
    lines = ["| run | scheme | N | steps | wall s | " + "".join(f"{m.header} | " for m in metrics)
             + "max abs(dE)/E0 |", "|---|---|---|---|---|" + "---|" * len(metrics) + "---|"]
    for r in runs:
        cells = "".join((m.fmt.format(r[m.key]) if m.key in r else "-") + " | " for m in metrics)
        lines.append(f"| {r['dir']} | {r['scheme']} | {r['n']} | {r['steps']} | {r['wall']:.1f} | {cells}"
                     f"{r['energy_drift']:.1e} |")
    return out_png, "\n".join(lines)


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="python -m pysph_iad compare",
                                description="Compare runs of one scene (e.g. std against iad0): PNG and a table.")
    p.add_argument("runs", type=Path, nargs="+", help="output folders of the runs")
    p.add_argument("--output", type=Path, default=Path("compare.png"), metavar="FILE.png")
    a = p.parse_args(argv)
    png, table = compare(a.runs, a.output)
    print(table)
    print(png)
    return 0
