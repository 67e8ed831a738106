"""The white-dwarf merger study of the paper's section 3.3: Figs. 10-14 with each scheme.

``python -m pysph_iad merger-study --output DIR [--schemes iad0 std hybrid_gv] [--particles N]
[--t-end T] [--quick] [--reuse] [--threads N]`` runs ``inputs/wd_merger.nml`` with each scheme
(each star relaxed with the scheme that then evolves the pair, as in the paper: the relaxed
stars are kept in ``DIR/stars/`` and reused by later studies), then writes

* ``merger_series.csv``: every run's per-step series (scheme, t, t/P, d12, Lz/Lz0, |L|/|L0|,
  the energy budget's drift, mass transferred and unbound, IAD fall-backs, few-neighbour
  particles);
* ``merger_fig12.png`` (d12 and Lz/Lz0 against t/P), ``merger_fig14.png`` (Omega against
  M_r in the orbital plane at the end, with the Keplerian curves);
* the density and star-of-origin pictures (Figs. 10, 11, 13) of the snapshots nearest the
  paper's times, ``pictures/<scheme>/``;
* ``merger_summary.md`` / ``.csv`` / ``.json``: per scheme, the Roche-lobe overflow
  separation, Lz at P and its drift after P, coalescence, the mixing number, the extent of
  rigid rotation, beside the paper's findings;
* ``runs/<scheme>/``: each run's snapshots, diagnostics and ``merger_report.json``.

Schemes: ``iad0`` (the paper's: &sph preset = 'paper'), ``std``, ``hybrid_gv`` (the hybrid
gradient with generalised volume elements, the volume-element study's best; not in the paper)
and ``iad0_cve`` (preset 'continuity_ve': IAD0 on the integrated density with generalised
volumes, the code's default for iad0). ``--quick``: a smoke test
(300 particles per star, a strong short braking, 6 s), not a measurement.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from pysph_iad.core.errors import PysphError
from pysph_iad.io.diagnostics import read_diagnostics, read_series
from pysph_iad.studies import common

NAMELIST = "wd_merger.nml"
#: scheme label -> &sph keys
SCHEMES = {"iad0": {"scheme": "iad0", "preset": "paper"}, "std": {"scheme": "std"},
           "hybrid_gv": {"scheme": "hybrid", "volume": "generalised"},
           "iad0_cve": {"scheme": "iad0", "preset": "continuity_ve"}}
QUICK = {"particles": 300, "t_end": 6.0, "braking_k0": 0.5, "braking_period": 3.0}
#: the paper's times of Figs. 10 (IAD0) and 11 (STD), in units of its P = 29.3 s
PAPER_TIMES = {"iad0": (0.31, 2.8, 4.3, 7.7), "std": (0.23, 2.15, 3.3, 7.4)}
PAPER = ("The paper (2 x 2e4 particles, P = 29.3 s): Roche-lobe overflow once d12 ~ 17,100 km "
         "with both schemes, then catastrophic mass transfer within a fraction of a period; "
         "coalescence slower with IAD0 (dynamical phase near t/P ~ 4); Lz well conserved after "
         "P with IAD0, less so with STD; more mixing of the two stars in the IAD0 core "
         "(onion-like layers) than in STD; STD core in rigid rotation below M_r ~ 0.8 Msun, "
         "IAD0 never rigid below 1 Msun; Keplerian beyond.")
_STYLE = {"iad0": dict(color="C3", ls="-"), "std": dict(color="C0", ls="--"),
          "hybrid_gv": dict(color="C2", ls="-."), "iad0_cve": dict(color="C1", ls=":")}
_SERIES = ("scheme", "time", "t_over_p", "separation", "separation_rs", "lz_lz0", "l_l0",
           "e_budget_drift", "transferred", "unbound", "iad_fallbacks", "few_neighbours")
_SUMMARY = ("scheme", "particles_per_star", "steps", "wall_s", "t_end_over_p",
            "lz_at_p_over_lz0", "lz_expected_at_p_over_lz0", "lz_braking_error", "lz_drift_after_p",
            "t_rl_overflow", "separation_rl_overflow_km", "t_coalescence", "separation_end_rs",
            "mixing", "rigid_mass", "unbound_end", "energy_budget_error", "iad_fallbacks_max",
            "few_neighbours_max")


def case_config(label: str, outdir: Path, particles: int | None = None,
                t_end: float | None = None, quick: bool = False, inputs: Path | None = None):
    """The shipped namelist with the scheme's &sph keys, a relaxed-star file of its own in
    DIR/stars/ and (``quick``) the smoke-test sizes."""
    scene: dict = dict(QUICK) if quick else {}
    scene.pop("t_end", None)
    if particles is not None:
        scene["particles"] = int(particles)
    over: dict = {"sph": dict(SCHEMES[label]), "output": {"plots": False}, "wd_merger": scene}
    if quick:
        over["sph"]["nb"] = 50.0
        over["wd_merger"].update(relax="tangential", relax_max_steps=20)
    base = common.case_config(NAMELIST, over, inputs)
    n = base.scene.particles
    scene["relaxed_star"] = str(Path(outdir) / "stars" / f"star_{label}_{n}.hdf5")
    end = QUICK["t_end"] if quick and t_end is None else t_end
    if end is not None:
        over["run"] = {"t_end": float(end)}
        over["output"]["dt_snap"] = float(end) / (3 if quick else 12)
    return common.case_config(NAMELIST, over, inputs)


def run_case(label: str, outdir: Path, particles=None, t_end=None, quick=False, threads=None,
             reuse=False) -> dict:
    cfg = case_config(label, outdir, particles, t_end, quick)
    c = common.run_case(cfg, Path(outdir) / "runs" / label, threads, reuse,
                        done_file="merger_report.json")
    rep = dict(c.report)
    rep.update(label=label, wall_s=c.wall, reused=c.reused, steps=rep.get("steps", c.steps),
               outdir=str(c.outdir), config=cfg)
    return rep


def write_series(results: list[dict], outdir: Path) -> Path:
    path = Path(outdir) / "merger_series.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(_SERIES)
        for r in results:
            run = Path(r["outdir"])
            s = read_series(run / "scene_diagnostics.csv")
            d = read_diagnostics(run / "diagnostics.csv")
            p = r["braking_period"]
            drift = (d["e_budget"] - d["e_budget"][0]) / abs(d["e_tot"][0])
            for i in range(len(s["time"])):
                w.writerow([r["label"], repr(float(s["time"][i])), repr(float(s["time"][i] / p)),
                            repr(float(s["separation"][i])), repr(float(s["separation_rs"][i])),
                            repr(float(s["lz_lz0"][i])), repr(float(s["l_l0"][i])),
                            repr(float(drift[i])), repr(float(s["transferred"][i])),
                            repr(float(s["unbound"][i])), int(s["iad_fallbacks"][i]),
                            int(s["few_neighbours"][i])])
    return path


def _fmt(v, spec: str = "{:.4g}") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return spec.format(v) if isinstance(v, (int, float)) else str(v)


def write_summary(results: list[dict], outdir: Path) -> list[Path]:
    rows = []
    for r in results:
        sep = r.get("separation_rl_overflow")
        rows.append({k: r.get(k) for k in _SUMMARY} | {
            "scheme": r["label"], "separation_rl_overflow_km": sep / 1e5 if sep else None,
            "separation_end_rs": r["separation_rs"]})
    head = ("| scheme | N/star | steps | t_end/P | Lz(P)/Lz0 (expected) | Lz drift after P | "
            "RL overflow t (s) | d12 there (km) | coalescence t (s) | d12 end / R_s | mixing | "
            "rigid below (Msun) | unbound (Msun) | energy budget | IAD fall-backs max | few-neighbour max |")
    lines = ["# White-dwarf merger: the schemes side by side", "",
             f"P = {results[0]['braking_period']:.4g} s (Keplerian period of the initial orbit "
             f"{results[0]['keplerian_period']:.4g} s). Lz drift after P: max |Lz/Lz(P) - 1| "
             "from P to the Roche-lobe overflow (or the end). RL overflow: the first time 1 % "
             "of the stars' mass lies nearer the other star's centre. Mixing: mass fraction of the "
             "innermost core_mass whose kernel neighbourhood holds 40-60 % of each star. Energy "
             "budget: max |(E - W) - (E0 - 0)| / |E0|, W the braking work.", "",
             head, "|" + "---|" * (head.count("|") - 1)]
    for r, row in zip(results, rows):
        lines.append(
            f"| {row['scheme']} | {r['particles_per_star']} | {r['steps']} | {r['t_end_over_p']:.2f} | "
            f"{_fmt(r.get('lz_at_p_over_lz0'))} ({_fmt(r.get('lz_expected_at_p_over_lz0'))}) | "
            f"{_fmt(r.get('lz_drift_after_p'), '{:.2g}')} | {_fmt(r.get('t_rl_overflow'))} | "
            f"{_fmt(row['separation_rl_overflow_km'], '{:.0f}')} | {_fmt(r.get('t_coalescence'))} | "
            f"{r['separation_rs']:.3f} | {r['mixing']:.3f} | {_fmt(r.get('rigid_mass'), '{:.2f}')} | "
            f"{r['unbound_end']:.2g} | {r['energy_budget_error']:.2g} | {r['iad_fallbacks_max']} | "
            f"{r['few_neighbours_max']} |")
    lines += ["", "## The paper's findings", "", PAPER, ""]
    if any(r["t_end_over_p"] < 4 for r in results):
        lines += ["(These runs end before t/P = 4, the paper's dynamical phase: the RL overflow, "
                  "coalescence, mixing and Omega(m) comparisons need the full run.)", ""]
    return common.write_table(outdir, "merger_summary", rows, _SUMMARY, "\n".join(lines))


def figure_orbit(results: list[dict], path: Path) -> Path:
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    for r in results:
        s = read_series(Path(r["outdir"]) / "scene_diagnostics.csv")
        tp = s["time"] / r["braking_period"]
        st = _STYLE.get(r["label"], {})
        ax1.plot(tp, s["separation"] / 1e5, label=r["label"], **st)
        ax2.plot(tp, s["lz_lz0"], label=r["label"], **st)
    ax1.axhline(17100.0, color="grey", ls=":", label="paper's RL overflow")
    ax1.set_xlabel("t / P")
    ax1.set_ylabel("d12 (km)")
    ax1.legend(fontsize=8)
    ax2.axvline(1.0, color="grey", ls=":")
    ax2.set_xlabel("t / P")
    ax2.set_ylabel("Lz / Lz0")
    ax2.legend(fontsize=8)
    fig.suptitle("Separation of the stars' centres and orbital Lz, as in the paper's Fig. 12",
                 fontsize=10)
    return common.save_figure(fig, path)


def figure_omega(results: list[dict], path: Path) -> Path:
    from pysph_iad.io.snapshot import read_snapshot
    from pysph_iad.scenes.wd_merger.binary import omega_profile
    fig = Figure(figsize=(6.5, 4.5), layout="constrained")
    ax = fig.subplots()
    for r in results:
        snap = common.snapshots(Path(r["outdir"]))[-1]
        state = read_snapshot(snap)[0]
        prof = omega_profile(r["config"], state)
        st = _STYLE.get(r["label"], {})
        ax.plot(prof["m_r"], prof["omega"], marker="o", ms=3, label=f"{r['label']} (t = {state.time:.0f} s)", **st)
        ax.plot(prof["m_r"], prof["omega_kepler"], color=st.get("color", "k"), ls=":", lw=1,
                label=f"Keplerian ({r['label']})")
    ax.set_yscale("log")
    ax.set_xlabel("M_r (Msun)")
    ax.set_ylabel("Omega (rad/s)")
    ax.legend(fontsize=8)
    fig.suptitle("Angular velocity in the orbital plane against mass, as in the paper's Fig. 14",
                 fontsize=10)
    return common.save_figure(fig, path)


def pictures(results: list[dict], outdir: Path, npix: int = 256) -> list[Path]:
    """The snapshots nearest the paper's times (Figs. 10-11) and the last one (Fig. 13)."""
    from pysph_iad.analysis.pictures import draw_snapshot
    from pysph_iad.io.snapshot import read_snapshot
    out = []
    for r in results:
        snaps = common.snapshots(Path(r["outdir"]))
        times = np.array([read_snapshot(p)[1].time for p in snaps])
        want = [f * r["braking_period"] for f in PAPER_TIMES.get(r["label"], PAPER_TIMES["iad0"])]
        pick = sorted({int(np.argmin(np.abs(times - t))) for t in want} | {len(snaps) - 1})
        dest = Path(outdir) / "pictures" / r["label"]
        dest.mkdir(parents=True, exist_ok=True)
        for i in pick:
            out += draw_snapshot(snaps[i], dest, f"wd_merger {r['label']}", npix=npix)
    return out


def study(outdir: Path, labels=("iad0", "std"), particles=None, t_end=None, quick=False,
          threads=None, reuse=False, log=print) -> dict:
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    results = []
    for label in labels:
        r = run_case(label, outdir, particles, t_end, quick, threads, reuse)
        results.append(r)
        how = "reused" if r["reused"] else f"{r['steps']} steps, {r['wall_s']:.0f} s"
        co = r.get("t_coalescence")
        log(f"{label:9s}: 2 x {r['particles_per_star']} particles to t = {r['time']:.4g} s, {how}: "
            f"d12 {r['separation_start'] / 1e5:.0f} -> {r['separation'] / 1e5:.0f} km, "
            f"Lz/Lz0 {r['lz_lz0']:.4f}, coalescence {'t = %.4g s' % co if co else 'not reached'}, "
            f"mixing {r['mixing']:.3f}")
    written = [write_series(results, outdir), *write_summary(results, outdir),
               figure_orbit(results, outdir / "merger_fig12.png"),
               figure_omega(results, outdir / "merger_fig14.png"),
               *pictures(results, outdir, 128 if quick else 384)]
    for p in written:
        log(f"wrote {p}")
    return {"results": results, "files": written}


def main(argv: list[str]) -> int:
    ap = common.study_parser(
        "merger-study",
        "White-dwarf merger (the paper's section 3.3): run inputs/wd_merger.nml with each "
        "scheme; write the time series (CSV), Figs. 12 and 14, the pictures of Figs. 10, 11, "
        "13 and a markdown summary beside the paper's findings.")
    ap.add_argument("--schemes", nargs="+", default=["iad0", "std"], choices=list(SCHEMES))
    ap.add_argument("--particles", type=int, default=None,
                    help="particles per star (default: the namelist's; the paper: 20000)")
    ap.add_argument("--t-end", type=float, default=None, help="end time (s; default: the namelist's)")
    ap.add_argument("--quick", action="store_true",
                    help="a smoke test: 300 particles per star, strong short braking, 6 s")
    ap.add_argument("--reuse", action="store_true",
                    help="keep finished runs in DIR/runs (a merger_report.json present)")
    a = ap.parse_args(argv)
    if a.t_end is not None and not a.t_end > 0:
        raise PysphError("--t-end must be positive")
    study(a.output, tuple(a.schemes), a.particles, a.t_end, a.quick, a.threads, a.reuse,
          log=lambda msg: print(msg, flush=True))
    return 0
