"""The polytrope scene (the paper's section 3.2): the model star's hydrostatic balance as the
SPH + octree forces see it, the non-radial relaxation, the relaxed-star snapshot as a one-key
input, a short free evolution (energy, momentum, boundness), a bit-exact restart of a
self-gravitating run, the barotropic EOS, and the Table 2 command end to end."""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from pysph_iad.core.errors import ConfigError
from pysph_iad.io.diagnostics import read_diagnostics, read_series
from pysph_iad.io.snapshot import read_snapshot
from pysph_iad.run.driver import run
from pysph_iad.scenes import polytrope as pt
from pysph_iad.scenes.loader import config_from_text, load_config
from pysph_iad.timestepping.integrator import kdk_step
from pysph_iad.timestepping.step import Step

ROOT = Path(__file__).resolve().parents[1]
N15 = ROOT / "inputs" / "polytrope_n1.5.nml"
N25 = ROOT / "inputs" / "polytrope_n2.5.nml"


def small(path: Path = N15, preset: str = "paper", **scene) -> "pt.Config":
    """The shipped namelist at 1000 particles (``scene``: more &polytrope keys); &sph preset
    'paper' (the summation density these tests were measured with) unless ``preset`` says."""
    over = {"particles": 1000} | scene
    return load_config(path, {"polytrope": over, "sph": {"preset": preset},
                              "output": {"plots": False, "progress_every": 10000}})


def radial_acceleration_vs_gravity(cfg) -> tuple[float, float]:
    """(mean, rms) over the inner 70% in radius of a_r / g_model(r), for the unrelaxed star."""
    star = pt.model(cfg)
    st = pt.place(cfg, star)
    Step.from_config(cfg).compute(st)
    r = np.linalg.norm(st.pos, axis=1)
    inner = (r > 0) & (r < 0.7 * star.radius)
    ratio = np.einsum("ij,ij->i", st.acc, st.pos)[inner] / r[inner] / star.gravity(r[inner])
    return float(np.mean(ratio)), float(np.sqrt(np.mean(ratio**2)))


@pytest.mark.parametrize("path", [N15, N25])
def test_model_star_is_in_hydrostatic_balance(path: Path) -> None:
    # Stretched lattice: near noise-free, so the SPH pressure force (u from the Lane-Emden
    # model) must cancel the octree gravity: measured mean residual 3% (n = 1.5), 5% (2.5) of g
    cfg = small(path, placement="stretched", particles=2000, relax="none")
    mean, rms = radial_acceleration_vs_gravity(cfg)
    assert abs(mean) < 0.08 and rms < 0.35
    # random sampling (the paper's start) is far noisier: what the relaxation is for
    mean_r, rms_r = radial_acceleration_vs_gravity(small(path, particles=2000, relax="none"))
    assert rms_r > 5 * rms


def layer_balance(scheme: str, lo: float, hi: float) -> float:
    """Mean a_r / g_model over the mass-fraction layer (lo, hi] of the unrelaxed stretched
    n = 5/2 star (5000 particles) with ``scheme``: > 0 pressure short of gravity, < 0 in excess."""
    cfg = load_config(N25, {"polytrope": {"particles": 5000, "placement": "stretched",
                                          "relax": "none"},
                            "sph": {"scheme": scheme, "preset": "paper"}})
    star = pt.model(cfg)
    st = pt.place(cfg, star)
    Step.from_config(cfg).compute(st)
    r = np.linalg.norm(st.pos, axis=1)
    q = star.enclosed_mass(r) / star.mass
    m = (q > lo) & (q <= hi) & (r > 0)
    return float(np.mean(np.einsum("ij,ij->i", st.acc[m], st.pos[m]) / r[m] / star.gravity(r[m])))


def test_tensor_iad0_overestimates_the_pressure_gradient_below_the_surface() -> None:
    # the paper's section 2.3 (tau underfilled near the edge): measured in the layers at mass
    # fraction 0.7-0.9 and 0.9-0.97, iad0 -0.14 and -0.42 (pressure force above gravity),
    # std -0.01 and +0.05; why the n = 5/2 star inflates with iad0 (README). One bound per
    # scheme and layer (the old chained form's -0.25 < -0.05 link compared two constants):
    # outer layer: iad0's excess beyond 25% (measured 42%), std's under 5% (measured a 5%
    # shortfall, 0.10 from the bound); inner layer: the schemes either side of -0.08 (iad0
    # -0.137 is 0.06 beyond it, std -0.009 is 0.07 inside it)
    assert layer_balance("iad0", 0.9, 0.97) < -0.25
    assert layer_balance("std", 0.9, 0.97) > -0.05
    assert layer_balance("iad0", 0.7, 0.9) < -0.08
    assert layer_balance("std", 0.7, 0.9) > -0.08


def test_measurement_of_a_stretched_star_is_close_to_the_model() -> None:
    cfg = small(placement="stretched", particles=2000, relax="none")
    st = pt.place(cfg, pt.model(cfg))
    Step.from_config(cfg).compute(st)
    m = pt.measure(cfg, st)
    assert abs(m["drho_c"]) < 0.04 and abs(m["dr_s"]) < 0.03   # measured -0.020, -0.017
    # the reference is the model averaged like the particles: below rho_c (the innermost 1%
    # of the mass, at N = 2000), by less than 5%
    assert 0.95 * pt.model(cfg).rho_c < m["rho_c_model"] < pt.model(cfg).rho_c


def test_relaxation_keeps_radii_and_writes_a_loadable_star(tmp_path: Path) -> None:
    cfg = small(relax="tangential", relax_max_steps=60)
    before = pt.place(cfg, pt.model(cfg))
    state = pt.setup(cfg, tmp_path)
    r0 = np.linalg.norm(before.pos - pt.centre_of_mass(before), axis=1)
    r1 = np.linalg.norm(state.pos - pt.centre_of_mass(before), axis=1)
    assert np.max(np.abs(r1 - r0)) < 1e-9 * cfg.scene.radius     # non-radial: radii exact
    assert np.max(np.abs(state.pos - before.pos)) > 1e-3 * cfg.scene.radius  # but it moved
    assert not state.vel.any()
    snap = tmp_path / pt.RELAXED_NAME
    loaded, meta = read_snapshot(snap)
    assert meta.meta["PolytropeIndex"] == 1.5 and meta.meta["RelaxedWith"] == "iad0"
    assert 0 < meta.meta["RelaxSteps"] <= 60
    assert meta.meta["RelaxResidual"] < meta.meta["RelaxResidualStart"]
    # one namelist key starts another run from it, skipping placement and relaxation
    cfg2 = small(relax="tangential", relaxed_star=str(snap))
    again = pt.setup(cfg2, tmp_path / "other")
    assert np.array_equal(again.pos, state.pos) and np.array_equal(again.u, state.u)
    assert not (tmp_path / "other").exists()
    # ...but refuses a star that is not the namelist's
    with pytest.raises(ConfigError, match=r"&polytrope relaxed_star: .* StarMass_Msun"):
        pt.setup(small(relaxed_star=str(snap), mass=0.7))


def test_relaxation_lowers_the_tangential_force() -> None:
    cfg = small(relax="tangential")
    st = pt.place(cfg, pt.model(cfg))
    res = pt.relax(st, pt._step_accelerations(Step.from_config(cfg)), mode="tangential",
                   tol=0.02, max_steps=200)
    assert res.converged and res.history[-1] < 0.1 * res.history[0]


def test_free_relaxation_settles_the_star_into_its_sph_equilibrium() -> None:
    cfg = small(relax="tangential_free", relax_max_steps=150, relax_free_tol=1e-9)
    star = pt.model(cfg)
    st, info = pt.relax_star(cfg, pt.place(cfg, star), log=lambda *_: None)
    assert info["RelaxSteps"] > 0 and info["RelaxFreeSteps"] == 150
    assert info["RelaxFreeResidual"] < 0.2 * info["RelaxFreeResidualStart"]
    # each particle on its model adiabat (gamma = 1 + 1/n: one adiabat, P = K rho^gamma)
    gam = cfg.eos.gamma
    np.testing.assert_allclose(st.u, star.K * st.rho ** (gam - 1) / (gam - 1), rtol=1e-6)
    Step.from_config(cfg).compute(st)
    free = pt.measure(cfg, st)
    tangential, _ = pt.relax_star(small(relax="tangential", relax_max_steps=60), pt.place(cfg, star),
                                  log=lambda *_: None)
    Step.from_config(cfg).compute(tangential)
    assert abs(free["drho_c"]) < abs(pt.measure(cfg, tangential)["drho_c"])


def test_star_needs_gravity_an_open_box_and_its_own_K() -> None:
    # the scene's cross_check: raised by the loader, before any set-up
    text = N15.read_text()
    with pytest.raises(ConfigError, match=r"^s.nml: &gravity enabled: a star is held together"):
        config_from_text(text.replace("enabled = .true.", "enabled = .false."), "s.nml")
    bad_k = text.replace("kind = 'ideal'", "kind = 'polytrope', k_polytrope = 1e12")
    with pytest.raises(ConfigError, match=r"^s.nml: &eos k_polytrope: 1e\+12 is not the star's polytropic constant"):
        config_from_text(bad_k, "s.nml")
    both = text.replace("enabled = .true.", "enabled = .false.").replace("ndim = 3", "ndim = 2")
    with pytest.raises(ConfigError) as err:
        config_from_text(both, "s.nml")
    assert [(p.group, p.key) for p in err.value.problems] == [("domain", "ndim"), ("gravity", "enabled")]
    # a config that did not come through the loader is checked by the set-up
    ok = config_from_text(text, "s.nml")
    with pytest.raises(ConfigError, match=r"&gravity enabled: a star is held together"):
        pt.setup(dataclasses.replace(ok, gravity=dataclasses.replace(ok.gravity, enabled=False)))
    with pytest.raises(ConfigError, match=r"&eos k_polytrope: must be > 0 when kind = 'polytrope'"):
        config_from_text(text.replace("kind = 'ideal'", "kind = 'polytrope'"), "s.nml")


def test_free_evolution_conserves_energy_and_stays_bound(tmp_path: Path) -> None:
    cfg = load_config(N15, {"polytrope": {"particles": 1200, "relax_max_steps": 100},
                            "run": {"t_end": 2.0},
                            "output": {"plots": False, "dt_snap": 1.0, "progress_every": 10000}})
    res = run(cfg, output_dir=tmp_path, quiet=True)
    d = read_diagnostics(tmp_path / "diagnostics.csv")
    e0 = d["e_tot"][0]
    assert e0 < 0                                            # bound
    assert np.max(np.abs(d["e_tot"] - e0)) / abs(e0) < 1e-3   # over ~0.3 periods
    s = read_series(tmp_path / "scene_diagnostics.csv")
    assert s["step"].size == d["step"].size
    rep = json.loads((tmp_path / "polytrope_report.json").read_text())
    assert rep["de_e0"] < 1e-3 and abs(rep["dr_s"]) < 0.15 and abs(rep["drho_c"]) < 0.3
    assert rep["momentum_drift"] < 1e-4      # the octree is not momentum-conserving: reported
    assert rep["relax_steps"] > 0
    assert (tmp_path / pt.RELAXED_NAME).is_file()


def test_self_gravitating_run_restarts_bit_exactly(tmp_path: Path) -> None:
    over = {"polytrope": {"particles": 600, "relax_max_steps": 10}, "run": {"t_end": 1e3},
            "output": {"plots": False, "dt_snap": 1e3, "progress_every": 10000}}
    cfg = load_config(N15, over)
    full = run(cfg, output_dir=tmp_path / "full", quiet=True, threads=2, max_steps=8)
    first = run(cfg, output_dir=tmp_path / "part", quiet=True, threads=2, max_steps=4)
    again = run(cfg, output_dir=tmp_path / "part", quiet=True, threads=2, max_steps=4,
                restart=first.snapshots[-1])
    a, b = full.state, again.state
    assert a.step == b.step == 8
    for name in ("pos", "vel", "u", "h", "rho", "acc", "phi"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    sa = read_series(tmp_path / "full" / "scene_diagnostics.csv")
    sb = read_series(tmp_path / "part" / "scene_diagnostics.csv")
    assert np.array_equal(sa["step"], sb["step"]) and np.array_equal(sa["rho_c"], sb["rho_c"])


@pytest.mark.parametrize("preset", ["paper", "continuity_ve"])
def test_barotropic_eos_keeps_u_on_the_adiabat(preset) -> None:
    """(With the integrated density too: the closing kick's rho gets its u, P and c.)"""
    cfg0 = small(particles=800, relax="none")
    k = pt.model(cfg0).K
    cfg = load_config(N15, {"polytrope": {"particles": 800, "relax": "none"},
                            "sph": {"preset": preset},
                            "eos": {"kind": "polytrope", "k_polytrope": k}, "output": {"plots": False}})
    st = pt.place(cfg, pt.model(cfg))
    solver = Step.from_config(cfg)
    rep = solver.compute(st)
    gam = cfg.eos.gamma
    for _ in range(3):
        st, rep = kdk_step(st, solver, rep.dt)
    np.testing.assert_allclose(st.pressure, k * st.rho**gam, rtol=1e-12)
    np.testing.assert_allclose(st.u, k * st.rho ** (gam - 1) / (gam - 1), rtol=1e-12)
    assert not st.dudt.any()


def test_study_writes_table2_and_figures(tmp_path: Path) -> None:
    from pysph_iad.studies.polytrope import study

    out = study(tmp_path, stars=(1.5,), schemes=("iad0", "std", "iad0_vector"), particles=400,
                quick=True, fraction=0.01, relax="tangential", log=lambda *_: None)
    names = {p.name for p in out["files"]}
    assert {"polytrope_table2.md", "polytrope_table2.csv", "polytrope_fig7.png",
            "polytrope_fig8.png", "polytrope_fig9.png"} <= names
    md = (tmp_path / "polytrope_table2.md").read_text()
    for model in ("E1", "E2", "E3"):
        assert f"| {model} |" in md
    assert "| 0.001 |" in md                     # the paper's E1 central-density error beside
    rows = json.loads((tmp_path / "polytrope_table2.json").read_text())
    assert all(np.isfinite(r["drho_c"]) and r["de_e0"] < 1e-2 for r in rows)
    # --reuse: nothing re-run, same table
    again = study(tmp_path, stars=(1.5,), schemes=("iad0",), particles=400, quick=True,
                  reuse=True, fraction=0.01, relax="tangential", log=lambda *_: None)
    assert again["results"][0]["reused"]


def test_initial_volume_estimator_is_set_by_the_relaxed_star(tmp_path: Path) -> None:
    """``volume_estimator = 'initial_volume_power'``: X follows the volumes through the
    relaxation (the relaxed star is volume_power's, bit for bit) and is frozen at the X of
    the relaxed star's last evaluation, not at the random placement's: the first free
    evaluation keeps it and finds the relaxation's own density; relaxed_star.hdf5 carries it."""
    def cfg_of(estimator: str):
        return load_config(N25, {
            "polytrope": {"particles": 600, "relax_tol": 1.0, "relax_free_tol": 1.0},
            "sph": {"scheme": "std", "volume": "generalised", "volume_weights": "crossed",
                    "volume_estimator": estimator},
            "output": {"plots": False, "progress_every": 10000}})
    cfg = cfg_of("initial_volume_power")
    placed = pt.place(cfg, pt.model(cfg))
    first = placed.copy()                      # what the placement's first evaluation sets
    Step.from_config(cfg).compute(first)
    quiet = lambda *_: None                                       # noqa: E731
    st, info = pt.relax_star(cfg, placed.copy(), log=quiet)
    follow, _ = pt.relax_star(cfg_of("volume_power"), placed.copy(), log=quiet)
    assert info["RelaxSteps"] == info["RelaxFreeSteps"] == 5      # converged at the 6th: the
    assert np.array_equal(st.pos, follow.pos)                      # last evaluation's positions
    assert np.array_equal(st.volume, follow.volume)
    by_id = lambda s, a: a[np.argsort(s.ids)]                      # noqa: E731
    x = by_id(st, st.volume_x)
    assert np.all(x > 0)
    moved = np.abs(np.log(x / by_id(first, first.volume_x)))
    assert np.median(moved) > 1e-3            # not the placement's X any more
    free = st.copy()
    Step.from_config(cfg).compute(free)       # the first free evaluation: X kept...
    assert np.array_equal(by_id(free, free.volume_x), x)
    # ...and the relaxed equilibrium's density (the relaxation's last evaluation, same X)
    np.testing.assert_allclose(by_id(free, free.rho), by_id(st, st.rho), rtol=1e-6)
    # the relaxed-star file carries X to a later run
    pt.setup(cfg, tmp_path)
    again = pt.setup(dataclasses.replace(cfg, scene=dataclasses.replace(
        cfg.scene, relaxed_star=str(tmp_path / pt.RELAXED_NAME))))
    assert np.array_equal(by_id(again, again.volume_x), x)
