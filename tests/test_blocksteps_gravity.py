"""Self-gravity on block (individual) time steps: the tree walked for the active targets only
equals the full evaluation for them, bit for bit (octree, the step's k-d tree, the softening
correction); a small n = 3/2 polytrope on block steps conserves energy and stays with the
global-step run; a restart mid-block is bit-exact; 1 and 2 threads agree."""
from __future__ import annotations

import json
import tempfile
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from helpers import positions_of, restart_inside_a_block_matches, substep_with_its_input

from pysph_iad.io.diagnostics import read_diagnostics, read_series
from pysph_iad.run.driver import Run, run
from pysph_iad.scenes.loader import load_config
from pysph_iad.timestepping import blocksteps

ROOT = Path(__file__).resolve().parents[1]
N15 = ROOT / "inputs" / "polytrope_n1.5.nml"


@cache
def _star(n: int) -> str:
    """A briefly relaxed n = 3/2 star of n particles, written once per session."""
    out = Path(tempfile.mkdtemp(prefix=f"bsg_star{n}_"))
    cfg = _cfg(n, False, t_end=1e-3, relaxed="")
    run(cfg, output_dir=out, quiet=True, threads=2, max_steps=1)
    return str(out / "relaxed_star.hdf5")


def _cfg(n: int, individual: bool, t_end: float = 2.0, dt_snap: float = 1.0,
         relaxed: str | None = None, tree: str = "octree", preset: str = "paper"):
    """The shipped n = 3/2 namelist at n particles; &sph preset = ``preset`` (default 'paper':
    the summation density these tests were measured with; the shipped namelist's own is
    'continuity_ve', on block steps in tests/test_continuity_blocks.py)."""
    scene = {"particles": n, "relax_max_steps": 40}
    scene["relaxed_star"] = _star(n) if relaxed is None else relaxed
    return load_config(N15, {"polytrope": scene, "run": {"t_end": t_end},
                             "sph": {"preset": preset},
                             "gravity": {"tree": tree},
                             "timestep": {"individual": individual},
                             "output": {"plots": False, "dt_snap": dt_snap, "progress_every": 10**6}})


@pytest.mark.parametrize("tree", ["octree", "shared"])
def test_active_only_gravity_equals_the_full_evaluation(tree: str) -> None:
    """Inside a block, the partial evaluation's gravity (tree over every particle, walked for
    the active targets; correction's zeta from the active particles and their halo) gives
    the active particles the acc and phi of a full evaluation of the same state: the tree
    term walked for a mask on one state bit for bit; through the step (where the full
    evaluation builds its trees in another particle order, and the halo's IAD coefficients
    read the drifted densities of the second ring) measured phi to 3e-16 of max |phi| (0 in
    most substeps), acc to 2e-14 of max |a|; bounds 1e-12 and 1e-10. The inactive
    particles keep the phi of their last evaluation."""
    cfg = _cfg(600, True, tree=tree)
    r = Run(cfg, Path(tempfile.mkdtemp(prefix="bsg_eq_")), quiet=True)
    step = r.step
    grav = step.term("gravity")
    state = r.scene.setup(cfg, r.outdir)
    block = blocksteps.begin(state, step, 1.0)
    # a spread of levels (the star's own is ~2): halve the limits of a random third
    pick = np.random.default_rng(3).random(state.n) < 0.33
    state.level[pick] += 2
    state.tick1[:] = blocksteps._steplen(state.level)
    checked = 0
    for _ in range(5):
        phi_before = state.phi.copy()
        ids_before = state.ids.copy()
        (state, _, _, nact), full = substep_with_its_input(state, step, block)
        act = np.flatnonzero(state.active)
        if act.size == state.n:
            continue
        checked += 1
        at = lambda idx: positions_of(full.ids)(state.ids[idx])  # noqa: E731
        # the tree term alone, walked for the active targets, on the same state
        mask = np.zeros(full.n, dtype=np.int32)
        mask[at(act)] = 1
        if tree == "shared":
            g_all = grav.gravity.kdtree(full.pos, full.mass, full.h, step.search)
            sentinel = (np.full((full.n, 3), 7.0), np.full(full.n, 7.0))
            g_act = grav.gravity.kdtree(full.pos, full.mass, full.h, step.search, out=sentinel, mask=mask)
        else:
            g_all = grav.gravity.tree(full.pos, full.mass, full.h)
            sentinel = (np.full((full.n, 3), 7.0), np.full(full.n, 7.0))
            g_act = grav.gravity.tree(full.pos, full.mass, full.h, out=sentinel, mask=mask)
        on = mask != 0
        assert np.array_equal(g_act.acc[on], g_all.acc[on]) and np.array_equal(g_act.phi[on], g_all.phi[on])
        assert np.all(g_act.acc[~on] == 7.0) and np.all(g_act.phi[~on] == 7.0)   # untouched
        # the evaluation: the active particles' phi is the full one's, their acc to rounding
        step.compute(full, predicted=True)                  # (puts it in its tree order)
        dphi = np.max(np.abs(state.phi[act] - full.phi[at(act)])) / np.max(np.abs(full.phi))
        acc = full.acc[at(act)]
        assert dphi < 1e-12, dphi
        assert np.max(np.abs(state.acc[act] - acc)) < 1e-10 * np.max(np.abs(acc))
        # the inactive particles keep the phi of their last evaluation
        ina = np.flatnonzero(~state.active.astype(bool))
        was = positions_of(ids_before)(state.ids[ina])
        assert np.array_equal(state.phi[ina], phi_before[was])
    assert checked >= 2


def test_correction_for_the_active_particles_equals_the_full_one() -> None:
    """The softening correction with zeta over every particle and the acceleration for a
    mask: the masked entries equal the full correction's bit for bit, the others are 0."""
    cfg = _cfg(600, False)
    r = Run(cfg, Path(tempfile.mkdtemp(prefix="bsg_corr_")), quiet=True)
    state = r.scene.setup(cfg, r.outdir)
    r.step.compute(state)
    g, s = r.step.term("gravity").gravity, r.step.search
    args = (state.pos, state.mass, state.h, state.rho, state.omega, s.noff, s.nnb, s.nlist)
    full, zeta = g.correction(*args)
    mask = (np.random.default_rng(1).random(state.n) < 0.2).astype(np.int32)
    part, zeta_p = g.correction(*args, amask=mask)
    on = mask != 0
    assert np.array_equal(part[on], full[on]) and np.all(part[~on] == 0.0)
    assert np.array_equal(zeta_p, zeta)
    assert np.max(np.abs(full)) > 0


@cache
def _polytrope(individual: bool):
    out = Path(tempfile.mkdtemp(prefix=f"bsg_run_{individual}_"))
    cfg = _cfg(600, individual)
    res = run(cfg, output_dir=out, quiet=True, threads=2)
    return cfg, res, out


def test_polytrope_on_block_steps_conserves_energy_and_matches_global_steps() -> None:
    """The briefly relaxed 600-particle star over 2 s (~0.2 of its radial period; blocks of
    1 s, every particle synchronised at t = 1, 2). Measured: dE/E0 at the block ends 1.5e-5,
    3.1e-5 (global steps 7.4e-6, 1.4e-5); over every substep up to 7.9e-4 (global 1.4e-5):
    an inactive particle's phi is that of its last evaluation, so mid-block E_pot mixes
    potentials of different times (the 1000-particle star: 2.1e-4); R_s and rho_c within
    1.3e-5 and 4.7e-5 of the global run's, with 25 N particle updates against 34 N. Bounds:
    1e-4 at the block ends, 3e-3 over the substeps, 2e-3 relative in R_s and rho_c."""
    cfg, res, out = _polytrope(True)
    _, res_g, out_g = _polytrope(False)
    d = read_diagnostics(out / "diagnostics.csv")
    de = (d["e_tot"] - d["e_tot"][0]) / abs(d["e_tot"][0])
    ends = np.abs(d["time"] - np.round(d["time"])) < 1e-9
    assert ends.sum() >= 3                  # t = 0, 1, 2
    assert np.max(np.abs(de[ends])) < 1e-4, de[ends]
    assert np.max(np.abs(de)) < 3e-3, np.max(np.abs(de))
    assert res.updates < 0.9 * res_g.updates, (res.updates, res_g.updates)
    rep = json.loads((out / "polytrope_report.json").read_text())
    rep_g = json.loads((out_g / "polytrope_report.json").read_text())
    assert abs(rep["r_s"] / rep_g["r_s"] - 1) < 2e-3, (rep["r_s"], rep_g["r_s"])
    assert abs(rep["rho_c"] / rep_g["rho_c"] - 1) < 2e-3, (rep["rho_c"], rep_g["rho_c"])
    s = read_series(out / "scene_diagnostics.csv")
    assert s["step"].size == d["step"].size


def test_gravity_run_restarts_mid_block_bit_exactly(tmp_path: Path) -> None:
    cfg = _cfg(600, True, t_end=1.0, dt_snap=1.0)
    restart_inside_a_block_matches(cfg, tmp_path, 5, 12, ("pos", "vel", "u", "h", "rho", "acc", "phi",
                                                          "tick0", "tick1", "level", "dt_limit"))


@pytest.mark.parametrize("tree", ["octree", "shared"])
def test_thread_count_does_not_change_gravity_on_block_steps(tmp_path: Path, tree: str) -> None:
    cfg = _cfg(600, True, tree=tree)
    one = run(cfg, output_dir=tmp_path / "t1", quiet=True, threads=1, max_steps=8).state
    two = run(cfg, output_dir=tmp_path / "t2", quiet=True, threads=2, max_steps=8).state
    assert len(np.unique(one.level)) >= 2 or np.any(one.active == 0)
    for name in ("pos", "vel", "u", "h", "acc", "phi", "level", "tick1"):
        assert np.array_equal(getattr(one, name), getattr(two, name)), name


def test_merger_braking_on_block_steps_closes_the_energy_budget(tmp_path: Path) -> None:
    """The merger's braking (a per-particle drag) is applied to the active particles only:
    the tiny binary of tests/test_wd_merger.py (2 x 300 particles, k0 = 0.5, P = 1.5 s,
    blocks of 1 s) runs on block steps (no fall-back) with 0.81x the particle updates, and
    its energy budget e_tot - W closes at the block ends, less well than on global steps.
    Measured: |d(e_tot - W)| at t = 1, 2, 3: 0.33%, 1.01%, 1.07% of |W| (global 0.17%,
    0.23%, 0.26%); W 0.94% above the global run's; Lz/Lz0 at t = 3 0.7034 against 0.7081
    (2^-0.5 = 0.7071 is the drag's exact total). Most of it is made just after t = P, where
    k(t) drops to 0: a particle whose step opened before P keeps the drag of its last
    evaluation over its half kick past P (a long step: up to the block's length), while the
    driver's W (the power of the synchronised state, trapezoidal over substeps) is 0 there;
    global steps make that error for one short step only (outputs every 0.5 s, a block end
    at P, give the same numbers). Bounds: 2% of |W|, W within 2%. Those figures are without
    the strict pairs of the limiter (&timestep limiter_dlnrho = 0: 28,640 updates, 0.81x);
    with them, as shipped (0.05), the budget closes to 0.47% of |W| but the small stars'
    particles, whose rho moves by more than 5% over a step, stay on their neighbours'
    levels: 36,114 updates, 1.02x the global steps'."""
    from test_wd_merger import merger_config

    from pysph_iad.scenes.wd_merger.binary import relaxed_star
    star = tmp_path / "star.hdf5"
    relaxed_star(merger_config(star), log=lambda *_: None)
    out = {}
    for key, ts in (("strict", {"individual": True}),
                    ("loose", {"individual": True, "limiter_dlnrho": 0.0}),
                    ("global", {"individual": False})):
        cfg = merger_config(star, timestep=ts)
        r = Run(cfg, tmp_path / key, quiet=True)
        assert r.individual == ts["individual"], r.fallback_note
        res = r.execute()
        d = read_diagnostics(tmp_path / key / "diagnostics.csv")
        ends = np.abs(d["time"] - np.round(d["time"])) < 1e-9
        out[key] = (res, d, ends)
    res_g, d_g, _ = out["global"]
    budgets = {}
    for key in ("strict", "loose"):
        res, d, ends = out[key]
        work, work_g = d["e_work"][-1], d_g["e_work"][-1]
        budgets[key] = np.max(np.abs(d["e_budget"][ends] - d["e_budget"][0])) / abs(work)
        assert work < 0 and abs(work / work_g - 1) < 0.02, (key, work, work_g)
        assert budgets[key] < 2e-2, (key, budgets)
    assert budgets["strict"] < budgets["loose"], budgets
    assert out["loose"][0].updates < 0.9 * res_g.updates, (out["loose"][0].updates, res_g.updates)
