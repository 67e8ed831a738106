"""Individual (block) time steps (pysph_iad.timestepping.blocksteps): energy, accuracy against global steps,
the limiter, restarts mid-block, thread independence, the fall-back for unsupported terms."""
from __future__ import annotations

import tempfile
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from helpers import positions_of, restart_inside_a_block_matches, substep_with_its_input
from sedov_runs import sedov_text

from pysph_iad.io.diagnostics import read_diagnostics
from pysph_iad.io.snapshot import read_snapshot
from pysph_iad.run.driver import Run, run
from pysph_iad.scenes.loader import config_from_text
from pysph_iad.scenes.sedov import measure
from pysph_iad.timestepping import blocksteps


def _cfg(nside: int, individual: bool, extra: str = "", courant: float = 0.18, force: float = 0.25):
    # the per-pair signal velocity; courant 0.18 (force 0.25): the energy-safe factor of the
    # first block-step measurements; benchmarks/time_to_solution.py now runs 0.3 with force 0.1
    text = sedov_text(nside, "iad0").replace("  courant = 0.2", f"  courant = {courant}").replace(
        "  force = 0.25", f"  force = {force}").replace(
        "  signal = 'particle'\n  individual = .false.",
        f"  signal = 'pair'\n  individual = {'.true.' if individual else '.false.'}" + extra)
    return config_from_text(text, f"<sedov {nside} individual={individual} courant={courant}>")


@cache
def sedov16(individual: bool, courant: float = 0.18, force: float = 0.25):
    """(cfg, result, max |dE|/E0 over every row of diagnostics.csv, dE/E0 at the block ends
    t = 0.05 and 0.1, where every particle is synchronised)."""
    cfg = _cfg(16, individual, courant=courant, force=force)
    out = Path(tempfile.mkdtemp(prefix=f"blocks16_{individual}_"))
    res = run(cfg, output_dir=out, quiet=True, threads=2)
    d = read_diagnostics(out / "diagnostics.csv")
    de = (d["e_tot"] - d["e_tot"][0]) / abs(d["e_tot"][0])
    synced = [float(de[np.argmin(np.abs(d["time"] - t))]) for t in (0.05, 0.1)]
    return cfg, res, float(np.max(np.abs(de))), synced


def test_individual_steps_conserve_energy_and_match_global_accuracy() -> None:
    """The issue's target is |dE|/E0 < 1e-3. With the halo and the limiter at factor 2,
    measured at 16^3 (courant 0.18, per-pair signal velocity): dE/E0 at the block ends -7.9e-4
    (t = 0.05) and -8.8e-4 (t = 0.1) against the global steps' -7.3e-4 and -7.8e-4 (before
    the halo: +1.05e-3 and +1.33e-3); over every substep the largest |dE|/E0 is 1.21e-3, at
    t = 0.0164, where the 8 hot central particles are half-way through a step and their
    predicted u (the rate of the step's start) lags the quickly falling cooling rate: it is
    back to -8.1e-4 one substep later. At 32^3: 9.3e-4 over the run, -8.7e-4 at t = 0.1; at
    64^3 (not a default test) 1.95e-3, a late drift from t ~ 0.01 not resolved yet."""
    cfg, res, drift, synced = sedov16(True)
    _, res_g, drift_g, synced_g = sedov16(False)
    for e, e_g in zip(synced, synced_g):
        assert abs(e) < 1e-3, synced
        assert abs(e - e_g) < 2e-4, (synced, synced_g)
    assert drift < 1.5e-3, drift          # the mid-step prediction above, a regression bound
    l1, l1_g = measure(cfg, res.state)["l1_density"], measure(cfg, res_g.state)["l1_density"]
    # margin 0.01 (about 10% of L1 at 16^3): the spread of L1 between global-step runs whose
    # Courant factors differ by 0.1 is a few 1e-3 at this size
    assert abs(l1 - l1_g) < 0.01, (l1, l1_g)
    # and the point of it: fewer particle updates than N per global step
    assert res.updates < 0.8 * res_g.updates, (res.updates, res_g.updates)


def test_individual_steps_at_the_time_to_solution_criterion() -> None:
    """benchmarks/time_to_solution.py's criterion: Phantom's Courant factor 0.3 with the
    acceleration criterion at 0.1 (which shortens the explosion's first steps, where the
    energy error is made). Measured at 16^3 (outputs every 0.05): dE/E0 at the block ends
    +7.0e-4 and +5.5e-4 against the global steps' -3.4e-4 and -3.9e-4 (the block steps' own
    error, of either sign, is ~1e-3 at this factor: README "Time to solution"; at 0.18 it is
    ~1e-4), L1 0.1092 against 0.1090, 0.65x the global steps' updates. The bound is the issue's
    1e-3 at the block ends; over every substep the largest |dE|/E0 is 1.5e-3 (particles
    half-way through a step counted with their predicted u and v), not bounded here."""
    cfg, res, _, synced = sedov16(True, 0.3, 0.1)
    _, res_g, _, synced_g = sedov16(False, 0.3, 0.1)
    for e, e_g in zip(synced, synced_g):
        assert abs(e) < 1e-3 and abs(e_g) < 1e-3, (synced, synced_g)
    l1, l1_g = measure(cfg, res.state)["l1_density"], measure(cfg, res_g.state)["l1_density"]
    assert abs(l1 - l1_g) < 0.01, (l1, l1_g)          # the margin of the test above
    assert res.updates < 0.8 * res_g.updates, (res.updates, res_g.updates)


def test_limiter_wakes_the_neighbours_of_an_arriving_shock() -> None:
    """Ahead of the blast the gas is cold and at rest (level 0: one step per block); as the
    shock comes, particles next to short-step neighbours are woken (their step cut short),
    and no active particle keeps a neighbour more than a factor 4 slower."""
    cfg = _cfg(12, True)
    r = Run(cfg, Path(tempfile.mkdtemp(prefix="blocks_wake_")), quiet=True)
    state = r.scene.setup(cfg, r.outdir)
    block = blocksteps.begin(state, r.step, 0.05)
    assert state.level.min() == 0 and state.level.max() >= 4   # cold halo on the block's step
    woken = 0
    for _ in range(12):
        state, _, _, nact = blocksteps.block_substep(state, r.step, block)
        woken += block.woken
        a, b = blocksteps._pairs(r.step, state.n)
        on = state.active[a] != 0          # the active particles' lists (the halo has its own)
        assert np.all(state.level[b[on]] >= state.level[a[on]] - 2)
    assert woken > 0


def test_halo_gives_the_active_particles_the_rates_of_a_full_evaluation() -> None:
    """The partial evaluation solves h, rho and Omega of the inactive particles in the active
    ones' lists (the halo) exactly as a full evaluation of the same state does (bit for bit),
    and their IAD coefficients up to the drifted densities of the second ring; so the active
    particles' rates are those of the full evaluation to rounding. Measured here: 3e-14 of
    max |a| at most; without the halo (&timestep halo = 'predicted', the default: the last
    evaluation's geometry, drifted) up to 2e-3."""
    cfg = _cfg(12, True, extra="\n  halo = 'solved'")
    r = Run(cfg, Path(tempfile.mkdtemp(prefix="blocks_halo_")), quiet=True)
    step = r.step
    state = r.scene.setup(cfg, r.outdir)
    block = blocksteps.begin(state, step, 0.05)
    halos = 0
    for _ in range(8):
        (state, _, _, _), full = substep_with_its_input(state, step, block)
        act = np.flatnonzero(state.active)
        a, b = blocksteps._pairs(step, state.n)
        read = np.unique(b[state.active[a] != 0])
        halo = np.setdiff1d(read, act)
        assert np.isin(read, step.geo_act - 1).all()       # every neighbour read was solved
        halos += halo.size
        step.compute(full, predicted=True)                  # the same state, every particle
        where = positions_of(full.ids)
        at = lambda idx: where(state.ids[idx])  # noqa: E731
        for name in ("h", "rho", "omega"):
            assert np.array_equal(getattr(state, name)[halo], getattr(full, name)[at(halo)]), name
        c_full = full.cij[at(halo)]
        assert np.max(np.abs(state.cij[halo] - c_full)) < 1e-6 * np.max(np.abs(c_full))
        acc = full.acc[at(act)]
        assert np.max(np.abs(state.acc[act] - acc)) < 1e-10 * np.max(np.abs(acc))
        dudt = full.dudt[at(act)]
        assert np.max(np.abs(state.dudt[act] - dudt)) < 1e-10 * np.max(np.abs(dudt))
    assert halos > 0


def test_restart_mid_block_is_bit_exact(tmp_path: Path) -> None:
    cfg = _cfg(10, True)
    restart_inside_a_block_matches(cfg, tmp_path, 6, 14, ("pos", "vel", "u", "h", "rho", "acc", "dudt",
                                                          "tick0", "tick1", "level", "dt_limit", "cij"))


def test_a_global_step_snapshot_restarts_on_block_steps(tmp_path: Path) -> None:
    """A run on global steps, then restarted from its snapshot with individual = .true.: the
    block steps start afresh at the snapshot's time (a message says so) and the blast goes on
    conserving energy as a block-step run does; before, the restart stopped asking for the
    bin-state datasets the global run never wrote."""
    glob = run(_cfg(10, False), output_dir=tmp_path / "g", quiet=True, threads=2, max_steps=10)
    snap = glob.snapshots[-1]
    assert not blocksteps.has_bin_state(snap)
    rest = run(_cfg(10, True), output_dir=tmp_path / "g", restart=snap, quiet=True, threads=2,
               max_steps=30)
    assert rest.state.time > glob.state.time and rest.state.has("tick1")
    assert (rest.state.level >= 0).all() and len(np.unique(rest.state.level)) > 1
    e = read_diagnostics(tmp_path / "g" / "diagnostics.csv")["e_tot"]
    assert np.max(np.abs(e - e[0])) / abs(e[0]) < 1.5e-3     # the block steps' bound above
    assert blocksteps.has_bin_state(rest.snapshots[-1])


def test_thread_count_does_not_change_block_steps(tmp_path: Path) -> None:
    cfg = _cfg(10, True)
    one = run(cfg, output_dir=tmp_path / "t1", quiet=True, threads=1, max_steps=8).state
    two = run(cfg, output_dir=tmp_path / "t2", quiet=True, threads=2, max_steps=8).state
    for name in ("pos", "vel", "u", "h", "acc", "level", "tick1"):
        assert np.array_equal(getattr(one, name), getattr(two, name)), name


@pytest.mark.parametrize("word", ["conduction", "hydro"])
def test_unsupported_terms_fall_back_to_global_steps_with_a_message(word: str) -> None:
    """Conduction (evaluated for every particle) or no hydro term at all: global steps, said."""
    from dataclasses import replace
    cfg = _cfg(10, True)
    if word == "conduction":
        cfg = replace(cfg, conduction=replace(cfg.conduction, enabled=True, kappa=1e-3))
    else:
        cfg = replace(cfg, run=replace(cfg.run, evolve="energy_only"))
    r = Run(cfg, Path(tempfile.mkdtemp(prefix="blocks_fb_")))
    assert not r.individual
    assert "global steps" in r.fallback_note and word in r.fallback_note


def test_pair_signal_velocity_criterion_against_numpy() -> None:
    """signal = 'pair': dt_a = C h_a / v_sig,a with v_sig,a the largest over a and its
    neighbours of c_b (receding pairs) or max(c_a, c_b) - beta v_ab . r_ab / r_ab (approaching
    ones), recomputed here from the step's own lists; the force criterion where it is smaller
    (at rest, du/dt has no sign to limit)."""
    from helpers import lattice_state, solver
    st = lattice_state(3, 8, jitter=0.3, seed=4, nb=50, vel_scale=0.5)
    st.u[:] = np.random.default_rng(7).uniform(0.5, 2.0, st.n)     # sound speeds differ
    step = solver(3, "iad0", nb=50, timestep={"signal": "pair", "energy": 1.0})
    report = step.compute(st)
    s = step.search
    vsig = st.cs.copy()
    for a in range(st.n):
        b = s.nlist[s.noff[a]:s.noff[a] + s.nnb[a]] - 1          # Fortran's 1-based lists
        dx = st.pos[a] - st.pos[b]
        dx -= np.round(dx)                                  # the unit periodic box
        r = np.sqrt((dx**2).sum(axis=1))
        w = ((st.vel[a] - st.vel[b]) * dx).sum(axis=1) / r
        cand = np.where(w < 0, np.maximum(st.cs[a], st.cs[b]) - 2.0 * w, st.cs[b])
        vsig[a] = max(vsig[a], cand.max())
    amag = np.sqrt((st.acc**2).sum(axis=1))
    want = np.minimum(0.3 * st.h / vsig, 0.25 * np.sqrt(st.h / amag))
    want = np.where(st.dudt < 0, np.minimum(want, st.u / -st.dudt), want)
    np.testing.assert_allclose(step.dt_part, want, rtol=1e-12)
    assert report.dt == pytest.approx(want.min(), rel=1e-12)


def test_a_failure_inside_a_block_leaves_its_start_to_restart_from(tmp_path: Path, monkeypatch) -> None:
    """The substeps work in place (no copy of the state per substep): a failure inside a
    block writes the block's start, copied once, as the last good state, and the run restarts
    from it (the block replayed from its first substep)."""
    import pysph_iad.run.driver as driver
    from pysph_iad.core.errors import RuntimeFailure
    cfg = _cfg(10, True)
    calls = {"n": 0}
    real = driver.unphysical

    def failing(state):
        calls["n"] += 1
        return "a test failure" if calls["n"] == 5 else real(state)
    monkeypatch.setattr(driver, "unphysical", failing)
    with pytest.raises(RuntimeFailure, match="a test failure"):
        run(cfg, output_dir=tmp_path, quiet=True, threads=2)
    monkeypatch.setattr(driver, "unphysical", real)
    good = tmp_path / "snapshot_last_good.hdf5"
    state, meta = read_snapshot(good)
    assert int(meta.meta["BlockTick"]) == 0 and state.time == meta.meta["BlockStart"] == 0.0
    assert np.all(state.tick0 == 0)                  # every particle at the block's start
    rest = run(cfg, output_dir=tmp_path, restart=good, quiet=True, threads=2, max_steps=8)
    assert rest.state.time > 0 and np.all(np.isfinite(rest.state.u))
