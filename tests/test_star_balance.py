"""The static surface balance of a Lane-Emden star (``python -m pysph_iad star-balance``, README "Continuity
density with generalised volumes"): at the model's structure the tensor IAD0's pair form pushes
the outermost particles out (the paper's section 2.3: the star inflates when relaxed) and
standard SPH pulls them in (its star is compact). 1000 particles on a stretched lattice, the
n = 5/2 star; measured +0.67 and -0.15 of gravity on the outermost 1% (the shipped 5000: +0.65
and -0.26). The bounds ask only the sign and a clear margin: what the README's explanation
rests on."""
from __future__ import annotations

from pathlib import Path

import pytest

from pysph_iad.studies.star_balance import balance

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("balance")


def _outer(scheme: str, cache: Path) -> float:
    _, outer = balance(str(ROOT / "inputs" / "polytrope_n2.5.nml"),
                       [f"sph.scheme={scheme}", "polytrope.particles=1000"], "stretched", cache)
    return outer


def test_iad0_pushes_the_surface_out_and_std_pulls_it_in(cache) -> None:
    assert _outer("iad0", cache) > 0.3
    assert _outer("std", cache) < -0.05
