"""Continuity density (``&sph density = 'continuity'``) on block time steps: each particle's
ln rho by its own kick-drift-kick, as u (``blocksteps._continuity_drift``), the partial
evaluation on the active particles and their halo with h from the predicted rho.

What is proved here: a partial evaluation gives the active particles the rates of a full
evaluation of the same (predicted) state, with self-gravity too; the 16^3 Sedov blast on block
steps conserves energy at the block ends as the global-step continuity run does, with its
accuracy and fewer particle updates; a restart mid-block is bit-exact (rho_half and the step's
rate of ln rho in the snapshot); a global-step snapshot restarts on block steps with its
integrated rho kept (not the summation's).
"""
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
from pysph_iad.scenes.loader import config_from_text, load_config
from pysph_iad.scenes.sedov import measure
from pysph_iad.timestepping import blocksteps

ROOT = Path(__file__).resolve().parents[1]


def _cfg(nside: int, individual: bool, diffusion: float = 0.0, preset: str = "paper",
         extra: str = ""):
    """The block-step tests' Sedov (per-pair signal velocity, courant 0.18) on the integrated
    rho (with the ell diffusion kappa = ``diffusion``; preset 'continuity_ve': the default
    preset's iad0, generalised volumes, its diffusion and relaxation; ``extra``: more
    &timestep lines)."""
    text = sedov_text(nside, "iad0", preset=preset).replace("  courant = 0.2", "  courant = 0.18").replace(
        "  signal = 'particle'\n  individual = .false.",
        f"  signal = 'pair'\n  individual = {'.true.' if individual else '.false.'}" + extra).replace(
        "  scheme = 'iad0'", "  scheme = 'iad0'\n  density = 'continuity'"
        + (f"\n  continuity_diffusion = {diffusion}" if diffusion else ""))
    assert "density = 'continuity'" in text
    return config_from_text(text, f"<sedov {nside} continuity individual={individual}>")


@cache
def sedov16(individual: bool, preset: str = "paper"):
    cfg = _cfg(16, individual, preset=preset)
    out = Path(tempfile.mkdtemp(prefix=f"cblocks16_{individual}_{preset}_"))
    res = run(cfg, output_dir=out, quiet=True, threads=2)
    d = read_diagnostics(out / "diagnostics.csv")
    de = (d["e_tot"] - d["e_tot"][0]) / abs(d["e_tot"][0])
    synced = [float(de[np.argmin(np.abs(d["time"] - t))]) for t in (0.05, 0.1)]
    return cfg, res, synced


def _check_partial_against_full(state, step, block, substeps: int, rtol: float = 1e-10) -> int:
    """Over ``substeps`` substeps: the active particles' acc, du/dt and drho/dt against a
    full evaluation of the state the partial one was given; returns the substeps checked.
    ``rtol``: 1e-10 where h follows from rho in closed form; with h from the count solve the
    two evaluations sum in their trees' orders and the Newton iteration may stop one step
    apart (|dh| < h_tol h), so they agree to about h_tol."""
    checked = 0
    for _ in range(substeps):
        (state, _, _, _), full = substep_with_its_input(state, step, block)
        act = np.flatnonzero(state.active)
        if act.size == state.n:
            continue
        checked += 1
        step.compute(full, predicted=True)
        at = positions_of(full.ids)
        idx = at(state.ids[act])
        for name in ("acc", "dudt", "drhodt"):
            ref = getattr(full, name)[idx]
            got = getattr(state, name)[act]
            # the halo's IAD coefficients are solved at the current positions as the full
            # evaluation's; rounding differs only by the sums' order (the trees' particle order)
            assert np.max(np.abs(got - ref)) < rtol * np.max(np.abs(ref)), name
        # the kernel sum over the same neighbours (summed in the lists' order)
        assert np.allclose(state.rho_sum[act], full.rho_sum[idx], rtol=max(1e-13, rtol), atol=0.0)
    return checked


@pytest.mark.parametrize("continuity_h", ["density", "count"])
@pytest.mark.parametrize("diffusion, preset", [(0.0, "paper"), (0.5, "paper"),
                                               (0.5, "continuity_ve")])
def test_partial_continuity_evaluation_is_the_full_one_for_the_active_particles(diffusion,
                                                                                preset,
                                                                                continuity_h) -> None:
    """With the solved halo (&timestep halo = 'solved'). (With the ell diffusion too: it
    reads the halo's rho_sum; and the default preset's generalised volumes, X = V^p of each
    particle's predicted rho, and its relaxation.) h from the integrated rho, or from the
    count (the default), whose solve agrees to its tolerance."""
    cfg = _cfg(12, True, diffusion, preset, extra="\n  halo = 'solved'")
    cfg = config_from_text(cfg.text.replace("  density = 'continuity'",
                                            f"  density = 'continuity'\n  continuity_h = '{continuity_h}'"), "<cblocks>")
    assert (cfg.sph.volume == "generalised") == (preset == "continuity_ve")
    assert cfg.sph.continuity_h == continuity_h
    r = Run(cfg, Path(tempfile.mkdtemp(prefix="cblocks_halo_")), quiet=True)
    state = r.scene.setup(cfg, r.outdir)
    block = blocksteps.begin(state, r.step, 0.05)
    assert r.step.continuity and state.has("rho_rate")
    rtol = 1e-10 if continuity_h == "density" else 1e-5
    assert _check_partial_against_full(state, r.step, block, 8, rtol) > 0


@pytest.mark.parametrize("preset", ["paper", "continuity_ve"])
def test_partial_continuity_evaluation_with_self_gravity(preset) -> None:
    """A small n = 3/2 star on block steps with the integrated rho, a spread of levels: the
    active particles' rates (hydro, tree gravity, the softening's continuity term from the
    active particles' and the halo's zeta; with the default preset also the generalised
    volumes' weights and the relaxation's energy term) are the full evaluation's."""
    cfg = load_config(ROOT / "inputs" / "polytrope_n1.5.nml", {
        "polytrope": {"particles": 600, "relax": "none"}, "run": {"t_end": 2.0},
        "sph": {"density": "continuity", "preset": preset}, "timestep": {"individual": True},
        "output": {"plots": False, "dt_snap": 1.0, "progress_every": 10**6}})
    r = Run(cfg, Path(tempfile.mkdtemp(prefix="cblocks_grav_")), quiet=True)
    state = r.scene.setup(cfg, r.outdir)
    block = blocksteps.begin(state, r.step, 1.0)
    pick = np.random.default_rng(3).random(state.n) < 0.33
    state.level[pick] += 2
    state.tick1[:] = blocksteps._steplen(state.level)
    assert _check_partial_against_full(state, r.step, block, 5) > 0


@pytest.mark.parametrize("preset", ["paper", "continuity_ve"])
def test_continuity_on_block_steps_conserves_energy_and_matches_global_accuracy(preset) -> None:
    """16^3, courant 0.18, as shipped otherwise (h from the count, the inactive neighbours
    predicted, the limiter strict where d ln rho over a step passes 0.05). Measured: dE/E0 at
    the block ends (t = 0.05, 0.1) -9.2e-4 and -1.02e-3 against the global-step continuity
    run's -7.0e-4 and -7.1e-4; with the solved halo -5.8e-4 and -6.0e-4; before this issue's
    changes (h from the integrated rho, solved halo, no strict pairs) -9.4e-4 and -9.9e-4;
    L1 0.0897 against 0.0960 then. The default preset's iad0 (generalised volumes, the
    diffusion and the relaxation) is in the same range. Bounds: the block steps' 1e-3 target
    with a tenth for rounding on another machine, the difference to the global run 4e-4 (the
    predicted neighbours' own error, 3.1e-4 here: README "Time to solution"), L1 within 0.01
    (the summation block-step test's margin), updates below 0.9x."""
    cfg, res, synced = sedov16(True, preset)
    _, res_g, synced_g = sedov16(False, preset)
    for e, e_g in zip(synced, synced_g):
        assert abs(e) < 1.1e-3, synced
        assert abs(e - e_g) < 4e-4, (synced, synced_g)
    l1, l1_g = measure(cfg, res.state)["l1_density"], measure(cfg, res_g.state)["l1_density"]
    assert abs(l1 - l1_g) < 0.01, (l1, l1_g)
    assert res.updates < 0.9 * res_g.updates, (res.updates, res_g.updates)


@pytest.mark.parametrize("preset", ["paper", "continuity_ve"])
def test_restart_mid_block_is_bit_exact_with_continuity(tmp_path: Path, preset) -> None:
    restart_inside_a_block_matches(_cfg(10, True, preset=preset), tmp_path, 6, 14,
                                   ("pos", "vel", "u", "h", "rho", "rho_half", "rho_rate", "acc",
                                    "dudt", "drhodt", "tick0", "tick1", "level"))


def test_a_global_continuity_snapshot_restarts_on_block_steps_with_its_rho(tmp_path: Path) -> None:
    glob = run(_cfg(10, False), output_dir=tmp_path / "g", quiet=True, threads=2, max_steps=10)
    snap = glob.snapshots[-1]
    start, _ = read_snapshot(snap)
    assert not np.allclose(start.rho, start.rho_sum)        # the integrated rho is its own
    seen = {}
    r = Run(_cfg(10, True), tmp_path / "g", quiet=True)
    compute = r.step.compute

    def first(st, **kw):
        seen.setdefault("rho", st.rho.copy())
        seen.setdefault("ids", st.ids.copy())
        return compute(st, **kw)
    r.step.compute = first
    rest = r.execute(restart=snap, max_steps=10)
    where = positions_of(start.ids)
    assert np.array_equal(seen["rho"], start.rho[where(seen["ids"])])
    e = read_diagnostics(tmp_path / "g" / "diagnostics.csv")["e_tot"]
    assert np.max(np.abs(e - e[0])) / abs(e[0]) < 1.5e-3
    assert rest.state.has("rho_rate") and blocksteps.has_bin_state(rest.snapshots[-1])
