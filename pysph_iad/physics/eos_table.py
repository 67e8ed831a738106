"""Tabulated equations of state in the stellarcollapse.org HDF5 format (LS220, SFHo, ...).

The format, as this reader assumes it (the GR1D / Zelmani / FLASH readers of those tables;
no table could be downloaded here to check against, so the assumption is stated):

* 1D axes ``logrho`` (log10 rho, rho in g/cm^3), ``logtemp`` (log10 T, T in MeV) and ``ye``
  (electron fraction), each uniformly spaced and increasing; their sizes in ``pointsrho``,
  ``pointstemp``, ``pointsye`` (integer, shape () or (1,)).
* 3D tables stored in HDF5 (C order) with shape ``(nye, ntemp, nrho)``, i.e. Fortran
  ``(nrho, ntemp, nye)``, the order the Fortran side indexes (a transpose, no copy):
  ``logpress`` (log10 P, dyn/cm^2), ``logenergy`` (log10(e + energy_shift), e in erg/g),
  ``cs2`` (sound speed squared, cm^2/s^2); ``entropy`` (k_B per baryon) and the rest are
  allowed but not read.
* ``energy_shift`` (erg/g, scalar, shape () or (1,)).

The axes may span any range and the units need only be consistent with the run's: the tests
build tables in the code units of the Sedov scene (rho ~ 1, u ~ 1e-6 .. 1e5) in exactly this
layout. :func:`read_table` checks everything the interpolation needs before any work and
raises :class:`EosTableError` naming the file and the dataset; :func:`write_table` writes the
same layout; :func:`ideal_radiation_table` builds one from an analytic EOS (ideal ions and
electrons plus radiation), the reference the tests measure the interpolation against.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pysph_iad.core.errors import PysphError

MEV_K = 1.160451812e10           # 1 MeV / k_B in K (the table's T unit; the particles' T is in K)
K_B = 1.380649e-16               # erg/K
M_U = 1.66053906660e-24          # g
A_RAD = 7.565723e-15             # erg/cm^3/K^4
AXES = ("logrho", "logtemp", "ye")
POINTS = ("pointsrho", "pointstemp", "pointsye")
TABLES = ("logpress", "logenergy", "cs2")


class EosTableError(PysphError, ValueError):
    """A table file that cannot be used: the message names the file and the dataset."""


@dataclass(frozen=True, eq=False)
class EosTable:
    """A table as the Fortran reads it: 1D axes and Fortran-ordered (nrho, ntemp, nye) float64
    arrays (``logcs2`` = log10 cs2, floored at the smallest positive cs2 of the table)."""

    path: str
    logrho: np.ndarray
    logtemp: np.ndarray
    ye: np.ndarray
    logpress: np.ndarray
    logenergy: np.ndarray
    logcs2: np.ndarray
    energy_shift: float

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.logrho.size, self.logtemp.size, self.ye.size)

    def args(self) -> tuple:
        """The table arguments of ``_core.eos`` after (kind, params, rho, u, ye, temp, pres, cs)."""
        return (self.logrho, self.logtemp, self.ye, self.logpress, self.logenergy, self.logcs2,
                self.energy_shift)


def _fail(path, name: str, what: str) -> EosTableError:
    return EosTableError(f"EOS table {path}: dataset '{name}' {what}")


def read_table(path: str | Path) -> EosTable:
    """Read and check a stellarcollapse.org table (see the module docstring for the layout)."""
    import h5py
    path = Path(path)
    if not path.is_file():
        raise EosTableError(f"EOS table {path}: no such file")
    try:
        fh = h5py.File(path, "r")
    except OSError as e:
        raise EosTableError(f"EOS table {path}: not a readable HDF5 file ({e})") from None
    with fh:
        missing = [k for k in (*AXES, *POINTS, *TABLES, "energy_shift") if k not in fh]
        if missing:
            raise _fail(path, missing[0], "is missing" + (
                f" (also missing: {', '.join(missing[1:])})" if len(missing) > 1 else ""))
        sizes = []
        for p in POINTS:
            v = np.asarray(fh[p][()]).ravel()
            if v.size != 1 or not np.issubdtype(v.dtype, np.number) or v[0] != int(v[0]) or v[0] < 2:
                raise _fail(path, p, f"must be one integer >= 2, got {v!r}")
            sizes.append(int(v[0]))
        axes = []
        for name, n in zip(AXES, sizes):
            a = np.asarray(fh[name][()], dtype=np.float64).ravel()
            if a.size != n:
                raise _fail(path, name, f"has {a.size} values but {POINTS[AXES.index(name)]} = {n}")
            if not np.all(np.isfinite(a)):
                raise _fail(path, name, "holds non-finite values")
            d = np.diff(a)
            if not np.all(d > 0):
                raise _fail(path, name, "is not strictly increasing")
            if np.max(np.abs(d - d.mean())) > 1e-6 * abs(d.mean()):
                raise _fail(path, name, "is not uniformly spaced (the interpolation assumes a "
                            "uniform axis)")
            axes.append(np.ascontiguousarray(a))
        nr, nt, ny = sizes
        tabs = {}
        for name in TABLES:
            d = fh[name]
            if d.shape != (ny, nt, nr):
                raise _fail(path, name, f"has shape {d.shape}; expected (pointsye, pointstemp, "
                            f"pointsrho) = {(ny, nt, nr)}")
            a = np.asarray(d[()], dtype=np.float64).T      # C (ny, nt, nr) -> Fortran (nr, nt, ny)
            if not np.all(np.isfinite(a)):
                bad = np.argwhere(~np.isfinite(a))[0]
                raise _fail(path, name, f"holds non-finite values (first at rho, T, Ye index "
                            f"{tuple(int(i) for i in bad)})")
            tabs[name] = a
        shift = np.asarray(fh["energy_shift"][()], dtype=np.float64).ravel()
        if shift.size != 1 or not np.isfinite(shift[0]):
            raise _fail(path, "energy_shift", f"must be one finite number, got {shift!r}")
    cs2 = tabs["cs2"]
    pos = cs2[cs2 > 0]
    if pos.size == 0:
        raise _fail(path, "cs2", "has no positive value")
    logcs2 = np.asfortranarray(np.log10(np.maximum(cs2, pos.min())))
    return EosTable(str(path), *axes, np.asfortranarray(tabs["logpress"]),
                    np.asfortranarray(tabs["logenergy"]), logcs2, float(shift[0]))


def write_table(path: str | Path, logrho, logtemp, ye, logpress, logenergy, cs2, energy_shift: float,
                entropy=None) -> Path:
    """Write a table in the stellarcollapse.org layout; the 3D arrays are given as
    (nrho, ntemp, nye) and stored as (nye, ntemp, nrho)."""
    import h5py
    path = Path(path)
    with h5py.File(path, "w") as fh:
        for name, a in zip(AXES, (logrho, logtemp, ye)):
            fh[name] = np.asarray(a, dtype=np.float64)
        for name, a in zip(POINTS, (logrho, logtemp, ye)):
            fh[name] = np.array([len(a)], dtype=np.int32)
        for name, a in (("logpress", logpress), ("logenergy", logenergy), ("cs2", cs2),
                        ("entropy", entropy)):
            if a is not None:
                fh[name] = np.ascontiguousarray(np.asarray(a, dtype=np.float64).T)
        fh["energy_shift"] = np.array([energy_shift], dtype=np.float64)
    return path


def ideal_radiation(rho, temp_k, ye, r_gas: float = K_B / M_U, abar: float = 4.0,
                    a_rad: float = A_RAD):
    """The analytic reference: ideal ions (mass number abar) and electrons (Ye per baryon),
    P_gas = r_gas rho T (1/abar + Ye), plus radiation a T^4 / 3. Returns (P, e, cs2) with
    e = 3/2 P_gas/rho + a T^4/rho and cs2 = Gamma_1 P/rho, Gamma_1 that of the mixture."""
    rho, temp_k, ye = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (rho, temp_k, ye)))
    pg = r_gas * rho * temp_k * (1.0 / abar + ye)
    pr = a_rad * temp_k**4 / 3.0
    p = pg + pr
    e = 1.5 * pg / rho + 3.0 * pr / rho
    beta = pg / p
    g1 = beta + (4.0 - 3.0 * beta) ** 2 * (2.0 / 3.0) / (beta + 8.0 * (1.0 - beta))
    return p, e, g1 * p / rho


def ideal_radiation_table(path, logrho, logtemp, ye, energy_shift: float, **analytic) -> Path:
    """Write the table of :func:`ideal_radiation` (keyword arguments passed on) on these axes
    (logtemp in log10 MeV)."""
    lr, lt, y = np.meshgrid(logrho, logtemp, ye, indexing="ij")
    p, e, cs2 = ideal_radiation(10.0**lr, MEV_K * 10.0**lt, y, **analytic)
    return write_table(path, logrho, logtemp, ye, np.log10(p), np.log10(e + energy_shift), cs2,
                       energy_shift, entropy=np.zeros_like(p))
