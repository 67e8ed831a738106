"""The white-dwarf merger scene (the paper's section 3.3), small and short: 2 x 300 particles,
a star relaxed once per session with few steps, the braking of eq. 23 made strong and short
(k0 = 0.5, P = 1.5 s: Lz must fall to 2^-0.5 of its start by t = P) so that its effects show
within a few dozen steps. The shipped run's numbers are in the README."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pysph_iad.config.shipped import shipped_namelist
from pysph_iad.core.errors import ConfigError
from pysph_iad.io.diagnostics import read_diagnostics, read_series
from pysph_iad.io.snapshot import read_snapshot
from pysph_iad.run.driver import run
from pysph_iad.scenes.loader import load_config

N = 300
K0, P, T_END = 0.5, 1.5, 3.0


def merger_config(star: Path, **keys):
    """The shipped namelist made tiny; ``keys``: {group: {key: value}} on top."""
    over = {"wd_merger": {"particles": N, "relaxed_star": str(star), "relax": "tangential",
                          "relax_max_steps": 20, "braking_k0": K0, "braking_period": P},
            "sph": {"nb": 50.0}, "run": {"t_end": T_END}, "output": {"plots": False, "dt_snap": 1.0}}
    for g, kv in keys.items():
        over.setdefault(g, {}).update(kv)
    return load_config(shipped_namelist("wd_merger.nml"), over)


@pytest.fixture(scope="module")
def star(tmp_path_factory) -> Path:
    """A tiny relaxed star, built by the scene itself (the file does not exist yet)."""
    from pysph_iad.scenes.wd_merger.binary import relaxed_star
    path = tmp_path_factory.mktemp("merger_star") / "sub" / "star.hdf5"
    lines: list[str] = []
    relaxed_star(merger_config(path), log=lines.append)
    assert path.is_file()
    assert "does not exist: building" in lines[0] and "built and relaxed in" in lines[-1]
    return path


@pytest.fixture(scope="module")
def braked(star, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("merger_braked")
    run(merger_config(star), output_dir=out, threads=2, quiet=True)
    return out


@pytest.fixture(scope="module")
def free(star, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("merger_free")
    run(merger_config(star, wd_merger={"braking_k0": 0.0}), output_dir=out, threads=2, quiet=True)
    return out


def test_the_binary_is_two_tagged_copies_in_rigid_rotation(star) -> None:
    from pysph_iad.scenes.wd_merger.binary import binary, relaxed_star
    cfg = merger_config(star)
    s = binary(cfg, relaxed_star(cfg, log=lambda _: None))
    assert s.star.dtype == np.int8 and np.count_nonzero(s.star == 1) == np.count_nonzero(s.star == 2) == N
    m = s.mass
    np.testing.assert_allclose((m[:, None] * s.pos).sum(0) / m.sum(), 0.0, atol=1e-9 * cfg.scene.radius)
    # v = Omega e_z x r with Omega^2 = G M_tot / a^3, a = 3 R_s
    a = 3.0 * cfg.scene.radius
    omega = np.sqrt(cfg.gravity.gconst * m.sum() / a**3)
    np.testing.assert_allclose(s.vel[:, 0], -omega * s.pos[:, 1], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(s.vel[:, 1], omega * s.pos[:, 0], rtol=1e-12, atol=1e-9)
    c1 = (m[s.star == 1, None] * s.pos[s.star == 1]).sum(0) / m[s.star == 1].sum()
    np.testing.assert_allclose(c1, [a / 2, 0, 0], atol=1e-6 * a)


def test_braking_shrinks_the_separation(braked, free) -> None:
    """The drag takes 1 - 2^-0.5 = 29 % of Lz by t = P: the stars fall towards each other,
    against the same binary unbraked (whose tiny, barely relaxed stars swell a little, which
    moves their centres apart). Measured at t = 2P: d12/R_s 3.032 -> 3.045 braked, 3.032 ->
    3.089 unbraked (gap 1.4 % of d12); after P the braked pair approaches at 2.0e7 cm/s, the
    unbraked at 0.7e7 cm/s (its oscillation about a wider orbit)."""
    b = read_series(braked / "scene_diagnostics.csv")
    f = read_series(free / "scene_diagnostics.csv")
    assert np.array_equal(b["time"][:2], f["time"][:2]) and b["separation"][0] == f["separation"][0]
    d0 = b["separation"][0]
    gap = (f["separation"][-1] - b["separation"][-1]) / d0
    assert gap > 0.007, gap
    # after the braking, the braked pair approaches faster
    late = b["time"] > P
    slope_b = np.polyfit(b["time"][late], b["separation"][late], 1)[0]
    slope_f = np.polyfit(f["time"][f["time"] > P], f["separation"][f["time"] > P], 1)[0]
    assert slope_b < 0 and slope_b < slope_f, (slope_b, slope_f)


def test_lz_changes_by_the_braking_torque_alone(braked, free) -> None:
    """Lz(t) - Lz0 is the integral of the drag's torque -k sum m (x v_y - y v_x) (trapezoid over
    the steps) while it acts, and constant after. Measured (2 x 300, 60 steps): the integral
    matches Lz to 5e-4 of Lz0 (a loss of 0.29: the leapfrog's and the tree's second-order
    errors), after P Lz stays within 4e-4; the limits leave a factor ~4."""
    s = read_series(braked / "scene_diagnostics.csv")
    t, tq, lz = s["time"], s["braking_torque"], s["lz"]
    pred = lz[0] + np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (tq[1:] + tq[:-1]))])
    assert abs(s["lz_lz0"][np.flatnonzero(t >= P)[0]] - 2 ** -K0) < 0.01
    assert np.max(np.abs(lz - pred)) < 2e-3 * lz[0], np.max(np.abs(lz - pred)) / lz[0]
    after = lz[t > P]
    assert np.all(tq[t > P] == 0.0)
    assert np.max(np.abs(after / after[0] - 1)) < 1.5e-3
    f = read_series(free / "scene_diagnostics.csv")
    assert np.max(np.abs(f["lz_lz0"] - 1)) < 1.5e-3 and np.max(np.abs(f["l_l0"] - 1)) < 1.5e-3


def test_energy_budget_closes_with_the_braking_work(braked) -> None:
    """e_tot - e_work stays constant while e_tot falls by the drag's work. Measured: the budget
    moves by 0.2 % of the work; the bound leaves a factor 5."""
    d = read_diagnostics(braked / "diagnostics.csv")
    work = d["e_work"][-1]
    assert work < 0 and abs((d["e_tot"][-1] - d["e_tot"][0]) - work) < 0.05 * abs(work)
    assert np.max(np.abs(d["e_budget"] - d["e_budget"][0])) < 1e-2 * abs(work)
    # the scene's own series sees the same power the driver integrated
    s = read_series(braked / "scene_diagnostics.csv")
    t = s["time"]
    integral = np.sum(0.5 * np.diff(t) * (s["braking_power"][1:] + s["braking_power"][:-1]))
    assert abs(integral - work) < 1e-9 * abs(work)


def test_report_and_restart_keep_star_tags_bit_exact(star, tmp_path) -> None:
    cfg = merger_config(star, run={"t_end": 0.5}, output={"dt_snap": 0.25})
    whole = run(cfg, output_dir=tmp_path / "whole", threads=2, quiet=True)
    part = run(cfg, output_dir=tmp_path / "part", threads=2, quiet=True, max_steps=3)
    snap = part.snapshots[-1]
    on = run(cfg, output_dir=tmp_path / "part", restart=snap, threads=2, quiet=True)
    a, b = whole.state, on.state
    assert a.step == b.step and a.time == b.time
    for name in ("star", "pos", "vel", "u", "ids"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    st, _ = read_snapshot(snap)
    assert st.star.dtype == np.int8 and set(np.unique(st.star)) == {1, 2}
    import h5py
    with h5py.File(snap) as f:
        assert f["PartType0/StarID"].dtype == np.int8
        np.testing.assert_array_equal(f["PartType0/StarID"][()], st.star)
    # the scene's series (Lz0 restored from its first row) and the work restart exactly too
    for name in ("scene_diagnostics.csv", "diagnostics.csv"):
        x, y = read_series(tmp_path / "whole" / name), read_series(tmp_path / "part" / name)
        for col in x:
            if col != "wall":
                np.testing.assert_array_equal(x[col], y[col], err_msg=f"{name} {col}")
    rep = on.report
    assert rep is not None and 0.0 <= rep["mixing"] < 0.05 and rep["lz_braking_error"] < 2e-3
    assert (tmp_path / "part" / "merger_report.json").is_file()


@pytest.mark.parametrize("keys, key, text", [
    ({"wd_merger": {"separation": 1.8}}, "separation", "would overlap"),
    ({"wd_merger": {"mass": 0.7}}, "relaxed_star", "StarMass_Msun"),
    ({"wd_merger": {"index": 2.5}}, "relaxed_star", "PolytropeIndex"),
])
def test_bad_setups_refused_naming_the_key(star, tmp_path, monkeypatch, keys, key, text) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError) as err:
        merger_config(star, output={"dir": str(tmp_path / "out")}, **keys)
    assert err.value.group == "wd_merger" and err.value.key == key and text in str(err.value)
    assert not (tmp_path / "out").exists()


def test_a_star_path_that_cannot_be_created_is_refused(star, tmp_path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    with pytest.raises(ConfigError) as err:
        merger_config(blocker / "sub" / "star.hdf5")
    assert err.value.key == "relaxed_star" and "cannot be created" in str(err.value)
    assert not (blocker / "sub").exists()


def test_merger_study_quick_writes_series_summary_and_figures(tmp_path) -> None:
    from pysph_iad.studies import command
    out = tmp_path / "study"
    assert command("merger-study")(["--quick", "--particles", "120", "--t-end", "1.0",
                                    "--output", str(out), "--threads", "2"]) == 0
    s = read_series(out / "merger_series.csv")
    assert set(s["scheme"]) == {"iad0", "std"}
    for scheme in ("iad0", "std"):
        lz = s["lz_lz0"][s["scheme"] == scheme]
        assert lz[0] == 1.0 and 0.7 < lz[-1] < 0.9      # braking (k0 0.5, P 3 s) acts for 1 s
        assert (out / "stars" / f"star_{scheme}_120.hdf5").is_file()
    md = (out / "merger_summary.md").read_text()
    assert "| iad0 | 120 |" in md and "| std | 120 |" in md and "17,100 km" in md
    for name in ("merger_fig12.png", "merger_fig14.png", "merger_summary.csv"):
        assert (out / name).stat().st_size > 0
    assert list((out / "pictures" / "std").glob("*_origin.png"))


def test_the_star_file_name_takes_the_scheme_and_the_particle_number(tmp_path) -> None:
    from pysph_iad.scenes.wd_merger import star_file
    cfg = merger_config(tmp_path / "s_{scheme}_{particles}.hdf5", sph={"scheme": "std"})
    assert star_file(cfg) == str(tmp_path / f"s_std_{N}.hdf5")
    assert shipped_namelist("wd_merger.nml").read_text().count("{scheme}_{particles}") == 1
    # one scheme with two methods (the shipped paper's iad0, the default preset's) gets two
    # files: a star relaxed with one is not read by a run of the other
    names = {star_file(merger_config(tmp_path / "s_{scheme}_{particles}.hdf5",
                                     sph={"preset": p})) for p in ("paper", "continuity_ve")}
    assert names == {str(tmp_path / f"s_iad0_{N}.hdf5"), str(tmp_path / f"s_iad0_cve_{N}.hdf5")}


def test_the_memory_precheck_counts_both_stars() -> None:
    # ``particles`` is per star: the driver's pre-check must size the whole binary
    from pysph_iad.run.edges import particle_number
    cfg = load_config(shipped_namelist("wd_merger.nml"), {"wd_merger": {"particles": 1234}})
    assert particle_number(cfg) == 2468
