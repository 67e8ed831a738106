"""Generalised volume elements (``&sph volume = 'generalised'``): V_a = X_a/k_a, k_a = sum_b
X_b W_ab(h_a), rho_a = m_a/V_a, composed with every gradient scheme.

What is proved here: one force evaluation conserves linear momentum and the total energy rate
to round-off for every scheme and every pair weighting; X = m reproduces standard SPH; the
volumes fill the box better than m/rho does (sum V against the box, and the local partition
of unity sum_b V_b W_ab); a restart is bit-exact with the kept ``volume`` field; a run's
energy error stays at the integrator's level; the 16^3 Sedov blast keeps the hot centre's
entropy with the tensor IAD0 (where standard volumes drain it).
"""
from __future__ import annotations

import numpy as np
import pytest
from helpers import clustered_state, lattice_state, omp_threads, solver
from sedov_runs import sedov_run
from test_conservation import rates
from test_restart import THREADS, K, restart_matches

from pysph_iad.io.diagnostics import read_diagnostics
from pysph_iad.io.snapshot import read_snapshot
from pysph_iad.run.driver import run
from pysph_iad.scenes.loader import config_from_text
from pysph_iad.timestepping.step import VolumeElements

SCHEMES = ["std", "iad0", "iad0_vector", "hybrid"]
GEN = {"volume": "generalised"}


def gen_solver(ndim, scheme, periodic=True, nb=100.0, **sph):
    return solver(ndim, scheme=scheme, periodic=periodic, nb=nb, sph={**GEN, **sph})


def evaluate(state, step, times: int = 1):
    """``times`` force evaluations of the same positions (X then follows the last volumes)."""
    for _ in range(times):
        step.compute(state)
    return state


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("case", ["lattice3d", "clustered3d", "lattice2d"])
@pytest.mark.parametrize("weights", ["atwood", "crossed", "uncrossed"])
def test_generalised_force_evaluation_conserves(scheme, case, weights) -> None:
    if case == "lattice3d":
        state, s = lattice_state(3, 12, jitter=0.4, seed=21, vel_scale=0.5), gen_solver(3, scheme, volume_weights=weights)
    elif case == "lattice2d":
        state, s = (lattice_state(2, 36, jitter=0.4, seed=22, nb=40, vel_scale=0.5),
                    gen_solver(2, scheme, nb=40, volume_weights=weights))
    else:   # a density contrast of 1e4: every Atwood regime (uncrossed, ramp, crossed) occurs
        state, s = clustered_state(3000, seed=23), gen_solver(3, scheme, periodic=False, nb=60,
                                                              volume_weights=weights)
    evaluate(state, s, 2)
    assert np.all(state.volume > 0) and np.all(np.isfinite(state.acc))
    dp, _, de = rates(state)
    assert dp < 1e-13                       # linear momentum: round-off
    assert de < 1e-13                       # sum m (v.a + du/dt): round-off


def test_clustered_set_exercises_every_weight_regime() -> None:
    """The conservation test's clustered set does hold pairs below, inside and above the
    Atwood ramp (else the ramp's exponent would go untested)."""
    state, s = clustered_state(3000, seed=23), gen_solver(3, "iad0", periodic=False, nb=60)
    evaluate(state, s, 2)
    srch = s.search
    a = np.repeat(np.arange(state.n), srch.nnb)
    b = np.concatenate([srch.neighbours(i) for i in range(state.n)])
    at = np.abs(state.rho[a] - state.rho[b]) / (state.rho[a] + state.rho[b])
    assert (at < 0.1).sum() > 0 and ((at >= 0.1) & (at <= 0.2)).sum() > 0 and (at > 0.2).sum() > 0


@pytest.mark.parametrize("scheme", SCHEMES)
def test_mass_estimator_is_standard_sph(scheme) -> None:
    """X = m: k = rho, the h solve, Omega and tau are the standard ones, and the crossed weight
    X_a X_b is m_a m_b, i.e. the standard momentum and energy equations, also with unequal
    masses; with equal masses the uncrossed weight X_a^2 is too (the Atwood default)."""
    rng = np.random.default_rng(5)
    for weights, unequal in (("crossed", True), ("atwood", False)):
        ref = lattice_state(3, 12, jitter=0.3, seed=31, vel_scale=0.5)
        if unequal:
            ref.mass[:] *= 1.0 + 0.5 * rng.random(ref.n)
        gen = ref.copy()
        solver(3, scheme=scheme).compute(ref)
        gen_solver(3, scheme, volume_estimator="mass", volume_weights=weights).compute(gen)
        for name in ("rho", "h", "omega"):
            assert np.array_equal(getattr(gen, name), getattr(ref, name)), name
        scale = np.abs(ref.acc).max()
        assert np.abs(gen.acc - ref.acc).max() < 1e-12 * scale
        assert np.abs(gen.dudt - ref.dudt).max() < 1e-12 * np.abs(ref.dudt).max()


def partition_of_unity(state, step) -> float:
    """rms over particles of sum_b V_b W_ab(h_a) - 1 (self included), V = m/rho."""
    s, kern = step.search, step.kernel
    vol = state.mass / state.rho
    total = vol * kern.interpolate(np.zeros(state.n))[0] / state.h ** 3
    for a in range(state.n):
        nb = s.neighbours(a)
        dx = state.pos[nb] - state.pos[a]
        dx -= np.round(dx)                                   # periodic unit box
        v = np.linalg.norm(dx, axis=1) / state.h[a]
        w = kern.interpolate(v)[0] / state.h[a] ** 3
        total[a] += np.sum(vol[nb] * w)
    return float(np.sqrt(np.mean((total - 1.0) ** 2)))


@pytest.mark.parametrize("jitter", [0.0, 0.3])
def test_volumes_fill_the_box(jitter) -> None:
    """The volumes add up to the box (volume 1) and partition unity locally (sum_b V_b W_ab =
    1). On the uniform lattice both volume choices are the same (X and m are uniform) and
    exact but for the kernel's normalisation on the lattice (1e-4). On the lattice perturbed
    by 0.3 spacings m/rho misses the box by 3.1% and unity by 4.9% rms; V = X/k with X the
    last volumes (p = 1) improves on both with every evaluation (measured after three: 2.0%
    and 2.8%): the estimator renormalises the kernel sum by the particles' own volumes."""
    out = {}
    for volume in ("standard", "generalised"):
        state = lattice_state(3, 12, jitter=jitter, seed=41)
        step = solver(3, "iad0", sph={"volume": volume, "volume_exponent": 1.0})
        evaluate(state, step, 3)
        out[volume] = (abs(np.sum(state.mass / state.rho) - 1.0), partition_of_unity(state, step))
    (sum_std, pu_std), (sum_gen, pu_gen) = out["standard"], out["generalised"]
    if jitter == 0.0:
        assert sum_gen < 2e-4 and abs(sum_gen - sum_std) < 1e-12
        assert pu_gen < 1e-12 and pu_std < 1e-12
    else:
        assert sum_gen < 0.75 * sum_std, out
        assert pu_gen < 0.7 * pu_std, out


def test_first_evaluation_starts_from_a_standard_pass() -> None:
    """A new state has no previous volume: X = (m/rho_std)^p with the standard density at the
    standard h; a second evaluation of the same positions takes X from the first one's volumes."""
    p = 0.7
    state = lattice_state(3, 10, jitter=0.3, seed=51)
    ref = state.copy()
    solver(3, "iad0").compute(ref)
    step = gen_solver(3, "iad0", volume_exponent=p)
    step.compute(state)
    assert np.allclose(step.xv, (ref.mass / ref.rho) ** p, rtol=1e-12)
    v1 = dict(zip(state.ids.tolist(), state.volume.tolist()))
    step.compute(state)
    assert np.array_equal(step.xv, np.array([v1[i] for i in state.ids.tolist()]) ** p)


def test_sph_volume_estimator_has_no_memory() -> None:
    """``sph_volume_power``: X = (m/rho_std)^p with the standard summation density of the
    same positions (solved first), so an evaluation does not depend on the last one's
    volumes: evaluating the same positions again gives the same X and rho but for the h
    solve's tolerance (its Newton iteration starts from the last h; measured 2e-6), where
    with ``volume_power`` X follows the first evaluation's volumes (measured: rho moves by
    ~1e-2 on this jittered lattice)."""
    p = 0.7

    def twice(**keys):
        state = lattice_state(3, 10, jitter=0.3, seed=51, vel_scale=0.5)
        step = gen_solver(3, "iad0", volume_exponent=p, **keys)
        step.compute(state)
        first = dict(zip(state.ids.tolist(), zip(step.xv.tolist(), state.rho.tolist())))
        step.compute(state)
        x0 = np.array([first[i][0] for i in state.ids.tolist()])
        rho0 = np.array([first[i][1] for i in state.ids.tolist()])
        return step, state, np.abs(step.xv / x0 - 1).max(), np.abs(state.rho / rho0 - 1).max()

    step, state, dx, drho = twice(volume_estimator="sph_volume_power")
    ref = lattice_state(3, 10, jitter=0.3, seed=51)
    solver(3, "iad0").compute(ref)
    std = dict(zip(ref.ids.tolist(), (ref.mass / ref.rho).tolist()))
    assert np.allclose(step.xv, np.array([std[i] for i in state.ids.tolist()]) ** p, rtol=1e-4)
    assert dx < 1e-4 and drho < 1e-4
    _, _, dx_prev, drho_prev = twice()
    assert dx_prev > 1e-3 and drho_prev > 1e-3


@pytest.mark.parametrize("estimator", ["sph_volume_power", "initial_volume_power"])
@pytest.mark.parametrize("scheme", SCHEMES)
def test_other_estimators_conserve(scheme, estimator) -> None:
    """The force evaluation with X from this evaluation's standard volumes, or with X fixed
    at the first evaluation's, conserves linear momentum and the energy rate to round-off (a
    density contrast of 1e4: every weight regime)."""
    state = clustered_state(3000, seed=23)
    s = gen_solver(3, scheme, periodic=False, nb=60, volume_estimator=estimator)
    evaluate(state, s, 1)
    assert np.all(state.volume > 0) and np.all(np.isfinite(state.acc))
    dp, _, de = rates(state)
    assert dp < 1e-13
    assert de < 1e-13


def test_initial_estimator_is_a_particle_constant() -> None:
    """``initial_volume_power``: X = (m/rho_std)^p of the first evaluation (the standard pass
    a new state starts with), then carried by the particle (field ``volume_x``) unchanged
    while it moves; the volumes V = X/k still follow the positions."""
    p = 0.7
    state = lattice_state(3, 10, jitter=0.3, seed=52, vel_scale=0.5)
    ref = state.copy()
    solver(3, "iad0").compute(ref)
    step = gen_solver(3, "iad0", volume_exponent=p, volume_estimator="initial_volume_power")
    step.compute(state)
    std = dict(zip(ref.ids.tolist(), (ref.mass / ref.rho).tolist()))
    assert np.allclose(state.volume_x, np.array([std[i] for i in state.ids.tolist()]) ** p, rtol=1e-12)
    x0 = dict(zip(state.ids.tolist(), state.volume_x.tolist()))
    v0 = dict(zip(state.ids.tolist(), state.volume.tolist()))
    state.pos[:] += 0.02 * state.vel
    step.compute(state)
    assert np.array_equal(state.volume_x, np.array([x0[i] for i in state.ids.tolist()]))
    assert np.array_equal(step.xv, state.volume_x)
    assert not np.allclose(state.volume, np.array([v0[i] for i in state.ids.tolist()]), rtol=1e-6)


def _entropy_change(sph: dict, steps: int = 20) -> float:
    """max |d ln(P/rho^gamma)| of 20 steps of a jittered periodic lattice in motion, no
    viscosity, std gradients, a short step (courant 0.05: the leapfrog's part small)."""
    from pysph_iad.timestepping.integrator import kdk_step
    st = lattice_state(3, 10, jitter=0.3, seed=8, vel_scale=0.05)
    st.u[:] = 1.0
    step = solver(3, "std", sph=sph, viscosity={"alpha": 0.0, "beta": 0.0}, timestep={"courant": 0.05})
    rep = step.compute(st)
    gam = step.eos.gamma
    a0 = dict(zip(st.ids.tolist(), np.log(st.pressure / st.rho ** gam).tolist()))
    for _ in range(steps):
        st, rep = kdk_step(st, step, rep.dt)
    a = np.log(st.pressure / st.rho ** gam)
    return float(np.abs(a - np.array([a0[i] for i in st.ids.tolist()])).max())


def test_initial_estimator_with_crossed_weights_is_adiabatic() -> None:
    """With X a particle constant, crossed weights and kernel gradients the generalised
    equations are those of a fixed Lagrangian: every particle keeps its entropy to the
    leapfrog's level, as standard SPH does (measured max |d ln A| 1.19e-3 against 1.18e-3),
    where an estimator that follows the volumes changes it at fixed u (measured 0.10 with
    ``volume_power`` and ``sph_volume_power``): the entropy noise that sorts the n = 5/2 star
    (README, generalised volume elements)."""
    gen = {"volume": "generalised", "volume_weights": "crossed"}
    standard = _entropy_change({})
    initial = _entropy_change({**gen, "volume_estimator": "initial_volume_power"})
    following = _entropy_change(gen)
    assert initial < 1.2 * standard
    assert following > 20 * initial


def test_generalised_force_evaluation_is_independent_of_thread_count() -> None:
    res = []
    for nthreads in (1, 2):
        state = clustered_state(3000, seed=61)
        with omp_threads(nthreads):
            evaluate(state, gen_solver(3, "iad0", periodic=False, nb=60), 2)
        res.append(state)
    for name in ("rho", "h", "omega", "volume", "acc", "dudt"):
        assert np.array_equal(getattr(res[0], name), getattr(res[1], name)), name


def test_volume_keys_are_validated() -> None:
    from pysph_iad.core.errors import ConfigError
    with pytest.raises(ConfigError, match="volume_exponent"):
        config_from_text("&run scene='sedov' t_end=1 / &sph volume='generalised' volume_exponent=1.5 /")
    with pytest.raises(ConfigError, match="atwood_max"):
        config_from_text("&run scene='sedov' t_end=1 / &sph preset='paper' volume='generalised' "
                         "atwood_min=0.3 atwood_max=0.2 /")
    with pytest.raises(ValueError):
        VolumeElements(estimator="density")


NML = """&run scene='sedov' t_end=0.1 /
&sph nb=50 scheme='{scheme}' preset='paper' volume='generalised' /
&output dt_snap=0.001 plots=.false. progress_every=1000 /
&sedov nside=12 /
"""


@pytest.mark.parametrize("estimator", ["volume_power", "initial_volume_power"])
def test_restart_is_bit_exact_with_generalised_volumes(tmp_path, estimator) -> None:
    cfg = config_from_text(NML.format(scheme="iad0").replace(
        "volume='generalised'", f"volume='generalised' volume_estimator='{estimator}'"))
    full, start, res = restart_matches(cfg, tmp_path)
    assert np.all(start.volume > 0)
    assert np.array_equal(full.state.volume, res.state.volume)
    if estimator == "initial_volume_power":
        assert np.all(start.volume_x > 0)
        assert np.array_equal(full.state.volume_x, res.state.volume_x)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_energy_error_is_the_integrators(tmp_path, scheme) -> None:
    """30 steps of a 12^3 blast: |dE|/E0 with generalised volumes stays at the level of the
    standard run's (the leapfrog's error; the semi-discrete rates conserve exactly)."""
    drift = {}
    for volume in ("standard", "generalised"):
        text = NML.format(scheme=scheme).replace("volume='generalised'", f"volume='{volume}'")
        out = tmp_path / volume
        run(config_from_text(text), output_dir=out, threads=THREADS, quiet=True, max_steps=K)
        e = read_diagnostics(out / "diagnostics.csv")["e_tot"]
        drift[volume] = float(np.max(np.abs(e - e[0])) / abs(e[0]))
    assert drift["generalised"] < 1e-3
    assert drift["generalised"] < 3 * drift["standard"], drift


def test_sedov_16_iad0_keeps_the_hot_centre() -> None:
    """The issue's criterion at 16^3 (its target is stated at full size): with generalised
    volumes the tensor IAD0's hot centre keeps its entropy (median P/rho^gamma of the 20
    initially hottest particles at t = 0.1 >= 0.9 of its start; measured 1.70, the viscous
    heating of the first steps), where standard volumes drain it (measured 0.83), and the L1
    error falls (measured 0.089 against 0.109)."""
    from pysph_iad.scenes.sedov.blast import hot_centre_entropy, measure
    out = {}
    for volume in ("standard", "generalised"):
        cfg, odir, res = sedov_run(16, "iad0", volume=volume)
        start = read_snapshot(odir / "snapshot_0000.hdf5")[0]
        out[volume] = (hot_centre_entropy(start, res.state, cfg.eos.gamma)["entropy_hot_ratio"],
                       measure(cfg, res.state)["l1_density"])
    (ent_std, l1_std), (ent_gen, l1_gen) = out["standard"], out["generalised"]
    assert ent_std < 0.9 <= ent_gen
    assert l1_gen < l1_std


def test_star_relaxation_carries_the_volumes() -> None:
    """The polytrope's relaxation evaluates copies of the star: the volumes each evaluation
    computes come back with the other fields, so the next one takes X from them (a star of
    1000 particles, tangential relaxation, generalised volumes)."""
    from pathlib import Path

    from pysph_iad.scenes import polytrope as pt
    from pysph_iad.scenes.loader import load_config
    from pysph_iad.timestepping.step import Step

    root = Path(__file__).resolve().parents[1]
    cfg = load_config(root / "inputs" / "polytrope_n1.5.nml",
                      {"polytrope": {"particles": 1000, "relax": "tangential"},
                       "sph": {"volume": "generalised"}, "output": {"plots": False}})
    st = pt.place(cfg, pt.model(cfg))
    res = pt.relax(st, pt._step_accelerations(Step.from_config(cfg)), mode="tangential",
                   tol=0.02, max_steps=200)
    assert res.converged and res.history[-1] < 0.1 * res.history[0]
    out = res.state
    assert np.all(out.volume > 0)
    assert np.allclose(out.volume, out.mass / out.rho, rtol=1e-12)
