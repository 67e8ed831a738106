"""The IAD0 matrix summed in the h solve (``Step.fused_tau``): with the integrated density,
generalised volumes and h from the neighbour count (the default preset), the count solve
already holds each particle's candidates at its solved h and the volumes X_b, so it sums tau
there (fortran/hydro/density.f90, use_w2 = 2), the IAD pass only inverts it (iad_from_tau) and the
hydro term's pair loop shrinks the superset lists to the exact ones. These tests hold it to
the separate IAD pass it replaces: the same coefficients and rates to round-off, the same
exact lists, the same block-step run."""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from helpers import brute_force_pairs

from pysph_iad.run.driver import Run
from pysph_iad.scenes.loader import load_config
from pysph_iad.timestepping import step as stepmod

ROOT = Path(__file__).resolve().parents[1]


def _sedov(nside: int, t_end: float):
    sets = {"sedov": {"nside": nside}, "run": {"t_end": t_end},
            "output": {"plots": False, "dt_snap": t_end}}
    return load_config(ROOT / "inputs" / "sedov.nml", sets)


@pytest.fixture
def unfused(monkeypatch):
    """Step.fused_tau off: the separate IAD pass over the lists, as before."""
    def off() -> None:
        monkeypatch.setattr(stepmod.Step, "fused_tau", property(lambda self: False))
    return off


def test_the_fused_matrix_is_the_iad_pass(unfused) -> None:
    """A 16^3 blast at t = 0.03 (the shipped namelist; 8 particles of its hot centre on the
    count ceiling), one full evaluation at its predicted state each way: c_ij, the fall-back
    flags, the accelerations, du/dt and drho/dt agree to round-off (measured: c_ij and the
    accelerations bit for bit, du/dt and drho/dt 3e-16 of the largest),
    and the lists the force pass left are the exact symmetric ones, as the IAD pass leaves
    them (checked against direct distances)."""
    cfg = _sedov(16, 0.03)
    run = Run(cfg, Path(tempfile.mkdtemp(prefix="fused_tau_")), quiet=True)
    state = run.execute().state
    step = run.step
    assert step.fused_tau and step.continuity_h == "count" and not step.halo
    assert step.search.nceil > 0
    got = {}
    for fused in (True, False):
        if not fused:
            unfused()
        st = state.copy()
        step.compute(st, predicted=True)
        assert step._tau_ready == fused
        order = np.argsort(st.ids)
        s = step.search
        lists = {int(st.ids[i]): sorted(st.ids[s.nlist[s.noff[i]:s.noff[i] + s.nnb[i]] - 1].tolist())
                 for i in range(st.n)}
        got[fused] = dict(cij=step.cij.T[order].copy(), fall=st.iad_fallback[order].copy(),
                          acc=st.acc[order].copy(), dudt=st.dudt[order].copy(),
                          drhodt=st.drhodt[order].copy(), lists=lists, ids=st.ids.copy(),
                          pos=st.pos.copy(), h=st.h.copy())
    a, b = got[True], got[False]
    np.testing.assert_array_equal(a["fall"], b["fall"])
    for key in ("cij", "acc", "dudt", "drhodt"):
        scale = np.abs(b[key]).max()
        assert np.abs(a[key] - b[key]).max() <= 1e-12 * scale, key
    assert a["lists"] == b["lists"]
    # the exact symmetric lists, against direct distances (a sample of the particles)
    want = brute_force_pairs(a["pos"], a["h"], step.domain)
    ids = a["ids"]
    for i in range(0, state.n, 53):
        assert a["lists"][int(ids[i])] == sorted(ids[sorted(want[i])].tolist())


def test_a_block_step_run_is_the_same_either_way(unfused) -> None:
    """The shipped blast at 16^3 to t = 0.05 on block steps: the same substeps and particle
    updates (28, 49,360) with the matrix summed in the solve as with the IAD pass, positions
    and energies to round-off (measured: 2e-16 of the box, 7e-16 of the largest u)."""
    res = {}
    for fused in (True, False):
        if not fused:
            unfused()
        r = Run(_sedov(16, 0.05), Path(tempfile.mkdtemp(prefix="fused_run_")), quiet=True)
        out = r.execute()
        order = np.argsort(out.state.ids)
        res[fused] = (out.steps, out.updates, out.state.pos[order], out.state.u[order])
    (s1, u1, p1, e1), (s2, u2, p2, e2) = res[True], res[False]
    assert (s1, u1) == (s2, u2)
    assert np.abs(p1 - p2).max() < 1e-12
    assert np.abs(e1 - e2).max() < 1e-10 * np.abs(e2).max()
