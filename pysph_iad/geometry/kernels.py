"""Kernel tables built by the Fortran side and the neighbour-number <-> eta relation."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pysph_iad.core.extension import _core
from pysph_iad.core.kinds import KERNEL_IDS


@dataclass(frozen=True)
class Kernel:
    """A tabulated kernel: W(r, h) = W_tab(r/h)/h^d and dW/dr = dW_tab(r/h)/h^(d+1).

    ``table`` is Fortran-ordered (4, ntab): W, dW/dv and their increments to the next node,
    side by side so that a look-up in the pair loops reads one cache line."""

    name: str
    index: float
    ndim: int
    table: np.ndarray
    bnorm: float
    tau_coef: float  # analytic IAD diagonal: tau^a_ii = tau_coef h^2 (paper eq. 17)

    @property
    def kind(self) -> int:
        return KERNEL_IDS[self.name]

    @classmethod
    def build(cls, name: str, index: float, ndim: int, ntab: int = 20000) -> "Kernel":
        if name not in KERNEL_IDS:
            raise ValueError(f"unknown kernel {name!r}; choose from {sorted(KERNEL_IDS)}")
        table = np.zeros((ntab, 4)).T
        bnorm, tau_coef = _core.kernel_table(KERNEL_IDS[name], float(index), ndim, table)
        table.flags.writeable = False
        return cls(name, float(index), ndim, table, float(bnorm), float(tau_coef))

    @property
    def wtab(self) -> np.ndarray:
        return self.table[0]

    @property
    def dwtab(self) -> np.ndarray:
        return self.table[1]

    def closed_form(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(W, dW/dv) at v, h = 1, evaluated exactly rather than from the table."""
        v = np.ascontiguousarray(v, dtype=np.float64)
        f = np.zeros_like(v)
        df = np.zeros_like(v)
        _core.kernel_eval(self.kind, self.index, self.ndim, v, f, df)
        return f, df

    def interpolate(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v = np.ascontiguousarray(v, dtype=np.float64)
        w = np.zeros_like(v)
        dw = np.zeros_like(v)
        _core.kernel_interp(v, self.table, w, dw)
        return w, dw


def eta_from_nb(nb: float, ndim: int) -> float:
    """h = eta (m/rho)^(1/d) holds nb particles in the support sphere of radius 2h."""
    if ndim == 3:
        return (3.0 * nb / (32.0 * math.pi)) ** (1.0 / 3.0)
    return math.sqrt(nb / (4.0 * math.pi))
