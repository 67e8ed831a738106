"""Paper-scale thermal wave (slow: `pytest -m validation`): nside = 36 (46,656 particles, the
paper's 47,707), nb = 25, 50, 100, both schemes, lattice and perturbed lattice, t = 0.04 ->
0.12 s, against eq. 26; and the shipped nside = 24 for the convergence of IAD0.

Measured here (README table): IAD0 is closer to eq. 26 than STD everywhere, by far at nb = 25
(lattice 0.011 vs 0.50, perturbed 0.12 vs 0.72) and on the perturbed lattice at nb = 50 (0.028
vs 0.091); on the lattice at nb = 100 the two agree to 1%. STD's error at nb = 25 on the
lattice does not fall with resolution: on that lattice its kernel-gradient sums give 46% of the
diffusivity whatever the spacing (tests/test_conduction.py::test_laplacian_on_a_lattice).
"""
from __future__ import annotations

import contextlib
import io
import tempfile
from functools import cache
from pathlib import Path

import pytest

from pysph_iad.run.driver import run
from pysph_iad.studies.thermal_wave import case_config

pytestmark = pytest.mark.validation


@cache
def l2(distribution: str, nb: int, scheme: str, nside: int) -> float:
    cfg = case_config(distribution, nb, scheme, nside)
    out = Path(tempfile.mkdtemp(prefix=f"thermal_wave_{distribution}_{nb}_{scheme}_{nside}_"))
    with contextlib.redirect_stdout(io.StringIO()):
        return run(cfg, output_dir=out, quiet=True).report["l2"]


@pytest.mark.parametrize("distribution, nb", [("lattice", 25), ("perturbed", 25), ("perturbed", 50)])
def test_iad0_far_closer_than_std(distribution: str, nb: int) -> None:
    assert l2(distribution, nb, "iad0", 36) < 0.5 * l2(distribution, nb, "std", 36)


@pytest.mark.parametrize("distribution", ["lattice", "perturbed"])
def test_iad0_never_worse(distribution: str) -> None:
    for nb in (50, 100):
        assert l2(distribution, nb, "iad0", 36) <= 1.01 * l2(distribution, nb, "std", 36)


def test_schemes_similar_on_the_lattice_at_nb_100() -> None:
    std, iad0 = l2("lattice", 100, "std", 36), l2("lattice", 100, "iad0", 36)
    assert abs(iad0 - std) < 0.1 * std


@pytest.mark.parametrize("distribution", ["lattice", "perturbed"])
@pytest.mark.parametrize("nb", [25, 50, 100])
def test_iad0_converges(distribution: str, nb: int) -> None:
    assert l2(distribution, nb, "iad0", 36) < l2(distribution, nb, "iad0", 24)


def test_std_at_nb_25_on_the_lattice_does_not_converge() -> None:
    """A zeroth-order error of the kernel-gradient Laplacian at this neighbour number: pinned so
    that a change to it is noticed (and the README updated)."""
    assert l2("lattice", 25, "std", 24) > 0.4 and l2("lattice", 25, "std", 36) > 0.4
