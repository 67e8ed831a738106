"""The continuity density's diffusion of ell = ln(rho/rho_sum) (``&sph continuity_diffusion =
kappa``, ``fortran/hydro/density.f90`` continuity_diffusion): d ln rho_a/dt gains (1/q_a) sum_b
m_b q_ab Wbar/rhobar (kappa c_ab/hbar) (ell_b - ell_a) with q = P/rho (q_ab and c_ab the
pair's harmonic means), and du/dt q_a times it.

What is proved here: an evaluation with it conserves linear momentum and the energy rate to
round-off (the pair terms of m q d ln rho cancel) and keeps du = (P/rho^2) drho per particle;
integrated, particle-scale noise in ell decays (at ~kappa c/h) while a smooth ell barely moves
and the entropy of every particle is kept; kappa = 0 is the plain continuity density bit for
bit; a restart is bit-exact; the key is validated. The star it is for (README "Continuity
density": the n = 3/2 star held over 100 s) is a validation test (``-m validation``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import clustered_state, lattice_state, solver
from test_conservation import rates
from test_continuity import NML, integrated
from test_restart import restart_matches

from pysph_iad.core.errors import ConfigError
from pysph_iad.run.driver import run
from pysph_iad.scenes.loader import config_from_text, load_config
from pysph_iad.timestepping.integrator import kdk_step

ROOT = Path(__file__).resolve().parents[1]


def diffused(kappa: float = 0.5) -> dict:
    return {"preset": "paper", "density": "continuity", "continuity_diffusion": kappa}


@pytest.mark.parametrize("case", ["lattice3d", "clustered3d"])
def test_diffusion_conserves_and_keeps_the_adiabat(case) -> None:
    if case == "lattice3d":
        state = lattice_state(3, 12, jitter=0.4, seed=21, vel_scale=0.5)
        s = solver(3, "iad0", sph=diffused(), viscosity={"alpha": 0.0, "beta": 0.0})
        plain = solver(3, "iad0", sph=diffused(0.0), viscosity={"alpha": 0.0, "beta": 0.0})
    else:
        state = clustered_state(3000, seed=23)
        s = solver(3, "iad0", periodic=False, nb=60, sph=diffused(),
                   viscosity={"alpha": 0.0, "beta": 0.0})
        plain = solver(3, "iad0", periodic=False, nb=60, sph=diffused(0.0),
                       viscosity={"alpha": 0.0, "beta": 0.0})
    ref = state.copy()
    integrated(state, s)
    integrated(ref, plain)
    assert np.std(np.log(state.rho / state.rho_sum)) > 0.01
    assert not np.allclose(state.drhodt, ref.drhodt)       # the diffusion acts here
    dp, _, de = rates(state)
    assert dp < 1e-13 and de < 1e-13
    ad = state.pressure / state.rho ** 2 * state.drhodt
    assert np.allclose(state.dudt, ad, rtol=1e-12, atol=1e-14 * np.abs(ad).max())
    assert np.array_equal(state.acc, ref.acc)               # no force of its own


@pytest.mark.parametrize("preset", ["paper", "continuity_ve"])
def test_the_force_pass_sums_the_diffusion_of_the_separate_routine(preset) -> None:
    """The hydro term sums the ell diffusion inside the force pass (0.83x the time of the two
    passes, Sedov 32^3); ``fortran/hydro/density.f90`` continuity_diffusion is the same sum alone:
    the two rates agree to rounding, with standard and with generalised volumes (the default
    preset's, X-weighted IAD tensor), and the forces are those of the pass without it, bit
    for bit. (Bit for bit the rates were equal too until the force pass took the pair's
    kernel values from its gradients, saving two table lookups per pair: the compiler
    contracts the sum W_a + W_b of the products W h^-d into a fused multiply-add in one loop
    and not in the other, so the last bit of 14 of the 2,000 rates differs.)"""
    from pysph_iad.core.extension import _core
    state = clustered_state(2000, seed=5)
    sph = {"preset": preset, "density": "continuity", "continuity_diffusion": 0.5,
           "continuity_relaxation": 0.0}
    s = solver(3, "iad0", periodic=False, nb=60, sph=sph, viscosity={"alpha": 0.0, "beta": 0.0})
    plain = solver(3, "iad0", periodic=False, nb=60, sph={**sph, "continuity_diffusion": 0.0},
                   viscosity={"alpha": 0.0, "beta": 0.0})
    integrated(state, s)                     # a state with ell spread by the integration
    assert np.std(np.log(state.rho / state.rho_sum)) > 0.01
    assert (s.volume is not None) == (preset == "continuity_ve")
    ref = state.copy()
    s.compute(state, predicted=True)
    plain.compute(ref, predicted=True)
    geo, d = s.geometry, s.domain
    q = state.pressure / state.rho
    rate = np.zeros(state.n)
    _core.continuity_diffusion(d.ndim, state.pos.T, state.mass, state.rho, state.rho_sum,
                               state.h, q, state.cs, s.search.noff, s.search.nnb, s.search.nlist,
                               d.boxsize, d.periodic, geo.kernel.table, 0.5, geo.active(state.n),
                               rate)
    assert np.abs(rate).max() > 0
    scale = np.abs(state.rho * rate).max()
    np.testing.assert_allclose(state.drhodt, ref.drhodt + state.rho * rate, rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(state.dudt, ref.dudt + q * rate, rtol=0,
                               atol=1e-13 * np.abs(q * rate).max())
    np.testing.assert_array_equal(state.acc, ref.acc)


def _decay(kappa: float, pattern: str) -> tuple[float, float, float]:
    """A lattice at rest with ell set to +-5% at random ('noise') or 5% sin(2 pi x)
    ('smooth', the box's wavelength: ~7 h) over two sound-crossing times of h: (std of ell
    over its start, max |d ln A|, |dE|/E)."""
    st = lattice_state(3, 10, jitter=0.1, seed=31)
    st.u[:] = 1.0
    s = solver(3, "iad0", sph=diffused(kappa), viscosity={"alpha": 0.0, "beta": 0.0})
    rep = s.compute(st)
    if pattern == "noise":
        st.rho[:] *= np.exp(0.05 * np.where(np.random.default_rng(2).random(st.n) < 0.5, 1.0, -1.0))
    else:
        st.rho[:] *= np.exp(0.05 * np.sin(2 * np.pi * st.pos[:, 0]))
    st.vel_pred[:] = st.vel
    st.u_pred[:] = st.u
    rep = s.compute(st, predicted=True)
    gam = s.eos.gamma
    sd0 = np.std(np.log(st.rho / st.rho_sum))
    a0 = dict(zip(st.ids.tolist(), np.log(st.u / st.rho ** (gam - 1.0)).tolist()))
    e0 = float(np.sum(st.mass * st.u))
    t_h = float(np.median(st.h / st.cs))
    while st.time < 2.0 * t_h:
        st, rep = kdk_step(st, s, rep.dt)
    a = np.log(st.u / st.rho ** (gam - 1.0))
    da = float(np.abs(a - np.array([a0[i] for i in st.ids.tolist()])).max())
    e = float(np.sum(st.mass * (st.u + 0.5 * np.einsum("ij,ij->i", st.vel, st.vel))))
    return float(np.std(np.log(st.rho / st.rho_sum)) / sd0), da, abs(e - e0) / e0


def test_particle_scale_drift_decays_and_a_smooth_one_stays() -> None:
    """Measured over 2 h/c (viscosity off): random +-5% ell falls to 0.45 of its spread with
    kappa = 0.5 and stays at 1.01 without; a smooth ell of wavelength ~7 h keeps 0.92 of it
    (1.02 without); every particle's entropy to the leapfrog's (max |d ln A| 6e-5; 9e-5
    without) and |dE|/E 4.8e-4 against 4.6e-4 without (the leapfrog's, on the motions the
    pressure noise drives: the diffusion adds nothing to it)."""
    noisy, da, de = _decay(0.5, "noise")
    kept, da0, de0 = _decay(0.0, "noise")
    assert noisy < 0.6 and kept > 0.98
    assert da < 2e-4 and da0 < 2e-4
    assert de < 1.1 * de0 + 1e-6
    smooth, _, _ = _decay(0.5, "smooth")
    assert smooth > 0.88


def test_kappa_zero_is_the_plain_continuity_density() -> None:
    out = []
    for sph in ({"density": "continuity"}, diffused(0.0)):
        state = lattice_state(3, 10, jitter=0.3, seed=5, vel_scale=0.3)
        integrated(state, solver(3, "iad0", sph=sph))
        out.append(state)
    for name in ("acc", "dudt", "drhodt", "rho_sum"):
        assert np.array_equal(getattr(out[0], name), getattr(out[1], name)), name


def test_restart_is_bit_exact_with_the_diffusion(tmp_path) -> None:
    text = NML.format(scheme="iad0", density="continuity").replace(
        "density='continuity'", "density='continuity' continuity_diffusion=0.5")
    full, start, res = restart_matches(config_from_text(text), tmp_path)
    assert np.array_equal(full.state.rho, res.state.rho)


def test_diffusion_key_is_validated() -> None:
    with pytest.raises(ConfigError, match="continuity_diffusion"):
        config_from_text("&run scene='sedov' t_end=1 / &sph density='summation' "
                         "continuity_diffusion=0.5 /")
    with pytest.raises(ConfigError, match="continuity_diffusion"):
        config_from_text("&run scene='sedov' t_end=1 / &sph density='continuity' "
                         "continuity_diffusion=-0.5 /")


@pytest.mark.validation
def test_the_diffusion_holds_the_n15_star_over_100_s(tmp_path) -> None:
    """1000 particles, the shipped n = 3/2 namelist's 100 s, iad0 on the integrated rho, the
    same relaxed star: without the diffusion the star comes apart (measured rho_c -11.5%, R_s
    +8.5%, E_kin/E_int 9.4e-4, |dE|/E0 2e-5), with kappa = 0.5 it holds (-4.4%, +0.5%, 3.2e-4,
    1.3e-4; the paper's iad0 on the summation density at this size: -11.3%, -0.5%). Bounds:
    the issue's star bounds, 10% and 5%; the energy the block steps' 1e-3."""
    out = {}
    relaxed = None
    for kappa in (0.0, 0.5):
        scene = {"particles": 1000}
        if relaxed is not None:
            scene["relaxed_star"] = relaxed
        cfg = load_config(ROOT / "inputs" / "polytrope_n1.5.nml", {
            "polytrope": scene, "sph": diffused(kappa),
            "output": {"plots": False, "dt_snap": 50.0, "progress_every": 10**6}})
        odir = tmp_path / f"k{kappa}"
        res = run(cfg, output_dir=odir, quiet=True, threads=2)
        relaxed = str(odir / "relaxed_star.hdf5")
        import json
        out[kappa] = json.loads((odir / "polytrope_report.json").read_text())
        out[kappa] = out[kappa].get("report", out[kappa])
        assert res.state.time == pytest.approx(100.0)
    plain, held = out[0.0], out[0.5]
    assert abs(held["drho_c"]) < 0.10 and abs(held["dr_s"]) < 0.05, held
    assert abs(plain["drho_c"]) > abs(held["drho_c"]) and abs(plain["dr_s"]) > abs(held["dr_s"])
    assert held["de_e0"] < 1e-3
