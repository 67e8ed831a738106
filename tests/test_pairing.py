"""The pairing instability (issue 13, the paper's section 2.2): the kernel-gradient profile of
Fig. 2 (scripts/pairing.py fig2 draws it) and the dynamic box measure (scripts/pairing.py box).
pysph_iad/pairing.py computes both with the solver's own operators."""
from __future__ import annotations

import numpy as np
import pytest

from pysph_iad import pairing as P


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
