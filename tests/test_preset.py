"""``&sph preset``: the defaults of the density and volume keys a namelist leaves out.

What is proved here: the default preset ('continuity_ve') gives scheme 'iad0' exactly the keys
the README's "Which to use, and the default" names, and no other scheme anything; 'paper' gives
the paper's forms; a key the namelist sets always wins (density = 'summation' is the paper's
iad0 again, volume = 'standard' keeps the diffusion and the relaxation); the namelist text a
run writes loads back to the same configuration; a bad preset, or a key that contradicts the
preset's others, is one error naming the key; and a run from the preset is bit for bit the
run with the same keys written out.
"""
from __future__ import annotations

import numpy as np
import pytest

from pysph_iad.config.schema import CONTINUITY_VE, SphConfig
from pysph_iad.core.errors import ConfigError
from pysph_iad.scenes.loader import config_from_text, config_to_namelist_text

RUN = "&run scene='sedov' t_end=1 /"
PAPER = dict(density="summation", volume="standard", volume_weights="atwood",
             continuity_diffusion=0.0, continuity_relaxation=0.0)


def _sph(keys: str = "") -> SphConfig:
    return config_from_text(f"{RUN} &sph {keys} /").sph


def _keys(s: SphConfig, names) -> dict:
    return {k: getattr(s, k) for k in names}


def test_the_default_is_the_measured_variant_for_iad0() -> None:
    s = _sph()
    assert (s.scheme, s.preset) == ("iad0", "continuity_ve")
    assert _keys(s, CONTINUITY_VE) == CONTINUITY_VE == dict(
        density="continuity", volume="generalised", volume_weights="crossed",
        continuity_diffusion=0.5, continuity_relaxation=50.0)
    assert (s.volume_estimator, s.volume_exponent) == ("volume_power", 0.7)


@pytest.mark.parametrize("scheme", ["std", "iad0_vector", "hybrid"])
def test_the_other_schemes_keep_their_own_forms(scheme) -> None:
    assert _keys(_sph(f"scheme='{scheme}'"), PAPER) == PAPER


@pytest.mark.parametrize("scheme", ["std", "iad0", "iad0_vector", "hybrid"])
def test_paper_is_the_paper_for_every_scheme(scheme) -> None:
    assert _keys(_sph(f"scheme='{scheme}' preset='paper'"), PAPER) == PAPER


def test_held_particles_keep_the_summation_density() -> None:
    """&run evolve = 'energy_only' integrates no density: the preset leaves the paper's forms
    (the shipped thermal waves) and adds nothing to the keys the namelist sets."""
    held = ("&run scene='thermal_wave' t_end=0.1 evolve='energy_only' / "
            "&conduction enabled=.true. kappa=1.0 /")
    assert _keys(config_from_text(f"{held} &sph /").sph, PAPER) == PAPER
    s = config_from_text(f"{held} &sph density='continuity' /").sph     # the namelist's own key
    assert (s.density, s.volume, s.continuity_diffusion) == ("continuity", "standard", 0.0)
    assert SphConfig.from_keys(moving=False) == config_from_text(f"{held} &sph /").sph


def test_a_key_the_namelist_sets_wins() -> None:
    assert _keys(_sph("density='summation'"), PAPER) == PAPER         # the paper's iad0
    s = _sph("volume='standard'")                                     # continuity, standard volumes
    assert (s.density, s.volume, s.continuity_diffusion, s.continuity_relaxation) == (
        "continuity", "standard", 0.5, 50.0)
    s = _sph("continuity_relaxation=0 volume_exponent=0.5")
    assert (s.density, s.continuity_relaxation, s.volume_exponent) == ("continuity", 0.0, 0.5)
    s = _sph("preset='paper' density='continuity'")                   # the plain continuity
    assert (s.volume, s.continuity_diffusion, s.continuity_relaxation) == ("standard", 0.0, 0.0)


def test_from_keys_is_what_a_namelist_gives() -> None:
    for keys in ({}, {"scheme": "std"}, {"preset": "paper"}, {"volume": "standard"}):
        text = " ".join(f"{k}='{v}'" for k, v in keys.items())
        assert SphConfig.from_keys(**keys) == _sph(text)
    with pytest.raises(ValueError, match="volume_estimator"):
        SphConfig.from_keys(volume_estimator="sph_volume_power")


def test_the_written_namelist_loads_back_the_same() -> None:
    for keys in ("", "scheme='std'", "density='summation'", "preset='paper'"):
        cfg = config_from_text(f"{RUN} &sph {keys} /")
        again = config_from_text(config_to_namelist_text(cfg))
        assert again.sph == cfg.sph


def test_bad_presets_are_one_error_naming_the_key() -> None:
    with pytest.raises(ConfigError, match="preset") as e:
        _sph("preset='ve'")
    assert "continuity_ve" in str(e.value)
    # the preset's continuity density with an estimator that needs a summation density
    with pytest.raises(ConfigError, match="volume_estimator"):
        _sph("volume_estimator='sph_volume_power'")
    assert _sph("volume_estimator='sph_volume_power' preset='paper' volume='generalised'").density \
        == "summation"


def test_a_run_from_the_preset_is_the_run_with_its_keys(tmp_path) -> None:
    from pysph_iad.run.driver import run
    keys = " ".join(f"{k}={v!r}" if isinstance(v, str) else f"{k}={v}"
                    for k, v in CONTINUITY_VE.items())
    base = ("&run scene='sedov' t_end=0.02 / &sedov nside=8 / &output dt_snap=0.02 plots=.false. /"
            " &timestep individual=.false. /")
    import h5py
    states = []
    for i, sph in enumerate(("", keys)):
        cfg = config_from_text(base + f" &sph nb=50 {sph} /")
        res = run(cfg, output_dir=tmp_path / str(i), quiet=True, max_steps=8)
        states.append(res.state)
        with h5py.File(res.snapshots[-1], "r") as f:     # the snapshot names the method
            assert f["HydroScheme"].attrs["Scheme"].decode() == "pysph_iad iad0_cve"
    a, b = states
    assert a.has("rho_sum")                         # the integrated density ran
    for name in ("pos", "vel", "u", "rho", "h"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
