"""Checks of pysph_iad.scenes.ics.relaxation with synthetic force fields whose minima are known (no hydro).

* Springs towards fixed targets t_i: restricted to the sphere |x| = r_i the minimum is
  r_i t_i/|t_i| (tangential mode); unrestricted it is t_i (free mode).
* Thomson problem: 12 unit charges on the unit sphere (Coulomb repulsion, tangential mode) relax
  to the icosahedron, energy 49.165253058 (the known minimum), all nearest distances 1.05146.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from pysph_iad.core.state import ParticleState
from pysph_iad.scenes.ics.relaxation import relax, residual


def _state(pos: np.ndarray, h: float = 0.1) -> ParticleState:
    n = pos.shape[0]
    return ParticleState(pos=pos, vel=np.zeros((n, 3)), mass=np.full(n, 1.0 / n), u=np.ones(n),
                         h=np.full(n, h), ids=np.arange(n))


def _random_sphere_points(rng: np.random.Generator, n: int, rmin: float, rmax: float) -> np.ndarray:
    d = rng.normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1)[:, None] * rng.uniform(rmin, rmax, n)[:, None]


def test_tangential_springs_reach_constrained_minimum() -> None:
    rng = np.random.default_rng(4)
    pos = _random_sphere_points(rng, 300, 0.2, 1.0)
    target = _random_sphere_points(rng, 300, 0.3, 1.2)
    k = 50.0
    st0 = _state(pos)
    pos0 = st0.pos.copy()
    res = relax(st0, lambda s: -k * (s.pos - target), mode="tangential", sound_speed=1.0,
                damping_time=1.0 / (2.0 * math.sqrt(k)), tol=1e-8, max_steps=5000)
    assert res.converged and res.residual < 1e-8
    r0 = np.linalg.norm(pos, axis=1)
    np.testing.assert_allclose(np.linalg.norm(res.state.pos, axis=1), r0, rtol=1e-13)
    expected = r0[:, None] * target / np.linalg.norm(target, axis=1)[:, None]
    # Residual 1e-8 of cs^2/h = 10 -> |a_t| ~ 1e-7 -> angle ~ 1e-7/(k |t| r): well below 1e-6.
    assert np.max(np.linalg.norm(res.state.pos - expected, axis=1)) < 1e-6
    # Velocities purely tangential, input state untouched
    radial_v = np.einsum("ij,ij->i", res.state.vel, res.state.pos) / r0
    assert np.max(np.abs(radial_v)) < 1e-12 * max(1e-300, np.max(np.abs(res.state.vel))) + 1e-15
    assert np.array_equal(st0.pos, pos0) and np.all(st0.vel == 0.0)
    assert res.steps == len(res.history) - 1 and res.history[-1] == res.residual


def test_free_springs_reach_targets() -> None:
    rng = np.random.default_rng(5)
    pos = _random_sphere_points(rng, 200, 0.1, 1.0)
    target = pos + 0.05 * rng.normal(size=pos.shape)
    k = 20.0
    res = relax(_state(pos), lambda s: -k * (s.pos - target), mode="free", sound_speed=1.0,
                damping_time=1.0 / (2.0 * math.sqrt(k)), tol=1e-9, max_steps=5000)
    assert res.converged
    assert np.max(np.linalg.norm(res.state.pos - target, axis=1)) < 1e-8


def test_radial_force_does_not_move_particles() -> None:
    """Non-radial relaxation of a state whose only force is radial: nothing moves; a particle
    at the centre is held too."""
    rng = np.random.default_rng(6)
    pos = np.vstack([[0.0, 0.0, 0.0], _random_sphere_points(rng, 50, 0.1, 1.0)])
    st = _state(pos)
    res = relax(st, lambda s: -3.0 * s.pos, mode="tangential", sound_speed=1.0, tol=1e-12, min_steps=20)
    assert res.converged and res.steps == 20
    np.testing.assert_allclose(res.state.pos, pos, rtol=0, atol=1e-15)
    assert np.all(res.state.pos[0] == 0.0)


def _coulomb(s: ParticleState) -> np.ndarray:
    d = s.pos[:, None, :] - s.pos[None, :, :]
    r2 = np.einsum("ijk,ijk->ij", d, d)
    np.fill_diagonal(r2, np.inf)
    return np.einsum("ijk,ij->ik", d, r2**-1.5)


def test_thomson_problem_icosahedron() -> None:
    rng = np.random.default_rng(12)
    res = relax(_state(_random_sphere_points(rng, 12, 1.0, 1.0), h=0.2), _coulomb, sound_speed=2.0,
                damping_time=0.4, tol=1e-9, max_steps=20000)
    assert res.converged
    p = res.state.pos
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), 1.0, rtol=1e-13)
    d = np.linalg.norm(p[:, None] - p[None, :], axis=2)
    iu = np.triu_indices(12, 1)
    assert np.sum(1.0 / d[iu]) == pytest.approx(49.165253058, rel=1e-9)
    np.fill_diagonal(d, np.inf)
    # Icosahedron inscribed in the unit sphere: edge 4/sqrt(10 + 2 sqrt 5) = 1.0514622
    np.testing.assert_allclose(d.min(axis=1), 4.0 / math.sqrt(10 + 2 * math.sqrt(5)), rtol=1e-6)


def test_residuals_and_limits() -> None:
    st = _state(_random_sphere_points(np.random.default_rng(0), 20, 0.5, 1.0))
    st.vel[:] = 0.3
    cs = np.full(20, 2.0)
    assert residual(st, np.zeros((20, 3)), cs, "velocity") == pytest.approx(0.3 * math.sqrt(3) / 2.0)
    acc = np.full((20, 3), 4.0)
    assert residual(st, acc, cs, "acceleration") == pytest.approx(4.0 * math.sqrt(3) / (4.0 / 0.1))
    # Not converged within max_steps: reported, not raised
    res = relax(st, _coulomb, sound_speed=1.0, tol=1e-15, max_steps=3)
    assert not res.converged and res.steps == 3 and len(res.history) == 3
    # Velocity residual: the damped run ends when the motion has died away
    res = relax(st, lambda s: -s.pos, mode="free", sound_speed=1.0, damping_time=0.5,
                residual_kind="velocity", tol=1e-6, max_steps=20000)
    assert res.converged and np.max(np.abs(res.state.vel)) < 1e-5
    # Default sound speed: state.cs (an SPH solver's EOS fills it); zero cs -> no time step
    with pytest.raises(ValueError):
        relax(_state(np.ones((3, 3))), lambda s: np.zeros((3, 3)))
    with pytest.raises(ValueError):
        relax(st, _coulomb, mode="radial", sound_speed=1.0)
    with pytest.raises(ValueError):
        residual(st, acc, cs, "energy")
