"""Self-gravity across ranks: the term of :mod:`pysph_iad.physics.terms.gravity` with its tree
part through the locally essential tree (:mod:`pysph_iad.parallel.let`).

Each rank sends every other rank what that rank's particles need of its mass under the
opening test (the accepted cells as multipoles, the particles of the cells that must be
opened), builds the octree over its own particles and the particles it received (its own the
only targets), and adds the received cells' far field. The softening correction is the
serial term's, its zeta refreshed on the ghosts (``Geometry.halo``). No rank holds every
particle; the cost of the exchange is the cells and particles sent (``bytes_sent``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pysph_iad.core.state import ParticleState
from pysph_iad.parallel.let import LocalCells, export, far_field
from pysph_iad.physics.terms.base import Geometry
from pysph_iad.physics.terms.gravity import SelfGravity


@dataclass
class DistributedGravity(SelfGravity):
    w: Any = None
    bytes_sent: int = 0
    n_cells: int = 0        # cells received in the last evaluation
    n_particles: int = 0    # particles received in the last evaluation

    @classmethod
    def from_term(cls, term: SelfGravity, w: Any) -> "DistributedGravity":
        return cls(term.gravity, term.correction, False, term.fields, w=w)

    def apply(self, state: ParticleState, geo: Geometry, t: dict[str, float]) -> None:
        """Always the partial evaluation's path (the rank's own particles among its ghosts),
        its tree part the locally essential tree's (:meth:`_tree`)."""
        self._apply_active(state, geo)

    def _tree(self, state: ParticleState, geo: Geometry, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """acc and phi of the rank's own particles (mask /= 0) from every rank's mass: the
        octree over them and the particles the others sent, plus the sent cells' far field."""
        w, g = self.w, self.gravity
        a = np.flatnonzero(mask)
        pos, mass, h = state.pos[a], state.mass[a], state.h[a]
        box = (pos.min(axis=0), pos.max(axis=0), float(h.max())) if a.size else None
        boxes = w.sync("", box)
        cells = LocalCells(pos, mass, h, 3)
        parts = []
        for r, b in enumerate(boxes):
            if r == w.rank or b is None:
                parts.append(None)
                continue
            ex = export(cells, b[0], b[1], b[2], g.theta)
            parts.append({"com": ex.com, "mass": ex.mass, "quad": ex.quad, "pos": pos[ex.rows],
                          "m": mass[ex.rows], "h": h[ex.rows]})
        self.bytes_sent = int(sum(v.nbytes for p in parts if p for v in p.values()))
        got = [p for p in w.alltoall(parts) if p is not None]
        src_pos = np.concatenate([pos] + [p["pos"] for p in got])
        src_m = np.concatenate([mass] + [p["m"] for p in got])
        src_h = np.concatenate([h] + [p["h"] for p in got])
        targets = np.zeros(src_pos.shape[0], dtype=np.int32)
        targets[:a.size] = 1
        res = g.tree(src_pos, src_m, src_h, mask=targets)
        com = np.concatenate([np.zeros((0, 3))] + [p["com"] for p in got])
        cm = np.concatenate([np.zeros(0)] + [p["mass"] for p in got])
        quad = np.concatenate([np.zeros((0, 6))] + [p["quad"] for p in got])
        self.n_cells, self.n_particles = int(cm.size), int(src_pos.shape[0] - a.size)
        facc, fphi = far_field(pos, com, cm, quad, g.G, g.quadrupole)
        acc, phi = np.zeros((state.n, 3)), np.zeros(state.n)
        acc[a] = res.acc[:a.size] + facc
        phi[a] = res.phi[:a.size] + fphi
        return acc, phi
