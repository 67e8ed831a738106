"""Self-gravity as a force term: tree accelerations and potentials
(:class:`pysph_iad.physics.gravity.Gravity`: its own octree, or the step's neighbour k-d tree with
``&gravity tree = 'shared'``) with the kernel softening of the SPH h, plus the
Price & Monaghan (2007) correction that makes the adaptive softening conservative (it reads
the step's neighbour lists, rho and Omega). Open boxes only. Writes ``state.phi``.

On block time steps (a partial evaluation, ``geo.act`` set) the tree is built over every
particle at its current (drifted) position and walked for the active targets only (the
groups with no active member are skipped), as Phantom and GADGET do; the correction's zeta
is computed for the active particles and their halo (whose lists, h, rho and Omega are
fresh), its acceleration for the active ones. The inactive particles keep the acc and phi of
their last evaluation: mid-block, E_pot = 0.5 sum m phi mixes potentials of different
times; at a block's end every particle is active, so it is exact there.

With continuity density (``&sph density = 'continuity'``) h follows the integrated rho, not
the positions, so E_pot depends on rho through the softening: dE_pot/dt has the term
sum_a (G/2) m_a zeta_a drho_a/dt (zeta_a = (dh_a/drho_a) sum_b m_b dphi(r_ab, h_a)/dh_a, the
correction's). Its exact counterpart is then not Price & Monaghan's force but the continuity
pair form with the pressure-like P_g = rho^2 (G/2) zeta (the same pair loop as the hydro's,
no viscosity, its du/dt dropped: the energy is E_pot's), so that sum m v.a of that force is
minus that term and the energy closes (``correction`` switches it the same way)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pysph_iad.core.state import ParticleState
from pysph_iad.physics.gravity import Gravity
from pysph_iad.physics.terms.base import Geometry, Term


def _mask(n: int, act: np.ndarray) -> np.ndarray:
    m = np.zeros(n, dtype=np.int32)
    m[act - 1] = 1
    return m


@dataclass
class SelfGravity(Term):
    gravity: Gravity
    correction: bool
    shared_tree: bool
    name = "gravity"
    fields: tuple[str, ...] = field(default=("phi",))

    @classmethod
    def from_config(cls, cfg, kernel) -> "SelfGravity":
        g = cfg.gravity
        return cls(Gravity(kernel, G=g.gconst, theta=g.theta, quadrupole=g.quadrupole),
                   correction=g.correction, shared_tree=g.tree == "shared")

    def apply(self, state: ParticleState, geo: Geometry, t: dict[str, float]) -> None:
        if geo.act is not None and geo.act.size < state.n:
            self._apply_active(state, geo)
            return
        if self.shared_tree:   # the step's k-d tree: the state is in its order, unmoved since
            g = self.gravity.kdtree(state.pos, state.mass, state.h, geo.search)
        else:
            g = self.gravity.tree(state.pos, state.mass, state.h)
        state.acc += g.acc
        if self.correction and geo.continuity:
            state.acc += self._continuity_correction(state, geo)
        elif self.correction:
            state.acc += self._correction(state, geo, None, None)
        state.phi[:] = g.phi

    def _correction(self, state: ParticleState, geo: Geometry, zmask: np.ndarray | None,
                    amask: np.ndarray | None) -> np.ndarray:
        """Price & Monaghan's acceleration (zeros outside amask). Across ranks (``geo.halo``)
        zeta is summed for the rank's own particles first and the ghosts' taken from their
        owners before the acceleration reads them (two passes of the one routine)."""
        s = geo.search
        args = (state.pos, state.mass, state.h, state.rho, state.omega, s.noff, s.nnb, s.nlist)
        if geo.halo is None:
            return self.gravity.correction(*args, zmask=zmask, amask=amask)[0]
        n = state.n
        _, zeta = self.gravity.correction(*args, zmask=zmask, amask=np.zeros(n, dtype=np.int32))
        geo.halo.refresh_array(state, zeta)
        return self.gravity.correction(*args, zmask=np.zeros(n, dtype=np.int32), amask=amask,
                                       zeta=zeta)[0]

    def _continuity_correction(self, state: ParticleState, geo: Geometry) -> np.ndarray:
        """The softening's rho dependence with an integrated rho (module doc): zeta from the
        correction pass (no acceleration), then the continuity pair form with P_g. With block
        steps zeta for the active particles and their halo (fresh lists), the force for the
        active ones; returns that acceleration (zero for the others)."""
        from pysph_iad.core.extension import _core
        n, s, d = state.n, geo.search, geo.domain
        zmask = None if geo.geo_act is None else _mask(n, geo.geo_act)
        _, zeta = self.gravity.correction(state.pos, state.mass, state.h, state.rho, state.omega,
                                          s.noff, s.nnb, s.nlist, zmask=zmask,
                                          amask=np.zeros(n, dtype=np.int32))
        zeta[state.h >= s.hmax] = 0.0          # h held at its bound does not follow rho
        if geo.halo is not None:               # across ranks: the ghosts' zeta, their owners'
            geo.halo.refresh_array(state, zeta)
        if geo.extra_drhodt is not None:
            # the diffusion's and the relaxation's drho change E_pot by sum (G/2) m zeta drho
            # with no force to pay for it: each particle's u gives it back (energy exact)
            act = geo.active(n) - 1
            state.dudt[act] -= 0.5 * self.gravity.G * zeta[act] * geo.extra_drhodt[act]
        pg = state.rho * state.rho * (0.5 * self.gravity.G) * zeta
        ones, scratch = np.ones(n), np.zeros(n)
        acc = np.zeros((n, 3))
        _core.forces(d.ndim, state.pos.T, state.vel_pred.T, state.mass, state.rho, state.h,
                     state.omega, pg, state.cs, geo.cij, s.noff, s.nnb, s.nlist, d.boxsize,
                     d.periodic, geo.kernel.table, geo.scheme_id, 0.0, 0.0, acc.T, np.zeros(n),
                     np.zeros(n), ones, 0, 0, 1, geo.continuity_x(state), -1.0, -1.0,
                     scratch, geo.active(n), np.zeros(n), 0.0, scratch, scratch, scratch, 0)
        return acc

    def _apply_active(self, state: ParticleState, geo: Geometry) -> None:
        """A partial evaluation (block steps): acc and phi of the active particles only."""
        n = state.n
        a = geo.act - 1
        mask = _mask(n, geo.act)
        acc, phi = self._tree(state, geo, mask)
        # the sums in the full evaluation's order (hydro + tree, then + correction): bit for bit
        state.acc[a] += acc[a]
        if self.correction and geo.continuity:
            state.acc[a] += self._continuity_correction(state, geo)[a]
        elif self.correction:
            zmask = mask if geo.geo_act is None else _mask(n, geo.geo_act)
            state.acc[a] += self._correction(state, geo, zmask, mask)[a]
        state.phi[a] = phi[a]

    def _tree(self, state: ParticleState, geo: Geometry, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tree's acc (N, 3) and phi (N,) at the targets (mask /= 0; every particle a
        source): a run across ranks overrides it with the locally essential tree."""
        if self.shared_tree:   # the step's k-d tree, refitted to the current positions
            g = self.gravity.kdtree(state.pos, state.mass, state.h, geo.search, mask=mask)
        else:
            g = self.gravity.tree(state.pos, state.mass, state.h, mask=mask)
        return g.acc, g.phi
