"""The equation of state the step calls for all particles at once (``fortran/hydro/eos.f90``)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pysph_iad.core.errors import RuntimeFailure
from pysph_iad.core.extension import _core
from pysph_iad.core.fields import EOS_TABLE_FIELDS
from pysph_iad.core.kinds import EOS_IDS
from pysph_iad.core.state import ParticleState
from pysph_iad.physics.eos_table import EosTable, read_table

#: the table arguments an analytic kind passes (never read): 1-point axes and tables
_NO_TABLE = (np.zeros(1), np.zeros(1), np.zeros(1), np.zeros((1, 1, 1), order="F"),
             np.zeros((1, 1, 1), order="F"), np.zeros((1, 1, 1), order="F"), 0.0)

#: the counts of particles clamped to a table's edge, per axis (diagnostics.csv columns)
CLAMP_KEYS = ("eos_clamp_rho", "eos_clamp_temp", "eos_clamp_ye")


@dataclass(frozen=True)
class EquationOfState:
    """``kind`` is a name of :data:`pysph_iad.core.kinds.EOS_IDS`; ``gamma`` and ``k_polytrope`` its
    parameters (K is used by 'polytrope' only); ``table`` the table of kind 'table' (read and
    checked by :func:`pysph_iad.physics.eos_table.read_table`) and ``ye_init`` the Ye a new state gets."""

    kind: str
    gamma: float
    k_polytrope: float = 0.0
    table: EosTable | None = None
    ye_init: float = 0.5

    def __post_init__(self) -> None:
        if self.kind not in EOS_IDS:
            raise ValueError(f"unknown equation of state {self.kind!r}; choose from {sorted(EOS_IDS)}")
        if (self.kind == "table") != (self.table is not None):
            raise ValueError("kind 'table' needs a table, and only it takes one")

    @classmethod
    def from_config(cls, cfg) -> "EquationOfState":
        e = cfg.eos
        table = read_table(e.table) if e.kind == "table" else None
        return cls(e.kind, e.gamma, e.k_polytrope, table, e.ye_init)

    @property
    def barotropic(self) -> bool:
        """Whether u is fixed by rho (P = K rho^gamma): then du/dt is not integrated and the
        energy dissipated by the artificial viscosity leaves the books."""
        return self.kind == "polytrope"

    @property
    def fields(self) -> tuple[str, ...]:
        """The per-particle fields this EOS needs beyond the base set (Ye and T for a table)."""
        return EOS_TABLE_FIELDS if self.kind == "table" else ()

    def initialise(self, state: ParticleState, new: tuple[str, ...]) -> None:
        """Give fields just allocated for this EOS their starting values (Ye = ye_init)."""
        if "ye" in new:
            state.ye[:] = self.ye_init

    def update(self, state: ParticleState, u: np.ndarray) -> dict[str, int]:
        """Pressure and sound speed (and T, for a table) from rho and ``u`` (the state's u or
        its predicted value; a barotropic EOS overwrites ``u`` with u(rho)). Returns the
        numbers of particles held at a table's edge (:data:`CLAMP_KEYS`; zeros for the
        analytic kinds). Raises RuntimeFailure on a negative or NaN density or energy (or a
        NaN Ye), naming the first such particle."""
        clamp = np.zeros(3, dtype=np.int32)
        params = np.array([self.gamma, self.k_polytrope, 0.0, 0.0])
        if self.table is not None:
            ye, temp, table = state.ye, state.temp, self.table.args()
        else:   # the analytic kinds read neither Ye, T nor a table: 1-point dummies for f2py
            ye, temp = np.zeros(state.n), np.zeros(state.n)
            table = _NO_TABLE
        nbad = int(_core.eos(EOS_IDS[self.kind], params, state.rho, u, ye, temp, state.pressure,
                             state.cs, *table, clamp))
        ok = ((state.rho > 0) & (u >= 0) & np.isfinite(state.ye)) if self.table is not None else None
        if nbad:
            ok = (state.rho > 0) & (u >= 0) if ok is None else ok
            bad = np.flatnonzero(~ok)
            raise RuntimeFailure(f"{nbad} particles have negative or NaN density or internal energy "
                                 f"(first id {int(state.ids[bad[0]])}: rho={state.rho[bad[0]]:.3g}, "
                                 f"u={u[bad[0]]:.3g})")
        return dict(zip(CLAMP_KEYS, (int(c) for c in clamp)))
