"""Continuity density (``&sph density = 'continuity'``): rho integrated with the scheme's own
rate drho_a/dt = rho_a sum_b (m_b/rho_b) v_ab . G_a, the pressure terms paired as
m_b (P_a G_a + P_b G_b)/(rho_a rho_b), so that du_a/dt = (P_a/rho_a^2) drho_a/dt.

What is proved here: a force evaluation on the integrated rho conserves linear momentum and
the energy rate to round-off for every scheme; the energy equation is the density's adiabatic
rate particle by particle; integrated in time the tensor IAD0 keeps every particle's entropy to
the leapfrog's level (where with the summation density the IAD divergence is not the density's
rate and the entropy drifts: README "Continuity density"); the set-up and relaxation
evaluations start it from the summation density; a restart is bit-exact; a run's energy error
is the integrator's; the 16^3 Sedov blast keeps the hot centre and lowers IAD0's L1; a bad
integrated rho fails loudly; the keys are validated; with self-gravity the softening's
dependence on the integrated rho is conserved exactly (the gravity term's continuity form).
"""
from __future__ import annotations

import numpy as np
import pytest
from helpers import clustered_state, lattice_state, omp_threads, solver
from sedov_runs import sedov_run
from test_conservation import rates
from test_restart import THREADS, K, restart_matches

from pysph_iad.core.errors import ConfigError, RuntimeFailure
from pysph_iad.io.diagnostics import read_diagnostics
from pysph_iad.io.snapshot import read_snapshot
from pysph_iad.run.driver import run
from pysph_iad.scenes.loader import config_from_text
from pysph_iad.timestepping.integrator import kdk_step

SCHEMES = ["std", "iad0", "iad0_vector", "hybrid"]
CONT = {"density": "continuity"}
INVISCID = {"alpha": 0.0, "beta": 0.0}


def by_id(state, name: str) -> np.ndarray:
    """A field in particle-id order (evaluations put the state in tree order)."""
    return getattr(state, name)[np.argsort(state.ids, kind="stable")]


def integrated(state, step):
    """The state as the integrator hands it to an evaluation: a summation evaluation first (a
    set-up's), then one on that rho, perturbed by 5% per particle (an integrated rho is not the
    summation), with predicted values."""
    step.compute(state)
    rng = np.random.default_rng(3)
    state.rho[:] *= 1.0 + 0.05 * rng.uniform(-1.0, 1.0, state.n)
    state.vel_pred[:] = state.vel
    state.u_pred[:] = state.u
    return step.compute(state, predicted=True)


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("case", ["lattice3d", "clustered3d", "lattice2d"])
def test_continuity_force_evaluation_conserves(scheme, case) -> None:
    if case == "lattice3d":
        state, s = lattice_state(3, 12, jitter=0.4, seed=21, vel_scale=0.5), solver(3, scheme, sph=CONT)
    elif case == "lattice2d":
        state, s = (lattice_state(2, 36, jitter=0.4, seed=22, nb=40, vel_scale=0.5),
                    solver(2, scheme, nb=40, sph=CONT))
    else:
        state, s = clustered_state(3000, seed=23), solver(3, scheme, periodic=False, nb=60, sph=CONT)
    integrated(state, s)
    assert np.all(state.omega == 1.0) and np.all(np.isfinite(state.acc))
    dp, _, de = rates(state)
    assert dp < 1e-13                       # linear momentum: round-off
    assert de < 1e-13                       # sum m (v.a + du/dt): round-off


@pytest.mark.parametrize("scheme", SCHEMES)
def test_energy_equation_is_the_densitys_adiabatic_rate(scheme) -> None:
    """Viscosity off: du_a/dt = (P_a/rho_a^2) drho_a/dt for every particle, to round-off, and
    drho/dt is rho_a times the scheme's divergence with the volumes m_b/rho_b: for a linear
    velocity field v = A x the tensor IAD0's (linear-exact) divergence is tr A everywhere (the
    hybrid's vector particles and the others are not linear-exact)."""
    state = lattice_state(3, 16, jitter=0.3, seed=5, nb=60)
    grad = np.array([[0.3, 0.1, 0.0], [-0.2, 0.5, 0.1], [0.0, 0.2, -0.4]])
    state.vel[:] = state.pos @ grad.T
    s = solver(3, scheme, periodic=False, nb=60, sph=CONT, viscosity=INVISCID)
    integrated(state, s)
    ad = state.pressure / state.rho ** 2 * state.drhodt
    assert np.allclose(state.dudt, ad, rtol=1e-12, atol=1e-14 * np.abs(ad).max())
    if scheme == "iad0":
        inner = np.all(np.abs(state.pos) < 0.5 - 2.5 * np.median(state.h), axis=1)
        assert inner.sum() > 100
        divv = -state.drhodt[inner] / state.rho[inner]
        assert np.allclose(divv, np.trace(grad), rtol=1e-10)


def _entropy_change(scheme: str, sph: dict, steps: int = 20) -> float:
    """max |d ln(P/rho^gamma)| over 20 steps of a jittered periodic lattice in motion, no
    viscosity, a short step (courant 0.05: the leapfrog's part small)."""
    st = lattice_state(3, 10, jitter=0.3, seed=8, vel_scale=0.05)
    st.u[:] = 1.0
    step = solver(3, scheme, sph=sph, viscosity=INVISCID, timestep={"courant": 0.05})
    rep = step.compute(st)
    gam = step.eos.gamma
    a0 = dict(zip(st.ids.tolist(), np.log(st.pressure / st.rho ** gam).tolist()))
    for _ in range(steps):
        st, rep = kdk_step(st, step, rep.dt)
    # the entropy of the state's own rho and u (the pressure field is the predicted one's)
    a = np.log((gam - 1.0) * st.u / st.rho ** (gam - 1.0))
    return float(np.abs(a - np.array([a0[i] for i in st.ids.tolist()])).max())


def test_iad0_with_continuity_density_is_adiabatic() -> None:
    """The tensor IAD0 on the integrated rho keeps every particle's entropy to the leapfrog's
    level: measured max |d ln A| 3.2e-5 after 20 steps (2.5e-5 after 10, 2.7e-5 after 40: it
    does not grow), below standard SPH on the summation density (5.9e-4, its own estimate's
    noise); with the summation density the IAD0 divergence is not the density's rate and the
    entropy changes by 4.5e-2, 77x standard SPH's (the drift that sorts the n = 5/2 star)."""
    standard = _entropy_change("std", {})
    iad_sum = _entropy_change("iad0", {})
    iad_cont = _entropy_change("iad0", CONT)
    assert iad_cont < 0.2 * standard
    assert iad_sum > 20.0 * standard


def test_set_up_evaluations_take_the_summation_density() -> None:
    """An evaluation outside the integrator (set-up, the relaxation's, a state at rest in
    time) solves the summation density and h, with Omega = 1 (the force the run evaluates);
    an integrator's evaluation takes rho as given, and h from the neighbour count (the same
    summation solve: ``continuity_h = 'count'``, the default without self-gravity) or h = eta
    (m/rho)^(1/d) of that rho (``'density'``)."""
    base = lattice_state(3, 10, jitter=0.3, seed=9, vel_scale=0.1)
    ref = base.copy()
    solver(3, "iad0").compute(ref)
    st = base.copy()
    s = solver(3, "iad0", sph=CONT)
    s.compute(st)
    assert np.array_equal(st.rho, ref.rho) and np.array_equal(st.h, ref.h)
    assert np.all(st.omega == 1.0) and np.array_equal(st.rho_sum, st.rho)
    by_rho = base.copy()
    integrated(by_rho, solver(3, "iad0", sph={**CONT, "continuity_h": "density"}))
    assert np.allclose(by_rho.h, s.eta * (by_rho.mass / by_rho.rho) ** (1 / 3), rtol=1e-14)
    integrated(st, s)
    # the positions have not moved: the count's h is the summation's, to the solve's tolerance,
    # whatever the perturbed rho
    assert np.allclose(by_id(st, "h"), by_id(ref, "h"), rtol=1e-4)
    ratio = st.rho / st.rho_sum
    assert 0.9 < ratio.min() and ratio.max() < 1.1 and np.ptp(ratio) > 0.05
    assert st.nneigh.min() > 50
    again = st.copy()
    s.compute(again)     # at rest in time: the summation again (the solve from another h)
    for name in ("rho", "h"):
        assert np.allclose(by_id(again, name), by_id(ref, name), rtol=1e-4), name


def test_continuity_evaluation_is_independent_of_thread_count() -> None:
    res = []
    for nthreads in (1, 2):
        state = clustered_state(3000, seed=61)
        with omp_threads(nthreads):
            integrated(state, solver(3, "iad0", periodic=False, nb=60, sph=CONT))
        res.append(state)
    for name in ("rho", "rho_sum", "h", "nneigh", "acc", "dudt", "drhodt"):
        assert np.array_equal(getattr(res[0], name), getattr(res[1], name)), name


def test_a_bad_integrated_density_fails_loudly() -> None:
    state = lattice_state(3, 8, jitter=0.2, seed=4)
    s = solver(3, "iad0", sph=CONT)
    s.compute(state)
    state.rho[7] = 0.0
    state.vel_pred[:] = state.vel
    state.u_pred[:] = state.u
    with pytest.raises(RuntimeFailure, match="integrated rho"):
        s.compute(state, predicted=True)


def test_continuity_keys_are_validated() -> None:
    with pytest.raises(ConfigError, match="volume_weights"):   # generalised needs crossed weights
        config_from_text("&run scene='sedov' t_end=1 / &sph preset='paper' density='continuity' "
                         "volume='generalised' /")
    # block steps are supported (tests/test_continuity_blocks.py)
    assert config_from_text("&run scene='sedov' t_end=1 / &sph density='continuity' / "
                            "&timestep individual=.true. /").timestep.individual
    with pytest.raises(ConfigError, match="density"):
        config_from_text("&run scene='sedov' t_end=1 / &sph density='integrated' /")


NML = """&run scene='sedov' t_end=0.1 /
&sph nb=50 scheme='{scheme}' preset='paper' density='{density}' /
&output dt_snap=0.001 plots=.false. progress_every=1000 /
&sedov nside=12 /
"""


def test_restart_is_bit_exact_with_continuity_density(tmp_path) -> None:
    cfg = config_from_text(NML.format(scheme="iad0", density="continuity"))
    full, start, res = restart_matches(cfg, tmp_path)
    assert start.has("drhodt") and np.any(start.drhodt != 0.0)
    assert np.array_equal(full.state.rho, res.state.rho)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_continuity_energy_error_is_the_integrators(tmp_path, scheme) -> None:
    """30 steps of a 12^3 blast: |dE|/E0 with the integrated rho stays at the level of the
    summation run's (the leapfrog's error; the semi-discrete rates conserve exactly)."""
    drift = {}
    for density in ("summation", "continuity"):
        out = tmp_path / density
        run(config_from_text(NML.format(scheme=scheme, density=density)), output_dir=out,
            threads=THREADS, quiet=True, max_steps=K)
        e = read_diagnostics(out / "diagnostics.csv")["e_tot"]
        drift[density] = float(np.max(np.abs(e - e[0])) / abs(e[0]))
    assert drift["continuity"] < 1e-3
    assert drift["continuity"] < 3 * drift["summation"], drift


def test_sedov_16_iad0_continuity_keeps_the_hot_centre() -> None:
    """The issue's criteria at 16^3 (its targets are stated at full size): with the integrated
    rho the tensor IAD0's hot centre keeps its entropy (median P/rho^gamma of the 20 initially
    hottest particles >= 0.9 of its start; measured 1.24, where the summation density drains it
    to 0.83), the L1 error falls (measured 0.096 against 0.109) and E_kin/E stays within 10% of
    the exact 0.283 (measured 0.262 here, the summation's 0.295; at 32^3 0.290 against 0.308:
    README "Continuity density")."""
    from pysph_iad.scenes.sedov.blast import hot_centre_entropy, measure
    out = {}
    for density in ("summation", "continuity"):
        cfg, odir, res = sedov_run(16, "iad0", density=density)
        start = read_snapshot(odir / "snapshot_0000.hdf5")[0]
        diag = read_diagnostics(odir / "diagnostics.csv")
        out[density] = (hot_centre_entropy(start, res.state, cfg.eos.gamma)["entropy_hot_ratio"],
                        measure(cfg, res.state)["l1_density"], diag["e_kin"][-1] / diag["e_tot"][-1])
    (ent_s, l1_s, ek_s), (ent_c, l1_c, ek_c) = out["summation"], out["continuity"]
    assert ent_s < 0.9 <= ent_c
    assert l1_c < l1_s
    assert abs(ek_c - 0.283) < 0.1 * 0.283 and abs(ek_s - 0.283) < 0.1 * 0.283


def test_sedov_iad0_continuity_converges() -> None:
    """The tensor IAD0 on the integrated rho converges with resolution, where on the summation
    density it does not (0.109, 0.112 at 16^3, 24^3). With h from the count (the default,
    bounded neighbour counts): measured L1 0.0898 (16^3), 0.0857 (24^3), 0.0741 (32^3, not a
    default test), standard SPH 0.0861 at 24^3 and 0.0775 at 32^3; with h from the integrated
    rho (continuity_h = 'density', counts up to 1,437) it was 0.096, 0.084, 0.072. Bounds: L1
    falls by 2% from 16^3 to 24^3 and is not above standard SPH's at 24^3 by more than 1% (the
    two are equal there to 0.5%; the integrated rho is 4% better at 32^3); energy to 1e-3."""
    from pysph_iad.scenes.sedov.blast import measure
    l1 = {}
    for nside in (16, 24):
        cfg, odir, res = sedov_run(nside, "iad0", density="continuity")
        l1[nside] = measure(cfg, res.state)["l1_density"]
        e = read_diagnostics(odir / "diagnostics.csv")["e_tot"]
        assert np.max(np.abs(e - e[0])) / abs(e[0]) < 1e-3
    cfg, _, res = sedov_run(24, "std")
    assert l1[24] < 0.98 * l1[16], l1
    assert l1[24] < 1.01 * measure(cfg, res.state)["l1_density"], l1


def _gas_sphere():
    """A jittered lattice ball (radius 0.45, ~1000 particles) in motion, cold enough to be
    bound (G = 1, total mass 1)."""
    from pysph_iad.core.state import ParticleState
    st = lattice_state(3, 14, jitter=0.3, seed=3, nb=60, vel_scale=0.3)
    keep = np.linalg.norm(st.pos, axis=1) < 0.45
    n = int(keep.sum())
    return ParticleState(pos=st.pos[keep], vel=st.vel[keep], mass=np.full(n, 1.0 / n),
                         u=0.1 * st.u[keep], h=st.h[keep], ids=np.arange(n))


def energy_rate_residual(st, s) -> tuple[float, float, float]:
    """An evaluated self-gravitating state: (sum m v.a + sum m du/dt + dE_pot/dt, dE_pot/dt,
    its part from h following rho), dE_pot/dt by central differences along the motion with
    rho by its whole rate and h = eta (m/rho)^(1/3) (direct summation)."""
    g = s.term("gravity").gravity
    kin = float(np.sum(st.mass * np.einsum("ij,ij->i", st.vel_pred, st.acc)))
    du = float(np.sum(st.mass * st.dudt))

    def epot(eps: float, fixed_h: bool = False) -> float:
        rho = st.rho * np.exp(eps * st.drhodt / st.rho)
        h = st.h if fixed_h else s.eta * (st.mass / rho) ** (1.0 / 3.0)
        return g.direct(st.pos + eps * st.vel_pred, st.mass, h).epot

    e = 1e-6
    dw = (epot(e) - epot(-e)) / (2 * e)
    h_part = dw - (epot(e, True) - epot(-e, True)) / (2 * e)
    return kin + du + dw, dw, h_part


@pytest.mark.parametrize("correction", [True, False])
def test_self_gravity_energy_closes_on_the_integrated_density(correction) -> None:
    """With h = eta (m/rho)^(1/3) of the integrated rho, E_pot depends on rho through the
    softening; the gravity term's continuity correction (a continuity pair form with P_g =
    rho^2 (G/2) zeta) is that dependence's exact counterpart: sum m v.a + sum m du/dt +
    dE_pot/dt (central difference along the motion, rho by its rate, direct summation) is
    measured at 1.2e-5 of dE_pot/dt, where the h part is 5.3% of it; with &gravity correction
    off the residual is that h part (what drove the n = 3/2 star's |dE|/E0 of 2.9e-3 over 100 s,
    now 9e-6: README "Continuity density")."""
    st = _gas_sphere()
    s = solver(3, "iad0", periodic=False, nb=60, sph=CONT, viscosity=INVISCID,
               gravity={"enabled": True, "gconst": 1.0, "correction": correction})
    g = s.term("gravity").gravity
    g.tree = lambda pos, mass, h, out=None, mask=None: g.direct(pos, mass, h)   # no tree error
    integrated(st, s)
    assert np.all(st.h < s.search.hmax)
    residual, dw, h_part = energy_rate_residual(st, s)
    assert abs(h_part) > 0.02 * abs(dw)
    if correction:
        assert abs(residual) < 1e-3 * abs(h_part)
    else:
        assert abs(residual) > 0.5 * abs(h_part)
