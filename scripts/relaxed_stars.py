"""The relaxed star of each method: central density and surface radius against Lane-Emden
right after the namelist's own relaxation (one free step), one line per ``--method``.

    .venv/bin/python scripts/relaxed_stars.py inputs/polytrope_n1.5.nml --particles 2000 \\
        --set viscosity.direction=radial --method paper: --method std:sph.scheme=std \\
        --method default:sph.preset=continuity_ve

A method is LABEL:KEY=VALUE,KEY=VALUE (group.key as ``--set``); every run starts from &sph
preset = 'paper' (scripts/star_entropy.py's parsing), so the default preset's iad0 is
``sph.preset=continuity_ve``. The README's merger section quotes it for the merger's stars
(2000 particles, the merger's radial viscosity).
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from star_entropy import _config  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("namelist")
    ap.add_argument("--particles", type=int, default=None)
    ap.add_argument("--set", action="append", default=[], dest="sets")
    ap.add_argument("--method", action="append", default=[], required=True)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    from pysph_iad.run.driver import run
    base = list(a.sets) + ["run.t_end=0.001", "output.dt_snap=0.001", "output.plots=false"]
    if a.particles:
        base.append(f"polytrope.particles={a.particles}")
    for m in a.method:
        label, _, keys = m.partition(":")
        cfg = _config(a.namelist, base + [k for k in keys.split(",") if k])
        out = Path(tempfile.mkdtemp(prefix="relaxed_stars_"))
        run(cfg, output_dir=out, quiet=True, threads=a.threads, max_steps=1)
        rep = json.loads((out / "polytrope_report.json").read_text())
        rep = rep.get("report", rep)
        print(f"{label} ({cfg.sph.method_label}, N = {cfg.scene.particles}): relaxed drho_c/rho_c "
              f"{rep['drho_c']:+.3f}, dR_s/R_s {rep['dr_s']:+.3f}", flush=True)


if __name__ == "__main__":
    main()
