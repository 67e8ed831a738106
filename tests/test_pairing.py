"""The pairing instability (issue 13, the paper's section 2.2): the kernel-gradient profile of
Fig. 2 and the dynamic box measure (docs/notes/2026-12-15-pairing-instability.md: the figure
and the table).
pysph_iad/studies/pairing.py computes both with the solver's own operators."""
from __future__ import annotations

import numpy as np
import pytest
from helpers import omp_threads

from pysph_iad.studies import pairing as P


@pytest.mark.parametrize("kernel, r0", [("m4", 2 / 3), ("sinc3", 0.661), ("sinc5", 0.504)])
def test_analytic_peak_of_the_kernel_gradient(kernel, r0) -> None:
    """The paper: r0 = 2h/3 for the cubic spline (sinc n = 3 is close to it), 0.504 h for
    sinc n = 5."""
    assert P.analytic_peak(kernel) == pytest.approx(r0, abs=2e-3)


@pytest.mark.parametrize("kernel", ["m4", "sinc3", "sinc5"])
def test_std_pair_gradients_are_the_analytic_kernel_gradient(kernel) -> None:
    prof = P.gradient_profile(kernel, 50, "std")
    assert np.allclose(prof.g, P.analytic_gradient(kernel, prof.v), rtol=2e-3, atol=2e-4)


@pytest.mark.parametrize("kernel, ratio", [("m4", 1.155), ("sinc3", 1.195), ("sinc5", 1.125)])
def test_iad0_gradient_peaks_higher_and_nearer_the_origin(kernel, ratio) -> None:
    """Fig. 2's argument: on the square lattice c_a = 1/tau, so IAD0's |G_ab| is r W(r)/tau,
    whose peak lies nearer the origin than |dW/dr|'s (M4 0.613 h against 0.667 h, sinc 5
    0.482 h against 0.504 h) and is higher (the measured ratio of the largest pair gradients,
    nb = 50: 1.155, 1.195, 1.125): less room inside r0 for a pair to clump."""
    std = P.gradient_profile(kernel, 50, "std")
    iad = P.gradient_profile(kernel, 50, "iad0")
    assert np.allclose(std.v, iad.v)
    # the IAD0 pair gradients are one constant times r W(r) on the square lattice
    w, _ = P.Kernel.build(*P.KERNELS[kernel], 2).closed_form(iad.v)
    shape = iad.g / (iad.v * w)
    ok = iad.v < 1.8                                  # W ~ 0 near the edge of the support
    assert np.ptp(shape[ok]) < 2e-3 * shape[ok].mean()
    v = np.linspace(1e-3, 2.0, 4001)
    w, _ = P.Kernel.build(*P.KERNELS[kernel], 2).closed_form(v)
    assert float(v[np.argmax(v * w)]) < P.analytic_peak(kernel) - 0.02
    assert iad.g_peak / std.g_peak == pytest.approx(ratio, abs=0.01)
    # perturbed by 0.3 spacing the IAD0 peak is higher still, the std one unchanged
    std_p = P.gradient_profile(kernel, 50, "std", 0.3)
    iad_p = P.gradient_profile(kernel, 50, "iad0", 0.3)
    assert std_p.g_peak == pytest.approx(std.g_peak, rel=0.02)
    assert iad_p.g_peak > std_p.g_peak


# --- the dynamic measure: a uniform periodic 2D box at high neighbour number -------------------
# nb = 120 in 2D is h = 3.1 spacings (the same h/spacing in 3D is nb ~ 990). The
# square lattice jittered by up to 0.25 (0.1) spacing, at rest with uniform u, is evolved to
# t_end; pairing shows as particles whose nearest neighbour is closer than half the mean
# spacing (none at t = 0: the jitter keeps every pair >= 0.5 spacing apart).

def test_m4_pairs_at_high_neighbour_number_and_sinc5_does_not() -> None:
    """Measured (16^2, jitter 0.25, t = 8, ~30 sound crossings of 2h): M4 under std has 26%
    of its particles paired (the smallest separation 0.17 spacing, from 0.54), sinc n = 5
    none (its smallest separation grows to 0.58), as the literature says of the cubic spline
    at high neighbour number (Price 2012, Dehnen & Aly 2012) and the paper of sinc n = 5."""
    with omp_threads(1):       # 256 particles: a second thread only waits (the result is the same)
        m4 = P.box_run("m4", "std", 120.0, nside=16, t_end=8.0, jitter=0.25)
        s5 = P.box_run("sinc5", "std", 120.0, nside=16, t_end=8.0, jitter=0.25)
    assert m4.fraction[0] == 0.0 and s5.fraction[0] == 0.0
    assert m4.fraction[-1] > 0.1 and min(m4.dmin) < 0.3
    assert s5.fraction[-1] == 0.0 and min(s5.dmin) >= s5.dmin[0]


@pytest.mark.validation
def test_pairing_table_32() -> None:
    """The box table (docs: "Where methods fail") at 32^2, jitter 0.1, t = 6 (~47 sound crossings
    of 2h), nb = 120 (measured: M4 0.189 std, 0.051 iad0; sinc 3 0.797, 0.609; sinc 5 0, 0):
    M4 and sinc 3 pair under both schemes, sinc 5 not at all; M4 pairs less under IAD0 (as at
    16^2: 0.141 against 0.258). Not asserted: sinc 3's order of the schemes, which flips at
    16^2 (0.531 iad0 against 0.434 std)."""
    frac = {(k, s): P.box_run(k, s, 120.0, nside=32, t_end=6.0).fraction[-1]
            for k in ("m4", "sinc3", "sinc5") for s in ("std", "iad0")}
    assert frac[("sinc5", "std")] == 0.0 and frac[("sinc5", "iad0")] == 0.0
    assert min(frac[("m4", "std")], frac[("sinc3", "std")], frac[("sinc3", "iad0")]) > 0.1
    assert 0 < frac[("m4", "iad0")] < frac[("m4", "std")]
