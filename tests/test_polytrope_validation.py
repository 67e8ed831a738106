"""Polytropes over about ten oscillation periods at the shipped resolution (slow: `pytest -m
validation`, ~25 min): the n = 3/2 star (0.6 Msun, 8e8 cm, 5000 particles, 100 s) with iad0 and
std, and the n = 5/2 star (1.35 Msun, 2e8 cm, 12 s) with iad0, each relaxed as shipped
(tangentially, then freely on its adiabat). What the paper's section 3.2 claims and what is
measured here (README, "Self-gravity and polytropes"): energy is conserved far better than the
paper's 2e-3; tensor IAD0 keeps the surface radius much closer to the model's than STD (STD's
is ~10% small, as in the paper) and stores more kinetic energy as noise (Fig. 9); the central
densities of both are within a few per cent; the n = 5/2 star stays bound, inflated by
tensor IAD0's surface pressure error (the paper's section 2.3).
"""
from __future__ import annotations

import tempfile
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from pysph_iad.io.diagnostics import read_diagnostics
from pysph_iad.studies.polytrope import case_dir, run_case

pytestmark = pytest.mark.validation

_OUT = Path(tempfile.mkdtemp(prefix="polytrope_validation_"))


@cache
def result(index: float, scheme: str) -> dict:
    return run_case(index, scheme, _OUT)


def diagnostics(index: float, scheme: str) -> dict[str, np.ndarray]:
    result(index, scheme)
    return read_diagnostics(case_dir(_OUT, index, scheme) / "diagnostics.csv")


@pytest.mark.parametrize("scheme", ["iad0", "std"])
def test_n15_conserves_energy_and_momentum(scheme: str) -> None:
    r = result(1.5, scheme)
    assert r["de_e0"] < 1e-4             # the paper: 2e-3 (iad0), 4e-4 (std); measured < 1e-6
    assert r["momentum_drift"] < 3e-4


def test_n15_iad0_radius_closer_than_std_and_noisier() -> None:
    iad0, std = result(1.5, "iad0"), result(1.5, "std")
    # two bounds (the 0.03 < 0.08 link of the old chained form tested nothing): measured
    # |dR_s/R_s| 0.013 (iad0), 0.106 (std). iad0 within 3% (2.3x its value); std's radius at
    # least 8% off, as the paper's ~10% shrinkage (0.106 clears it by 25%)
    assert abs(iad0["dr_s_tail"]) < 0.03
    assert abs(std["dr_s_tail"]) > 0.08
    assert iad0["ekin_eint"] > 10 * std["ekin_eint"]   # the paper: 6e-4 against 3e-5


def test_n15_central_density_measured_level() -> None:
    # within 2% is the paper's claim at 2e4 particles; at 5000 measured -3.1% (iad0), -2.3% (std)
    for scheme in ("iad0", "std"):
        assert abs(result(1.5, scheme)["drho_c_tail"]) < 0.045


def test_n25_iad0_stays_bound_and_near_equilibrium() -> None:
    r = result(2.5, "iad0")
    d = diagnostics(2.5, "iad0")
    assert np.all(d["e_tot"] < 0) and np.all(d["e_kin"] < 0.01 * d["e_int"])
    assert r["de_e0"] < 2e-3
    # tensor IAD0 over-estimates the pressure gradient near the surface and the loosely bound
    # n = 5/2 star inflates (the paper's section 2.3): measured R_s +44%, rho_c -38%
    assert 0.2 < r["dr_s_tail"] < 0.7 and -0.6 < r["drho_c_tail"] < -0.2
