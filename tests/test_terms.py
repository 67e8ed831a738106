"""Force terms: a step is a list of them, chosen by the configuration; an external force is a
few lines (the braking force of the paper's eq. 23), its work on the gas accounted."""
from __future__ import annotations

import numpy as np
import pytest
from helpers import config, lattice_state, solver

from pysph_iad.io.diagnostics import conserved
from pysph_iad.physics.terms.conduction import Conduction
from pysph_iad.physics.terms.external import Braking
from pysph_iad.physics.terms.gravity import SelfGravity
from pysph_iad.physics.terms.hydro import Hydro
from pysph_iad.timestepping.integrator import kdk_step
from pysph_iad.timestepping.step import Step


def test_configuration_picks_the_terms() -> None:
    assert [type(t) for t in solver(3).terms] == [Hydro]
    grav = solver(3, periodic=False, gravity={"enabled": True})
    assert [type(t) for t in grav.terms] == [Hydro, SelfGravity] and grav.fields == ("phi",)
    cond = solver(3, conduction={"enabled": True, "kappa": 1.0})
    assert [type(t) for t in cond.terms] == [Hydro, Conduction] and cond.moves_particles
    # 'energy_only' is a combination: conduction alone, so nothing moves and the geometry is kept
    frozen = solver(3, conduction={"enabled": True, "kappa": 1.0}, run={"evolve": "energy_only"})
    assert [type(t) for t in frozen.terms] == [Conduction] and not frozen.moves_particles


def test_the_term_that_assigns_the_rates_comes_first() -> None:
    s = solver(3)
    with pytest.raises(ValueError, match="first"):
        s.with_terms([Braking(0.1, 1.0), *s.terms])


def braking_step(k0: float, period: float, with_hydro: bool, courant: float = 0.3) -> Step:
    s = solver(3, nb=50)
    return s.with_terms([*(s.terms if with_hydro else []), Braking(k0, period, courant)])


def test_braking_adds_minus_k_v_to_what_the_other_terms_give() -> None:
    st0 = lattice_state(3, 8, jitter=0.3, seed=3, nb=50, vel_scale=0.2)
    st1 = st0.copy()
    st0.time = st1.time = 0.5
    plain = solver(3, nb=50)
    plain.compute(st0)
    rep = braking_step(0.1, 2.0, True).compute(st1)
    k = 0.1 / (2.0 + 0.5)
    np.testing.assert_allclose(st1.acc, st0.acc - k * st0.vel, rtol=0, atol=1e-14 * np.abs(st0.acc).max())
    np.testing.assert_array_equal(st1.dudt, st0.dudt)     # a drag does no work on u
    assert rep.dt_criterion != "braking"                  # C/k = 7.5 is far above the Courant step
    after = st1.copy()
    after.time = 2.5
    assert braking_step(0.1, 2.0, True).term("braking").rate(after.time) == 0.0  # released after P


def test_braking_alone_decays_velocities_as_eq_23_integrates() -> None:
    """dv/dt = -k0 v/(P + t): v(t) = v0 (P/(P + t))^k0. The leapfrog's error is second order in
    the step C (P + t)/k0 (measured at t = P: velocity error 1.9e-3, 4.2e-4, 6.3e-5, 8.0e-6 at
    C = 0.3, 0.1, 0.03, 0.01; the drag's work summed by the trapezoid rule matches the kinetic
    energy lost to 8e-2, 1.6e-2, 1.8e-3, 2.2e-4): second order both. C = 0.01, 36 steps; the
    bounds leave a factor ~5 on the measurement."""
    k0, period = 0.5, 1.0
    s = braking_step(k0, period, False, courant=0.01)
    st = lattice_state(3, 6, nb=50, vel_scale=1.0)
    v0 = st.vel.copy()
    ids0 = st.ids.copy()
    rep = s.compute(st)
    assert rep.dt_criterion == "braking"
    ekin0 = conserved(st)["e_kin"]
    work = 0.0
    while st.time < period - 1e-12:
        dt = min(rep.dt, period - st.time)
        p0 = s.energy_rate(st)
        st, rep = kdk_step(st, s, dt)
        work += 0.5 * dt * (p0 + s.energy_rate(st))        # trapezoid: the drag's work
    order = np.argsort(st.ids)
    v_exact = v0[np.argsort(ids0)] * (period / (2 * period)) ** k0
    err = np.abs(st.vel[order] - v_exact).max() / np.abs(v_exact).max()
    assert err < 4e-5, err
    # the energy budget closes: E_kin(t) - E_kin(0) is the work the drag did
    ekin = conserved(st)["e_kin"]
    assert abs((ekin - ekin0) - work) < 1e-3 * (ekin0 - ekin), (ekin - ekin0, work)


def test_a_step_without_hydro_has_no_pressure_force() -> None:
    st = lattice_state(3, 6, jitter=0.4, seed=5, nb=50)
    st.vel[:] = 0.0
    braking_step(0.1, 1.0, False).compute(st)
    assert np.all(st.acc == 0.0) and np.all(st.dudt == 0.0)
    assert config(3).run.evolve == "full"
