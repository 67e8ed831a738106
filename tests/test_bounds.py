"""Isolated particles and tiny groups: h bounded by &sph h_max (the box on an open box), Omega
by omega_min, the IAD tensor refused below iad_min_neigh neighbours; each hit counted in the
force report and in diagnostics.csv."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from helpers import config, lattice_state, solver

from pysph_iad.core.state import ParticleState
from pysph_iad.io.diagnostics import BOUND_COLUMNS, COLUMNS, read_diagnostics


def _state(pos: np.ndarray, h: float = 0.05) -> ParticleState:
    n = pos.shape[0]
    return ParticleState(pos=pos, vel=np.zeros((n, 3)), mass=np.full(n, 1e-3), u=np.ones(n),
                         h=np.full(n, h), ids=np.arange(n))


def test_two_particles_in_an_open_box_keep_h_bounded() -> None:
    step = solver(3, periodic=False)
    st = _state(np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]]))
    report = step.compute(st)                      # no failure
    assert step.search.h_cap == 1.0                # the box's largest side
    assert (st.h <= 1.0).all() and (st.h > 0.99).all()
    assert (st.omega >= 0.2).all() and np.isfinite(st.acc).all()
    assert report.h_max_hits == 2 and report.omega_min_hits == 2
    assert report.iad_min_neigh_hits == 2 and report.n_fallback == 2


def test_h_max_key() -> None:
    step = solver(3, periodic=False, sph={"h_max": 0.3})
    st = _state(np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]]))
    report = step.compute(st)
    assert (st.h <= 0.3).all() and report.h_max_hits == 2


def test_three_particles_split_off_a_lattice() -> None:
    """A lattice in an open box and three particles far from it: only the three are held."""
    lat = lattice_state(3, 8, nb=50)
    trio = np.array([[0.45, 0.45, 0.45], [0.46, 0.45, 0.45], [0.45, 0.46, 0.45]])
    pos = np.vstack([lat.pos * 0.5 - 0.2, trio])
    st = _state(pos, h=0.05)
    st.mass[:] = 1.0 / pos.shape[0]
    step = solver(3, periodic=False, nb=50)
    report = step.compute(st)
    far = np.arange(pos.shape[0] - 3, pos.shape[0])
    assert (st.omega[far] >= 0.2).all()              # was 0.022: the pressure force x45
    assert report.omega_min_hits >= 3 and report.omega_min_hits == int((st.omega <= 0.2).sum())
    assert (st.iad_fallback[far] == 1).all()         # 3 neighbours: no tensor
    inner = np.setdiff1d(np.arange(pos.shape[0]), far)
    assert (st.omega[inner] > 0.2).sum() > 0.9 * inner.size


def test_four_particles_fall_back_from_the_tensor() -> None:
    step = solver(3, periodic=False, nb=30)
    tet = 0.02 * np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    st = _state(tet)
    report = step.compute(st)
    assert (st.nneigh == 4).all()
    assert (st.iad_fallback == 1).all() and report.iad_min_neigh_hits == 4
    tau = step.kernel.tau_coef * st.h**2
    np.testing.assert_array_equal(step.cij[0], 1.0 / tau)   # the vector form
    assert not step.cij[3:].any()


def test_a_normal_lattice_hits_no_bound() -> None:
    step = solver(3, periodic=True, nb=50)
    st = lattice_state(3, 8, jitter=0.2, nb=50)
    report = step.compute(st)
    assert (report.h_max_hits, report.omega_min_hits, report.iad_min_neigh_hits) == (0, 0, 0)


def test_diagnostics_have_the_bound_columns(tmp_path: Path) -> None:
    from pysph_iad.run.driver import run
    cfg = config(3, periodic=False, nb=30, sedov={"nside": 6},
                 output={"plots": False, "dir": str(tmp_path)})
    run(cfg, output_dir=tmp_path, max_steps=1, quiet=True)
    d = read_diagnostics(tmp_path / "diagnostics.csv")
    assert COLUMNS[:22][-1] == "wall"                  # the old columns keep their order
    assert COLUMNS[22:25] == ("h_max_hits", "omega_min_hits", "iad_min_neigh_hits")
    assert d["h_max_hits"].shape == d["step"].shape


def _random_box(n: int = 3000, seed: int = 1) -> ParticleState:
    pos = np.random.default_rng(seed).random((n, 3)) - 0.5
    return ParticleState(pos=pos, vel=np.zeros((n, 3)), mass=np.full(n, 1.0 / n), u=np.ones(n),
                         h=np.full(n, 0.06), ids=np.arange(n))


def test_count_floor_gives_every_particle_a_quarter_of_nb() -> None:
    """Random points, sinc n = 5, nb = 50: the h solve alone leaves about 50 of 3000 particles
    on 5-9 neighbours (close clumps make the summation density high at a small h). With the
    floor (&sph nb_floor = 0.25: 13 particles within 2h) they get the smallest h that holds 13; the
    other particles keep exactly the h of the plain solve."""
    free = _random_box()
    plain = solver(3, nb=50, sph={"nb_floor": 0.0})
    plain.compute(free)
    few = free.nneigh < 13
    assert 20 < few.sum() < 300 and free.nneigh.min() <= 9     # the trouble is real
    st = _random_box()
    step = solver(3, nb=50, sph={"nb_floor": 0.25})
    report = step.compute(st)
    assert st.nneigh.min() >= 13
    order = np.argsort(st.ids)
    free_order = np.argsort(free.ids)
    raised = st.omega[order] == 1.0
    assert report.nb_floor_hits == int(few.sum()) == int(raised.sum())
    np.testing.assert_array_equal(raised, few[free_order])
    h_floor, h_plain = st.h[order], free.h[free_order]
    assert (h_floor[raised] > h_plain[raised]).all()
    assert (h_floor[raised] < 3.0 * h_plain[raised]).all()    # the floor's reach
    np.testing.assert_array_equal(h_floor[~raised], h_plain[~raised])
    # the smallest h that holds 13: 13 within 2h, fewer within 2h(1 - 1e-5)
    assert step.search.nmin == 13
    for i in np.flatnonzero(st.omega == 1.0)[:20]:
        dx = st.pos - st.pos[i]
        dx -= np.round(dx)                                     # the unit periodic box
        r = np.sqrt((dx**2).sum(axis=1))
        assert (r < 2 * st.h[i]).sum() >= 13 > (r < 2 * st.h[i] * (1 - 1e-5)).sum()


def test_count_floor_counted_in_diagnostics(tmp_path: Path) -> None:
    from pysph_iad.run.driver import run
    cfg = config(3, periodic=True, nb=50, sedov={"nside": 10, "perturb": 0.5},
                 sph={"nb_floor": 0.5}, output={"plots": False, "dir": str(tmp_path)})
    run(cfg, output_dir=tmp_path, max_steps=1, quiet=True)
    d = read_diagnostics(tmp_path / "diagnostics.csv")
    assert BOUND_COLUMNS[-2:] == ("nb_floor_hits", "nb_ceiling_hits")
    assert (d["nb_floor_hits"] > 0).all() and (d["nneigh_min"] >= 25).all()
