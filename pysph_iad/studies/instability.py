"""``python -m pysph_iad instability-study``: paper I's 2D tests side by side for each scheme.

Runs the shipped ``noh2d``, ``kelvin_helmholtz`` and ``rayleigh_taylor`` namelists with every
method of :data:`METHODS` (std, the paper's iad0, iad0_cve (the default preset's iad0: the
integrated density with generalised volumes); hybrid and iad0 with generalised volumes for
Noh, and iad0 with generalised volumes for the instabilities), plus an unseeded box of each
instability (iad0 and iad0_cve: the noise level), into ``OUTPUT/runs/<scene>_<method>/``, and writes

* ``noh_profiles.png``: the density and u against radius of every method with the exact
  solution; ``kh_growth.png``, ``rt_growth.png``: the mode amplitude against time of every
  method beside the linear rates (sharp interface and the smoothed profile);
* ``instability_study.md`` / ``.csv`` / ``.json``: one row per run (the scene's measurements,
  steps, wall time).

``--quick``: tiny sizes (Noh nside 40, KH / RT nside 24, shortened) for a smoke test;
``--reuse``: runs that already reached t_end are measured again, not rerun.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from pysph_iad.studies.common import CaseRun, case_config, run_case, save_figure, study_parser, write_table

#: method name -> &sph overrides
METHOD_SPH = {
    "std": {"scheme": "std"},
    "iad0": {"scheme": "iad0", "preset": "paper"},
    "hybrid": {"scheme": "hybrid"},
    "iad0+ve": {"scheme": "iad0", "preset": "paper", "volume": "generalised"},
    "iad0_cve": {"scheme": "iad0", "preset": "continuity_ve"},
}
METHODS = {"noh": ("std", "iad0", "hybrid", "iad0+ve", "iad0_cve"),
           "kelvin_helmholtz": ("std", "iad0", "iad0+ve", "iad0_cve"),
           "rayleigh_taylor": ("std", "iad0", "iad0+ve", "iad0_cve")}
#: the methods whose unseeded box (the noise level) the instabilities also run
UNSEEDED = ("iad0", "iad0_cve")
FILES = {"noh": "noh2d.nml", "kelvin_helmholtz": "kelvin_helmholtz.nml",
         "rayleigh_taylor": "rayleigh_taylor.nml"}
QUICK = {"noh": {"noh": {"nside": 40}},
         "kelvin_helmholtz": {"kelvin_helmholtz": {"nside": 24}, "run": {"t_end": 0.6}},
         "rayleigh_taylor": {"rayleigh_taylor": {"nside": 24, "fit_start": 0.5, "fit_end": 1.0},
                             "run": {"t_end": 1.0}}}


def case_config_for(scene: str, method: str, quick: bool = False, seeded: bool = True, extra=None):
    over: dict = {g: dict(kv) for g, kv in (QUICK[scene] if quick else {}).items()}
    over.setdefault("sph", {}).update(METHOD_SPH[method])
    if not seeded:
        over.setdefault(scene, {})["amplitude"] = 0.0
    for g, kv in (extra or {}).items():
        over.setdefault(g, {}).update(kv)
    return case_config(FILES[scene], over)


def case_name(scene: str, method: str, seeded: bool = True) -> str:
    return f"{scene}_{method.replace('+', '_')}" + ("" if seeded else "_unseeded")


def noh_figure(runs: list[tuple[str, CaseRun]], path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from pysph_iad.io.snapshot import read_snapshot
    from pysph_iad.scenes.noh.model import exact_profiles

    fig = Figure(figsize=(11, 4.5))
    ax_rho, ax_u = fig.subplots(1, 2)
    cfg0 = runs[0][1].cfg
    t = float(runs[0][1].report["time"])
    r_s = float(runs[0][1].report["shock_radius_exact"])
    edges = np.linspace(0.0, 2.0 * r_s, 81)
    mid = 0.5 * (edges[1:] + edges[:-1])
    for label, case in runs:
        state = read_snapshot(case.snapshots[-1])[0]
        r = np.linalg.norm(state.pos[:, :2], axis=1)
        idx = np.digitize(r, edges) - 1
        ok = (idx >= 0) & (idx < mid.size)
        cnt = np.bincount(idx[ok], minlength=mid.size)
        for ax, q in ((ax_rho, state.rho), (ax_u, state.u)):
            s = np.bincount(idx[ok], weights=q[ok], minlength=mid.size)
            rep = case.report
            ax.plot(mid, np.where(cnt > 0, s / np.maximum(cnt, 1), np.nan),
                    label=f"{label}: L1 {rep['l1_post']:.3f}, dip {rep['centre_dip']:.2f}" if ax is ax_rho else label)
    rr = np.linspace(1e-4, 2.0 * r_s, 400)
    ex = exact_profiles(cfg0, t, rr)
    ax_rho.plot(rr, ex["density"], "k--", lw=1, label="exact (Noh 1987)")
    ax_u.plot(rr, ex["specific internal energy"], "k--", lw=1, label="exact")
    ax_rho.set_ylabel("density (radial bins)")
    ax_u.set_ylabel("specific internal energy")
    ax_u.set_yscale("log")
    for ax in (ax_rho, ax_u):
        ax.set_xlabel("r")
        ax.axvline(r_s, color="0.6", lw=0.8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"Noh 2D at t = {t:g}, N = {runs[0][1].report['n']}", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def growth_figure_for(scene: str, runs: list[tuple[str, CaseRun]], path: Path) -> Path:
    from pysph_iad.scenes.mode_growth import growth_figure, series

    curves = [(f"{label}: sigma {c.report.get('rate', math.nan):.2f}", *series(c.outdir)) for label, c in runs]
    rep, p = runs[0][1].report, runs[0][1].cfg.scene
    a0 = float(curves[0][2][0]) if curves[0][2].size and curves[0][2][0] > 0 else 1e-2
    name = "Kelvin-Helmholtz" if scene == "kelvin_helmholtz" else "Rayleigh-Taylor"
    what = "layer" if scene == "kelvin_helmholtz" else "interface"
    window = (p.fit_start, min(p.fit_end, float(rep["time"])))
    return growth_figure(curves, [(f"linear, smoothed {what}", rep["rate_smooth"]),
                                  (f"linear, sharp {what}", rep["rate_sharp"])], a0, window,
                         f"{name}: N = {rep['n']}, amplitude against time", path)


COLUMNS = ("scene", "method", "seeded", "n", "steps", "wall", "l1_post", "l1_plateau", "l1_pre",
           "shock_radius_error", "centre_dip", "u_centre_excess", "rate", "rate_smooth",
           "rate_sharp", "rate_over_smooth", "rate_over_sharp", "amplitude", "amplitude_max")


def study(outdir: Path, quick: bool = False, reuse: bool = False, threads: int | None = None,
          scenes=tuple(METHODS), methods=None) -> dict:
    outdir = Path(outdir)
    (outdir / "runs").mkdir(parents=True, exist_ok=True)
    rows, figures, done = [], [], {}
    for scene in scenes:
        mine = [m for m in METHODS[scene] if methods is None or m in methods]
        cases = [(m, True) for m in mine]
        if scene != "noh":
            cases += [(m, False) for m in UNSEEDED if m in mine]
        done[scene] = []
        for method, seeded in cases:
            cfg = case_config_for(scene, method, quick, seeded)
            name = case_name(scene, method, seeded)
            print(f"{name} ...", flush=True)
            case = run_case(cfg, outdir / "runs" / name, threads=threads, reuse=reuse)
            label = method if seeded else f"{method} unseeded"
            done[scene].append((label, case))
            row = {"scene": scene, "method": method, "seeded": seeded, "steps": case.steps,
                   "wall": round(case.wall, 1) if math.isfinite(case.wall) else "reused"}
            row.update({k: case.report.get(k, "") for k in COLUMNS if k not in row})
            rows.append(row)
        if scene == "noh":
            figures.append(noh_figure(done[scene], outdir / "noh_profiles.png"))
        else:
            short = "kh" if scene == "kelvin_helmholtz" else "rt"
            figures.append(growth_figure_for(scene, done[scene], outdir / f"{short}_growth.png"))

    def fmt(v):
        return f"{v:.4g}" if isinstance(v, float) else str(v)
    md = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    md += ["| " + " | ".join(fmt(r.get(c, "")) for c in COLUMNS) + " |" for r in rows]
    tables = write_table(outdir, "instability_study", rows, COLUMNS, "\n".join(md) + "\n")
    print("\n".join(md))
    for f in [*figures, *tables]:
        print(f"wrote {f}")
    return {"rows": rows, "figures": figures, "tables": tables}


def main(argv: list[str]) -> int:
    ap = study_parser("instability-study", "Noh, Kelvin-Helmholtz and Rayleigh-Taylor (2D) for "
                      "each scheme: profiles, mode amplitude against time and the linear rates")
    ap.add_argument("--quick", action="store_true", help="tiny sizes (a smoke test)")
    ap.add_argument("--reuse", action="store_true", help="measure finished runs again instead of rerunning")
    ap.add_argument("--scenes", nargs="+", choices=tuple(METHODS), default=list(METHODS))
    ap.add_argument("--methods", nargs="+", choices=tuple(METHOD_SPH), default=None,
                    help="only these methods (default: each scene's all: std, iad0 (the "
                    "paper's), hybrid (Noh), iad0+ve, iad0_cve (the default preset's iad0))")
    a = ap.parse_args(argv)
    study(a.output, quick=a.quick, reuse=a.reuse, threads=a.threads, scenes=tuple(a.scenes),
          methods=a.methods)
    return 0
