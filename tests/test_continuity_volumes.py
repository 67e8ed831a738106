"""Continuity density with generalised volumes (``&sph density = 'continuity', volume =
'generalised', volume_estimator = 'initial_volume_power', volume_weights = 'crossed'``, scheme
'iad0'): the generalised loop's own rate drho_a/dt = (m_a/X_a) sum_b X_b v_ab . G_a integrated,
with X a particle constant and the IAD tensor summed with the pair weights X_b V_a/X_a.

What is proved here: an evaluation conserves linear momentum and the energy rate to round-off
with a strongly non-uniform X; du = (P/rho^2) drho particle by particle; the divergence is
linear-exact for every X (the tensor's weights), where the same rate with the standard tensor
is not; the set-up evaluation starts rho (and the kernel sum the diffusion compares with) from
the generalised summation m k/X; integrated in time every particle keeps its entropy; the
self-gravity correction closes the energy rate with these weights; the combination is checked
when the namelist is read.
"""
from __future__ import annotations

import numpy as np
import pytest
from helpers import lattice_state, solver
from test_conservation import rates
from test_continuity import INVISCID, _entropy_change, _gas_sphere, energy_rate_residual, integrated

from pysph_iad.core.errors import ConfigError
from pysph_iad.scenes.loader import config_from_text

CVOL = {"density": "continuity", "volume": "generalised", "volume_weights": "crossed",
        "volume_estimator": "initial_volume_power"}


def _state_with_x(seed: int, spread: float = 0.5):
    """A jittered open lattice in motion (linear v) with X scattered by a factor up to e^spread
    about the first evaluation's V^p: X is a particle constant, any positive one is legitimate."""
    st = lattice_state(3, 16, jitter=0.3, seed=seed, nb=60)
    grad = np.array([[0.3, 0.1, 0.0], [-0.2, 0.5, 0.1], [0.0, 0.2, -0.4]])
    st.vel[:] = st.pos @ grad.T
    s = solver(3, "iad0", periodic=False, nb=60, sph=CVOL, viscosity=INVISCID)
    s.compute(st)
    rng = np.random.default_rng(seed)
    st.volume_x[:] *= np.exp(spread * rng.uniform(-1.0, 1.0, st.n))
    return st, s, grad


def test_evaluation_conserves_and_is_adiabatic() -> None:
    st, s, _ = _state_with_x(11)
    integrated(st, s)
    assert np.all(st.omega == 1.0) and np.all(np.isfinite(st.acc))
    dp, _, de = rates(st)
    assert dp < 1e-13 and de < 1e-13
    ad = st.pressure / st.rho ** 2 * st.drhodt
    assert np.allclose(st.dudt, ad, rtol=1e-12, atol=1e-14 * np.abs(ad).max())


def test_divergence_is_linear_exact_for_any_x() -> None:
    """v = A x: -drho_a/dt / rho_a = tr A inside the lattice with X scattered by e^+-0.5, since
    the tensor is summed with the rate's weights; without that (the tensor with the volumes
    V_b, as the summation scheme has it) the same rate is off by several percent."""
    st, s, grad = _state_with_x(12)
    integrated(st, s)
    inner = np.all(np.abs(st.pos) < 0.5 - 2.5 * np.median(st.h), axis=1)
    assert inner.sum() > 100
    divv = -st.drhodt[inner] / st.rho[inner]
    assert np.allclose(divv, np.trace(grad), rtol=1e-10)
    c_w = s.cij.copy()
    s.continuity = False          # the tensor with the volumes V_b (the summation scheme's)
    s.iad(st)
    s.continuity = True
    assert np.ptp((s.cij[0] / c_w[0])[inner]) > 0.1
    s.term("hydro").apply(st, s.geometry, {})      # the same rate with that tensor
    off = np.abs(-st.drhodt[inner] / st.rho[inner] / np.trace(grad) - 1.0)
    assert off.max() > 0.05


def test_set_up_takes_the_generalised_summation() -> None:
    """The set-up's evaluation solves the generalised density (rho = m k/X, h = eta (X/k)^(1/3))
    with Omega = 1 and writes it as the kernel sum; an integrator's evaluation keeps rho and
    computes rho_sum = m k/X at its h, so ln(rho/rho_sum) starts at zero."""
    st = lattice_state(3, 10, jitter=0.3, seed=9, vel_scale=0.1)
    ref = st.copy()
    solver(3, "iad0").compute(ref)          # the standard summation at these positions
    s = solver(3, "iad0", sph=CVOL)
    s.compute(st)
    assert np.all(st.omega == 1.0) and np.array_equal(st.rho_sum, st.rho)
    x = st.volume_x.copy()
    assert np.all(x > 0)
    assert np.allclose(st.volume, st.mass / st.rho, rtol=1e-14)
    st.vel_pred[:] = st.vel
    st.u_pred[:] = st.u
    s.compute(st, predicted=True)
    # h from the count (continuity_h 'auto' -> 'count': the mass-weighted summation solve,
    # where the set-up's came from the X-weighted one), to the solve's tolerance; rho_sum = m
    # k/X at that h is the set-up's generalised rho to a few per cent on this jittered lattice
    order = lambda x: np.argsort(x.ids, kind="stable")  # noqa: E731
    assert np.allclose(st.h[order(st)], ref.h[order(ref)], rtol=1e-4)
    assert np.allclose(st.rho_sum, st.rho, rtol=0.1)
    by_rho = solver(3, "iad0", sph={**CVOL, "continuity_h": "density"})
    again = lattice_state(3, 10, jitter=0.3, seed=9, vel_scale=0.1)
    by_rho.compute(again)
    again.vel_pred[:] = again.vel
    again.u_pred[:] = again.u
    by_rho.compute(again, predicted=True)
    assert np.allclose(again.h, by_rho.eta * (again.mass / again.rho) ** (1 / 3), rtol=1e-14)
    # the solve stops within h_tol of its fixed point: the sum at that h agrees to its tolerance
    assert np.allclose(again.rho_sum, again.rho, rtol=1e-3)
    assert np.array_equal(np.sort(st.volume_x), np.sort(x))     # X is a particle constant


def test_integrated_in_time_every_particle_keeps_its_entropy() -> None:
    """20 steps of a jittered periodic lattice in motion, viscosity off: max |d ln A| at the
    leapfrog's level as with standard volumes (tests/test_continuity.py), far below standard
    SPH's on the summation density."""
    standard = _entropy_change("std", {})
    with_x = _entropy_change("iad0", CVOL)
    assert with_x < 0.2 * standard


def test_self_gravity_energy_closes_with_the_x_weights() -> None:
    """The softening's continuity correction with the same weights X: the energy rate of an
    inviscid self-gravitating sphere closes (central differences along the motion, direct
    summation) to 1e-3 of the softening's h part."""
    st = _gas_sphere()
    s = solver(3, "iad0", periodic=False, nb=60, sph=CVOL, viscosity=INVISCID,
               gravity={"enabled": True, "gconst": 1.0})
    g = s.term("gravity").gravity
    g.tree = lambda pos, mass, h, out=None, mask=None: g.direct(pos, mass, h)
    s.compute(st)
    st.volume_x[:] *= np.exp(0.3 * np.random.default_rng(5).uniform(-1.0, 1.0, st.n))
    integrated(st, s)
    residual, dw, h_part = energy_rate_residual(st, s)
    assert abs(h_part) > 0.02 * abs(dw)
    assert abs(residual) < 1e-3 * abs(h_part)


@pytest.mark.parametrize("extra, key", [
    ("volume_estimator='sph_volume_power' volume_weights='crossed'", "volume_estimator"),
    ("volume_estimator='initial_volume_power' volume_weights='atwood'", "volume_weights"),
    ("volume_estimator='initial_volume_power' volume_weights='crossed' scheme='std'", "scheme"),
])
def test_the_combination_is_checked_when_read(extra, key) -> None:
    with pytest.raises(ConfigError, match=key):
        config_from_text(f"&run scene='sedov' t_end=1 / &sph density='continuity' "
                         f"volume='generalised' {extra} /")
    ok = config_from_text("&run scene='sedov' t_end=1 / &sph density='continuity' volume="
                          "'generalised' volume_estimator='initial_volume_power' "
                          "volume_weights='crossed' /")
    assert ok.sph.volume == "generalised"


STAR = {"density": "continuity", "volume": "generalised", "volume_weights": "crossed",
        "volume_estimator": "volume_power", "continuity_diffusion": 0.5,
        "continuity_relaxation": 50.0}


@pytest.mark.validation
def test_the_n25_star_holds_with_generalised_volumes(tmp_path) -> None:
    """1000 particles, the shipped n = 5/2 namelist's 12 s, relaxed with the method: the
    integrated rho with X = V^0.7, the diffusion and the relaxation keeps the surface, R_s
    within the issue's 5% (measured -0.2%; the shipped 5000: README "With generalised
    volumes"), with the energy at the integrator's level (bound: the block steps' 2e-3).
    The central density is not bounded at this size: measured -14.4%, where the central
    kernel holds 10% of the star's mass (nb = 100 of 1000 particles), so the smoothing of
    the peak dominates; the issue's 10% is met at the shipped size (a README run, not a test)."""
    import json
    from pathlib import Path

    from pysph_iad.run.driver import run
    from pysph_iad.scenes.loader import load_config
    root = Path(__file__).resolve().parents[1]
    cfg = load_config(root / "inputs" / "polytrope_n2.5.nml", {
        "polytrope": {"particles": 1000}, "sph": STAR,
        "output": {"plots": False, "dt_snap": 6.0, "progress_every": 10**6}})
    res = run(cfg, output_dir=tmp_path, quiet=True, threads=2)
    rep = json.loads((tmp_path / "polytrope_report.json").read_text())
    held = rep.get("report", rep)
    assert res.state.time == pytest.approx(12.0)
    assert abs(held["dr_s"]) < 0.05, held
    assert held["de_e0"] < 2e-3, held
