"""Every gradient scheme x volume choice on the three scenes: errors and wall time, as a
markdown table and JSON (issue 9's table).

    .venv/bin/python benchmarks/method_table.py                       # Sedov 32^3, both deposits
    .venv/bin/python benchmarks/method_table.py --scenes sedov --nside 16 --schemes iad0 std
    .venv/bin/python benchmarks/method_table.py --scenes polytrope thermal_wave \
        --schemes iad0 --volumes generalised
    .venv/bin/python benchmarks/method_table.py --set viscosity.switch=cullen_dehnen --tag av

Cases (each a shipped namelist with overrides, run one at a time into its own folder under
``--output``; a finished case is measured again without rerunning with ``--reuse``):

* ``sedov``: ``inputs/sedov.nml`` at ``--nside`` (32) with the shipped kernel deposit and
  ``deposit = 'gaussian', r_deposit = 0.2`` (weight exp(-(2r/r_dep)^2) = exp(-r^2/0.1^2), cut
  at r = 0.2: the SPH-EXA set-up of issue 9); L1 and shock-radius error (the scene's
  ``measure``), the hot centre's entropy (median P/rho^gamma of the 20 initially hottest
  particles at t_end over that at t = 0), E_kin/E at the end (exact 0.283 for gamma = 5/3),
  max |dE|/E0, steps, wall time.
* ``polytrope``: ``inputs/polytrope_n2.5.nml`` and ``polytrope_n1.5.nml`` at the shipped
  size (relaxed with the case's own method): drho_c/rho_c and dR_s/R_s at the end and over
  the last tenth.
* ``thermal_wave``: ``inputs/thermal_wave.nml`` at ``--tw-nb`` (25) on the lattice or
  (``--tw-distribution perturbed``) the perturbed lattice: L2 and max error.

Every case starts from ``&sph preset = 'paper'`` (summation density, the schemes as the
paper has them); ``--set sph.preset=continuity_ve --volumes generalised`` runs the default
preset's iad0. ``--set group.key=value`` (repeatable) adds namelist overrides to every case
(e.g. an AV switch, a volume exponent); ``--tag`` names the set in the folders and the table. Runs use
``--threads`` (2) OpenMP threads. Writes ``method_table.md`` and ``method_table.json`` in
``--output`` and prints the table.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

SCHEMES = ("std", "iad0", "iad0_vector", "hybrid")
VOLUMES = ("standard", "generalised")
EKIN_EXACT = 0.283


def _value(text: str):
    low = text.strip().lower()
    if low in (".true.", "true"):
        return True
    if low in (".false.", "false"):
        return False
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text.strip().strip("'\"")


def parse_sets(items: list[str]) -> dict[str, dict]:
    out: dict[str, dict] = {}
    for item in items:
        key, _, val = item.partition("=")
        group, _, name = key.partition(".")
        if not (group and name and _):
            raise SystemExit(f"--set {item!r}: expected group.key=value")
        out.setdefault(group, {})[name] = _value(val)
    return out


def merge(*dicts: dict) -> dict:
    out: dict[str, dict] = {}
    for d in dicts:
        for g, kv in d.items():
            out.setdefault(g, {}).update(kv)
    return out


def run_case(namelist: str, overrides: dict, outdir: Path, threads: int, reuse: bool):
    """Run (or reuse) one case; returns (cfg, final state, run report, steps, wall, outdir)."""
    from pysph_iad.run.driver import run
    from pysph_iad.scenes.loader import load_config

    cfg = load_config(ROOT / "inputs" / namelist, merge({"output": {"plots": False}}, overrides))
    done = outdir / "case.json"
    if reuse and done.is_file():
        from pysph_iad.io.snapshot import latest_snapshot, read_snapshot
        info = json.loads(done.read_text())
        return cfg, read_snapshot(latest_snapshot(outdir))[0], info["report"], info["steps"], info["wall"]
    outdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    res = run(cfg, output_dir=outdir, threads=threads, quiet=True)
    wall = time.perf_counter() - t0
    report = {k: v for k, v in (res.report or {}).items() if isinstance(v, (int, float, str))}
    done.write_text(json.dumps({"report": report, "steps": res.steps, "wall": wall}, indent=1))
    return cfg, res.state, report, res.steps, wall


def energy_drift(outdir: Path) -> tuple[float, float]:
    """max |dE|/E0 over the run and E_kin/E at the end."""
    from pysph_iad.io.diagnostics import read_diagnostics
    d = read_diagnostics(outdir / "diagnostics.csv")
    e = d["e_tot"]
    return float(np.max(np.abs(e - e[0])) / abs(e[0])), float(d["e_kin"][-1] / e[-1])


def sedov_case(args, scheme, volume, deposit, extra) -> dict:
    from pysph_iad.io.snapshot import read_snapshot
    from pysph_iad.scenes.sedov.blast import hot_centre_entropy, measure

    dep = {"deposit": deposit, **({"r_deposit": 0.2} if deposit == "gaussian" else {})}
    from pysph_iad.scenes.sedov import GLOBAL_STEPS  # the schemes at fixed global steps
    over = merge({"sedov": {"nside": args.nside, **dep}, "sph": {"scheme": scheme, "volume": volume, "preset": "paper"},
                  "output": {"dt_snap": 0.1}, "timestep": dict(GLOBAL_STEPS)}, extra)
    out = args.output / f"sedov{args.nside}_{deposit}_{scheme}_{volume}{args.tag and '_' + args.tag}"
    cfg, state, _, steps, wall = run_case("sedov.nml", over, out, args.threads, args.reuse)
    start = read_snapshot(out / "snapshot_0000.hdf5")[0]
    m = measure(cfg, state)
    ent = hot_centre_entropy(start, state, cfg.eos.gamma)
    de, ekin = energy_drift(out)
    row = {"scene": f"sedov {args.nside}^3 {deposit}", "scheme": scheme, "volume": volume,
           "L1": m["l1_density"], "shock_err": m["shock_radius_error"],
           "entropy_hot": ent["entropy_hot_ratio"], "ekin_e": ekin, "dE": de,
           "steps": steps, "wall": wall}
    if state.has("rho_sum"):   # continuity density: the L1 of the same particles' kernel sum
        summed = state.copy()
        summed.rho[:] = state.rho_sum
        row["L1_sum"] = measure(cfg, summed)["l1_density"]
    return row


def polytrope_case(args, scheme, volume, star, extra) -> dict:
    over = merge({"sph": {"scheme": scheme, "volume": volume, "preset": "paper"}}, extra)
    out = args.output / f"polytrope_{star}_{scheme}_{volume}{args.tag and '_' + args.tag}"
    _, _, rep, steps, wall = run_case(f"polytrope_{star}.nml", over, out, args.threads, args.reuse)
    return {"scene": f"polytrope {star}", "scheme": scheme, "volume": volume,
            "drho_c": rep.get("drho_c", math.nan), "dR_s": rep.get("dr_s", math.nan),
            "drho_c_tail": rep.get("drho_c_tail", math.nan), "dR_s_tail": rep.get("dr_s_tail", math.nan),
            "dE": rep.get("de_e0", math.nan), "steps": steps, "wall": wall}


def thermal_case(args, scheme, volume, extra) -> dict:
    from pysph_iad.scenes.thermal_wave.wave import measure
    over = merge({"sph": {"scheme": scheme, "volume": volume, "preset": "paper", "nb": float(args.tw_nb)},
                  "thermal_wave": {"distribution": args.tw_distribution}}, extra)
    out = args.output / (f"thermal_wave_{args.tw_distribution}_nb{args.tw_nb}_{scheme}_{volume}"
                         f"{args.tag and '_' + args.tag}")
    cfg, state, _, steps, wall = run_case("thermal_wave.nml", over, out, args.threads, args.reuse)
    m = measure(cfg, state)
    return {"scene": f"thermal wave {args.tw_distribution} nb {args.tw_nb}", "scheme": scheme, "volume": volume,
            "L2": m["l2"], "Linf": m["linf"], "steps": steps, "wall": wall}


COLUMNS = {
    "sedov": [("L1", "{:.4f}"), ("shock_err", "{:.2%}"), ("entropy_hot", "{:.3f}"),
              ("ekin_e", "{:.3f}"), ("dE", "{:.1e}"), ("steps", "{}"), ("wall", "{:.0f} s")],
    "polytrope": [("drho_c", "{:+.3f}"), ("dR_s", "{:+.3f}"), ("drho_c_tail", "{:+.3f}"),
                  ("dR_s_tail", "{:+.3f}"), ("dE", "{:.1e}"), ("steps", "{}"), ("wall", "{:.0f} s")],
    "thermal": [("L2", "{:.4f}"), ("Linf", "{:.4f}"), ("steps", "{}"), ("wall", "{:.0f} s")],
}


def table(rows: list[dict], tag: str) -> str:
    out = []
    for key, cols in COLUMNS.items():
        sel = [r for r in rows if r["scene"].startswith(key)]
        if not sel:
            continue
        head = ["scene", "scheme", "volume", *(c for c, _ in cols)]
        out.append("| " + " | ".join(head) + " |")
        out.append("|" + "---|" * len(head))
        for r in sel:
            vals = [r["scene"], r["scheme"], r["volume"] + (f" ({tag})" if tag else "")]
            for c, fmt in cols:
                v = r.get(c, math.nan)
                vals.append("n/a" if isinstance(v, float) and not math.isfinite(v) else fmt.format(v))
            out.append("| " + " | ".join(vals) + " |")
        out.append("")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", nargs="+", default=["sedov"], choices=("sedov", "polytrope", "thermal_wave"))
    ap.add_argument("--schemes", nargs="+", default=list(SCHEMES), choices=SCHEMES)
    ap.add_argument("--volumes", nargs="+", default=list(VOLUMES), choices=VOLUMES)
    ap.add_argument("--nside", type=int, default=32)
    ap.add_argument("--deposits", nargs="+", default=["kernel", "gaussian"], choices=("kernel", "gaussian"))
    ap.add_argument("--stars", nargs="+", default=["n2.5", "n1.5"], choices=("n2.5", "n1.5"))
    ap.add_argument("--tw-nb", type=int, default=25)
    ap.add_argument("--tw-distribution", default="lattice", choices=("lattice", "perturbed"))
    ap.add_argument("--set", action="append", default=[], metavar="GROUP.KEY=VALUE",
                    help="namelist override for every case (repeatable)")
    ap.add_argument("--tag", default="", help="name of the --set variant (folders and table)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--output", type=Path, default=ROOT / "runs" / "method_table")
    ap.add_argument("--reuse", action="store_true", help="measure finished cases again, no rerun")
    args = ap.parse_args(argv)
    extra = parse_sets(args.set)
    args.output.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    jpath = args.output / f"method_table{args.tag and '_' + args.tag}.json"

    def done(row: dict) -> None:
        rows.append(row)
        print(json.dumps(row), flush=True)
        jpath.write_text(json.dumps({"set": extra, "tag": args.tag, "rows": rows}, indent=1) + "\n")

    for scene in args.scenes:
        for scheme in args.schemes:
            for volume in args.volumes:
                if scene == "sedov":
                    for dep in args.deposits:
                        done(sedov_case(args, scheme, volume, dep, extra))
                elif scene == "polytrope":
                    for star in args.stars:
                        done(polytrope_case(args, scheme, volume, star, extra))
                else:
                    done(thermal_case(args, scheme, volume, extra))
    rows.sort(key=lambda r: (r["scene"], SCHEMES.index(r["scheme"]), r["volume"]))
    md = table(rows, args.tag)
    (args.output / f"method_table{args.tag and '_' + args.tag}.md").write_text(md + "\n")
    jpath.write_text(json.dumps({"set": extra, "tag": args.tag, "rows": rows}, indent=1) + "\n")
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
