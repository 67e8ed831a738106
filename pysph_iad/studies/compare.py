"""Side-by-side comparison of runs of one scene with different schemes: the question the code
exists to answer (which is more accurate, at what cost).

`python -m pysph_iad compare RUN_DIR [RUN_DIR ...] --output FILE.png` reads each run's newest
snapshot and diagnostics and draws the radial density profile of every run against the exact
Sedov solution (when the scene is 'sedov'), the relative energy error against time, and prints
a table: scheme, N, steps, wall time, L1 and shock-radius error (Sedov), |dE|/E0.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from pysph_iad.loader import config_from_text
from pysph_iad.io.diagnostics import read_diagnostics
from pysph_iad.errors import PysphError
from pysph_iad.reference.sedov_exact import SedovSolution
from pysph_iad.io.snapshot import latest_snapshot, read_snapshot


def summarise(run_dir: Path) -> dict:
    snap = latest_snapshot(run_dir)
    if snap is None:
        raise PysphError(f"{run_dir}: no snapshot found")
    state, meta = read_snapshot(snap)
    cfg = config_from_text(meta.namelist_text, str(snap))
    diag = read_diagnostics(run_dir / "diagnostics.csv")
    e = diag["e_tot"]
    out = {"dir": run_dir, "state": state, "cfg": cfg, "diag": diag,
           "scheme": cfg.sph.scheme, "n": state.n, "steps": int(diag["step"][-1]),
           "wall": float(diag["wall"][-1]), "energy_drift": float(np.max(np.abs(e - e[0])) / abs(e[0]))}
    if cfg.run.scene == "sedov":
        from pysph_iad.scenes.sedov import measure
        out.update(measure(cfg, state))
    return out


def compare(run_dirs: list[Path], out_png: Path) -> tuple[Path, str]:
    runs = [summarise(Path(d)) for d in run_dirs]
    fig = Figure(figsize=(11, 4.5))
    ax_rho, ax_e = fig.subplots(1, 2)
    for r in runs:
        st, cfg = r["state"], r["cfg"]
        ndim = cfg.domain.ndim
        centre = 0.5 * (np.array(cfg.domain.box_lo) + np.array(cfg.domain.box_hi))
        rad = np.linalg.norm(st.pos[:, :ndim] - centre[:ndim], axis=1)
        edges = np.linspace(0.0, rad.max(), 120)
        idx = np.digitize(rad, edges) - 1
        cnt = np.bincount(idx, minlength=edges.size)[: edges.size - 1]
        tot = np.bincount(idx, weights=st.rho, minlength=edges.size)[: edges.size - 1]
        ok = cnt > 0
        label = f"{r['scheme']} (N={r['n']})" + (f", L1 {r['l1_density']:.3f}" if "l1_density" in r else "")
        ax_rho.plot(0.5 * (edges[1:] + edges[:-1])[ok], tot[ok] / cnt[ok], label=label)
        d = r["diag"]
        ax_e.plot(d["time"], (d["e_tot"] - d["e_tot"][0]) / abs(d["e_tot"][0]), label=r["scheme"])
    first = runs[0]
    if first["cfg"].run.scene == "sedov":
        cfg = first["cfg"]
        exact = SedovSolution(cfg.eos.gamma, cfg.domain.ndim, cfg.scene.rho0, cfg.scene.e_blast)
        rr = np.linspace(1e-4, 1.5 * exact.shock_radius(first["state"].time), 800)
        ax_rho.plot(rr, exact.profile(rr, first["state"].time)[0], "k--", label="exact Sedov")
    ax_rho.set_xlabel("r (distance from the box centre)")
    ax_rho.set_ylabel("density (binned mean)")
    ax_rho.set_title(f"t = {first['state'].time:.4g}")
    ax_rho.legend(fontsize=8)
    ax_e.set_xlabel("time")
    ax_e.set_ylabel("(E - E0) / |E0|")
    ax_e.set_title("total energy error")
    ax_e.legend(fontsize=8)
    fig.tight_layout()
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    lines = ["| run | scheme | N | steps | wall s | L1 | shock radius error | max abs(dE)/E0 |",
             "|---|---|---|---|---|---|---|---|"]
    for r in runs:
        l1 = f"{r['l1_density']:.4f}" if "l1_density" in r else "-"
        rs = f"{100 * r['shock_radius_error']:.2f}%" if "shock_radius_error" in r else "-"
        lines.append(f"| {r['dir']} | {r['scheme']} | {r['n']} | {r['steps']} | {r['wall']:.1f} | {l1} | {rs} "
                     f"| {r['energy_drift']:.1e} |")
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
