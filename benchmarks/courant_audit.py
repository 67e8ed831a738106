"""The Courant audit on the 2D Noh shock (the shipped ``inputs/noh2d.nml``) and on the n = 3/2
polytrope (``--scene polytrope``: the shipped ``inputs/polytrope_n1.5.nml`` over one radial
period, t = 0-10 s, from one relaxed star), on global steps with ``&timestep signal`` and
``courant`` replaced, one run after the other.

    .venv/bin/python benchmarks/courant_audit.py [--runs particle:0.2 pair:0.2 pair:0.4 ...]
        [--threads 2] [--nside 100] [--scene noh|polytrope]

Prints per run: steps and max |dE|/E0 over the run; for Noh the L1 error of the post-shock
density (and of its plateau), the plateau density (exact 16), the shock-radius error and the
central wall-heating dip; for the star rho_c and R_s against Lane-Emden at the end and the
largest kinetic energy over the run relative to E_int (a star that holds stays near 0; one
that goes unstable grows). README "Time to solution" states the values measured here.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from pysph_iad.io.diagnostics import read_diagnostics
from pysph_iad.run.driver import run
from pysph_iad.scenes.loader import config_from_text
from pysph_iad.scenes.noh.model import measure

ROOT = Path(__file__).resolve().parents[1]
#: the audit's figures (README) were measured on the paper's iad0
PAPER = {"sph": {"preset": "paper"}}


def noh(signal: str, courant: float, threads: int, nside: int) -> dict[str, float]:
    text = (ROOT / "inputs/noh2d.nml").read_text()
    text = text.replace("  courant = 0.2", f"  courant = {courant}\n  signal = '{signal}'")
    text = text.replace("  nside = 100", f"  nside = {nside}")
    text = text.replace("  dt_snap = 0.1", "  dt_snap = 0.1\n  plots = .false.")
    cfg = config_from_text(text, f"<noh2d {signal} {courant}>", overrides=PAPER)
    out = Path(tempfile.mkdtemp(prefix=f"courant_{signal}_{courant}_"))
    c0 = time.process_time()
    res = run(cfg, output_dir=out, quiet=True, threads=threads)
    e = read_diagnostics(out / "diagnostics.csv")["e_tot"]
    m = measure(cfg, res.state)
    return {"steps": res.steps, "dE": float(np.max(np.abs(e - e[0])) / abs(e[0])),
            "cpu": time.process_time() - c0, **m}


def polytrope(signal: str, courant: float, threads: int, relaxed: Path | None) -> dict:
    """The shipped n = 3/2 star from rest over one radial period (10 s) at this criterion;
    ``relaxed``: a relaxed_star.hdf5 to start from (else it is relaxed, and written)."""
    from pysph_iad.scenes.polytrope.star import measure as star_measure
    text = (ROOT / "inputs/polytrope_n1.5.nml").read_text().replace("t_end = 100.0", "t_end = 10.0")
    text = text.replace("&output\n", f"&timestep\n  courant = {courant}\n  signal = '{signal}'\n/\n"
                        "&output\n  plots = .false.\n")
    over = {**PAPER, **({"polytrope": {"relaxed_star": str(relaxed)}} if relaxed is not None else {})}
    cfg = config_from_text(text, f"<polytrope {signal} {courant}>", overrides=over)
    out = Path(tempfile.mkdtemp(prefix=f"courant_star_{signal}_{courant}_"))
    c0 = time.process_time()
    res = run(cfg, output_dir=out, quiet=True, threads=threads)
    d = read_diagnostics(out / "diagnostics.csv")
    e = d["e_tot"]
    m = star_measure(cfg, res.state)
    return {"steps": res.steps, "dE": float(np.max(np.abs(e - e[0])) / abs(e[0])),
            "ekin": float(np.max(d["e_kin"] / np.abs(d["e_int"]))), "cpu": time.process_time() - c0,
            "relaxed": out / "relaxed_star.hdf5", **m}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", nargs="+", default=["particle:0.2", "pair:0.2", "pair:0.3", "pair:0.4",
                                                  "pair:0.5", "pair:0.6", "pair:0.7"])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--nside", type=int, default=100)
    ap.add_argument("--scene", choices=("noh", "polytrope"), default="noh")
    args = ap.parse_args()
    relaxed = None
    for spec in args.runs:
        signal, courant = spec.split(":")
        if args.scene == "polytrope":
            r = polytrope(signal, float(courant), args.threads, relaxed)
            if relaxed is None and r["relaxed"].is_file():
                relaxed = r["relaxed"]       # the same star for every later run
            print(f"polytrope n=1.5 {signal:8s} courant {float(courant):.2f}: steps {r['steps']:5d}  "
                  f"drho_c {r['drho_c']:+.4f}  dR_s {r['dr_s']:+.4f}  max E_kin/E_int {r['ekin']:.2e}  "
                  f"|dE|/E0 {r['dE']:.2e}  cpu {r['cpu']:.1f} s", flush=True)
            continue
        r = noh(signal, float(courant), args.threads, args.nside)
        print(f"noh2d {signal:8s} courant {float(courant):.2f}: steps {r['steps']:5d}  L1 {r['l1_post']:.4f} "
              f"(plateau {r['l1_plateau']:.4f}, rho {r['rho_plateau']:.2f})  R_s err {r['shock_radius_error']:+.4f}  "
              f"dip {r['centre_dip']:.3f}  |dE|/E0 {r['dE']:.2e}  cpu {r['cpu']:.1f} s", flush=True)


if __name__ == "__main__":
    main()
