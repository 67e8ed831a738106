"""Sedov-Taylor runs shared by the default and the validation tests (run once per session)."""
from __future__ import annotations

import re
import tempfile
from functools import cache
from pathlib import Path

import numpy as np

from pysph_iad.io.diagnostics import read_diagnostics
from pysph_iad.run.driver import run
from pysph_iad.scenes.loader import config_from_text
from pysph_iad.scenes.sedov import GLOBAL_STEPS, measure

ROOT = Path(__file__).resolve().parents[1]


def _timestep_group() -> str:
    """GLOBAL_STEPS as a &timestep group."""
    def lit(v):
        return (".true." if v else ".false.") if isinstance(v, bool) else (f"'{v}'" if isinstance(v, str) else repr(v))
    return "&timestep\n" + "".join(f"  {k} = {lit(v)}\n" for k, v in GLOBAL_STEPS.items()) + "/"


def global_steps(text: str) -> str:
    """A Sedov namelist's &timestep group replaced by the method tables' global steps
    (``pysph_iad.scenes.sedov.GLOBAL_STEPS``; the shipped 3D namelist runs block steps, which
    tests/test_blocksteps.py sets on top of this)."""
    out, n = re.subn(r"(?ms)^&timestep\b.*?^/", _timestep_group(), text)
    if n != 1:
        raise ValueError("no single &timestep group in the Sedov namelist")
    return out


def sedov_text(nside: int, scheme: str, ndim: int = 3, nb: float = 100.0, extra: str = "",
               preset: str = "paper") -> str:
    """The shipped Sedov namelist at the method tables' global steps with this size, scheme, nb
    and &sph preset (default 'paper': the schemes as the paper has them, summation density),
    with their kernel deposit over 2h."""
    text = global_steps((ROOT / ("inputs/sedov.nml" if ndim == 3 else "inputs/sedov2d.nml")).read_text())
    text = text.replace("nside = 32", f"nside = {nside}").replace("nside = 128", f"nside = {nside}")
    text = re.sub(r"(?m)^\s*preset\s*=.*\n", "", text)   # the shipped namelist's own preset
    text, n = re.subn(r"(?m)^(\s*)scheme = 'iad0'", rf"\g<1>scheme = '{scheme}'\n\g<1>preset = '{preset}'", text)
    if n != 1:
        raise ValueError("no single scheme = 'iad0' line in the Sedov namelist")
    text = text.replace("nb = 100.0", f"nb = {nb}").replace("nb = 50.0", f"nb = {nb}")
    # the method tables' initial condition: the energy in a kernel profile over 2h (the
    # shipped 3D namelist deposits it as Phantom's setup does, over 4.8 spacings)
    text = text.replace("deposit = 'phantom'", "deposit = 'kernel'")
    return text.replace("  dt_snap = 0.02", "  dt_snap = 0.05\n  plots = .false." + extra)


@cache
def sedov_run(nside: int, scheme: str, ndim: int = 3, nb: float = 100.0, volume: str = "standard",
              density: str = "summation"):
    """Run to t = 0.1 (once per session): (cfg, output folder, RunResult)."""
    sph = {**({"volume": volume} if volume != "standard" else {}),
           **({"density": density} if density != "summation" else {})}
    cfg = config_from_text(sedov_text(nside, scheme, ndim, nb), f"<sedov {ndim}D {nside} {scheme}>",
                           overrides={"sph": sph} if sph else None)
    out = Path(tempfile.mkdtemp(prefix=f"sedov{ndim}d_{nside}_{scheme}_{volume}_{density}_"))
    return cfg, out, run(cfg, output_dir=out, quiet=True)


@cache
def sedov_result(nside: int, scheme: str, ndim: int = 3, nb: float = 100.0) -> dict[str, float]:
    """Run to t = 0.1 and return the exact-solution errors and the energy drift."""
    cfg, out, res = sedov_run(nside, scheme, ndim, nb)
    errors = measure(cfg, res.state)
    diag = read_diagnostics(out / "diagnostics.csv")
    e = diag["e_tot"]
    errors["energy_drift"] = float(np.max(np.abs(e - e[0])) / abs(e[0]))
    errors["steps"] = float(res.steps)
    return errors
