"""The pairing instability (the paper's section 2.2, Fig. 2; issue 13): the kernel-gradient
profile a particle at the centre of a 2D lattice feels from its neighbours, standard against
IAD0, and a dynamic measure of pairing in a uniform periodic box.

* :func:`gradient_profile`: for the particle at the centre of a periodic 2D square lattice
  (optionally perturbed by up to ``perturb`` spacings), each neighbour's pair gradient
  G_ab, from the solver's own gradient operator on user arrays (:mod:`pysph_iad.lib`,
  ``fortran/hydro/interpolate.f90``): the gradient of the field that is 1 on neighbour b and 0
  elsewhere is (m_b/rho_b) G_ab, so G_ab = grad(delta_b) rho_b/m_b -- grad W_ab for ``std``,
  c_a (x_b - x_a) W_ab for ``iad0``. Returned as r/h and |G| h^(d+1) (h = h_a), with the
  analytic |dW/dr| h^(d+1) of the kernel (the paper's STD curve). Within the radius r0 where
  |G| peaks, a closer pair is pushed apart more weakly: the nearer r0 is to 0, the less room
  the pairing instability has.
* :func:`box_run`: a uniform 2D periodic box (square lattice jittered by ``jitter`` spacings,
  at rest, uniform u) evolved by the solver (hydro with the artificial viscosity, global
  kick-drift-kick steps) to ``t_end``; :func:`close_fraction` is the fraction of particles
  whose nearest neighbour is closer than ``f`` mean spacings, the pairing measure.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pysph_iad.geometry.kernels import Kernel, eta_from_nb  # noqa: F401 (Kernel: scripts/pairing.py)
from pysph_iad.timestepping import arrays as lib

KERNELS = {"m4": ("m4", 3.0), "sinc3": ("sinc", 3.0), "sinc5": ("sinc", 5.0)}


def lattice_2d(nside: int, perturb: float = 0.0, seed: int = 0) -> np.ndarray:
    """(nside^2, 2) points of a square lattice in the periodic box [-0.5, 0.5)^2, a point at
    the origin, each moved by up to ``perturb`` spacings in x and y (uniform)."""
    g = (np.arange(nside) - nside // 2) / nside
    pos = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    if perturb:
        rng = np.random.default_rng(seed)
        pos = pos + rng.uniform(-perturb, perturb, pos.shape) / nside
        pos[np.argmin(np.einsum("ij,ij->i", pos, pos))] = 0.0
    return np.mod(pos + 0.5, 1.0) - 0.5


@dataclass
class Profile:
    kernel: str
    nb: float
    perturb: float
    scheme: str
    v: np.ndarray          # r_ab / h_a of each neighbour
    g: np.ndarray          # |G_ab| h_a^(d+1)
    h: float

    @property
    def v_peak(self) -> float:
        """r/h of the neighbour with the largest |G| (the numerical r0)."""
        return float(self.v[np.argmax(self.g)])

    @property
    def g_peak(self) -> float:
        return float(self.g.max())


def gradient_profile(kernel: str, nb: float, scheme: str, perturb: float = 0.0,
                     nside: int = 41, seed: int = 0) -> Profile:
    """The pair gradients the central particle of the lattice feels (module doc)."""
    name, index = KERNELS[kernel]
    pos = lattice_2d(nside, perturb, seed)
    n = pos.shape[0]
    mass = np.full(n, 1.0 / n)
    p = lib.Particles(pos, mass, box=(1.0, 1.0), nb=nb, kernel=name, index=index)
    a = int(np.argmin(np.einsum("ij,ij->i", pos, pos)))
    indptr, idx = p.neighbours()
    nbrs = idx[indptr[a]:indptr[a + 1]]
    field = np.zeros((n, nbrs.size))
    field[nbrs, np.arange(nbrs.size)] = 1.0
    grad = p.gradient(field, scheme)[a]                        # (k, 2): (m_b/rho_b) G_ab
    g = grad * (p.rho[nbrs] / mass[nbrs])[:, None]
    h = float(p.h[a])
    dx = pos[nbrs] - pos[a]
    dx -= np.round(dx)
    r = np.sqrt(np.einsum("ij,ij->i", dx, dx))
    keep = r < 2.0 * h                                         # pairs within a's own support
    return Profile(kernel, nb, perturb, scheme, r[keep] / h,
                   np.linalg.norm(g[keep], axis=1) * h**3, h)


def analytic_gradient(kernel: str, v: np.ndarray, ndim: int = 2) -> np.ndarray:
    """|dW/dr| h^(d+1) at v = r/h: the standard scheme's analytic profile."""
    name, index = KERNELS[kernel]
    _, dw = Kernel.build(name, index, ndim).closed_form(np.asarray(v, dtype=float))
    return np.abs(dw)


def analytic_peak(kernel: str, ndim: int = 2) -> float:
    """r0/h where |dW/dr| peaks (M4 and sinc n = 3: 2/3; sinc n = 5: 0.504)."""
    v = np.linspace(1e-4, 2.0 - 1e-4, 20001)
    return float(v[np.argmax(analytic_gradient(kernel, v, ndim))])


# --- the dynamic measure -----------------------------------------------------------------

def close_fraction(pos: np.ndarray, nside: int, f: float = 0.5) -> float:
    """Fraction of particles whose nearest neighbour (periodic unit box, 2D) is closer than
    ``f`` mean spacings 1/nside."""
    from scipy.spatial import cKDTree
    x = np.mod(pos[:, :2] + 0.5, 1.0)
    d, _ = cKDTree(x, boxsize=1.0).query(x, k=2)
    return float(np.mean(d[:, 1] < f / nside))


@dataclass
class BoxResult:
    kernel: str
    scheme: str
    nb: float
    steps: int
    t: list[float]
    fraction: list[float]        # close_fraction at each t
    dmin: list[float]            # the smallest nearest-neighbour distance, in spacings


def box_run(kernel: str, scheme: str, nb: float, nside: int = 32, t_end: float = 2.0,
            jitter: float = 0.1, f: float = 0.5, every: int = 25, seed: int = 0) -> BoxResult:
    """The uniform periodic box of the module doc (unit box, rho = 1, u = 1, gamma = 5/3,
    c_s = 0.75 so t_end = 2 is 1.5 box and ~45 kernel-radius crossings at nb = 120)."""
    from scipy.spatial import cKDTree

    from pysph_iad.core.state import ParticleState
    from pysph_iad.scenes.loader import config_from_text
    from pysph_iad.timestepping.integrator import kdk_step
    from pysph_iad.timestepping.step import Step

    name, index = KERNELS[kernel]
    rng = np.random.default_rng(seed)
    g = (np.arange(nside) + 0.5) / nside - 0.5
    xy = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    n = xy.shape[0]
    xy = np.mod(xy + rng.uniform(-jitter, jitter, xy.shape) / nside + 0.5, 1.0) - 0.5
    pos = np.zeros((n, 3))
    pos[:, :2] = xy
    state = ParticleState(pos=pos, vel=np.zeros((n, 3)), mass=np.full(n, 1.0 / n),
                          u=np.ones(n), h=np.full(n, eta_from_nb(nb, 2) / nside), ids=np.arange(n))
    cfg = config_from_text("&run scene = 'sedov', t_end = 1 /", overrides={
        "domain": {"ndim": 2, "periodic": [True] * 3},
        "sph": {"scheme": scheme, "nb": nb, "kernel": name, "kernel_index": index}})
    step = Step.from_config(cfg)
    state.dt = step.compute(state).dt
    res = BoxResult(kernel, scheme, nb, 0, [], [], [])

    def record(s):
        x = np.mod(s.pos[:, :2] + 0.5, 1.0)
        d, _ = cKDTree(x, boxsize=1.0).query(x, k=2)
        res.t.append(float(s.time))
        res.fraction.append(float(np.mean(d[:, 1] < f / nside)))
        res.dmin.append(float(d[:, 1].min() * nside))

    record(state)
    while state.time < t_end * (1 - 1e-12):
        state, rep = kdk_step(state, step, min(state.dt, t_end - state.time))
        state.dt = rep.dt
        res.steps += 1
        if res.steps % every == 0:
            record(state)
    if res.t[-1] != state.time:
        record(state)
    return res
