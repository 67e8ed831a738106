"""Self-gravity as a force term: tree accelerations and potentials
(:class:`pysph_iad.gravity.Gravity`: its own octree, or the step's neighbour k-d tree with
``&gravity tree = 'shared'``) with the kernel softening of the SPH h, plus the
Price & Monaghan (2007) correction that makes the adaptive softening conservative (it reads
the step's neighbour lists, rho and Omega). Open boxes only. Writes ``state.phi``."""
from __future__ import annotations

from dataclasses import dataclass, field

from pysph_iad.gravity import Gravity
from pysph_iad.state import ParticleState
from pysph_iad.terms.base import Geometry, Term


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
        if self.shared_tree:   # the step's k-d tree: the state is in its order, unmoved since
            g = self.gravity.kdtree(state.pos, state.mass, state.h, geo.search)
        else:
            g = self.gravity.tree(state.pos, state.mass, state.h)
        state.acc += g.acc
        if self.correction:
            s = geo.search
            state.acc += self.gravity.correction(state.pos, state.mass, state.h, state.rho,
                                                 state.omega, s.noff, s.nnb, s.nlist)[0]
        state.phi[:] = g.phi
