"""The time-to-solution issue's bounds on the neighbour count and the block steps' limiter:
the count ceiling (&sph nb_ceiling) on a hollow centre, h from the count with the integrated
density (&sph continuity_h), the counts of the shipped blast, the strict pairs of the
limiter (&timestep limiter_dlnrho), and the shipped deposit (Phantom's set-up)."""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from helpers import solver

from pysph_iad import lib
from pysph_iad.core.errors import ConfigError
from pysph_iad.core.extension import _core
from pysph_iad.core.state import ParticleState
from pysph_iad.io.diagnostics import read_diagnostics
from pysph_iad.scenes.loader import config_from_text, load_config
from pysph_iad.timestepping import blocksteps

ROOT = Path(__file__).resolve().parents[1]


def _hollow(seed: int = 1) -> np.ndarray:
    """A thin dense shell (20,000 points at r = 0.30-0.32) around 8 points near its centre:
    the centre's kernel must reach the shell to hold its mass (a blast's hollow centre)."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(20000, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    shell = d * (0.3 + 0.02 * rng.random(20000))[:, None]
    return np.vstack([shell, 0.05 * rng.normal(size=(8, 3))]) + 0.5


def _counts(pos: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Particles (itself included) within 2 h_a of each a, by direct distances (unit box)."""
    from scipy.spatial import cKDTree
    tree = cKDTree(pos, boxsize=1.0)
    return np.array([len(tree.query_ball_point(pos[i], 2 * h[i] * (1 - 1e-12))) for i in range(len(pos))])


def test_the_ceiling_bounds_a_hollow_centre() -> None:
    """Without the ceiling the 8 central points solve h with ~1,000 particles within 2h (their
    kernels reach into the shell); with it (2 nb, the default) every particle holds at most
    200, the 8 get an h below their solved one, the others keep theirs exactly."""
    pos = _hollow()
    free = lib.Particles(pos, np.ones(len(pos)), box=[1, 1, 1], nb=100, nb_ceiling=0.0)
    capped = lib.Particles(pos, np.ones(len(pos)), box=[1, 1, 1], nb=100)
    n_free, n_cap = _counts(pos, free.h), _counts(pos, capped.h)
    assert n_free[-8:].min() > 500
    assert n_cap.max() <= 200 and (n_cap[-8:] == 200).all()
    lowered = capped.h < free.h * (1 - 1e-9)
    assert lowered[-8:].all()
    np.testing.assert_allclose(capped.h[~lowered], free.h[~lowered], rtol=1e-12)
    assert (capped.omega[lowered] >= 1.0).all()       # h no longer follows rho there


def test_the_ceiling_is_counted_and_validated() -> None:
    pos = _hollow()
    n = len(pos)
    st = ParticleState(pos=pos - 0.5, vel=np.zeros((n, 3)), mass=np.full(n, 1.0 / n),
                       u=np.ones(n), h=np.full(n, 0.03), ids=np.arange(n))
    step = solver(3, nb=100)
    report = step.compute(st)
    assert report.nb_ceiling_hits == step.search.nceil >= 8
    assert report.nneigh_max <= 200
    for bad in (0.5, 1.0):
        with pytest.raises(ConfigError, match="nb_ceiling"):
            config_from_text(f"&run scene='sedov', t_end=0.1 /\n&sph nb_ceiling = {bad} /")


def _shipped_sedov(nside: int, **over) -> tuple:
    sets = {"sedov": {"nside": nside}, "output": {"plots": False, "dt_snap": 0.05}, **over}
    cfg = load_config(ROOT / "inputs" / "sedov.nml", sets)
    out = Path(tempfile.mkdtemp(prefix=f"bounds_sedov{nside}_"))
    from pysph_iad.run.driver import run
    res = run(cfg, output_dir=out, quiet=True, threads=2)
    return cfg, res, read_diagnostics(out / "diagnostics.csv")


@pytest.mark.parametrize("preset", ["continuity_ve", "paper"])
def test_the_shipped_blast_keeps_its_neighbour_counts(preset: str) -> None:
    """The shipped Sedov (block steps, Phantom's deposit) at 16^3: the largest count over
    every substep is at most 2 nb in both presets (measured 200, with 64 and 128 particles
    held at the ceiling at most; before this issue the
    default's ran to 1,437 at 32^3, the paper's to 555); the ceiling acts (counted)."""
    cfg, res, d = _shipped_sedov(16, sph={"preset": preset})
    assert d["nneigh_max"].max() <= 2 * cfg.sph.nb
    assert d["nb_ceiling_hits"].max() > 0
    assert 0.8 * cfg.sph.nb < d["nneigh_mean"].min() and d["nneigh_mean"].max() < 1.2 * cfg.sph.nb


def test_h_from_the_integrated_rho_lets_the_count_run_away() -> None:
    """What the count-based h of the integrated density prevents: with h = eta (m/rho)^(1/3)
    of the integrated rho (continuity_h = 'density') the same 16^3 blast's hollow centre
    reaches far more than 2 nb (measured 446, with no ceiling to hold it: that h has no solve)."""
    cfg, res, d = _shipped_sedov(16, sph={"continuity_h": "density"})
    assert cfg.sph.density == "continuity"
    assert d["nneigh_max"].max() > 2 * cfg.sph.nb


def test_the_limiter_takes_a_strict_pair_to_one_level() -> None:
    """fortran list_gather_limit on a chain of lists: a's cap is factor x the smallest limit
    among its neighbours, and 1 x it where the pair holds a particle whose density would move
    by more than dlnrho over its limit (an active neighbour counts with its new limit)."""
    # a (0) lists b (1) and c (2); b is inactive, limit 1.0; c active, new limit 0.5
    noff = np.array([0, 2, 2, 2], dtype=np.int64)
    nnb = np.array([2, 0, 0], dtype=np.int32)
    nlist = np.array([2, 3], dtype=np.int32)            # 1-based
    active = np.array([1, 0, 1], dtype=np.int8)
    dt_part = np.array([4.0, 9.0, 0.5])
    dt_limit = np.array([9.0, 1.0, 9.0])
    rho = np.ones(3)

    def cap(drhodt, dlnrho=0.05, factor=2.0):
        out = np.zeros(3)
        _core.list_gather_limit(noff, nnb, nlist, np.array([1], dtype=np.int32), active, dt_part,
                                dt_limit, np.asarray(drhodt, dtype=float), rho, dlnrho, factor, out)
        return out[0]
    assert cap([0.0, 0.0, 0.0]) == 2.0 * 0.5            # factor x c's new limit
    assert cap([0.0, 0.0, 0.2]) == 0.5                  # c: 0.2 x 0.5 = 0.1 > 0.05: strict
    assert cap([0.0, 0.02, 0.0]) == 2.0 * 0.5           # b strict (0.02 x 1 = 0.02): not the min
    assert cap([0.0, 0.2, 0.0]) == 1.0                  # b strict: 1 x its 1.0 beats 2 x 0.5
    assert cap([0.02, 0.0, 0.0]) == 0.5                 # a itself strict (0.02 x 4 = 0.08)
    assert cap([0.0, 0.0, 0.2], dlnrho=0.0) == 1.0      # off: factor everywhere
    limiter = blocksteps.Limiter.from_config(load_config(ROOT / "inputs" / "sedov.nml"))
    assert (limiter.factor, limiter.dlnrho) == (2.0, 0.06)      # the shipped namelist's


def test_the_shipped_deposit_is_phantoms() -> None:
    """&sedov deposit = 'phantom' (shipped): u proportional to the M4 kernel W(r, h_s), h_s = 2.4
    spacings (Phantom's setup_sedov: 2 hfact dx, hfact 1.2), over r < 4.8 spacings, so 480
    heated particles of the cubic lattice at any resolution, and sum m u = E exactly (written
    here from the kernel's formula, independently of the code's table)."""
    from pysph_iad.scenes.sedov.blast import setup
    for nside in (16, 24):
        cfg = load_config(ROOT / "inputs" / "sedov.nml", {"sedov": {"nside": nside}})
        assert cfg.scene.deposit == "phantom"
        st = setup(cfg)
        dx = 1.0 / nside
        q = np.linalg.norm(st.pos, axis=1) / (2.4 * dx)
        w = np.where(q < 1, 1 - 1.5 * q**2 + 0.75 * q**3, np.where(q < 2, 0.25 * (2 - q) ** 3, 0.0))
        u_amb = cfg.scene.p_ambient / ((cfg.eos.gamma - 1) * cfg.scene.rho0)
        blast = st.u - u_amb
        assert (blast > 0).sum() == (w > 0).sum() == 480
        # (the code interpolates the kernel's table: 0.4% off in the last particles of the
        # tail, where W is 1e-4 of its peak)
        want = cfg.scene.e_blast * w / np.sum(st.mass * w)
        np.testing.assert_allclose(blast, want, rtol=1e-3, atol=1e-6 * want.max())
        assert np.sum(st.mass * blast) == pytest.approx(cfg.scene.e_blast, rel=1e-12)
