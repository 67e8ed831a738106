"""The domain, the tree and the neighbour lists of one particle set, reused between steps.

One tree per step (``fortran/neighbours/tree.f90``): built over the positions, it gives the
order the particles are kept in (so that the particles of a node are contiguous: the caller
applies it with ``state.permute``), serves the density solve and the neighbour lists, and
(through ``nodes``) the gravity walk. Lists are padded CSR: particle a owns
``nlist[noff[a]:noff[a+1]]`` and fills ``nnb[a]`` of it (1-based indices, as the Fortran
reads them).

Lists are built once per step as a superset, r < 2 SLACK max(h_a, h_b) with the h of the
previous step; the density solve reads its candidates from them and, unless some h grew by
more than SLACK, they are filtered down to the exact lists (one tree walk per step).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pysph_iad.core.errors import RuntimeFailure
from pysph_iad.core.extension import _core
from pysph_iad.core.state import ParticleState
from pysph_iad.geometry.kernel_norms import VOLUME_FACTOR
from pysph_iad.geometry.kernels import Kernel

LEAFSIZE = 16
#: the superset lists' reach over 2 max(h_a, h_b) of the last h, for the h solve: the h a
#: substep starts from is drifted with the particle's density rate, so it rarely grows past
#: 3% (Sedov 32^3 on block steps: never; 24^3 on global steps: 1-2 exact re-walks over ~100
#: steps); 1.06 gave 19% more candidate pairs than exact lists to walk, solve and filter,
#: 1.03 9% (0.95x the CPU time of the 32^3 Sedov, 20 MB less)
SLACK = 1.03


@dataclass(frozen=True)
class Domain:
    ndim: int
    box_lo: np.ndarray
    box_hi: np.ndarray
    periodic: np.ndarray  # int32 (3,), 1 on periodic axes

    @classmethod
    def make(cls, ndim: int, box_lo, box_hi, periodic) -> "Domain":
        lo = np.array(list(box_lo)[:3], dtype=np.float64)
        hi = np.array(list(box_hi)[:3], dtype=np.float64)
        per = np.array([1 if p else 0 for p in list(periodic)[:3]], dtype=np.int32)
        if ndim == 2:
            per[2] = 0
        return cls(ndim, lo, hi, per)

    @property
    def boxsize(self) -> np.ndarray:
        return self.box_hi - self.box_lo

    @property
    def is_open(self) -> bool:
        return not any(self.periodic[: self.ndim])

    def wrap(self, pos: np.ndarray) -> np.ndarray:
        """Periodic axes folded back into the box (a new array)."""
        if pos.ndim == 2 and pos.shape[1] == 3 and all(self.periodic[:3]):
            # every axis periodic: the same arithmetic as below on the whole array at once
            out = pos - self.box_lo
            np.mod(out, self.boxsize, out=out)
            out += self.box_lo
            return out
        out = pos.copy()
        for k in range(3):
            if self.periodic[k]:
                out[:, k] = self.box_lo[k] + np.mod(pos[:, k] - self.box_lo[k], self.boxsize[k])
        return out

    def hmax(self) -> float:
        """Largest h the minimum-image search can serve: 2h < L/2 on periodic axes."""
        sizes = [self.boxsize[k] for k in range(self.ndim) if self.periodic[k]]
        return 0.25 * min(sizes) * (1.0 - 1e-12) if sizes else np.inf


class NeighbourSearch:
    """The tree and the lists, with their work arrays (sized here, kept between steps)."""

    def __init__(self, kernel: Kernel, domain: Domain, eta: float, h_tol: float) -> None:
        self.kernel, self.domain, self.eta, self.h_tol = kernel, domain, float(eta), float(h_tol)
        #: a bound on h beyond the periodic box's (&sph h_max), inf for none
        self.h_cap = np.inf
        #: the neighbour-count floor (particles within 2 h, itself included; 0: none) and how
        #: many particles the last density pass raised to it
        self.nmin = 0
        self.nfloor = 0
        #: the neighbour-count ceiling (particles within 2 h, itself included; 0: none) and
        #: how many particles the last density pass lowered to it
        self.nmax = 0
        self.nceil = 0
        self._one = np.zeros(0)      # the unused second-sum arrays of density()
        self._tau1 = np.zeros((6, 1), order="F")     # ... and its unused IAD0 sums
        self._n = -1
        self._nlist = np.zeros(0, dtype=np.int32)
        self.nnode = 0
        self.hratio_max = 1.0
        #: the walk-cost proxy of the tree's boxes right after its last build (see refit)
        self.tree_cost0 = 0.0
        self.tree_pad = 0.0
        self.refits = 0          # refits since the last build

    def _alloc(self, n: int) -> None:
        if n == self._n:
            return
        self._n = n
        self.maxnode = tree_capacity(n, LEAFSIZE)
        self.order = np.zeros(n, dtype=np.int32)
        self.node_lo = np.zeros((self.maxnode, 3)).T
        self.node_hi = np.zeros((self.maxnode, 3)).T
        self.node_start = np.zeros(self.maxnode, dtype=np.int32)
        self.node_end = np.zeros(self.maxnode, dtype=np.int32)
        self.node_child = np.zeros((self.maxnode, 2), dtype=np.int32).T
        self.node_hmax = np.zeros(self.maxnode)
        self.noff = np.zeros(n + 1, dtype=np.int64)
        self.floored = np.zeros(n, dtype=np.int32)
        self.nnb = np.zeros(n, dtype=np.int32)
        self.walk_counts = np.zeros(n, dtype=np.int32)  # last walk's counts: next capacities

    def seed_counts(self, counts: np.ndarray) -> None:
        """The list capacities the next walk starts from, per particle in the state's current
        order (a state assembled afresh each evaluation, a rank's own particles and its
        ghosts, brings its particles' last counts: else every walk would overflow once)."""
        self._alloc(int(counts.shape[0]))
        self.walk_counts[:] = counts

    # --- the tree -------------------------------------------------------------------------
    def build_tree(self, pos: np.ndarray) -> np.ndarray:
        """Tree over ``pos``; returns the tree order (0-based): the particles must then be
        permuted by it (``state.permute(order)``) before any other call."""
        n = pos.shape[0]
        self._alloc(n)
        nnode, ierr = _core.build_tree(self.domain.ndim, pos.T, LEAFSIZE, self.order,
                                       self.node_lo, self.node_hi, self.node_start, self.node_end,
                                       self.node_child)
        if ierr:
            raise RuntimeFailure("tree build ran out of nodes or stack")
        self.nnode = int(nnode)
        perm = self.order - 1
        self.walk_counts = np.ascontiguousarray(self.walk_counts[perm])
        self.refits = 0
        self.tree_cost0 = 0.0
        return perm

    def refit(self, state: ParticleState, pad: float, grow: float, rebuild: bool = False) -> bool:
        """Block steps' substeps: keep the tree's partition and the state's order, and
        recompute the node boxes for the current positions (O(N), no sort, no permutation),
        unless ``rebuild`` or the tree has degraded: when the leaves' padded box volumes
        (each leaf's count times its box widened by ``pad`` on every side, ``pad`` as at the
        last build: what a walk from the leaf scans) exceed ``grow`` times their value right
        after the build, build again. Returns True if it refitted, False if it built a new
        tree (the state then permuted, as :meth:`sort`)."""
        if not rebuild and self.tree_cost0 > 0.0 and self._n == state.n:
            if self._refit(state) <= grow * self.tree_cost0:
                self.refits += 1
                return True
        self.sort(state)
        self.tree_pad = float(pad)
        self.tree_cost0 = self._refit(state)     # the built boxes themselves: their cost
        return False

    def restore(self, state: ParticleState, cost0: float, pad: float) -> None:
        """A restarted run on block steps, inside a block: the tree the interrupted run was
        refitting (its partition replayed over the state, which a snapshot keeps in that
        build's order, fortran tree_ranges), with that build's cost and pad, so that the next
        :meth:`refit` decides and walks exactly as the interrupted run would have."""
        self._alloc(state.n)
        nnode, ierr = _core.tree_ranges(state.n, LEAFSIZE, self.node_start, self.node_end,
                                        self.node_child)
        if ierr:
            raise RuntimeFailure("tree ranges ran out of nodes or stack")
        self.nnode = int(nnode)
        self.tree_pad, self.tree_cost0 = float(pad), float(cost0)
        self._refit(state)

    def _refit(self, state: ParticleState) -> float:
        return float(_core.refit_tree(self.domain.ndim, state.pos.T, self.nnode, self.node_start,
                                      self.node_end, self.node_child, self.tree_pad,
                                      self.node_lo, self.node_hi))

    def sort(self, state: ParticleState) -> np.ndarray:
        """Build the tree and put the state in its order; returns the order applied."""
        perm = self.build_tree(state.pos)
        state.permute(perm)
        return perm

    # --- density and h --------------------------------------------------------------------
    @property
    def hmax(self) -> float:
        """The largest h the solve may reach: the periodic box's bound and h_cap."""
        return min(self.domain.hmax(), self.h_cap)

    def density(self, state: ParticleState, use_lists: bool = False,
                weights: np.ndarray | None = None, act: np.ndarray | None = None,
                second: tuple[np.ndarray, np.ndarray] | None = None,
                tau: np.ndarray | None = None) -> int:
        """rho, h, Omega; with use_lists the candidates come from the superset lists built by
        lists(slack=SLACK) with the previous h. Returns the number of failures;
        self.hratio_max is max(h_new/h_old). ``weights`` (default: the masses) are summed in
        their place: with the estimator X of generalised volumes, state.rho receives
        k = sum X W and h, Omega are those of V = X/k. ``act``: the particles solved for
        (1-based int32; all by default), the others keep theirs. ``second`` = (w2, out):
        also out[a] = sum_b w2_b W(r_ab, h_a) at each solved h (in the same pass); with it,
        ``tau`` (6, N, Fortran order) receives the IAD0 sums with the volumes w2 at that h
        (before the 1/h^d: ``fortran iad_from_tau``'s input)."""
        if tau is not None and (second is None or tau.shape != (6, state.n)):
            raise ValueError("density: tau needs second = (w2, out) and the shape (6, N)")
        if not use_lists:
            self.nnb[:] = 0
        if second is None and self._one.shape != (state.n,):
            self._one = np.zeros(state.n)
        if act is None:
            act = np.arange(1, state.n + 1, dtype=np.int32)
        nfail, ratio, nfloor, nceil, ncollapse, collapsed = _core.density(
            self.domain.ndim, state.pos.T, state.mass if weights is None else weights,
            state.h, state.rho, state.omega,
            state.nneigh, self.nnode, self.node_lo, self.node_hi, self.node_start, self.node_end,
            self.node_child, self.domain.boxsize, self.domain.periodic, self.kernel.table, self.eta,
            self.h_tol, self.hmax, int(use_lists),
            self.noff, self.nnb, self._nlist if self._nlist.size else np.zeros(1, np.int32), SLACK,
            self.nmin, self.floored, act, self.nmax,
            0 if second is None else (2 if tau is not None else 1),
            *(second if second is not None else (self._one, self._one)),
            tau if tau is not None else self._tau1)
        self.hratio_max = float(ratio)
        self.nfloor = int(nfloor)
        self.nceil = int(nceil)
        if ncollapse:
            a = int(collapsed) - 1
            raise RuntimeFailure(
                f"the h solve collapsed to h -> 0 for {int(ncollapse)} particle(s) (one: id "
                f"{int(state.ids[a])} at {state.pos[a, :self.domain.ndim].tolist()}, h = "
                f"{state.h[a]:.3g}): its own kernel value, with the particles at zero distance, "
                f"holds rho h^d = m eta^d alone, so no h > 0 solves it. Coincident particles, or "
                f"&sph nb at or below the kernel's nb_min = {self._nb_min():.4g}")
        return int(nfail)

    def _nb_min(self) -> float:
        return VOLUME_FACTOR[self.domain.ndim] * float(self.kernel.table[0, 0])

    def timestep_h(self, state: ParticleState) -> np.ndarray:
        """The length a time-step criterion should use: h, except where the count floor
        raised it (the last density pass): there eta (m/rho)^(1/d), the length the density
        resolves (a sheet compressed thinner than the raised kernel must not get a step that
        long). ``state.h`` itself when the floor raised nobody."""
        if self.nfloor == 0 or self.floored.shape != (state.n,):
            return state.h
        raised = self.floored == 1
        h = state.h.copy()
        h[raised] = self.eta * (state.mass[raised] / state.rho[raised]) ** (1.0 / self.domain.ndim)
        return h

    # --- lists ----------------------------------------------------------------------------
    def _set_capacity(self, counts: np.ndarray) -> None:
        """Segments of the padded CSR lists: each particle's count plus 1/8 and 4 spare."""
        caps = counts.astype(np.int64)
        caps += caps // 8 + 4
        np.cumsum(caps, out=self.noff[1:])
        need = int(self.noff[-1])
        if self._nlist.size < need or self._nlist.size > 1.5 * need:
            self._nlist = np.zeros(int(need * 1.05) + 16, dtype=np.int32)

    def _walk_args(self, state: ParticleState, slack: float) -> tuple:
        """The arguments of fortran neighbour_lists before the list and the mask."""
        return (state.pos.T, state.h, self.nnode, self.node_lo, self.node_hi, self.node_start,
                self.node_end, self.node_child, self.node_hmax, self.domain.boxsize,
                self.domain.periodic, slack, self.noff, self.nnb)

    def lists(self, state: ParticleState, slack: float = 1.0, mask: np.ndarray | None = None,
              reserve: bool = False) -> None:
        """Symmetric lists r < 2 slack max(h_a, h_b) for the current h (slack 1: exact).
        ``mask`` (int32, per particle): only where it is non-zero (the active particles of
        block steps); the others get no list (nnb 0) and keep their last count as capacity.
        ``reserve``: every particle gets its segment all the same, so that :meth:`extend`
        can add lists later without moving these."""
        if mask is None:
            mask = np.ones(state.n, dtype=np.int32)
        _core.update_hmax(state.h, self.nnode, self.node_start, self.node_end,
                          self.node_child, self.node_hmax)
        args = self._walk_args(state, slack)
        counts = self.walk_counts
        self._set_capacity(counts if reserve else np.where(mask != 0, counts, 0))
        novf = int(_core.neighbour_lists(*args, self._nlist, mask))
        if novf:
            # some particles gained neighbours beyond their segment: resize from the true counts
            self._set_capacity(self.nnb)
            novf = int(_core.neighbour_lists(*args, self._nlist, mask))
            if novf:
                raise RuntimeFailure(f"neighbour lists overflowed twice ({novf} particles)")
        on = mask != 0
        self.walk_counts[on] = self.nnb[on]

    def extend(self, state: ParticleState, slack: float, more: np.ndarray, mask: np.ndarray) -> None:
        """Add the lists of the particles ``more`` (0-based) to those of ``mask`` (int32 per
        particle, the particles listed by the last :meth:`lists` call, made with ``reserve``),
        which are kept; ``mask`` becomes the union. Falls back to one :meth:`lists` call over
        the union when a new list does not fit its reserved segment."""
        walk = np.where(mask != 0, -1, 0).astype(np.int32)
        walk[more] = 1
        mask[more] = 1
        if int(_core.neighbour_lists(*self._walk_args(state, slack), self._nlist, walk)):
            self.lists(state, slack, mask)
            return
        self.walk_counts[more] = self.nnb[more]

    def filter(self, state: ParticleState) -> None:
        """Shrink the superset lists to the exact ones of the current h, in place."""
        _core.filter_lists(state.pos.T, state.h, self.domain.boxsize, self.domain.periodic,
                           self.noff, self.nnb, self._nlist)

    def list_members(self, act: np.ndarray) -> np.ndarray:
        """Per particle, 0 if it is in the list of one of the particles ``act`` (1-based
        int32), else -1 (the halo of block steps' partial evaluations; one pass over those
        lists, fortran list_scatter_level)."""
        n = self.nnb.shape[0]
        need = np.empty(n, dtype=np.int32)
        _core.list_scatter_level(self.noff, self.nnb, self._nlist, act, np.zeros(n, dtype=np.int32), 0, need)
        return need

    def neighbours(self, a: int) -> np.ndarray:
        """0-based indices of particle a's symmetric neighbours (for tests and tools)."""
        return self._nlist[self.noff[a]:self.noff[a] + self.nnb[a]] - 1

    @property
    def nlist(self) -> np.ndarray:
        return self._nlist

    @property
    def pairs(self) -> int:
        return int(self.nnb.sum())


def tree_capacity(n: int, leafsize: int = LEAFSIZE) -> int:
    """Nodes the tree of n particles has (exact: the partition depends on n and the leaf size
    alone; computed by the Fortran from the median-split rule)."""
    return int(_core.tree_capacity(n, leafsize))
