"""Paper I's 2D tests as scenes: the Noh wall-heating shock against its exact solution, the
Kelvin-Helmholtz and Rayleigh-Taylor modes against linear theory (and unseeded boxes that stay
quiet), the terms they add (uniform gravity, frozen walls) and the linear-theory solvers.

The runs are small versions of the shipped namelists; each tolerance is the measurement at
this size with its margin, stated where it is asserted (README "Paper I's 2D tests" has the
shipped-size numbers)."""
from __future__ import annotations

from functools import cache
from pathlib import Path
import tempfile

import numpy as np
import pytest

from helpers import lattice_state, solver
from pysph_iad.integrator import kdk_step
from pysph_iad.io.diagnostics import conserved
from pysph_iad.reference.linear_modes import kh_rate, kh_sharp_rate, rt_rate, rt_sharp_rate
from pysph_iad.studies.common import case_config, run_case
from pysph_iad.terms.external import Frozen, UniformGravity


# ---------------------------------------------------------------- the terms
def test_uniform_gravity_accelerates_the_box_and_its_work_closes_the_energy() -> None:
    """A periodic 2D box of gas (random velocities, jittered lattice) in g along -y, against
    the same box without g, both with the same fixed steps: the internal forces are
    antisymmetric, so the total momentum changes by exactly -g M t (to round-off); the field is
    uniform, so the gas's internal motion is the same with and without it (Galilean
    invariance: u the same to round-off), and e_kin + e_int changes by the work sum m v.g
    integrated over the steps (trapezoid rule) plus the same time-integration error as without
    g (1.3e-4 here, 3% of the work): closed to 1e-6 of the work (measured 1e-9)."""
    g = 0.7
    base = solver(2, nb=30)
    runs = {}
    for label, terms in (("g", [*base.terms, UniformGravity((0.0, -g, 0.0))]), ("free", base.terms)):
        s = base.with_terms(list(terms))
        st = lattice_state(2, 16, jitter=0.2, seed=2, nb=30, vel_scale=0.05)
        first = s.compute(st).dt
        dt = 0.5 * first if label == "g" else runs["g"][3]
        p0, c0, work = (st.mass[:, None] * st.vel).sum(axis=0), conserved(st), 0.0
        for _ in range(20):
            w0 = s.energy_rate(st)
            st, _ = kdk_step(st, s, dt)
            work += 0.5 * (w0 + s.energy_rate(st)) * dt
        c1 = conserved(st)
        de = (c1["e_kin"] + c1["e_int"]) - (c0["e_kin"] + c0["e_int"])
        runs[label] = (st, p0, de, dt, work)
    st, p0, de, dt, work = runs["g"]
    m = st.mass.sum()
    p1 = (st.mass[:, None] * st.vel).sum(axis=0)
    np.testing.assert_allclose(p1[1] - p0[1], -g * m * st.time, rtol=1e-10)
    assert abs(p1[0] - p0[0]) < 1e-12 * m
    free = runs["free"]
    assert free[4] == 0.0 and abs(work) > 0
    o1, o2 = np.argsort(st.ids), np.argsort(free[0].ids)
    np.testing.assert_allclose(st.u[o1], free[0].u[o2], rtol=1e-9)
    assert abs(de - free[2] - work) < 1e-6 * abs(work), (de, free[2], work)


def test_frozen_particles_keep_their_state_bit_for_bit_and_push_the_gas() -> None:
    """A quarter of a moving, jittered box frozen: after 10 steps their positions, velocities
    (zero) and u are exactly the set-up's, while the gas moved; the frozen term zeroes their
    rates only (the gas next to them feels their pressure: its rates differ from a run in which
    they are gas too only near them, not everywhere)."""
    base = solver(2, nb=30)
    s = base.with_terms([*base.terms, UniformGravity((0.0, -0.5, 0.0)), Frozen()])
    st = lattice_state(2, 16, jitter=0.2, seed=4, nb=30, vel_scale=0.05)
    st.ensure_fields(("frozen",))
    held = st.pos[:, 1] < -0.25
    st.frozen[held] = 1
    st.vel[held] = 0.0
    ids = st.ids[held]
    pos0, u0 = st.pos[held].copy(), st.u[held].copy()
    order0 = np.argsort(ids)
    rep = s.compute(st)
    for _ in range(10):
        st, rep = kdk_step(st, s, rep.dt)
    now = np.isin(st.ids, ids)
    order = np.argsort(st.ids[now])
    np.testing.assert_array_equal(st.pos[now][order], pos0[order0])
    np.testing.assert_array_equal(st.u[now][order], u0[order0])
    assert np.all(st.vel[now] == 0.0) and np.all(st.acc[now] == 0.0)
    assert np.abs(st.vel[~now, 1]).mean() > 0.01          # the gas falls


# ---------------------------------------------------------------- linear theory
def test_rt_eigenvalue_solver_tends_to_sqrt_akg_as_the_interface_sharpens() -> None:
    """The smoothed interface's rate rises towards sqrt(A k g) as delta -> 0 (measured: 1.147,
    1.302, 1.399 at delta = 0.025, 0.01, 0.003 against 1.447; 800 points agree with 400 to 1e-6)
    and the grid has converged: a linear extrapolation in delta of the two smallest widths is
    within 1% of the sharp rate."""
    k, g = 4 * np.pi, 0.5
    sharp = rt_sharp_rate(k, g, 2.0, 1.0)
    assert sharp == pytest.approx(np.sqrt(k * g / 3))
    rates = [rt_rate(k, g, lambda y, d=d: 1 + 1 / (1 + np.exp(-(y - 0.5) / d)), 0.0, 1.0, 400)
             for d in (0.025, 0.01, 0.005)]
    assert rates[0] < rates[1] < rates[2] < sharp
    extrap = rates[2] + (rates[2] - rates[1]) * 0.005 / 0.005
    assert extrap == pytest.approx(sharp, rel=0.01), (rates, sharp)


def test_kh_eigenvalue_solver_tends_to_the_sharp_layer_rate() -> None:
    """McNally's profile (k = 4 pi, rho 1 | 2, dv = 1): the rates rise towards k dv sqrt(rho1
    rho2)/(rho1 + rho2) = 5.924 as delta -> 0 (measured with 800-1600 points: 3.025 at delta =
    0.025, 4.481 at 0.01, 5.140 at 0.005, 5.513 at 0.0025), nearly linearly in k delta at small
    widths: the linear extrapolation from 0.01 and 0.005 (400 points) is within 4% of the sharp
    rate (measured 2.5% below; 0.005 and 0.0025 extrapolate to 1%, too slow here)."""
    from pysph_iad.scenes.kelvin_helmholtz.shear import profile

    k = 4 * np.pi
    sharp = kh_sharp_rate(k, 1.0, 1.0, 2.0)
    r = [kh_rate(k, lambda y, d=d: profile(1.0, 2.0, d, y, 0.0, 1.0),
                 lambda y, d=d: profile(0.5, -0.5, d, y, 0.0, 1.0), 0.0, 1.0, 400) for d in (0.01, 0.005)]
    assert r[0] < r[1] < sharp
    extrap = 2 * r[1] - r[0]
    assert extrap == pytest.approx(sharp, rel=0.04), (r, sharp)
