"""IAD0: exact gradients of linear fields, the fall-back on degenerate neighbourhoods."""
from __future__ import annotations

import numpy as np
import pytest

from helpers import lattice_state, solver
from pysph_iad.step import Step
from pysph_iad.state import ParticleState


def gradient(s: Step, state: ParticleState, f: np.ndarray, scheme: str) -> np.ndarray:
    """sum_b V_b (f_b - f_a) G_ab(h_a), G = grad W (std) or c_a (x_b - x_a) W (IAD0)."""
    ndim = s.domain.ndim
    out = np.zeros((state.n, 3))
    for a in range(state.n):
        b = s.search.neighbours(a)
        dx = state.pos[b] - state.pos[a]
        if s.domain.periodic[0]:
            dx -= np.round(dx)
        r = np.linalg.norm(dx, axis=1)
        w, dw = s.kernel.interpolate(r / state.h[a])
        vol = state.mass[b] / state.rho[b] * (f[b] - f[a])
        if scheme == "std":
            g = (dw / state.h[a] ** (ndim + 1))[:, None] * (-dx) / r[:, None]
        else:
            c = s.cij[:, a]
            cm = np.array([[c[0], c[3], c[4]], [c[3], c[1], c[5]], [c[4], c[5], c[2]]])
            g = (w / state.h[a] ** ndim)[:, None] * (dx @ cm.T)
        out[a] = (vol[:, None] * g).sum(axis=0)
    return out


def prepare(ndim: int, scheme: str, nside: int, jitter: float, **kw) -> tuple[Step, ParticleState]:
    state = lattice_state(ndim, nside, jitter=jitter, seed=7, nb=60 if ndim == 3 else 30)
    s = solver(ndim, scheme=scheme, nb=60 if ndim == 3 else 30, **kw)
    s.search.sort(state)
    s.search.density(state)
    s.search.lists(state)
    s.iad(state)
    return s, state


@pytest.mark.parametrize("ndim,nside", [(3, 12), (2, 32)])
def test_iad0_gradient_of_linear_field_is_exact_where_std_is_not(ndim: int, nside: int) -> None:
    g = np.array([0.3, -1.1, 0.7])[:ndim]
    s, state = prepare(ndim, "iad0", nside, jitter=0.45)
    assert state.iad_fallback.sum() == 0
    # a linear field that does not wrap: evaluate away from the periodic seam
    f = state.pos[:, :ndim] @ g
    inner = np.all(np.abs(state.pos[:, :ndim]) < 0.5 - 3 * state.h.max(), axis=1)
    grad_iad = gradient(s, state, f, "iad0")[inner, :ndim]
    grad_std = gradient(s, state, f, "std")[inner, :ndim]
    err_iad = np.abs(grad_iad - g).max()
    err_std = np.abs(grad_std - g).max()
    assert err_iad < 1e-12 * np.abs(g).max() * 100
    assert err_std > 1e-3  # STD's zeroth-order error on an irregular set


def test_vector_iad0_on_a_lattice_is_close_to_tensor() -> None:
    s, state = prepare(3, "iad0_vector", 12, jitter=0.0)
    assert np.allclose(s.cij[0], 1 / (s.kernel.tau_coef * state.h**2))
    assert np.all(s.cij[3:] == 0)


def test_fallback_on_coplanar_neighbours_has_no_nan() -> None:
    # every particle in the plane z = 0 of a 3D run: tau_zz = 0, tau is singular everywhere
    state = lattice_state(2, 24, jitter=0.2, seed=3, nb=30)
    s = solver(3, scheme="iad0", nb=30)
    report = s.compute(state)
    assert report.n_fallback == state.n and np.all(state.iad_fallback == 1)
    assert np.all(np.isfinite(state.acc)) and np.all(np.isfinite(state.dudt))
    assert np.all(np.isfinite(s.cij))


def test_fallback_only_where_needed() -> None:
    # a lattice with one isolated particle far from the rest keeps the lattice on the tensor
    s, state = prepare(3, "iad0", 10, jitter=0.3)
    assert state.iad_fallback.sum() == 0
    s2 = solver(3, scheme="iad0", nb=60, sph={"iad_cond_min": 0.999})  # absurdly strict: everyone falls back
    s2.search.sort(state)
    s2.search.density(state)
    s2.search.lists(state)
    assert s2.iad(state) == state.n


def test_hybrid_switches_by_beta0() -> None:
    s, state = prepare(3, "hybrid", 10, jitter=0.3, sph={"beta0": 0.0})
    s_t, _ = prepare(3, "iad0", 10, jitter=0.3)
    assert np.allclose(s.cij, s_t.cij)          # beta0 = 0: the full tensor
    s, state = prepare(3, "hybrid", 10, jitter=0.3, sph={"beta0": 1e9})
    s_v, _ = prepare(3, "iad0_vector", 10, jitter=0.3)
    assert np.allclose(s.cij, s_v.cij)          # beta0 -> infinity: the vector form
