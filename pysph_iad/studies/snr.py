"""The supernova-remnant study of the paper's section 3.1: Table 1, Figs. 4 and 6, and the
Rayleigh-Taylor growth curves.

``python -m pysph_iad snr-study --output DIR [--schemes std iad0 iad0_vector [hybrid]]
[--generalised] [--ejecta N] [--model A|B|C] [--placement random|stretched] [--delta KM_S]
[--ambient-gap G] [--quick] [--reuse] [--threads N]`` runs the shipped ``inputs/snr.nml`` with
each scheme, then writes

* ``snr_table1.md`` / ``.csv`` / ``.json``: per scheme at t_end, |dE|/E0 (and its largest value
  over the run), the centre-of-mass drift over 2.5 pc, |L| / sum |L_i|, beside the paper's
  |dE|/E0 (6.5e-3 IAD0, 1.3e-2 STD); the shock radii, the mode-m amplitude of the ejecta
  fraction and of the density in the shell between contact and forward shock, and the
  mixing-layer width, with their ratios to std;
* ``snr_fig4.png``: the density in the YZ plane, one row per scheme, at t_end/2 and t_end;
* ``snr_fig6_<scheme>.png``: density and radial velocity against radius with the shocks;
* ``snr_growth.png``: r_fs, r_cd, r_rs (and the Sedov-Taylor bound), the mode amplitudes and
  the mixing width against time, per scheme (from each run's ``scene_diagnostics.csv``);
* ``snr_fig5_<scheme>.png`` / ``snr_fig5.json``: the IAD0 matrix's tau_ii/h^2 and tau_ij/h^2
  against radius at t_end, beside the analytic tau_ii/h^2 of eq. 17 (Fig. 5; the tensor
  matrix of each run's last snapshot, whatever its scheme; ``--fig5 SNAPSHOT`` draws it from
  any snapshot alone);
* ``runs/<case>/``: each run's files and ``snr_report.json``.

``--model`` names the paper's Table 1 models: A (random ejecta, no perturbation), B (random,
delta = 500 km/s: the shipped namelist) or C (Herant's stretched lattice, no perturbation);
the rows then carry the paper's model labels (A1/A2, B1/B2/B3, C1/C2) and its three
numbers beside ours. ``--placement`` / ``--delta`` override a model's.

How each number is measured: :mod:`pysph_iad.scenes.snr.remnant`.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from pysph_iad.core.errors import PysphError
from pysph_iad.io.diagnostics import read_series
from pysph_iad.scenes.snr.model import PC, YR
from pysph_iad.studies import common

NAMELIST = "snr.nml"
SCHEMES = ("std", "iad0", "iad0_vector")
PAPER_DE = {"iad0": 6.5e-3, "std": 1.3e-2}      # Table 1's |dE|/E0 at 698 yr
#: the paper's Table 1 models: ejecta placement and perturbation delta (km/s)
MODELS = {"A": ("random", 0.0), "B": ("random", 500.0), "C": ("stretched", 0.0)}
#: Table 1 at 698 yr, 1.46e6 particles: (model, scheme) -> (label, |dE|/E0, |com drift|/2.5 pc,
#: |L| / sum |L_i|)
PAPER_TABLE1 = {
    ("A", "iad0"): ("A1", 6.5e-3, 8e-5, 1e-4), ("A", "std"): ("A2", 1.3e-2, 8.2e-5, 4e-4),
    ("B", "iad0"): ("B1", 6.5e-3, 7.5e-5, 5.5e-5), ("B", "std"): ("B2", 1.3e-2, 8.4e-5, 4e-4),
    ("B", "iad0_vector"): ("B3", 7e-3, 7.5e-5, 3e-4),
    ("C", "iad0"): ("C1", 6.5e-3, 9e-12, 4e-12), ("C", "std"): ("C2", 1.3e-2, 7e-11, 9e-9)}
QUICK = {"ejecta_particles": 300, "t_end_yr": 60.0, "nb": 50.0, "relax_max_steps": 10}
_STYLE = {"iad0": dict(color="C3", ls="-"), "std": dict(color="C0", ls="--"),
          "iad0_vector": dict(color="C2", ls="-"), "hybrid": dict(color="C1", ls="-."),
          "iad0_generalised": dict(color="C4", ls=":"), "iad0_cve": dict(color="C5", ls="-")}


def case_name(scheme: str, generalised: bool = False) -> str:
    return f"{scheme}_generalised" if generalised else scheme


def case_config(scheme: str, generalised: bool = False, ejecta: int | None = None,
                placement: str | None = None, delta: float | None = None, quick: bool = False,
                t_end_yr: float | None = None, inputs: Path | None = None,
                ambient_gap: float | None = None):
    # 'iad0' is the paper's (preset 'paper'); 'iad0_cve' the default preset's iad0
    sph = ({"scheme": "iad0", "preset": "continuity_ve"} if scheme == "iad0_cve"
           else {"scheme": scheme, "preset": "paper"})
    over: dict = {"sph": sph, "output": {"plots": False}, "snr": {}}
    if ambient_gap is not None:
        over["snr"]["ambient_gap"] = float(ambient_gap)
    if generalised:
        over["sph"]["volume"] = "generalised"
    if quick:
        ejecta = ejecta or QUICK["ejecta_particles"]
        t_end_yr = t_end_yr or QUICK["t_end_yr"]
        over["sph"]["nb"] = QUICK["nb"]
        over["snr"]["relax_max_steps"] = QUICK["relax_max_steps"]
    if ejecta is not None:
        over["snr"]["ejecta_particles"] = int(ejecta)
    if placement is not None:
        over["snr"]["ejecta_placement"] = placement
    if delta is not None:
        over["snr"]["perturb_delta"] = float(delta)
    if t_end_yr is not None:
        t_end = t_end_yr * YR
        over["run"] = {"t_end": t_end}
        over["output"]["dt_snap"] = t_end / 10
    return common.case_config(NAMELIST, over, inputs)


_COLUMNS = ("case", "scheme", "n", "n_ejecta", "time_yr", "steps", "wall_s", "de_e0", "de_e0_max",
            "paper_de_e0", "com_drift", "l_ratio", "r_fs_pc", "r_cd_pc", "r_rs_pc", "r_st_pc",
            "rt_mode_fraction", "rt_mode_density", "rt_noise", "mix_width_pc",
            "rt_ratio_to_std", "mix_ratio_to_std", "paper_model", "paper_com_drift",
            "paper_l_ratio")


def table_rows(results: dict[str, dict], model: str | None = None) -> list[dict]:
    std = results.get("std")
    rows = []
    for case, r in results.items():
        row = {k: r.get(k, math.nan) for k in _COLUMNS}
        row["case"] = case
        row["paper_de_e0"] = PAPER_DE.get(case, math.nan)
        paper = PAPER_TABLE1.get((model, case)) if model else None
        row["paper_model"] = paper[0] if paper else ""
        row["paper_com_drift"] = paper[2] if paper else math.nan
        row["paper_l_ratio"] = paper[3] if paper else math.nan
        if paper:
            row["paper_de_e0"] = paper[1]
        row["rt_ratio_to_std"] = (r["rt_mode_fraction"] / std["rt_mode_fraction"]
                                  if std and std["rt_mode_fraction"] > 0 else math.nan)
        row["mix_ratio_to_std"] = (r["mix_width_pc"] / std["mix_width_pc"]
                                   if std and std["mix_width_pc"] > 0 else math.nan)
        rows.append(row)
    return rows


def write_tables(results: dict[str, dict], outdir: Path, note: str,
                 model: str | None = None) -> list[Path]:
    rows = table_rows(results, model)
    lines = ["| case | N (ejecta) | t (yr) | steps | abs(dE)/E0 (max) | paper | com drift / 2.5 pc "
             "| abs(L)/sum abs(L_i) | R_fs / R_cd / R_rs (pc) | R_ST (pc) | RT mode (noise) "
             "| density mode | mixing width (pc) | RT, width / std |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        paper = f"{r['paper_de_e0']:.1e}" if math.isfinite(r["paper_de_e0"]) else "-"
        if r["paper_model"]:
            paper = (f"{r['paper_model']}: {paper}, com {r['paper_com_drift']:.1e}, L "
                     f"{r['paper_l_ratio']:.1e}")
        lines.append(
            f"| {r['case']} | {r['n']} ({r['n_ejecta']}) | {r['time_yr']:.0f} | {r['steps']} "
            f"| {r['de_e0']:.1e} ({r['de_e0_max']:.1e}) | {paper} | {r['com_drift']:.1e} "
            f"| {r['l_ratio']:.1e} | {r['r_fs_pc']:.2f} / {r['r_cd_pc']:.2f} / {r['r_rs_pc']:.2f} "
            f"| {r['r_st_pc']:.2f} | {r['rt_mode_fraction']:.3f} ({r['rt_noise']:.3f}) "
            f"| {r['rt_mode_density']:.3f} | {r['mix_width_pc']:.2f} "
            f"| {r['rt_ratio_to_std']:.2f}, {r['mix_ratio_to_std']:.2f} |")
    md = (note + "\n\nTable 1 (the paper's |dE|/E0 beside, 698 yr, 1.46e6 particles; with "
          "--model its model's label and com drift and L ratio too). RT mode: amplitude of angular mode m of the ejecta mass fraction in the "
          "shell between contact and forward shock (noise: what random phases alone give); "
          "density mode: the same of the density contrast; mixing width: radial extent where "
          "both ejecta and ambient mass fractions exceed the threshold. Ratios to std: RT mode "
          "and mixing width.\n\n" + "\n".join(lines) + "\n")
    return common.write_table(outdir, "snr_table1", rows, _COLUMNS, md)


def figure_slices(runs: dict[str, common.CaseRun], path: Path) -> Path:
    """Fig. 4: YZ density slices, rows = cases, columns = the snapshots nearest t_end/2 and t_end."""
    from pysph_iad.analysis.pictures import render_picture
    from pysph_iad.io.snapshot import read_snapshot
    from pysph_iad.scenes.snr.remnant import pictures

    fig = Figure(figsize=(8, 3.8 * len(runs)), layout="constrained")
    axes = np.array(fig.subplots(len(runs), 2, squeeze=False))
    for i, (case, c) in enumerate(runs.items()):
        snaps = common.snapshots(c.outdir, c.cfg.output.prefix)
        if not snaps:
            continue
        t_end = c.cfg.run.t_end
        # snapshot k of dt_snap spacing is at k dt_snap: the one nearest t_end/2, and the last
        half = min(len(snaps) - 1, int(round(0.5 * t_end / c.cfg.dt_snap)))
        for j, k in enumerate((half, len(snaps) - 1)):
            st, meta = read_snapshot(snaps[k])
            pic = pictures(c.cfg, st, meta)[0]
            rend = render_picture(st, meta, pic, c.cfg, npix=256)
            w = pic.width / PC
            data = np.where(rend.data > 0, rend.data, np.nan)
            im = axes[i, j].imshow(np.log10(data), origin="lower", cmap="viridis",
                                   extent=(-w / 2, w / 2, -w / 2, w / 2))
            axes[i, j].set_title(f"{case}, t = {meta.time / YR:.0f} yr", fontsize=9)
            axes[i, j].set_xlabel("y [pc]")
            axes[i, j].set_ylabel("z [pc]")
            fig.colorbar(im, ax=axes[i, j], label=r"log$_{10}$ $\rho$ [g cm$^{-3}$]", shrink=0.8)
    fig.suptitle("Density in the YZ plane (the paper's Fig. 4)", fontsize=10)
    return common.save_figure(fig, path)


def figure_growth(runs: dict[str, common.CaseRun], path: Path) -> Path:
    fig = Figure(figsize=(11, 7.5), layout="constrained")
    ax = np.array(fig.subplots(2, 2)).ravel()
    for case, c in runs.items():
        f = c.outdir / "scene_diagnostics.csv"
        if not f.is_file():
            continue
        d = read_series(f)
        t = d["time"] / YR
        st = _STYLE.get(case, {})
        ax[0].plot(t, d["r_fs"] / PC, label=f"{case} forward", lw=1.2, **st)
        ax[0].plot(t, d["r_cd"] / PC, lw=0.8, **st)
        ax[0].plot(t, d["r_rs"] / PC, lw=0.8, alpha=0.6, **st)
        ax[1].plot(t, d["rt_mode_fraction"], label=case, lw=1.2, **st)
        ax[1].plot(t, d["rt_noise"], lw=0.6, alpha=0.5, **st)
        ax[2].plot(t, d["rt_mode_density"], label=case, lw=1.2, **st)
        ax[3].plot(t, d["mix_width"] / PC, label=case, lw=1.2, **st)
    if runs:
        c = next(iter(runs.values()))
        f = c.outdir / "scene_diagnostics.csv"
        if f.is_file():
            d = read_series(f)
            ax[0].plot(d["time"] / YR, d["r_st"] / PC, "k:", lw=1, label="Sedov-Taylor bound")
    titles = ("forward shock, contact, reverse shock [pc]",
              "mode-m amplitude of the ejecta fraction, contact..forward shock (thin: noise)",
              "mode-m amplitude of the density contrast, same shell",
              "mixing-layer width [pc]")
    for a, title in zip(ax, titles):
        a.set_title(title, fontsize=9)
        a.set_xlabel("t [yr]")
        a.grid(alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7)
    return common.save_figure(fig, path)


def _write_json(path: Path, data) -> Path:
    import json
    Path(path).write_text(json.dumps(data, indent=2, default=float) + "\n")
    return Path(path)


def fig5_figure(cfg, state, path: Path, name: str = "") -> tuple[Path, dict]:
    """Fig. 5 of one state (remnant.tau_figure) and its numbers per region, logged."""
    from pysph_iad.scenes.snr.remnant import tau_figure
    title = (f"{name + ', ' if name else ''}IAD0 matrix at t = {state.time / YR:.0f} yr "
             "(the paper's Fig. 5)")
    path, numbers = tau_figure(cfg, state, path, title=title)
    return path, numbers


def fig5_from_snapshot(snapshot: Path, outdir: Path, log=print) -> list[Path]:
    """``snr-study --fig5 SNAPSHOT``: Fig. 5 of one snapshot of an snr run (its own namelist)."""
    from pysph_iad.io.snapshot import read_snapshot
    from pysph_iad.scenes.loader import config_from_text
    state, meta = read_snapshot(snapshot, ("origin",))
    if not meta.namelist_text.strip():
        raise PysphError(f"{snapshot}: the snapshot holds no namelist")
    cfg = config_from_text(meta.namelist_text, str(snapshot))
    if cfg.run.scene != "snr":
        raise PysphError(f"{snapshot}: not an snr run (scene {cfg.run.scene!r})")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    stem = Path(snapshot).stem
    path, numbers = fig5_figure(cfg, state, outdir / f"snr_fig5_{stem}.png", cfg.sph.scheme)
    js = _write_json(outdir / f"snr_fig5_{stem}.json", numbers)
    for region, v in numbers["regions"].items():
        log(f"{region:18s} {v['particles']:7d} particles: tau_ii / analytic "
            f"{v['tau_ii_over_analytic']:.3f} (spread {v['tau_ii_spread']:.3f}), rms tau_ij / "
            f"analytic {v['tau_ij_rms_over_analytic']:.3f}")
    log(f"wrote {path}\nwrote {js}")
    return [path, js]


def study(outdir: Path, schemes=SCHEMES, generalised: bool = False, ejecta: int | None = None,
          placement: str | None = None, delta: float | None = None, quick: bool = False,
          threads: int | None = None, reuse: bool = False, t_end_yr: float | None = None,
          log=print, model: str | None = None, ambient_gap: float | None = None) -> dict:
    from pysph_iad.io.snapshot import latest_snapshot, read_snapshot
    from pysph_iad.scenes.snr.remnant import profile_figure

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    if model is not None:
        placement = MODELS[model][0] if placement is None else placement
        delta = MODELS[model][1] if delta is None else delta
    cases = [(s, False) for s in schemes] + ([("iad0", True)] if generalised else [])
    runs: dict[str, common.CaseRun] = {}
    results: dict[str, dict] = {}
    for scheme, gen in cases:
        name = case_name(scheme, gen)
        cfg = case_config(scheme, gen, ejecta, placement, delta, quick, t_end_yr,
                          ambient_gap=ambient_gap)
        c = common.run_case(cfg, outdir / "runs" / name, threads, reuse, done_file="snr_report.json")
        runs[name] = c
        results[name] = c.report | {"wall_s": c.wall, "steps": c.report.get("steps", c.steps)}
        r = results[name]
        log(f"{name:17s} N = {r['n']}, {r['steps']} steps, {c.wall:.0f} s: |dE|/E0 "
            f"{r['de_e0']:.1e}, R_fs {r['r_fs_pc']:.2f} pc, RT mode {r['rt_mode_fraction']:.3f} "
            f"(noise {r['rt_noise']:.3f}), mixing width {r['mix_width_pc']:.2f} pc")
    first = next(iter(runs.values())).cfg
    p = first.scene
    note = (f"snr-study: {p.ejecta_placement} ejecta, {p.ejecta_particles} particles requested, "
            f"mass_ratio {p.mass_ratio:g}, perturbation m = {p.perturb_mode}, delta = "
            f"{p.perturb_delta:g} km/s, ambient_gap {p.ambient_gap:g}, nb = {first.sph.nb:g}"
            f"{f', the paper model {model}' if model else ''}"
            f"{' (--quick: a smoke test, not a measurement)' if quick else ''}.")
    written = write_tables(results, outdir, note, model)
    written.append(figure_slices(runs, outdir / "snr_fig4.png"))
    fig5: dict[str, dict] = {}
    for name, c in runs.items():
        last = latest_snapshot(c.outdir)
        if last is not None:
            st = read_snapshot(last)[0]
            written.append(profile_figure(c.cfg, st, outdir / f"snr_fig6_{name}.png",
                                          title=f"{name}, t = {st.time / YR:.0f} yr (the paper's Fig. 6)"))
            path, fig5[name] = fig5_figure(c.cfg, st, outdir / f"snr_fig5_{name}.png", name)
            written.append(path)
    if fig5:
        written.append(_write_json(outdir / "snr_fig5.json", fig5))
    written.append(figure_growth(runs, outdir / "snr_growth.png"))
    for f in written:
        log(f"wrote {f}")
    return {"results": results, "files": written}


def main(argv: list[str]) -> int:
    ap = common.study_parser(
        "snr-study",
        "Supernova remnant (the paper's section 3.1): run inputs/snr.nml with each scheme; "
        "write Table 1 (beside the paper's), Figs. 4 and 6 and the Rayleigh-Taylor growth curves.")
    ap.add_argument("--schemes", nargs="+", default=list(SCHEMES),
                    choices=["std", "iad0", "iad0_vector", "hybrid", "iad0_cve"],
                    help="iad0: the paper's (&sph preset = 'paper'); iad0_cve: preset "
                    "'continuity_ve' (the integrated density with generalised volumes)")
    ap.add_argument("--generalised", action="store_true",
                    help="also iad0 with generalised volume elements")
    ap.add_argument("--ejecta", type=int, default=None, metavar="N",
                    help="ejecta particles (default: the namelist's; the paper: 257776)")
    ap.add_argument("--model", choices=sorted(MODELS), default=None,
                    help="the paper's Table 1 model: A (random, delta 0), B (random, 500 km/s: "
                    "the namelist's), C (stretched lattice, delta 0); rows get its labels and numbers")
    ap.add_argument("--placement", choices=["random", "stretched"], default=None)
    ap.add_argument("--ambient-gap", type=float, default=None, metavar="G",
                    help="&snr ambient_gap (default: the namelist's, 0.5 in inputs/snr.nml)")
    ap.add_argument("--fig5", type=Path, default=None, metavar="SNAPSHOT",
                    help="only draw Fig. 5 (the IAD0 matrix against radius) of this snapshot")
    ap.add_argument("--delta", type=float, default=None, metavar="KM_S",
                    help="perturbation amplitude (default: the namelist's 500; 0: models A/C)")
    ap.add_argument("--t-end-yr", type=float, default=None, metavar="YR")
    ap.add_argument("--quick", action="store_true",
                    help=f"{QUICK['ejecta_particles']} ejecta particles, {QUICK['t_end_yr']:g} yr, "
                    f"nb = {QUICK['nb']:g} (a smoke test, not a measurement)")
    ap.add_argument("--reuse", action="store_true",
                    help="keep finished runs in DIR/runs (an snr_report.json present)")
    a = ap.parse_args(argv)
    if a.fig5 is not None:
        fig5_from_snapshot(a.fig5, a.output, log=lambda msg: print(msg, flush=True))
        return 0
    if a.ejecta is not None and a.ejecta < 100:
        raise PysphError("--ejecta must be >= 100")
    study(a.output, tuple(a.schemes), a.generalised, a.ejecta, a.placement, a.delta, a.quick,
          a.threads, a.reuse, a.t_end_yr, log=lambda msg: print(msg, flush=True), model=a.model,
          ambient_gap=a.ambient_gap)
    return 0
