"""The measurements behind the viscosity switch: shipped scenes run with and without it, one
line of JSON per run (errors against the exact solution, steps, wall time, energy drift).

    .venv/bin/python scripts/av_switch_runs.py sedov --nside 32 --scheme iad0 --deposit gaussian \
        [--r-deposit 0.2] --switch cullen_dehnen --direction radial [--beta-scaling] [--alpha-min 0.05] \
        [--decay 0.1] [--threads 2]
    .venv/bin/python scripts/av_switch_runs.py polytrope_n1.5 --switch cullen_dehnen

Each run is the shipped namelist (inputs/<scene>.nml) with the &viscosity keys (and for Sedov
&sedov nside, deposit and &sph scheme) replaced; output in a temporary folder (printed).
"""
from __future__ import annotations

import argparse
import json
import re
import tempfile
import time
from pathlib import Path

import numpy as np

from pysph_iad.io.diagnostics import read_diagnostics
from pysph_iad.run.driver import run
from pysph_iad.scenes.loader import config_from_text

ROOT = Path(__file__).resolve().parents[1]


def set_key(text: str, group: str, key: str, value: str) -> str:
    """Set group:key in a namelist text (replacing the key, or adding it to the group)."""
    body = re.search(rf"(?ms)^&{group}\b.*?^/", text)
    if body is None:
        return text + f"&{group}\n  {key} = {value}\n/\n"
    block = body.group(0)
    new, n = re.subn(rf"(?m)^(\s*{key}\s*=\s*)[^!\n]+", rf"\g<1>{value}", block)
    if not n:
        new = block[:-1] + f"  {key} = {value}\n/"
    return text.replace(block, new)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", choices=("sedov", "polytrope_n1.5", "polytrope_n2.5"))
    ap.add_argument("--nside", type=int, default=32)
    ap.add_argument("--scheme", default=None)
    ap.add_argument("--preset", default="paper", help="&sph preset (default 'paper': the "
                    "README's switch figures were measured on the paper's iad0)")
    ap.add_argument("--deposit", default="kernel")
    ap.add_argument("--r-deposit", type=float, default=None,
                    help="&sedov r_deposit (0.2: the issue's exp(-r^2/0.1^2) Gaussian)")
    ap.add_argument("--switch", default="none")
    ap.add_argument("--direction", default="gradient")
    ap.add_argument("--beta-scaling", action="store_true")
    ap.add_argument("--alpha-min", type=float, default=None)
    ap.add_argument("--decay", type=float, default=None)
    ap.add_argument("--courant", type=float, default=None, help="&timestep courant")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()

    text = (ROOT / "inputs" / f"{args.scene}.nml").read_text()
    v = {"switch": f"'{args.switch}'", "direction": f"'{args.direction}'",
         "beta_scaling": ".true." if args.beta_scaling else ".false."}
    if args.alpha_min is not None:
        v["alpha_min"] = repr(args.alpha_min)
    if args.decay is not None:
        v["decay"] = repr(args.decay)
    for key, value in v.items():
        text = set_key(text, "viscosity", key, value)
    if args.courant is not None:
        text = set_key(text, "timestep", "courant", repr(args.courant))
    if args.scheme:
        text = set_key(text, "sph", "scheme", f"'{args.scheme}'")
    text = set_key(text, "sph", "preset", f"'{args.preset}'")
    if args.scene == "sedov":
        text = set_key(text, "sedov", "nside", str(args.nside))
        text = set_key(text, "sedov", "deposit", f"'{args.deposit}'")
        if args.r_deposit is not None:
            text = set_key(text, "sedov", "r_deposit", repr(args.r_deposit))
    text = set_key(text, "output", "plots", ".false.")
    cfg = config_from_text(text, f"<{args.scene}>")
    out = Path(tempfile.mkdtemp(prefix=f"av_{args.scene}_"))
    t0 = time.perf_counter()
    res = run(cfg, output_dir=out, threads=args.threads, quiet=True)
    wall = time.perf_counter() - t0
    diag = read_diagnostics(out / "diagnostics.csv")
    e = diag["e_tot"]
    row = {"scene": args.scene, "scheme": cfg.sph.scheme, **{k: getattr(cfg.viscosity, k) for k in (
        "switch", "direction", "beta_scaling", "alpha_min", "alpha_max", "decay")},
        "courant": cfg.timestep.courant,
        "steps": res.steps, "wall_s": round(wall, 1), "dE_E0": float(np.max(np.abs(e - e[0])) / abs(e[0])),
        "out": str(out)}
    if args.scene == "sedov":
        from pysph_iad.scenes.sedov import measure
        row.update(nside=args.nside, deposit=args.deposit, r_deposit=cfg.scene.r_deposit)
        m = measure(cfg, res.state)
        row.update(l1=m["l1_density"], shock_radius_error=m["shock_radius_error"])
        p = np.array([diag[k] for k in ("px", "py", "pz")])
        row["p_max"] = float(np.abs(p).max())
    else:
        r = res.report or {}
        row.update({k: r.get(k) for k in ("drho_c", "dr_s", "drho_c_tail", "dr_s_tail", "de_e0")})
    if res.state.has("alpha"):
        row.update(alpha_median=float(np.median(res.state.alpha)), alpha_max_end=float(res.state.alpha.max()))
    print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
