"""The equation of state the step calls for all particles at once (``fortran/eos.f90``)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pysph_iad import _core
from pysph_iad.errors import RuntimeFailure
from pysph_iad.kinds import EOS_IDS
from pysph_iad.state import ParticleState


@dataclass(frozen=True)
class EquationOfState:
    """``kind`` is a name of :data:`pysph_iad.kinds.EOS_IDS`; ``gamma`` and ``k_polytrope`` its
    parameters (K is used by 'polytrope' only)."""

    kind: str
    gamma: float
    k_polytrope: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in EOS_IDS:
            raise ValueError(f"unknown equation of state {self.kind!r}; choose from {sorted(EOS_IDS)}")

    @classmethod
    def from_config(cls, cfg) -> "EquationOfState":
        return cls(cfg.eos.kind, cfg.eos.gamma, cfg.eos.k_polytrope)

    @property
    def barotropic(self) -> bool:
        """Whether u is fixed by rho (P = K rho^gamma): then du/dt is not integrated and the
        energy dissipated by the artificial viscosity leaves the books."""
        return self.kind == "polytrope"

    def update(self, state: ParticleState, u: np.ndarray) -> None:
        """Pressure and sound speed from rho and ``u`` (the state's u or its predicted value;
        a barotropic EOS overwrites ``u`` with u(rho)). Raises RuntimeFailure on a negative or
        NaN density or energy, naming the first such particle."""
        params = np.array([self.gamma, self.k_polytrope, 0.0, 0.0])
        nbad = int(_core.eos(EOS_IDS[self.kind], params, state.rho, u, state.pressure, state.cs))
        if nbad:
            bad = np.flatnonzero(~((state.rho > 0) & (u >= 0)))
            raise RuntimeFailure(f"{nbad} particles have negative or NaN density or internal energy "
                                 f"(first id {int(state.ids[bad[0]])}: rho={state.rho[bad[0]]:.3g}, "
                                 f"u={u[bad[0]]:.3g})")
