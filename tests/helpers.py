"""Small particle sets shared by the tests (built in numpy; the solver under test is Fortran)."""
from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Iterator

import numpy as np

from pysph_iad.config.schema import Config
from pysph_iad.core.state import ParticleState
from pysph_iad.geometry.kernels import eta_from_nb
from pysph_iad.geometry.neighbours import Domain
from pysph_iad.scenes.ics.lattice import cubic
from pysph_iad.scenes.loader import config_from_text
from pysph_iad.timestepping.step import Step, set_threads


def box(ndim: int, periodic: bool = True) -> Domain:
    return Domain.make(ndim, [-0.5] * 3, [0.5] * 3, [periodic] * 3)


def lattice_state(ndim: int, nside: int, jitter: float = 0.0, seed: int = 0, nb: float = 100.0,
                  vel_scale: float = 0.0) -> ParticleState:
    rng = np.random.default_rng(seed)
    lo, hi = np.array([-0.5] * 3), np.array([0.5] * 3)
    pos = cubic(ndim, nside, lo, hi)
    n = pos.shape[0]
    pos[:, :ndim] += rng.uniform(-jitter, jitter, (n, ndim)) / nside
    pos[:, :ndim] = np.mod(pos[:, :ndim] + 0.5, 1.0) - 0.5
    vel = np.zeros((n, 3))
    vel[:, :ndim] = rng.normal(size=(n, ndim)) * vel_scale
    return ParticleState(pos=pos, vel=vel, mass=np.full(n, 1.0 / n), u=1.0 + rng.random(n),
                         h=np.full(n, eta_from_nb(nb, ndim) / nside), ids=np.arange(n))


def clustered_state(n: int, seed: int = 0, contrast: float = 1e4) -> ParticleState:
    """A dense Plummer-like core in a sparse open background: density spans ~contrast."""
    rng = np.random.default_rng(seed)
    ncore = n // 2
    r = 0.01 * rng.random(ncore) ** (1 / 3)
    d = rng.normal(size=(ncore, 3))
    core = d / np.linalg.norm(d, axis=1)[:, None] * r[:, None]
    halo = rng.uniform(-0.5, 0.5, (n - ncore, 3))
    pos = np.vstack([core, halo])
    m = np.full(n, 1.0 / n)
    return ParticleState(pos=pos, vel=rng.normal(size=(n, 3)), mass=m, u=1.0 + rng.random(n),
                         h=np.full(n, 0.05), ids=np.arange(n))


def config(ndim: int, scheme: str = "iad0", periodic: bool = True, nb: float = 100.0,
           kernel: str = "sinc", index: float = 5.0, **groups: dict) -> Config:
    """A run configuration for a box [-0.5, 0.5]^ndim (scene 'sedov' as a placeholder: the
    step never reads the scene), with &sph scheme, nb, kernel and index, and any other group's
    keys given as ``group={key: value}`` (e.g. ``conduction={'enabled': True, 'kappa': 2.0}``).
    &sph starts from preset = 'paper' (each scheme's own form, the summation density) unless
    ``sph`` sets it: a test names the density and volume keys it means."""
    sph = {"scheme": scheme, "preset": "paper", "nb": nb, "kernel": kernel, "kernel_index": index,
           **groups.pop("sph", {})}
    domain = {"ndim": ndim, "periodic": [periodic] * 3, **groups.pop("domain", {})}
    return config_from_text("&run scene = 'sedov', t_end = 1 /",
                            overrides={"sph": sph, "domain": domain, **groups})


def solver(ndim: int, scheme: str = "iad0", periodic: bool = True, nb: float = 100.0,
           kernel: str = "sinc", index: float = 5.0, **groups: dict) -> Step:
    """The step of :func:`config` (built the way a run builds it: from its configuration)."""
    return Step.from_config(config(ndim, scheme, periodic, nb, kernel, index, **groups))


def brute_force_pairs(pos: np.ndarray, h: np.ndarray, dom: Domain) -> list[set[int]]:
    """Symmetric neighbours r < 2 max(h_a, h_b) by direct O(N^2) distances."""
    n = pos.shape[0]
    out = []
    L = dom.boxsize
    for a in range(n):
        dx = pos[a] - pos
        for k in range(3):
            if dom.periodic[k]:
                dx[:, k] -= L[k] * np.round(dx[:, k] / L[k])
        r = np.sqrt((dx**2).sum(axis=1))
        hit = np.flatnonzero(r < 2 * np.maximum(h[a], h))
        out.append(set(hit[hit != a].tolist()))
    return out


@contextlib.contextmanager
def omp_threads(n: int) -> Iterator[None]:
    """Run the block with n OpenMP threads, asserting the extension took the count (a build
    without OpenMP answers 1 whatever is asked), and restore the count in force before."""
    before = set_threads(0)                 # 0 changes nothing, it only reports
    try:
        assert set_threads(n) == n, f"the extension runs {set_threads(0)} threads, not {n}: built without OpenMP?"
        yield
        assert set_threads(0) == n          # nothing in the block reset it
    finally:
        set_threads(before)


# Bounds on other_threads_cpu() across a call (test_threads.py, test_gravity.py). The worker's
# share with 2 threads was >= 0.12 s there; 0.03 s (3 clock ticks) is a quarter of that, room
# for a busy machine that preempts the worker. With 1 thread no worker runs: an idle pool thread
# left by an earlier 2-thread call spins < 1 ms before it sleeps, so 0.02 s (2 ticks of sampled
# accounting) is far above it, and the two bounds do not overlap.
WORKER_MIN_2 = 0.03
# (the accounting counts 10 ms ticks, and the difference of two tick totals is 0.02 only to float
# rounding: 0.0200000000000102 was read once, so the bound carries a margin far below a tick)
WORKER_MAX_1 = 0.02 + 1e-9


def other_threads_cpu() -> float | None:
    """CPU seconds used so far by this process's OS threads other than the calling one (Linux
    /proc; None elsewhere). OpenMP's worker threads are such threads: the difference across a
    call shows whether its parallel regions really ran on more than the calling thread."""
    me = threading.get_native_id()
    try:
        tids = os.listdir("/proc/self/task")
    except OSError:
        return None
    ticks = 0
    for tid in tids:
        if int(tid) == me:
            continue
        try:
            with open(f"/proc/self/task/{tid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:                     # the thread ended meanwhile
            continue
        ticks += int(fields[11]) + int(fields[12])   # utime + stime (stat fields 14, 15)
    return ticks / os.sysconf("SC_CLK_TCK")


def substep_with_its_input(state: ParticleState, step: Step, block):
    """One ``blocksteps.block_substep``, and a copy of the state its partial evaluation was
    given (drifted and predicted): a full evaluation of that copy is the reference the
    block-step tests compare the active particles and the halo with. Returns
    (substep's result tuple, the copy)."""
    from pysph_iad.timestepping import blocksteps
    compute = step.compute
    seen: dict[str, ParticleState] = {}

    def keep(st, predicted=False, partial=False, **kw):
        if partial:
            seen["state"] = st.copy()
        return compute(st, predicted=predicted, partial=partial, **kw)
    step.compute = keep
    try:
        out = blocksteps.block_substep(state, step, block)
    finally:
        del step.compute          # the class's method again
    return out, seen["state"]


def positions_of(ids: np.ndarray):
    """idx -> the positions in an array ordered by ``ids`` of the particles whose ids are
    given (states in different tree orders compared particle by particle)."""
    order = np.argsort(ids)
    return lambda other_ids: order[np.searchsorted(ids[order], other_ids)]


def restart_inside_a_block_matches(cfg: Config, tmp_path, first: int, total: int,
                                   names: tuple[str, ...]) -> None:
    """A block-step run stopped after ``first`` substeps (inside a block) and restarted from
    its snapshot ends, after ``total``, bit for bit where the uninterrupted run does."""
    from pysph_iad.io.snapshot import read_snapshot
    from pysph_iad.run.driver import run
    from pysph_iad.timestepping import blocksteps
    full = run(cfg, output_dir=tmp_path / "full", quiet=True, threads=2, max_steps=total)
    part = run(cfg, output_dir=tmp_path / "part", quiet=True, threads=2, max_steps=first)
    snap = part.snapshots[-1]
    _, meta = read_snapshot(snap)
    assert 0 < int(meta.meta["BlockTick"]) < blocksteps.TICKS      # stopped inside a block
    rest = run(cfg, output_dir=tmp_path / "part", restart=snap, quiet=True, threads=2,
               max_steps=total - first)
    a, b = full.state, rest.state
    for name in names:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.time == b.time and a.step == b.step
