"""Self-gravity: Barnes-Hut octree (monopole + quadrupole) with kernel-consistent softening.

The work runs in Fortran (``fortran/gravity/``, its headers document the method and the
choice of softening). This module owns the arrays: positions are C-ordered ``(N, 3)`` and
are passed transposed, as everywhere on the f2py boundary, so nothing is copied. The octree is
built afresh inside each call, for the particles in whatever order they come, so there is
no tree state to keep consistent with the hydro tree.

Softening is adaptive by default: pass the SPH smoothing lengths ``h`` and add
:meth:`Gravity.correction` (which needs the SPH neighbour lists, rho and Omega of the same
step) to keep the total energy conserved. A fixed softening length is ``h=eps`` (a float).
The potential excludes self-interaction; the potential energy is ``0.5 sum m phi``.
Not periodic (no Ewald summation).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pysph_iad.core.errors import RuntimeFailure
from pysph_iad.core.extension import _core
from pysph_iad.geometry.kernels import Kernel

#: Newton's constant in cgs (the code's units; SPEC.md).
G_CGS = 6.674e-8
#: Particles per leaf of the octree (leaves that must be opened are summed directly).
LEAFSIZE = 8
#: Targets walk the tree in groups (the highest nodes of at most this many particles) that
#: share one interaction list; 0: one walk per particle (most accurate for a theta, slower).
GROUPSIZE = 16
#: Rows of the softened-gravity table on v = r/h in [0, 2] (an odd number: M4's kink at v = 1
#: falls on a node).
NGTAB = 4001


@dataclass(frozen=True)
class GravityResult:
    acc: np.ndarray        # (N, 3) gravitational acceleration
    phi: np.ndarray        # (N,) potential per unit mass, sum over b /= a
    epot: float            # 0.5 sum_a m_a phi_a
    nnode: int = 0         # octree nodes built (0: direct summation)
    n_multipole: int = 0   # node (multipole) interactions summed over targets
    n_direct: int = 0      # particle-particle interactions summed over targets


class Gravity:
    """Gravitational accelerations and potentials of a particle set.

    ``kernel`` fixes the softening law (it must be the SPH kernel, built for ndim = 3, for the
    softening to be consistent with the hydrodynamics); ``theta`` is the opening angle,
    ``quadrupole`` switches the quadrupole moments on, ``groupsize`` sets the walk (see
    GROUPSIZE)."""

    def __init__(self, kernel: Kernel, G: float = G_CGS, theta: float = 0.5, quadrupole: bool = True,
                 leafsize: int = LEAFSIZE, groupsize: int = GROUPSIZE, ngtab: int = NGTAB) -> None:
        if kernel.ndim != 3:
            raise ValueError("self-gravity is three-dimensional: build the kernel with ndim = 3")
        if not 0.0 < theta <= 1.5:
            raise ValueError(f"opening angle theta = {theta} outside (0, 1.5]")
        if leafsize < 1 or groupsize < 0 or ngtab < 3 or ngtab % 2 == 0:
            raise ValueError("leafsize must be >= 1, groupsize >= 0 and ngtab odd and >= 3")
        self.kernel = kernel
        self.G = float(G)
        self.theta = float(theta)
        self.quadrupole = bool(quadrupole)
        self.leafsize = int(leafsize)
        self.groupsize = int(groupsize)
        table = np.zeros((ngtab, 6)).T
        _core.gravity_table(kernel.kind, kernel.index, table)
        table.flags.writeable = False
        self.table = table

    # --- inputs ---------------------------------------------------------------------------
    @staticmethod
    def _inputs(pos: np.ndarray, mass: np.ndarray, h: np.ndarray | float) -> tuple[np.ndarray, ...]:
        pos = np.ascontiguousarray(pos, dtype=np.float64)
        n = pos.shape[0]
        if pos.shape != (n, 3):
            raise ValueError(f"pos has shape {pos.shape}, expected (N, 3)")
        mass = np.ascontiguousarray(mass, dtype=np.float64)
        hh = np.full(n, float(h)) if np.isscalar(h) else np.ascontiguousarray(h, dtype=np.float64)
        if mass.shape != (n,) or hh.shape != (n,):
            raise ValueError("mass and h must have shape (N,)")
        if n and not (np.all(hh > 0.0) and np.all(np.isfinite(hh))):
            raise ValueError("softening lengths must be positive and finite")
        return pos, mass, hh

    def _result(self, mass: np.ndarray, acc: np.ndarray, phi: np.ndarray, **kw: int) -> GravityResult:
        return GravityResult(acc=acc, phi=phi, epot=0.5 * float(np.dot(mass, phi)), **kw)

    @staticmethod
    def _mask(n: int, mask: np.ndarray | None) -> np.ndarray:
        """The targets as an int32 mask of length n (all when None)."""
        if mask is None:
            return np.ones(n, dtype=np.int32)
        mask = np.ascontiguousarray(mask, dtype=np.int32)
        if mask.shape != (n,):
            raise ValueError(f"mask has shape {mask.shape}, expected ({n},)")
        return mask

    # --- the force evaluations ------------------------------------------------------------
    def tree(self, pos: np.ndarray, mass: np.ndarray, h: np.ndarray | float,
             out: tuple[np.ndarray, np.ndarray] | None = None,
             mask: np.ndarray | None = None) -> GravityResult:
        """Octree accelerations and potentials; ``out = (acc, phi)`` reuses arrays. ``mask``
        (N,): only the particles with mask /= 0 are targets (every particle a source): their
        acc and phi are those of the evaluation for all, bit for bit, the others' entries of
        ``out`` are left as they are (zeros without ``out``); ``epot`` is then that of the
        phi array as it stands (block time steps)."""
        pos, mass, hh = self._inputs(pos, mass, h)
        acc, phi = out if out is not None else (np.zeros_like(pos), np.zeros(pos.shape[0]))
        if pos.shape[0] == 0:
            return self._result(mass, acc, phi)
        nnode, nmult, ndir, ierr = _core.gravity_tree_forces(
            pos.T, mass, hh, self.G, self.theta, int(self.quadrupole), self.leafsize, self.groupsize,
            self.table, self._mask(pos.shape[0], mask), acc.T, phi)
        if ierr:
            raise RuntimeFailure("gravity octree: out of memory")
        return self._result(mass, acc, phi, nnode=int(nnode), n_multipole=int(nmult), n_direct=int(ndir))

    def kdtree(self, pos: np.ndarray, mass: np.ndarray, h: np.ndarray, search,
               out: tuple[np.ndarray, np.ndarray] | None = None,
               mask: np.ndarray | None = None) -> GravityResult:
        """The same forces walked on an existing k-d tree (a :class:`NeighbourSearch` after
        its ``sort``, or its ``refit``): pos, mass, h must be in that tree's particle order;
        no octree is built (the moments and boxes come from pos). acc, phi come back in that
        order. ``out`` and ``mask`` as for :meth:`tree`."""
        pos, mass, hh = self._inputs(pos, mass, h)
        acc, phi = out if out is not None else (np.zeros_like(pos), np.zeros(pos.shape[0]))
        if pos.shape[0] == 0:
            return self._result(mass, acc, phi)
        nmult, ndir, ierr = _core.gravity_kdtree_forces(
            pos.T, mass, hh, self.G, self.theta, int(self.quadrupole), self.leafsize, self.groupsize,
            self.table, int(search.nnode), search.node_start, search.node_end, search.node_child,
            self._mask(pos.shape[0], mask), acc.T, phi)
        if ierr:
            raise RuntimeFailure("gravity on the k-d tree: out of memory")
        return self._result(mass, acc, phi, nnode=int(search.nnode), n_multipole=int(nmult),
                            n_direct=int(ndir))

    def direct(self, pos: np.ndarray, mass: np.ndarray, h: np.ndarray | float) -> GravityResult:
        """Direct O(N^2) summation with the same softening (reference for tests)."""
        pos, mass, hh = self._inputs(pos, mass, h)
        n = pos.shape[0]
        acc, phi = np.zeros_like(pos), np.zeros(n)
        if n:
            _core.gravity_direct(pos.T, mass, hh, self.G, self.table, acc.T, phi)
        return self._result(mass, acc, phi, n_direct=n * (n - 1))

    def correction(self, pos: np.ndarray, mass: np.ndarray, h: np.ndarray, rho: np.ndarray,
                   omega: np.ndarray, noff: np.ndarray, nnb: np.ndarray,
                   nlist: np.ndarray, zmask: np.ndarray | None = None,
                   amask: np.ndarray | None = None,
                   zeta: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The adaptive-softening correction acceleration (N, 3) and zeta (N,), from the SPH
        neighbour lists (NeighbourSearch.noff, nnb, nlist: exact symmetric lists, same particle
        order), rho and Omega; requires h = eta (m/rho)^(1/3) as the density pass solves.
        ``amask`` (N,): the acceleration only where amask /= 0, ``zmask``: zeta only where
        zmask /= 0 (it must hold every neighbour of an amask particle, with fresh lists; block
        time steps: the active particles and their halo); the other entries are 0. ``zeta``
        (N,): the values the particles outside zmask hold (a run across ranks: the ghosts',
        from their owners), else 0; it is filled in place and returned."""
        pos = np.ascontiguousarray(pos, dtype=np.float64)
        acc = np.zeros_like(pos)
        zeta = np.zeros(pos.shape[0]) if zeta is None else zeta
        n = pos.shape[0]
        if n:
            _core.gravity_correction(pos.T, mass, h, rho, omega, noff, nnb, nlist, self.kernel.table,
                                     self.table, self.G, self._mask(n, zmask), self._mask(n, amask),
                                     acc.T, zeta)
        return acc, zeta

    # --- the softening law itself ---------------------------------------------------------
    def softened(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """At v = r/h (h = 1): phi'(r)/r, phi(r) and dphi/dh, interpolated from the table
        (Newtonian 1/v^3, -1/v, 0 beyond v = 2)."""
        v = np.ascontiguousarray(v, dtype=np.float64)
        fa, pot, dpdh = np.zeros_like(v), np.zeros_like(v), np.zeros_like(v)
        _core.gravity_interp(v, self.table, fa, pot, dpdh)
        return fa, pot, dpdh


def gravity_forces(pos: np.ndarray, mass: np.ndarray, h: np.ndarray | float, kernel: Kernel,
                   G: float = G_CGS, theta: float = 0.5, quadrupole: bool = True) -> GravityResult:
    """One-off octree evaluation (builds the table each call: use Gravity in a loop)."""
    return Gravity(kernel, G, theta, quadrupole).tree(pos, mass, h)
