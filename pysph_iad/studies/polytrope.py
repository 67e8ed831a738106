"""The polytrope study of the paper's section 3.2: Table 2 and Figs. 7-9.

``python -m pysph_iad polytrope-study --output DIR [--stars 1.5 2.5] [--schemes iad0 std
iad0_vector] [--particles N] [--quick] [--reuse] [--threads N]`` runs the shipped namelists
(``inputs/polytrope_n1.5.nml``, ``inputs/polytrope_n2.5.nml``) with each scheme (each star is
placed and relaxed with the scheme that then evolves it, as in the paper), then writes

* ``polytrope_table2.md`` / ``.csv``: per model, drho_c/rho_c, dR_s/R_s, E_kin/E_int and
  |dE|/E0 at the end, beside the paper's Table 2;
* ``polytrope_fig7.png`` (rho_c and R_s against time, iad0 vs std), ``polytrope_fig8.png``
  (the same, iad0_vector vs std), ``polytrope_fig9.png`` (E_kin/E_int against time);
* ``runs/n<index>_<scheme>/``: each run's snapshots, diagnostics, ``scene_diagnostics.csv``
  (the per-step series of the figures), ``relaxed_star.hdf5`` and ``polytrope_report.json``.

How each column is measured is in :mod:`pysph_iad.scenes.polytrope` (like-for-like averages
over the particles nearest the centre and the surface). ``--reuse`` keeps the runs that have
already finished (a report present and the last snapshot at t_end), measures them again from
their files, and only runs the missing ones.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from pysph_iad.config.schema import Config
from pysph_iad.core.errors import PysphError
from pysph_iad.io.diagnostics import read_diagnostics, read_series
from pysph_iad.studies import common

NAMELISTS = {1.5: "polytrope_n1.5.nml", 2.5: "polytrope_n2.5.nml"}
SCHEMES = ("iad0", "std", "iad0_vector")
MODEL = {(1.5, "iad0"): "E1", (1.5, "std"): "E2", (1.5, "iad0_vector"): "E3",
         (2.5, "iad0"): "F1", (2.5, "std"): "F2", (2.5, "iad0_vector"): "F3"}
#: The paper's Table 2: drho_c/rho_c, dR_s/R_s, E_kin/E_tot (the caption: normalised to the
#: internal energy), |dE|/E0, with 2e4 particles.
PAPER = {"E1": (1e-3, 0.02, 6e-4, 2e-3), "E2": (6e-2, 0.11, 3e-5, 4e-4),
         "E3": (3e-2, 0.14, 4e-5, 2e-4), "F1": (0.33, 0.04, 8e-4, 2e-3),
         "F2": (0.42, 0.11, 2e-4, 2e-3), "F3": (5e-3, 0.24, 5e-5, 3e-4)}
QUICK_PARTICLES = 1000
QUICK_PERIODS = 0.2      # --quick: this fraction of the namelist's t_end
_STYLE = {"iad0": dict(color="C3", ls="-"), "std": dict(color="C0", ls="--"),
          "iad0_vector": dict(color="C2", ls="-")}


def case_dir(outdir: Path, index: float, scheme: str) -> Path:
    return Path(outdir) / "runs" / f"n{index:g}_{scheme}"


def _scene_overrides(particles: int | None, relax: str | None) -> dict:
    over: dict = {}
    if particles is not None:
        over["particles"] = int(particles)
    if relax is not None:
        over["relax"] = relax
    return over


def case_config(index: float, scheme: str, particles: int | None = None, quick: bool = False,
                fraction: float | None = None, relax: str | None = None,
                inputs: Path | None = None) -> Config:
    """The shipped namelist with the scheme (and particles) set; ``fraction`` runs only that
    fraction of its t_end (``quick``: QUICK_PERIODS and QUICK_PARTICLES unless given)."""
    over: dict = {"sph": {"scheme": scheme, "preset": "paper"}, "output": {"plots": False}}  # the paper's forms
    if quick:
        particles = particles or QUICK_PARTICLES
        fraction = fraction or QUICK_PERIODS
    if _scene_overrides(particles, relax):
        over["polytrope"] = _scene_overrides(particles, relax)
    cfg = common.case_config(NAMELISTS[index], over, inputs)
    if fraction is not None:
        t_end = fraction * cfg.run.t_end
        cfg = common.case_config(NAMELISTS[index], {**over, "run": {"t_end": t_end},
                                                    "output": {"plots": False, "dt_snap": t_end / 2}},
                                 inputs)
    return cfg


def run_case(index: float, scheme: str, outdir: Path, particles: int | None = None,
             quick: bool = False, threads: int | None = None, reuse: bool = False,
             fraction: float | None = None, relax: str | None = None) -> dict:
    """One star with one scheme in runs/n<index>_<scheme>: the scene's report (Table 2's
    row) with wall_s and steps; ``reuse``: a finished run is measured again, not run again."""
    cfg = case_config(index, scheme, particles, quick, fraction, relax)
    c = common.run_case(cfg, case_dir(outdir, index, scheme), threads, reuse,
                        done_file="polytrope_report.json")
    if c.reused:
        return c.report | {"wall_s": math.nan, "reused": True}
    return c.report | {"wall_s": c.wall, "steps": c.steps}


_COLUMNS = ("model", "scheme", "index", "n", "time", "drho_c", "dr_s", "ekin_eint", "de_e0",
            "drho_c_tail", "dr_s_tail", "momentum_drift",
            "paper_drho_c", "paper_dr_s", "paper_ekin_eint", "paper_de_e0")


def table_rows(results: list[dict]) -> list[dict]:
    rows = []
    for r in results:
        model = MODEL[(float(r["index"]), r["scheme"])]
        paper = PAPER[model]
        rows.append({"model": model, "scheme": r["scheme"], "index": r["index"], "n": r["n"],
                     "time": r["time"], "drho_c": r["drho_c"], "dr_s": r["dr_s"],
                     "ekin_eint": r["ekin_eint"], "de_e0": r["de_e0"],
                     "drho_c_tail": r["drho_c_tail"], "dr_s_tail": r["dr_s_tail"],
                     "momentum_drift": r["momentum_drift"],
                     "paper_drho_c": paper[0], "paper_dr_s": paper[1],
                     "paper_ekin_eint": paper[2], "paper_de_e0": paper[3]})
    return sorted(rows, key=lambda r: r["model"])


def write_tables(results: list[dict], outdir: Path) -> list[Path]:
    """polytrope_table2.md, .csv, .json."""
    rows = table_rows(results)
    lines = ["| model | scheme | n | N | t_end (s) | drho_c/rho_c (last 10%) | paper "
             "| dR_s/R_s (last 10%) | paper | E_kin/E_int | paper | abs(dE)/E0 | paper |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['model']} | {r['scheme']} | {r['index']:g} | {r['n']} | {r['time']:.3g} "
                     f"| {r['drho_c']:+.3f} ({r['drho_c_tail']:+.3f}) | {r['paper_drho_c']:.2g} "
                     f"| {r['dr_s']:+.3f} ({r['dr_s_tail']:+.3f}) | "
                     f"{r['paper_dr_s']:.2g} | {r['ekin_eint']:.1e} | {r['paper_ekin_eint']:.0e} | "
                     f"{r['de_e0']:.1e} | {r['paper_de_e0']:.0e} |")
    relax = sorted({str(r.get("relax", "?")) for r in results})
    md = (
        f"Relaxation before the free evolution: {', '.join(relax)}.\n"
        "Polytropes at the end of the free evolution (the paper's Table 2 beside; the paper "
        "lists magnitudes, ours are signed: - is a central density or radius below the "
        "model's).\ndrho_c/rho_c: mean SPH density of the particles nearest the centre of mass "
        "against the model's mean over the same innermost mass; dR_s/R_s: mean radius of the "
        "outermost particles against the model's over the same outermost mass; E = E_kin + "
        "E_int + E_pot, E0 at the start of the free evolution. In brackets: the means over the last "
        "tenth of the run (the end values depend on the phase of the remaining oscillation).\n\n" + "\n".join(lines) + "\n")
    return common.write_table(outdir, "polytrope_table2", rows, _COLUMNS, md)


def _series(outdir: Path, index: float, scheme: str) -> dict[str, np.ndarray] | None:
    p = case_dir(outdir, index, scheme) / "scene_diagnostics.csv"
    return read_series(p) if p.is_file() else None


def figure_structure(outdir: Path, stars, schemes: tuple[str, str], path: Path,
                     title: str) -> Path:
    """Figs. 7/8: rho_c and R_s (each over its model reference) against time."""
    fig = Figure(figsize=(10, 3.6 * len(stars)), layout="constrained")
    axes = np.array(fig.subplots(len(stars), 2, squeeze=False))
    for i, index in enumerate(stars):
        for scheme in schemes:
            d = _series(outdir, index, scheme)
            if d is None:
                continue
            st = _STYLE[scheme]
            axes[i, 0].plot(d["time"], d["rho_c"] / d["rho_c_model"], label=scheme, lw=1.2, **st)
            axes[i, 1].plot(d["time"], d["r_s"] / d["r_s_model"], label=scheme, lw=1.2, **st)
        for j, what in enumerate(("central density rho_c / model", "surface radius R_s / model")):
            ax = axes[i, j]
            ax.axhline(1.0, color="k", lw=0.8)
            ax.set_ylabel(what)
            ax.set_title(f"n = {index:g} ({'0.6 Msun, 8e8 cm' if index == 1.5 else '1.35 Msun, 2e8 cm'})",
                         fontsize=10)
            ax.grid(alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8)
            ax.set_xlabel("t (s)")
    fig.suptitle(title, fontsize=10)
    return common.save_figure(fig, path)


def figure_energy(outdir: Path, stars, path: Path) -> Path:
    """Fig. 9: E_kin/E_int against time; left iad0 vs std, right iad0_vector vs std."""
    fig = Figure(figsize=(10, 3.6 * len(stars)), layout="constrained")
    axes = np.array(fig.subplots(len(stars), 2, squeeze=False))
    for i, index in enumerate(stars):
        for j, pair in enumerate((("iad0", "std"), ("iad0_vector", "std"))):
            ax = axes[i, j]
            for scheme in pair:
                f = case_dir(outdir, index, scheme) / "diagnostics.csv"
                if not f.is_file():
                    continue
                d = read_diagnostics(f)
                ax.semilogy(d["time"][1:], (d["e_kin"] / d["e_int"])[1:], label=scheme, lw=1.0,
                            **_STYLE[scheme])
            ax.set_title(f"n = {index:g}", fontsize=10)
            ax.set_xlabel("t (s)")
            ax.set_ylabel("E_kin / E_int")
            ax.grid(alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8)
    fig.suptitle("Kinetic energy stored in the star (numerical noise and oscillation), "
                 "as in the paper's Fig. 9", fontsize=10)
    return common.save_figure(fig, path)


def study(outdir: Path, stars=(1.5, 2.5), schemes=SCHEMES, particles: int | None = None,
          quick: bool = False, threads: int | None = None, reuse: bool = False,
          fraction: float | None = None, relax: str | None = None, log=print) -> dict:
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    results = []
    for index in stars:
        for scheme in schemes:
            r = run_case(index, scheme, outdir, particles, quick, threads, reuse, fraction, relax)
            results.append(r)
            how = "reused" if r.get("reused") else f"{r['steps']} steps, {r['wall_s']:.0f} s"
            log(f"n = {index:g} {scheme:11s} ({MODEL[(index, scheme)]}): N = {r['n']}, {how}: "
                f"drho_c/rho_c {r['drho_c']:+.3f}, dR_s/R_s {r['dr_s']:+.3f}, "
                f"E_kin/E_int {r['ekin_eint']:.1e}, |dE|/E0 {r['de_e0']:.1e}")
    written = write_tables(results, outdir)
    if "std" in schemes and "iad0" in schemes:
        written.append(figure_structure(outdir, stars, ("iad0", "std"), outdir / "polytrope_fig7.png",
                                        "Polytropes: tensor IAD0 (solid) vs STD (dashed), as in "
                                        "the paper's Fig. 7"))
    if "std" in schemes and "iad0_vector" in schemes:
        written.append(figure_structure(outdir, stars, ("iad0_vector", "std"),
                                        outdir / "polytrope_fig8.png",
                                        "Polytropes: vector IAD0 (solid) vs STD (dashed), as in "
                                        "the paper's Fig. 8"))
    written.append(figure_energy(outdir, stars, outdir / "polytrope_fig9.png"))
    for p in written:
        log(f"wrote {p}")
    return {"results": results, "files": written}


def main(argv: list[str]) -> int:
    ap = common.study_parser(
        "polytrope-study",
        "Polytropes in equilibrium (the paper's section 3.2): run each star with each "
        "scheme; write Table 2 (markdown + CSV, beside the paper's) and Figs. 7-9 (PNG).")
    ap.add_argument("--stars", type=float, nargs="+", default=[1.5, 2.5], choices=[1.5, 2.5],
                    help="polytropic indices (the shipped namelists)")
    ap.add_argument("--schemes", nargs="+", default=list(SCHEMES), choices=list(SCHEMES))
    ap.add_argument("--particles", type=int, default=None,
                    help="particles per star (default: the namelists', 5000; the paper: 20000)")
    ap.add_argument("--quick", action="store_true",
                    help=f"{QUICK_PARTICLES} particles and {QUICK_PERIODS:g} of the namelists' "
                    "t_end (a smoke test, not a measurement)")
    ap.add_argument("--reuse", action="store_true",
                    help="keep finished runs in DIR/runs (a polytrope_report.json present)")
    ap.add_argument("--fraction", type=float, default=None, metavar="F",
                    help="run only this fraction of the namelists' t_end")
    ap.add_argument("--relax", default=None, choices=["tangential", "free", "tangential_free", "none"],
                    help="relaxation before the free evolution (default: the namelists', "
                    "'tangential' as in the paper)")
    a = ap.parse_args(argv)
    if a.fraction is not None and not 0 < a.fraction <= 1:
        raise PysphError("--fraction must be in (0, 1]")
    study(a.output, tuple(a.stars), tuple(a.schemes), a.particles, a.quick, a.threads, a.reuse,
          a.fraction, a.relax, log=lambda msg: print(msg, flush=True))
    return 0
