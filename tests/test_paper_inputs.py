"""The paper's experiments at the paper's sizes (inputs/paper/): every namelist validates as a
run would (keys, ranges, the scene's cross-checks: the remnant's box against its forward shock),
holds the paper's particle numbers, states what it stands for and its expected wall time, and
fits this machine's memory by the run's own pre-check estimate."""
from __future__ import annotations

from pathlib import Path

import pytest

from pysph_iad.run.edges import estimate_bytes, particle_number
from pysph_iad.scenes.loader import load_config

PAPER = Path(__file__).resolve().parents[1] / "inputs" / "paper"
#: file -> (scene, the paper's particle number by the scene's count, or None: checked by key)
EXPECTED = {
    "polytrope_n1.5_table2.nml": ("polytrope", 20_000),
    "polytrope_n2.5_table2.nml": ("polytrope", 20_000),
    "wd_merger_fig10.nml": ("wd_merger", 40_000),
    "snr_table1.nml": ("snr", None),
    "snr_table1_951yr.nml": ("snr", None),
    "thermal_wave_fig15.nml": ("thermal_wave", 36**3),
    "thermal_wave_perturbed_fig16.nml": ("thermal_wave", 36**3),
}


def test_the_folder_holds_the_listed_experiments() -> None:
    assert sorted(p.name for p in PAPER.glob("*.nml")) == sorted(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_a_paper_namelist_validates_and_states_its_cost(name: str) -> None:
    path = PAPER / name
    cfg = load_config(path)
    scene, n_expected = EXPECTED[name]
    assert cfg.run.scene == scene
    n = particle_number(cfg)
    if n_expected is not None:
        assert n == n_expected
    else:   # the remnant: the paper's ejecta and mass ratio, the ambient from the box
        assert cfg.scene.ejecta_particles == 257_776 and cfg.scene.mass_ratio == 4.7
        assert n > 1.4e6
    header = "\n".join(line for line in path.read_text().splitlines() if line.startswith("!"))
    assert "The paper's" in header and "Expected wall on 2 cores" in header
    assert estimate_bytes(n, cfg.sph.nb) < 12 * 2**30      # half of this machine's 24 GiB


def test_the_remnant_to_951_yr_needs_its_larger_box() -> None:
    """The 951-yr namelist's box is what lets the scene accept it: in the 698-yr (shipped) box the
    cross-check refuses 951 yr (the forward shock would reach the edge)."""
    from pysph_iad.core.errors import ConfigError
    with pytest.raises(ConfigError, match="forward shock may reach the box edge"):
        load_config(PAPER / "snr_table1.nml", {"run": {"t_end": 3.0011e10}})
    assert load_config(PAPER / "snr_table1_951yr.nml").run.t_end == 3.0011e10
