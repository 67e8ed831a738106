"""The thermal-wave study of the paper's section 4: Figs. 15-16 and a table of L2 errors.

``python -m pysph_iad thermal-wave-study [--quick] [--nside N] [--nb 25 50 100]
[--distribution lattice perturbed] [--threads N] --output DIR`` runs the shipped namelists
(``inputs/thermal_wave.nml``, lattice; ``inputs/thermal_wave_perturbed.nml``, perturbed lattice)
for both schemes (std, eq. 24; iad0, eq. 25) and every neighbour number, then writes

* ``thermal_wave_fig15_lattice.png``, ``thermal_wave_fig16_perturbed.png``: u against r at
  every snapshot time (binned means of both schemes and the analytic eq. 26; bottom row: their
  difference from eq. 26);
* ``thermal_wave_l2.md`` and ``thermal_wave_l2.csv``: the L2 (and max) error against eq. 26 at
  t_end for each distribution, neighbour number and scheme;
* ``runs/<distribution>_nb<nb>_<scheme>/``: each run's snapshots, diagnostics and
  ``thermal_wave_errors.json``.

The L2 error is the scene's (``pysph_iad.scenes.thermal_wave.measure``): mass-weighted over all
particles, relative to the wave, ||u - u_exact|| / ||u_exact - u0||.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from pysph_iad.config.schema import Config
from pysph_iad.io.snapshot import read_snapshot
from pysph_iad.scenes import thermal_wave as tw
from pysph_iad.studies import common

NAMELISTS = {"lattice": "thermal_wave.nml", "perturbed": "thermal_wave_perturbed.nml"}
FIGURES = {"lattice": "thermal_wave_fig15_lattice.png", "perturbed": "thermal_wave_fig16_perturbed.png"}
SCHEMES = ("std", "iad0")
NBS = (25, 50, 100)
QUICK_NSIDE = 16
_STYLE = {"std": dict(color="C0", marker="o", ls="--"), "iad0": dict(color="C3", marker="s", ls="-")}


@dataclass
class Case:
    distribution: str
    nb: int
    scheme: str
    cfg: Config
    result: dict
    snapshots: list[Path]
    steps: int
    wall: float


def case_config(distribution: str, nb: float, scheme: str, nside: int | None = None,
                inputs: Path | None = None) -> Config:
    """The shipped namelist of the distribution with nb and scheme (and nside) overridden."""
    over: dict = {"sph": {"nb": float(nb), "scheme": scheme, "preset": "paper"}}  # the paper's forms
    if nside is not None:
        over["thermal_wave"] = {"nside": int(nside)}
    return common.case_config(NAMELISTS[distribution], over, inputs)


def run_case(distribution: str, nb: int, scheme: str, outdir: Path, nside: int | None = None,
             threads: int | None = None, reuse: bool = False) -> Case:
    cfg = case_config(distribution, nb, scheme, nside)
    c = common.run_case(cfg, outdir, threads, reuse, done_file="thermal_wave_errors.json")
    return Case(distribution, nb, scheme, cfg, c.report, c.snapshots, c.steps, c.wall)


def _profiles(case: Case, edges: np.ndarray) -> list[tuple[float, np.ndarray, np.ndarray, np.ndarray]]:
    """(time, bin centres, binned mean of u, binned mean of u - u_exact(r_a)) per snapshot."""
    p = case.cfg.scene
    alpha = tw.diffusivity(case.cfg)
    out = []
    for snap in case.snapshots:
        state, meta = read_snapshot(snap)
        r = tw.radius(case.cfg, state.pos)
        err = state.u - tw.u_exact(r, meta.time, p.amplitude, alpha, p.u0)
        idx = np.digitize(r, edges) - 1
        ok = (idx >= 0) & (idx < edges.size - 1)
        cnt = np.bincount(idx[ok], minlength=edges.size - 1)
        has = cnt > 0
        mean = [np.bincount(idx[ok], weights=q[ok], minlength=edges.size - 1)[has] / cnt[has]
                for q in (state.u, err)]
        out.append((meta.time, 0.5 * (edges[:-1] + edges[1:])[has], mean[0], mean[1]))
    return out


def figure(distribution: str, cases: list[Case], path: Path) -> Path:
    """Fig. 15 (lattice) / 16 (perturbed): one column per nb, both schemes and eq. 26."""
    nbs = sorted({c.nb for c in cases})
    fig = Figure(figsize=(4.6 * len(nbs), 7.5), layout="constrained")
    axes = np.array(fig.subplots(2, len(nbs), sharex=True, squeeze=False))
    for j, nb in enumerate(nbs):
        top, bottom = axes[0, j], axes[1, j]
        mine = [c for c in cases if c.nb == nb]
        cfg = mine[0].cfg
        p = cfg.scene
        alpha = tw.diffusivity(cfg)
        half = 0.5 * float(np.min(np.array(cfg.domain.box_hi) - np.array(cfg.domain.box_lo)))
        spacing = 2.0 * half / p.nside
        edges = np.arange(0.0, half + 0.5 * spacing, 0.5 * spacing)
        rx = np.linspace(0.0, half, 400)
        times = None
        for c in mine:
            prof = _profiles(c, edges)
            times = [t for t, _, _, _ in prof]
            shades = np.linspace(0.35, 1.0, len(prof))
            for k, (t, rb, ub, eb) in enumerate(prof):
                st = _STYLE[c.scheme]
                label = f"{c.scheme} (L2 {c.result['l2']:.3f})" if k == len(prof) - 1 else None
                top.plot(rb, ub, marker=st["marker"], ls="none", ms=3, color=st["color"],
                         alpha=shades[k], label=label)
                if k == 0:
                    continue  # the initial state is eq. 26 itself
                bottom.plot(rb, eb, ls=st["ls"], color=st["color"], alpha=shades[k], lw=1.2,
                            label=f"{c.scheme}, t = {t:.2f} s" if k in (1, len(prof) - 1) else None)
        for k, t in enumerate(times or []):
            top.plot(rx, tw.u_exact(rx, t, p.amplitude, alpha, p.u0), "k-", lw=0.9,
                     label="eq. 26" if k == 0 else None)
            ue_peak = tw.u_exact(0.0, t, p.amplitude, alpha, p.u0)
            top.annotate(f"{t:.2f} s", (0.0, ue_peak), xytext=(3, 0), textcoords="offset points",
                         fontsize=7, va="center")
        bottom.axhline(0.0, color="k", lw=0.8)
        top.set_title(f"nb = {nb}, N = {mine[0].result['n']}", fontsize=10)
        top.set_ylabel("u (erg/g)")
        bottom.set_ylabel("binned u_a - u(r_a, t) of eq. 26 (erg/g)")
        bottom.set_xlabel("r (cm)")
        top.legend(fontsize=8)
        bottom.legend(fontsize=7)
        for a in (top, bottom):
            a.grid(alpha=0.3)
            a.set_xlim(0.0, half)
    what = {"lattice": "cubic lattice (Fig. 15)",
            "perturbed": "lattice perturbed by up to 0.3 spacings, masses for rho = 1 (Fig. 16)"}
    fig.suptitle(f"Thermal wave through a {what[distribution]}\nbinned means at each snapshot "
                 "(lighter = earlier): std vs iad0 against eq. 26", fontsize=10)
    return common.save_figure(fig, path)


_COLUMNS = ("distribution", "nb", "scheme", "n", "steps", "time", "l2", "linf", "wall_s")


def table_rows(cases: list[Case]) -> list[dict]:
    return [{"distribution": c.distribution, "nb": c.nb, "scheme": c.scheme, "n": c.result["n"],
             "steps": c.steps, "time": c.result["time"], "l2": c.result["l2"],
             "linf": c.result["linf"], "wall_s": round(c.wall, 2)} for c in cases]


def write_tables(cases: list[Case], outdir: Path) -> list[Path]:
    """thermal_wave_l2.md, .csv, .json."""
    rows = table_rows(cases)
    by = {(r["distribution"], r["nb"], r["scheme"]): r for r in rows}
    lines = ["| distribution | nb | N | L2 std | L2 iad0 | iad0 / std | max err std | max err iad0 |",
             "|---|---|---|---|---|---|---|---|"]
    for dist in ("lattice", "perturbed"):
        for nb in sorted({r["nb"] for r in rows if r["distribution"] == dist}):
            s, i = by.get((dist, nb, "std")), by.get((dist, nb, "iad0"))
            if s is None or i is None:
                continue
            lines.append(f"| {dist} | {nb} | {s['n']} | {s['l2']:.4f} | {i['l2']:.4f} | "
                         f"{i['l2'] / s['l2']:.2f} | {100 * s['linf']:.1f}% | {100 * i['linf']:.1f}% |")
    t = rows[0]["time"] if rows else float("nan")
    md = (f"L2 error against eq. 26 at t = {t:g} s, ||u - u_exact|| / ||u_exact - u0|| (mass-weighted, "
          "all particles); max err: max |u - u_exact| over the peak of u_exact - u0.\n\n"
          + "\n".join(lines) + "\n")
    return common.write_table(outdir, "thermal_wave_l2", rows, _COLUMNS, md)


def study(outdir: Path, nside: int | None = None, nbs=NBS, distributions=("lattice", "perturbed"),
          threads: int | None = None, log=print, reuse: bool = False) -> dict:
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    cases: list[Case] = []
    for dist in distributions:
        for nb in nbs:
            for scheme in SCHEMES:
                c = run_case(dist, nb, scheme, outdir / "runs" / f"{dist}_nb{nb}_{scheme}", nside,
                             threads, reuse)
                cases.append(c)
                log(f"{dist:9s} nb {nb:3d} {scheme:4s}: N = {c.result['n']}, {c.steps} steps, "
                    f"L2 = {c.result['l2']:.4f}, max err {100 * c.result['linf']:.2f}% "
                    + ("(reused)" if math.isnan(c.wall) else f"({c.wall:.1f} s)"))
    written = [figure(d, [c for c in cases if c.distribution == d], outdir / FIGURES[d])
               for d in distributions]
    written.extend(write_tables(cases, outdir))
    for p in written:
        log(f"wrote {p}")
    return {"cases": cases, "files": written}


def main(argv: list[str]) -> int:
    ap = common.study_parser(
        "thermal-wave-study",
        "Thermal wave (the paper's section 4): run std and iad0 on the lattice and the "
        "perturbed lattice for each neighbour number; write Figs. 15-16 (PNG) and the L2 table "
        "(markdown + CSV).")
    ap.add_argument("--quick", action="store_true",
                    help=f"nside = {QUICK_NSIDE} instead of the namelists' (a few seconds per run)")
    ap.add_argument("--nside", type=int, default=None,
                    help="particles per side (default: the namelists', 24; the paper: 36)")
    ap.add_argument("--nb", type=int, nargs="+", default=list(NBS), help="neighbour numbers")
    ap.add_argument("--distribution", nargs="+", default=["lattice", "perturbed"],
                    choices=["lattice", "perturbed"])
    ap.add_argument("--reuse", action="store_true",
                    help="keep finished runs in DIR/runs (a thermal_wave_errors.json present "
                    "and the last snapshot at t_end): measured again, not run again")
    a = ap.parse_args(argv)
    nside = a.nside if a.nside is not None else (QUICK_NSIDE if a.quick else None)
    study(a.output, nside, tuple(a.nb), tuple(a.distribution), a.threads, reuse=a.reuse)
    return 0
