"""A singular IAD0 matrix (issue 13): particles on a plane and a particle alone, as in a
merger's diluted halo. The test-only unguarded inversion (``lib.Particles(iad_guard=False)``,
``Step.iad_guard``; no namelist key) shows what the guard of ``fortran/hydro/iad.f90`` prevents
(Inf/NaN coefficients, NaN gradients and forces); the guarded scheme falls back to the
vector form there and carries on; and the fall-back's cost on a linear field is measured
against the exact IAD0 gradient of the normal particles."""
from __future__ import annotations

import numpy as np
import pytest

from pysph_iad import lib

GRAD = np.array([1.0, -2.0, 0.5])     # the linear field f = GRAD . x


def halo_set():
    """A ball (cubic lattice, spacing 1, radius 5), a sheet (square lattice, spacing 1.5, in
    the plane z = 25, beyond every ball particle's reach) and one particle far away held at
    a small h (as at &sph h_max) with no neighbour within 2h. Returns pos, kind (0 ball, 1
    sheet, 2 alone), h and rho (solved for nb = 50; the lone particle's set by hand)."""
    g = np.arange(-6, 7, dtype=float)
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    ball = x[np.linalg.norm(x, axis=1) <= 5.0]
    s = np.arange(-7, 8) * 1.5
    sheet = np.stack(np.meshgrid(s, s, indexing="ij"), -1).reshape(-1, 2)
    sheet = np.column_stack([sheet, np.full(len(sheet), 25.0)])
    pos = np.vstack([ball, sheet, [[60.0, 0.0, 0.0]]])
    kind = np.r_[np.zeros(len(ball)), np.ones(len(sheet)), 2].astype(int)
    p = lib.Particles(pos, np.ones(len(pos)), nb=50)
    h, rho = p.h.copy(), p.rho.copy()
    h[-1], rho[-1] = 2.0, 0.01
    return pos, kind, h, rho


@pytest.fixture(scope="module")
def halo():
    pos, kind, h, rho = halo_set()
    out = {}
    for guard in (True, False):
        p = lib.Particles(pos, np.ones(len(pos)), h=h, rho=rho, nb=50, iad_guard=guard)
        cij, fallback = p.coefficients("iad0")
        f = pos @ GRAD
        out[guard] = dict(c=cij[:, p._inverse].T, fallback=fallback, grad=p.gradient(f),
                          std=p.gradient(f, "std"), nnb=np.diff(p.neighbours()[0]),
                          acc=p.hydro_forces(np.zeros_like(pos), np.ones(len(pos))).acc)
    return pos, kind, out


def test_the_set_has_a_plane_and_a_lone_particle(halo) -> None:
    pos, kind, out = halo
    nnb = out[True]["nnb"]
    assert nnb[kind == 2][0] == 0 and nnb[kind == 1].min() > 8   # alone; the sheet is no tiny group
    assert np.all(nnb[kind == 0] > 20)


def test_unguarded_inversion_gives_inf_and_nan(halo) -> None:
    pos, kind, out = halo
    u = out[False]
    assert u["fallback"].sum() == 0                                # nothing was guarded
    assert (~np.isfinite(u["c"][kind == 1]).all(axis=1)).all()    # tau_zz = 0: det = 0
    assert np.isnan(u["c"][kind == 2]).all()                      # tau = 0: 0/0
    assert (~np.isfinite(u["grad"][kind == 1])).any(axis=1).all()  # every sheet gradient
    assert (~np.isfinite(u["acc"][kind == 1])).any(axis=1).all()   # and its hydro force
    # the ball, which no sheet particle reaches, is untouched: the damage is where tau is singular
    assert np.isfinite(u["acc"][kind == 0]).all()


def test_guarded_scheme_falls_back_and_carries_on(halo) -> None:
    pos, kind, out = halo
    g = out[True]
    assert np.array_equal(g["fallback"] == 1, kind != 0)           # exactly the sheet and the lone one
    for k in ("c", "grad", "std", "acc"):
        assert np.isfinite(g[k]).all(), k
    # the normal particles (the whole ball, its surface too) have the exact IAD0 gradient
    err = np.linalg.norm(g["grad"] - GRAD, axis=1) / np.linalg.norm(GRAD)
    assert err[kind == 0].max() < 1e-12
    # and the two runs agree wherever nothing fell back
    assert np.array_equal(out[False]["grad"][kind == 0], g["grad"][kind == 0])


def test_what_the_fall_back_costs_on_a_linear_field(halo) -> None:
    """The vector form's gradient is (tau / tau^a) GRAD with tau^a the uniform medium's
    tensor: on the plane the component across it is lost (exactly 0: the neighbours carry no
    information there) and the in-plane ones are scaled by tau_xx / tau^a, the same factor for
    x and y in the sheet's interior (its square lattice), a few per cent from 1 (measured:
    1.040, i.e. 4.0% against the standard gradient's 0.22% there and IAD0's 1e-15 in the
    ball); at the sheet's edge the truncated sum costs up to 70%. The lone particle has no
    pair at all: its gradient is 0 whatever the scheme."""
    pos, kind, out = halo
    g = out[True]["grad"]
    sheet = kind == 1
    assert np.all(g[sheet, 2] == 0.0)
    inner = sheet & (np.abs(pos[:, :2]).max(axis=1) <= 6.0)        # > 2h from the sheet's edge
    ratio = g[inner, :2] / GRAD[:2]
    assert np.allclose(ratio[:, 0], ratio[:, 1], rtol=1e-4, atol=0)   # h varies by 1e-5
    scale = float(np.median(ratio))
    assert 1.0 + 1e-3 < scale < 1.1                                  # measured 1.040
    inplane = np.linalg.norm(g[:, :2] - GRAD[:2], axis=1) / np.linalg.norm(GRAD[:2])
    std = out[True]["std"]
    inplane_std = np.linalg.norm(std[:, :2] - GRAD[:2], axis=1) / np.linalg.norm(GRAD[:2])
    assert np.median(inplane_std[inner]) < np.median(inplane[inner])  # std does better there
    assert inplane[sheet].max() > 0.3                                # the sheet's edge
    assert np.array_equal(g[kind == 2], np.zeros((1, 3)))


def test_the_step_carries_on_guarded_and_stops_unguarded() -> None:
    """The same set (scaled into the open unit box, h solved by the step) through the solver's
    own evaluation: guarded, every acceleration is finite and the sheet is counted in the
    report's fall-backs; unguarded, the step raises on the non-finite accelerations (the
    driver's stop, with the last good snapshot) instead of carrying NaN on."""
    from helpers import solver

    from pysph_iad.core.errors import RuntimeFailure
    from pysph_iad.core.state import ParticleState

    pos, kind, h, _ = halo_set()
    n = len(pos)

    def state():
        return ParticleState(pos=pos / 150.0, vel=np.zeros((n, 3)), mass=np.full(n, 1.0 / n),
                             u=np.ones(n), h=h / 150.0, ids=np.arange(n))

    step = solver(3, "iad0", periodic=False, nb=50.0)
    s = state()
    rep = step.compute(s)
    assert np.isfinite(s.acc).all() and np.isfinite(s.dudt).all()
    assert rep.n_fallback >= np.count_nonzero(kind == 1)
    assert np.all(s.iad_fallback[np.isin(s.ids, np.flatnonzero(kind == 1))] == 1)
    step.iad_guard = False
    with pytest.raises(RuntimeFailure, match="non-finite acceleration"):
        step.compute(state())
