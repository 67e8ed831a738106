"""The continuity density's relaxation to the kernel sum (``&sph continuity_relaxation = K``):
d ln rho_a/dt -= ln(rho_a/rho_sum_a) c_a/(K h_a), u untouched.

What is proved here: it changes only the density rate (the accelerations and du/dt are those
without it, so the energy rate is the same round-off); integrated, a uniform offset of the
integrated rho from the kernel sum, which the diffusion cannot remove (its pair terms cancel
for a uniform ell), decays as exp(-t c/(K h)) with u and hence E_int held exactly; the key is
validated; a restart is bit-exact.
"""
from __future__ import annotations

import numpy as np
import pytest
from helpers import lattice_state, solver
from test_conservation import rates
from test_continuity import NML, integrated
from test_restart import restart_matches

from pysph_iad.core.errors import ConfigError
from pysph_iad.scenes.loader import config_from_text
from pysph_iad.timestepping.integrator import kdk_step

INVISCID = {"alpha": 0.0, "beta": 0.0}


def relaxed(k: float, kappa: float = 0.5) -> dict:
    return {"density": "continuity", "continuity_diffusion": kappa, "continuity_relaxation": k}


def test_only_the_density_rate_changes() -> None:
    st = lattice_state(3, 12, jitter=0.4, seed=21, vel_scale=0.5)
    ref = st.copy()
    s = solver(3, "iad0", sph=relaxed(20.0), viscosity=INVISCID)
    integrated(st, s)
    integrated(ref, solver(3, "iad0", sph=relaxed(0.0), viscosity=INVISCID))
    assert np.array_equal(st.acc, ref.acc) and np.array_equal(st.dudt, ref.dudt)
    ell = np.log(st.rho / st.rho_sum)
    assert np.std(ell) > 0.01
    assert np.allclose(st.drhodt - ref.drhodt, -st.rho * ell * st.cs / (20.0 * st.h),
                       rtol=1e-12, atol=1e-14 * np.abs(st.drhodt).max())
    dp, _, de = rates(st)
    assert dp < 1e-13 and de < 1e-13


@pytest.mark.parametrize("k", [0.0, 2.0])
def test_a_uniform_offset_decays_at_fixed_energy(k) -> None:
    """A periodic lattice at rest with rho 5% above the kernel sum everywhere: after one
    K h/c (K = 2) ell is e^-1 of its start to 2% (measured 0.7% high in 20 steps: h follows
    rho, so the rate c/(K h) is not constant as rho falls, nor the lattice's kernel sum at that h), without the relaxation it
    stays (the diffusion leaves a uniform ell alone); u, hence E_int, never changes (no
    pressure gradient on the uniform lattice: nothing moves)."""
    st = lattice_state(3, 8, jitter=0.0, seed=3)
    st.u[:] = 1.0
    s = solver(3, "iad0", sph=relaxed(k), viscosity=INVISCID)
    rep = s.compute(st)
    st.rho[:] *= np.exp(0.05)
    st.vel_pred[:] = st.vel
    st.u_pred[:] = st.u
    rep = s.compute(st, predicted=True)
    t_k = 2.0 * float(np.median(st.h / st.cs))
    while st.time < t_k:
        st, rep = kdk_step(st, s, min(rep.dt, 0.05 * t_k, t_k - st.time + 1e-15))
    ell = np.log(st.rho / st.rho_sum)
    assert np.allclose(st.u, 1.0, rtol=0, atol=1e-12)
    expect = 0.05 * (np.exp(-st.time / t_k) if k > 0 else 1.0)
    assert np.allclose(ell, expect, rtol=0.02)


def test_relaxation_key_is_validated() -> None:
    with pytest.raises(ConfigError, match="continuity_relaxation"):
        config_from_text("&run scene='sedov' t_end=1 / &sph density='summation' "
                         "continuity_relaxation=50 /")
    with pytest.raises(ConfigError, match="continuity_relaxation"):
        config_from_text("&run scene='sedov' t_end=1 / &sph density='continuity' "
                         "continuity_relaxation=-1 /")


def test_restart_is_bit_exact_with_the_relaxation(tmp_path) -> None:
    text = NML.format(scheme="iad0", density="continuity").replace(
        "density='continuity'", "density='continuity' continuity_relaxation=20")
    full, start, res = restart_matches(config_from_text(text), tmp_path)
    assert np.array_equal(full.state.rho, res.state.rho)


@pytest.mark.parametrize("k", [0.0, 2.0])
def test_self_gravity_energy_closes_with_the_relaxation(k) -> None:
    """The relaxation and the diffusion change rho, hence the softening h and E_pot, with no
    force doing that work; the gravity term gives it back to u, -(G/2) zeta drho_extra per
    particle, so the energy rate of an inviscid self-gravitating sphere closes (central
    differences along the motion with rho by its whole rate, direct summation) to 1e-3 of the
    softening's h part: measured 2.3e-4 with K = 2 and with K = 0 (the diffusion alone), where
    without the return it was 1.7e-2 and 5.2e-3."""
    from test_continuity import _gas_sphere, energy_rate_residual
    st = _gas_sphere()
    s = solver(3, "iad0", periodic=False, nb=60, sph=relaxed(k), viscosity=INVISCID,
               gravity={"enabled": True, "gconst": 1.0})
    g = s.term("gravity").gravity
    g.tree = lambda pos, mass, h, out=None, mask=None: g.direct(pos, mass, h)
    integrated(st, s)
    residual, dw, h_part = energy_rate_residual(st, s)
    assert abs(h_part) > 0.02 * abs(dw)
    assert abs(residual) < 1e-3 * abs(h_part)
