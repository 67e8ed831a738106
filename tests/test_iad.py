"""IAD0: exact gradients of linear fields, the fall-back on degenerate neighbourhoods."""
from __future__ import annotations

import numpy as np
import pytest
from helpers import lattice_state, solver

from pysph_iad.core.state import ParticleState
from pysph_iad.timestepping.step import Step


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


@pytest.mark.parametrize("ndim,nside,tol", [(3, 12, 0.05), (2, 32, 1e-3)])
def test_vector_iad0_on_a_lattice_is_close_to_tensor(ndim: int, nside: int, tol: float) -> None:
    """The vector form replaces tau by its analytic value for a uniform medium, tau^a =
    tau_coef h^2 (eq. 17): on a regular lattice at its own h the particles' tau is that value
    up to the lattice sum's discretisation, so the vector gradient of a linear field is close to
    the tensor one (exact); on an irregular set it is not. Measured relative difference of the
    two gradients (std's error alongside): lattice 2.6e-2 in 3D (nb 60), 2.7e-4 in 2D (nb 30);
    jitter 0.45: 0.65 (3D), 0.59 (2D). tol is twice the lattice value (3D) and ~4x (2D), far
    below what a wrong tau^a gives: sinc n = 3's tau_coef with n = 5's kernel is 47% off."""
    g = np.array([0.3, -1.1, 0.7])[:ndim]
    for jitter in (0.0, 0.45):
        s_v, state = prepare(ndim, "iad0_vector", nside, jitter=jitter)
        s_t, state_t = prepare(ndim, "iad0", nside, jitter=jitter)
        assert np.array_equal(state.pos, state_t.pos) and state_t.iad_fallback.sum() == 0
        f = state.pos[:, :ndim] @ g
        inner = np.all(np.abs(state.pos[:, :ndim]) < 0.5 - 3 * state.h.max(), axis=1)
        grad_v = gradient(s_v, state, f, "iad0")[inner, :ndim]
        grad_t = gradient(s_t, state_t, f, "iad0")[inner, :ndim]
        diff = np.abs(grad_v - grad_t).max() / np.abs(g).max()
        if jitter == 0.0:
            assert diff < tol
        else:
            assert diff > 0.3          # the comparison can tell a regular set from an irregular one


def test_fallback_on_coplanar_neighbours_has_no_nan() -> None:
    # every particle in the plane z = 0 of a 3D run: tau_zz = 0, tau is singular everywhere
    state = lattice_state(2, 24, jitter=0.2, seed=3, nb=30)
    s = solver(3, scheme="iad0", nb=30)
    report = s.compute(state)
    assert report.n_fallback == state.n and np.all(state.iad_fallback == 1)
    assert np.all(np.isfinite(state.acc)) and np.all(np.isfinite(state.dudt))
    assert np.all(np.isfinite(s.cij))


def test_fallback_only_where_needed() -> None:
    """A jittered block lattice in an open box, one particle far from it and a filament (a line
    of particles) far from both. Only the filament falls back: each of its particles has all its
    neighbours on the line, so tau has rank 1. The far particle is not degenerate: its h grows
    until its kernel reaches the block (measured h = 0.41, 508 neighbours, all on one side), and
    a one-sided 3D neighbourhood still has a well-conditioned tau; the block's edges and corners
    likewise. Measured: 30 fall-backs, exactly the filament."""
    block = lattice_state(3, 10, jitter=0.3, seed=7)
    far = np.array([[0.45, 0.45, 0.45]])
    line = np.zeros((30, 3))
    line[:, 0] = np.linspace(-0.2, 0.2, 30)
    line[:, 1:] = [0.45, -0.45]
    pos = np.vstack([0.5 * block.pos, far, line])          # the block in [-0.25, 0.25]^3
    n, nblock = pos.shape[0], block.n
    state = ParticleState(pos=pos, vel=np.zeros((n, 3)), mass=np.full(n, block.mass[0]), u=np.ones(n),
                          h=np.full(n, 0.5 * block.h[0]), ids=np.arange(n))
    s = solver(3, scheme="iad0", periodic=False, nb=60)
    s.search.sort(state)
    assert s.search.density(state) == 0
    s.search.lists(state)
    nfall = s.iad(state)
    on_line = state.ids > nblock                            # ids: block, then far, then the line
    assert nfall == int(on_line.sum()) == 30
    assert np.array_equal(state.iad_fallback == 1, on_line)
    assert np.all(np.isfinite(s.cij))
    # the flagged particles carry the vector form; the far one its tensor inverse (off-diagonal,
    # as its neighbours all lie towards -x, -y, -z)
    assert np.all(s.cij[3:, state.ids == nblock] != 0)
    assert np.allclose(s.cij[:3, on_line], 1 / (s.kernel.tau_coef * state.h[on_line] ** 2))
    assert np.all(s.cij[3:, on_line] == 0)
    # and the threshold is what decides: absurdly strict, everyone falls back
    s2 = solver(3, scheme="iad0", periodic=False, nb=60, sph={"iad_cond_min": 0.999})
    s2.search.sort(state)
    s2.search.density(state)
    s2.search.lists(state)
    assert s2.iad(state) == n and np.all(state.iad_fallback == 1)


def test_hybrid_switches_by_beta0() -> None:
    s, state = prepare(3, "hybrid", 10, jitter=0.3, sph={"beta0": 0.0})
    s_t, _ = prepare(3, "iad0", 10, jitter=0.3)
    assert np.allclose(s.cij, s_t.cij)          # beta0 = 0: the full tensor
    s, state = prepare(3, "hybrid", 10, jitter=0.3, sph={"beta0": 1e9})
    s_v, _ = prepare(3, "iad0_vector", 10, jitter=0.3)
    assert np.allclose(s.cij, s_v.cij)          # beta0 -> infinity: the vector form
