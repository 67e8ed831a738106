"""pysph_iad.studies.iad_overhead (the paper's Table 3): its set-up and its arithmetic, not its
timings (speed is measured by the script, never by a test)."""
from __future__ import annotations

import numpy as np
import pytest

from pysph_iad.reference.lane_emden import Polytrope
from pysph_iad.scenes.ics.stellar_setup import mass_profile_deviation
from pysph_iad.studies import iad_overhead as bench


def test_sobol_core_follows_the_polytrope() -> None:
    """Stretched Sobol points: the enclosed mass follows the n = 3 profile to within what a
    quasi-random set gives (measured KS distance 2.2e-3 at N = 2e4, against ~0.87/sqrt(N) =
    6e-3 typical of a random set), the centre of mass at the centre, and h follows the model
    density."""
    n = 20_000
    pos, mass, h, u = bench.core_star(n)
    poly = Polytrope(3.0, 1.4 * bench.MSUN, 1.0e9)
    r = np.linalg.norm(pos, axis=1)
    assert pos.shape == (n, 3) and np.all(r < poly.radius)
    assert mass.sum() == pytest.approx(poly.mass)
    assert mass_profile_deviation(r, mass, poly) < 0.5 / np.sqrt(n)
    assert np.linalg.norm(pos.mean(axis=0)) < 3e-3 * poly.radius
    assert np.all(u > 0) and np.all(h > 0) and h[np.argmin(r)] < h[np.argmax(r)] / 3


def test_overhead_arithmetic_and_slope() -> None:
    """Eq. 27 on the paper's own 2e4 row gives its 17.97%; the slope of t = N^1.09 is 1.09."""
    t_tot_std, t_mom_std, t_tot_iad, t_cal, t_mom_iad, pct = bench.PAPER[(20_000, 1, 0.6)]
    row = {"std": {"tot": t_tot_std, "phases": {"mom": t_mom_std}},
           "iad0": {"tot": t_tot_iad, "phases": {"cal": t_cal, "mom": t_mom_iad}}}
    eq27, whole = bench.overheads(row)
    assert 100 * eq27 == pytest.approx(pct, abs=0.01)
    assert whole == pytest.approx(t_tot_iad / t_tot_std - 1)
    ns = [2e4, 5e4, 1.5e5]
    assert bench.slope([(n, 3e-5 * n ** 1.09) for n in ns]) == pytest.approx(1.09)
