"""Speed against accuracy: every method at several resolutions on the three validated scenes,
error against wall-clock time (issue 13's ``accuracy-study``).

``python -m pysph_iad accuracy-study --output DIR [--scenes sedov thermal_wave polytrope]
[--methods std iad0 iad0_vector hybrid hybrid+ve iad0+ve iad0+av] [--sedov-sizes 12 16 24 32]
[--tw-sizes 12 16 24 32] [--poly-sizes 1000 2000 5000] [--poly-t-end 20] [--quick] [--reuse]
[--threads N]`` runs, one case after the other (so that the timings do not compete with each
other), each scene's shipped namelist with each method and resolution, then writes

* ``accuracy_<scene>.png``: the error at t_end against the wall time of the whole run (set-up
  and relaxation included: what a user waits for) and, beside it, against its CPU time (all
  threads: the steadier axis on a shared machine), log-log, one line per method through its
  resolutions, each point labelled with its resolution; points measured while the process got
  less than ``NOISY_SHARE`` of its threads' CPU (a loaded machine) are drawn hollow
  (``--replot`` redraws them from ``accuracy.json``);
* ``accuracy.csv`` / ``accuracy.json``: one row per run with the error, its components, the
  wall and CPU time, steps, the thread count, the CPU share (CPU time / (wall x threads)), the
  load average before and after, and the machine (host, CPU model, cores);
* ``accuracy.md``: per scene the table and the runs on the error-cost front (no other run is
  both faster and more accurate): the chart a user reads to pick a method and a resolution for
  a budget;
* ``runs/<scene>/<method>_<size>/``: each run's files and ``accuracy_point.json`` (its timing,
  kept so that ``--reuse`` re-measures a finished run from its files without losing its cost).

A method is a gradient scheme (``std``, ``iad0``, ``iad0_vector``, ``hybrid``) with optional
modifiers: ``+ve`` generalised volume elements (``&sph volume = 'generalised'``), ``+av`` the
Cullen-Dehnen viscosity switch, ``+bs`` individual (block) time steps, ``+cd`` continuity density
(``&sph density = 'continuity'``: standard volumes only, so not with ``+ve``), ``+dd`` its
diffusion of ln(rho/rho_sum) (``&sph continuity_diffusion = 0.5``: with ``+cd`` only), ``+cve``
the default preset (``&sph preset = 'continuity_ve'``: with ``iad0`` the integrated density
with generalised volumes, its diffusion and relaxation); without it every method starts from
``preset = 'paper'`` (``iad0`` is the paper's scheme). A modifier that does not
change a scene is skipped there (the thermal wave is conduction alone: no viscosity, no
volume elements), with a note.

Errors (each scene's own measurement, relative):

* ``sedov``: L1 of the density within 1.5 shock radii, of the post-shock density, at t = 0.1;
* ``thermal_wave``: the mass-weighted L2 error of u against eq. 26, of the wave, at t_end;
* ``polytrope`` (n = 3/2, relaxed with the case's own method): sqrt(drho_c^2 + dR_s^2) with both
  relative deviations from Lane-Emden averaged over the last tenth of the run (the end values
  alone depend on the phase of the remaining oscillation).
"""
from __future__ import annotations

import json
import math
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from pysph_iad.core.errors import PysphError
from pysph_iad.studies import common

SCENES = ("sedov", "thermal_wave", "polytrope")
SCHEMES = ("std", "iad0", "iad0_vector", "hybrid")
MODIFIERS = {"ve": ("sph", "volume", "generalised"),
             "av": ("viscosity", "switch", "cullen_dehnen"),
             "bs": ("timestep", "individual", True),
             "cd": ("sph", "density", "continuity"),
             "dd": ("sph", "continuity_diffusion", 0.5),
             "cve": ("sph", "preset", "continuity_ve")}
METHODS = ("std", "iad0", "iad0_vector", "hybrid", "hybrid+ve", "iad0+ve", "iad0+av", "iad0+cd",
           "iad0+cd+dd")
NAMELISTS = {"sedov": "sedov.nml", "thermal_wave": "thermal_wave.nml",
             "polytrope": "polytrope_n1.5.nml"}
SIZES = {"sedov": (12, 16, 24, 32), "thermal_wave": (12, 16, 24, 32),
         "polytrope": (1000, 2000, 5000)}
QUICK_SIZES = {"sedov": (8, 10), "thermal_wave": (8, 10), "polytrope": (300, 500)}
SIZE_LABEL = {"sedov": "nside", "thermal_wave": "nside", "polytrope": "particles"}
ERROR_LABEL = {"sedov": "L1 density error at t = 0.1",
               "thermal_wave": "L2 error of the wave at t_end",
               "polytrope": "sqrt(drho_c^2 + dR_s^2), last tenth"}
#: the polytrope's default end time: two periods of the fundamental mode (~10 s here)
POLY_T_END = 20.0
QUICK_POLY_T_END = 2.0
#: a point whose process got less than this share of its threads' CPU is drawn hollow
NOISY_SHARE = 0.8
#: what a modifier does not change, per scene
_INERT = {"thermal_wave": {"ve": "conduction alone: the volume elements enter no equation it solves",
                           "av": "conduction alone: no viscosity",
                           "bs": "conduction alone runs on global steps",
                           "cd": "particles held: the set-up's summation density is the only one",
                           "dd": "particles held: the set-up's summation density is the only one",
                           "cve": "particles held: the preset keeps the paper's forms"}}
POINT_FILE = "accuracy_point.json"
COLUMNS = ("scene", "method", "size", "n", "error", "l1_density", "shock_radius_error", "l2",
           "drho_c_tail", "dr_s_tail", "de_e0", "wall_s", "cpu_s", "cpu_share", "steps",
           "threads", "load_before", "load_after", "host", "cpu_model", "cores")


def parse_method(method: str) -> tuple[str, tuple[str, ...]]:
    """'hybrid+ve+av' -> ('hybrid', ('ve', 'av')); raises PysphError on an unknown part."""
    scheme, *mods = method.split("+")
    if scheme not in SCHEMES:
        raise PysphError(f"method {method!r}: unknown scheme {scheme!r} (one of {', '.join(SCHEMES)})")
    bad = [m for m in mods if m not in MODIFIERS]
    if bad:
        raise PysphError(f"method {method!r}: unknown modifier {bad[0]!r} "
                         f"(one of {', '.join('+' + m for m in MODIFIERS)})")
    return scheme, tuple(dict.fromkeys(mods))


def inert(scene: str, method: str) -> str | None:
    """Why ``method`` is the same run as another one on ``scene`` (None: it is not)."""
    _, mods = parse_method(method)
    why = [_INERT.get(scene, {}).get(m) for m in mods]
    why = [w for w in why if w]
    return "; ".join(why) if why else None


def overrides(scene: str, method: str, size: int, quick: bool = False,
              poly_t_end: float | None = None) -> dict:
    """The namelist overrides of one case."""
    scheme, mods = parse_method(method)
    # every method starts from the paper's forms (preset 'paper'); +cve takes the default preset
    over: dict = {"sph": {"scheme": scheme, "preset": "paper"}, "output": {"plots": False}}
    if scene == "sedov":       # the methods compared at the README tables' global steps
        from pysph_iad.scenes.sedov import GLOBAL_STEPS
        over["timestep"] = dict(GLOBAL_STEPS)
    for m in mods:
        group, key, value = MODIFIERS[m]
        over.setdefault(group, {})[key] = value
    if scene == "sedov":      # the kernel deposit over 2h the published tables were measured on
        over["sedov"] = {"nside": int(size), "deposit": "kernel"}
    elif scene == "thermal_wave":
        over["thermal_wave"] = {"nside": int(size)}
    elif scene == "polytrope":
        t_end = poly_t_end if poly_t_end is not None else (QUICK_POLY_T_END if quick else POLY_T_END)
        over["polytrope"] = {"particles": int(size)}
        over["run"] = {"t_end": float(t_end)}
        over["output"].update(dt_snap=float(t_end) / 2, progress_every=1000000)
        if quick:
            over["polytrope"]["relax_max_steps"] = 30
    else:
        raise PysphError(f"unknown scene {scene!r} (one of {', '.join(SCENES)})")
    return over


def scene_error(scene: str, report: dict) -> float:
    """The one error number the chart plots (see the module doc)."""
    if scene == "sedov":
        return float(report["l1_density"])
    if scene == "thermal_wave":
        return float(report["l2"])
    return math.hypot(float(report["drho_c_tail"]), float(report["dr_s_tail"]))


def machine() -> dict[str, object]:
    """Host, CPU model and core count of this machine."""
    model = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"host": platform.node(), "cpu_model": model, "cores": os.cpu_count() or 0}


def _load() -> float:
    try:
        return float(os.getloadavg()[0])
    except OSError:
        return math.nan


@dataclass
class Point:
    scene: str
    method: str
    size: int
    row: dict


def run_point(scene: str, method: str, size: int, outdir: Path, threads: int | None = None,
              quick: bool = False, reuse: bool = False, poly_t_end: float | None = None) -> Point:
    """One case in ``outdir``: its report, error and cost (``reuse``: a finished run is measured
    again from its files and keeps the cost recorded when it ran)."""
    from pysph_iad.timestepping.step import set_threads

    cfg = common.case_config(NAMELISTS[scene], overrides(scene, method, size, quick, poly_t_end))
    outdir = Path(outdir)
    point_file = outdir / POINT_FILE
    done = {"sedov": "sedov_errors.json", "thermal_wave": "thermal_wave_errors.json",
            "polytrope": "polytrope_report.json"}[scene]
    cost: dict | None = None
    if reuse and point_file.is_file():
        cost = json.loads(point_file.read_text()).get("cost")
    nthreads = set_threads(threads or 0)
    load0 = _load()
    c0 = time.process_time()
    case = common.run_case(cfg, outdir, threads, reuse and cost is not None, done_file=done)
    cpu = time.process_time() - c0
    if not case.reused or cost is None:
        cost = {"wall_s": case.wall, "cpu_s": cpu, "threads": nthreads,
                "cpu_share": cpu / (case.wall * nthreads) if case.wall > 0 else math.nan,
                "steps": case.steps, "load_before": load0, "load_after": _load(), **machine()}
    rep = case.report
    row = {"scene": scene, "method": method, "size": int(size), "n": int(rep.get("n", 0) or 0),
           "error": scene_error(scene, rep),
           **{k: rep.get(k, math.nan) for k in ("l1_density", "shock_radius_error", "l2",
                                                 "drho_c_tail", "dr_s_tail", "de_e0")},
           **cost}
    point_file.write_text(json.dumps({"cost": cost, "row": row}, indent=2) + "\n")
    return Point(scene, method, int(size), row)


def front(rows: list[dict], cost: str = "wall_s") -> list[dict]:
    """The runs no other run beats on both error and ``cost`` (``wall_s`` or ``cpu_s``: the
    CPU time compares runs made under different loads), by that cost."""
    ok = [r for r in rows if math.isfinite(r["error"]) and math.isfinite(r.get(cost, math.nan))]
    ok.sort(key=lambda r: (r[cost], r["error"]))
    out, best = [], math.inf
    for r in ok:
        if r["error"] < best:
            out.append(r)
            best = r["error"]
    return out


def figure(scene: str, rows: list[dict], path: Path) -> Path:
    """Error against wall time (left) and against CPU time (right: the steadier axis on a
    shared machine) for one scene (see the module doc)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 4.8))
    axes = fig.subplots(1, 2, sharey=True)
    methods = list(dict.fromkeys(r["method"] for r in rows))
    for ax, key, label in ((axes[0], "wall_s", "wall time of the run [s]"),
                           (axes[1], "cpu_s", "CPU time of the run, all threads [s]")):
        for i, method in enumerate(methods):
            pts = sorted((r for r in rows if r["method"] == method), key=lambda r: r["size"])
            colour = f"C{i % 10}"
            ax.plot([r[key] for r in pts], [r["error"] for r in pts], "-", color=colour, lw=1.2,
                    label=method)
            for r in pts:
                noisy = not (r.get("cpu_share", 1.0) >= NOISY_SHARE)
                ax.plot([r[key]], [r["error"]], "o", ms=6, color=colour,
                        mfc="none" if noisy else colour)
                ax.annotate(str(r["size"]), (r[key], r["error"]), textcoords="offset points",
                            xytext=(4, 3), fontsize=7, color=colour)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel(ERROR_LABEL[scene])
    axes[0].legend(fontsize=8, title=f"hollow: CPU share < {NOISY_SHARE:g}", title_fontsize=7)
    host = rows[0].get("host", "") if rows else ""
    thr = rows[0].get("threads", "") if rows else ""
    fig.suptitle(f"{scene}: error against cost ({SIZE_LABEL[scene]} by each point; "
                 f"{thr} threads on {host})", fontsize=10)
    fig.tight_layout()
    return common.save_figure(fig, path)


def replot(outdir: Path) -> list[Path]:
    """The figures and the markdown again from ``accuracy.json`` (no run)."""
    outdir = Path(outdir)
    rows = json.loads((outdir / "accuracy.json").read_text())
    notes = []
    md = outdir / "accuracy.md"
    if md.is_file() and "## Skipped" in md.read_text():
        notes = [line[2:] for line in md.read_text().split("## Skipped", 1)[1].splitlines()
                 if line.startswith("- ")]
    paths = [figure(scene, [r for r in rows if r["scene"] == scene], outdir / f"accuracy_{scene}.png")
             for scene in dict.fromkeys(r["scene"] for r in rows)]
    md.write_text(markdown(rows, notes))
    return [*paths, md]


def markdown(rows: list[dict], notes: list[str]) -> str:
    lines = ["# Speed against accuracy", ""]
    if rows:
        r0 = rows[0]
        lines += [f"Machine: {r0['host']} ({r0['cpu_model']}, {r0['cores']} cores), "
                  f"{r0['threads']} threads. Wall time of the whole run (set-up included).", ""]
    for scene in dict.fromkeys(r["scene"] for r in rows):
        rs = [r for r in rows if r["scene"] == scene]
        lines += [f"## {scene} ({ERROR_LABEL[scene]})", "",
                  f"| method | {SIZE_LABEL[scene]} | N | error | wall [s] | CPU [s] | steps | CPU share | load |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in rs:
            lines.append(f"| {r['method']} | {r['size']} | {r['n']} | {r['error']:.4g} | "
                         f"{r['wall_s']:.1f} | {r['cpu_s']:.1f} | {r['steps']} | {r['cpu_share']:.2f} | "
                         f"{r['load_before']:.1f}-{r['load_after']:.1f} |")
        for cost, name in (("cpu_s", "CPU time (comparable across loads)"), ("wall_s", "wall time")):
            lines += ["", f"Front (no other run both cheaper and more accurate), by {name}: " +
                      "; ".join(f"{r['method']} {SIZE_LABEL[scene]} {r['size']} "
                                f"({r['error']:.3g} in {r[cost]:.1f} s)" for r in front(rs, cost))]
        lines += [""]
    if notes:
        lines += ["## Skipped", ""] + [f"- {n}" for n in notes] + [""]
    return "\n".join(lines)


def study(outdir: Path, scenes: tuple[str, ...] = SCENES, methods: tuple[str, ...] = METHODS,
          sizes: dict[str, tuple[int, ...]] | None = None, quick: bool = False,
          threads: int | None = None, reuse: bool = False, poly_t_end: float | None = None,
          log: Callable[[str], None] = lambda msg: None) -> dict[str, object]:
    """Run every (scene, method, size) case; write the figures and tables; returns
    {'rows': [...], 'figures': [...], 'tables': [...], 'notes': [...]}."""
    for m in methods:
        parse_method(m)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    table = QUICK_SIZES if quick else SIZES
    sizes = {s: tuple((sizes or {}).get(s) or table[s]) for s in scenes}
    rows: list[dict] = []
    notes: list[str] = []
    figures: list[Path] = []
    for scene in scenes:
        if scene not in SCENES:
            raise PysphError(f"unknown scene {scene!r} (one of {', '.join(SCENES)})")
        scene_rows = []
        for method in methods:
            why = inert(scene, method)
            if why:
                notes.append(f"{scene} {method}: {why}")
                continue
            for size in sizes[scene]:
                folder = outdir / "runs" / scene / f"{method}_{size}"
                p = run_point(scene, method, size, folder, threads, quick, reuse, poly_t_end)
                r = p.row
                log(f"{scene:12s} {method:12s} {SIZE_LABEL[scene]} {size:6d}: error {r['error']:.4g}, "
                    f"{r['wall_s']:.1f} s wall, {r['steps']} steps, CPU share {r['cpu_share']:.2f}")
                scene_rows.append(r)
        rows += scene_rows
        if scene_rows:
            figures.append(figure(scene, scene_rows, outdir / f"accuracy_{scene}.png"))
    tables = common.write_table(outdir, "accuracy", rows, COLUMNS, markdown(rows, notes))
    return {"rows": rows, "figures": figures, "tables": tables, "notes": notes}


def main(argv: list[str]) -> int:
    ap = common.study_parser(
        "accuracy-study",
        "Speed against accuracy: every method at several resolutions on Sedov 3D, the thermal "
        "wave and the n = 3/2 polytrope; error against wall time as one PNG per scene, CSV and "
        "a markdown summary with the error-cost front.")
    ap.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES))
    ap.add_argument("--methods", nargs="+", default=list(METHODS), metavar="METHOD",
                    help="scheme[+ve][+av][+bs][+cd][+dd][+cve]: e.g. std iad0 hybrid+ve iad0+av iad0+cd+dd iad0+cve (default: "
                    + " ".join(METHODS) + ")")
    ap.add_argument("--sedov-sizes", type=int, nargs="+", default=None, metavar="NSIDE")
    ap.add_argument("--tw-sizes", type=int, nargs="+", default=None, metavar="NSIDE")
    ap.add_argument("--poly-sizes", type=int, nargs="+", default=None, metavar="N")
    ap.add_argument("--poly-t-end", type=float, default=None, metavar="S",
                    help=f"polytrope run length in s (default {POLY_T_END:g}: two periods)")
    ap.add_argument("--quick", action="store_true",
                    help="tiny sizes and a short polytrope (a smoke test, not a measurement)")
    ap.add_argument("--reuse", action="store_true",
                    help="keep finished runs in DIR/runs (measured again, with their recorded cost)")
    ap.add_argument("--replot", action="store_true",
                    help="only redraw the figures and the summary from DIR/accuracy.json")
    a = ap.parse_args(argv)
    if a.replot:
        for p in replot(a.output):
            print(f"wrote {p}")
        return 0
    sizes = {"sedov": a.sedov_sizes, "thermal_wave": a.tw_sizes, "polytrope": a.poly_sizes}
    out = study(a.output, tuple(a.scenes), tuple(a.methods),
                {k: tuple(v) for k, v in sizes.items() if v}, a.quick, a.threads, a.reuse,
                a.poly_t_end, log=lambda msg: print(msg, flush=True))
    for p in [*out["figures"], *out["tables"]]:
        print(f"wrote {p}")
    return 0
