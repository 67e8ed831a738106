"""One force evaluation conserves momentum (every scheme), energy, and angular momentum where
the pair forces are central (STD, vector IAD0); the full tensor IAD0 does not conserve L exactly
(its A_ab is not along r_ab) and is held to its known, small level."""
from __future__ import annotations

import numpy as np
import pytest
from helpers import clustered_state, lattice_state, solver

SCHEMES = ["std", "iad0", "iad0_vector", "hybrid"]


def rates(state):
    m = state.mass[:, None]
    dp = (m * state.acc).sum(axis=0)
    dp_scale = (m * np.abs(state.acc)).sum()
    # L = sum r x m v, so dL/dt = sum (v x m v + r x m a) = sum r x m a: the v x v term is
    # identically zero (it was added here and tested nothing), the forces carry all of dL/dt
    dl = (m * np.cross(state.pos, state.acc)).sum(axis=0)
    dl_scale = (m * np.abs(np.cross(state.pos, state.acc))).sum()
    de = (state.mass * (np.einsum("ij,ij->i", state.vel, state.acc) + state.dudt)).sum()
    de_scale = (state.mass * np.abs(state.dudt)).sum()
    return np.abs(dp).max() / dp_scale, np.abs(dl).max() / dl_scale, abs(de) / de_scale


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("case", ["lattice3d", "clustered3d", "lattice2d"])
def test_force_evaluation_conserves(scheme: str, case: str) -> None:
    if case == "lattice3d":
        state, s = lattice_state(3, 14, jitter=0.4, seed=11, vel_scale=0.5), solver(3, scheme=scheme)
    elif case == "lattice2d":
        state, s = lattice_state(2, 40, jitter=0.4, seed=12, nb=40, vel_scale=0.5), solver(2, scheme=scheme, nb=40)
    else:
        state, s = clustered_state(4000, seed=13), solver(3, scheme=scheme, periodic=False, nb=60)
    s.compute(state)
    dp, dl, de = rates(state)
    assert dp < 1e-13                         # linear momentum: round-off
    assert de < 1e-13                         # total energy rate: round-off
    if case == "lattice3d" or case == "lattice2d":
        # the periodic box has no angular momentum conservation: check it only in open space
        return
    if scheme in ("std", "iad0_vector"):
        assert dl < 1e-13                     # central pair forces
    else:
        assert dl < 5e-2                      # the tensor scheme's known non-central level


def test_open_lattice_angular_momentum_levels() -> None:
    """Measured levels on an open jittered lattice: central schemes at round-off, IAD0 small."""
    levels = {}
    for scheme in SCHEMES:
        state = lattice_state(3, 14, jitter=0.4, seed=5, vel_scale=0.5)
        s = solver(3, scheme=scheme, periodic=False)
        s.compute(state)
        levels[scheme] = rates(state)[1]
    assert levels["std"] < 1e-13 and levels["iad0_vector"] < 1e-13
    assert 1e-12 < levels["iad0"] < 5e-2
