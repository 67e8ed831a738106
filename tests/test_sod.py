"""Sod's shock tube (``&run scene = 'sod'``) and the exact Riemann solver it is measured
against (pysph_iad/reference/riemann_exact.py)."""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest

from pysph_iad.io.diagnostics import read_diagnostics
from pysph_iad.reference.riemann_exact import RiemannSolution
from pysph_iad.run.driver import run
from pysph_iad.scenes.loader import load_config

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("states, p_star, u_star", [
    ((1.0, 0.0, 1.0, 0.125, 0.0, 0.1), 0.30313, 0.92745),
    ((1.0, -2.0, 0.4, 1.0, 2.0, 0.4), 0.00189, 0.0),
    ((1.0, 0.0, 1000.0, 1.0, 0.0, 0.01), 460.894, 19.5975),
    ((1.0, 0.0, 0.01, 1.0, 0.0, 100.0), 46.0950, -6.19633),
    ((5.99924, 19.5975, 460.894, 5.99242, -6.19633, 46.0950), 1691.64, 8.68975),
])
def test_the_star_states_are_toros(states, p_star: float, u_star: float) -> None:
    """Toro's Table 4.2 (his five tests, gamma = 1.4), to the digits he prints."""
    p, u = RiemannSolution(*states).star()
    assert p == pytest.approx(p_star, rel=2e-5, abs=1e-5)
    assert u == pytest.approx(u_star, rel=2e-5, abs=1e-5)


def test_the_exact_profile_conserves_mass_momentum_and_energy() -> None:
    """Sod's states at t = 0.1 on [-0.4, 0.4] (the waves inside): the mass and the total energy
    of the sampled profile are those of t = 0, and the momentum is the end pressures' impulse
    (p_l - p_r) t; trapezoidal sums on 2e6 points, to 1e-5."""
    sol = RiemannSolution(1.0, 0.0, 1.0, 0.125, 0.0, 0.1)
    x = np.linspace(-0.4, 0.4, 2_000_001)
    rho, v, p = sol.profile(x, 0.1)
    energy = p / 0.4 + 0.5 * rho * v * v
    mass0, energy0 = 0.4 * (1.0 + 0.125), 0.4 * (1.0 + 0.1) / 0.4
    assert np.trapezoid(rho, x) == pytest.approx(mass0, rel=1e-5)
    assert np.trapezoid(rho * v, x) == pytest.approx((1.0 - 0.1) * 0.1, rel=1e-5)
    assert np.trapezoid(energy, x) == pytest.approx(energy0, rel=1e-5)


def _sod(nx: int, **sph):
    cfg = load_config(ROOT / "inputs" / "sod.nml", {"sod": {"nx": nx}, "sph": sph,
                                                    "output": {"plots": False, "dt_snap": 0.1}})
    out = Path(tempfile.mkdtemp(prefix=f"sod{nx}_"))
    res = run(cfg, output_dir=out, quiet=True, threads=2)
    return res, read_diagnostics(out / "diagnostics.csv")


def test_the_shipped_tube_converges_to_the_exact_solution() -> None:
    """The shipped namelist (the default scheme, nb = 50) at nx = 32 and 48 (2,304 and 7,776
    particles, 1-2 s): L1 of the density in |x| < 0.25 falls with resolution (measured 0.0167,
    0.0134 of rho_left) and stays below 0.025 (a tube that misses the shock or the contact,
    whose jumps are 0.14 and 0.16, is above 0.04), the shock within 10% / 5% of its exact
    position (measured 6.1%, 2.3%: the last particle above the mid-jump density), the energy
    kept to 1e-4 (measured 4e-5)."""
    (r32, d32), (r48, d48) = _sod(32), _sod(48)
    l1 = [r.report["l1_density"] for r in (r32, r48)]
    assert l1[1] < l1[0] < 0.025, l1
    assert r32.report["shock_position_error"] < 0.10 and r48.report["shock_position_error"] < 0.05
    for d in (d32, d48):
        e = d["e_tot"]
        assert np.max(np.abs(e - e[0])) < 1e-4 * abs(e[0])


@pytest.mark.validation
def test_the_methods_on_the_tube() -> None:
    """nx = 96 (62,208 particles, ~20 s each): the default preset's L1 below std's below the
    paper's iad0 (measured 0.0082, 0.0108, 0.0127), as in the README's table."""
    l1 = {name: _sod(96, **sph)[0].report["l1_density"] for name, sph in (
        ("default", {}), ("std", {"preset": "paper", "scheme": "std"}), ("paper", {"preset": "paper"}))}
    assert l1["default"] < l1["std"] < l1["paper"], l1
