"""Fields interpolated with the SPH kernel onto a pixel grid: slices and projections.

A **slice** through the plane w = w0 is A(x) = sum_b m_b/rho_b A_b W(|x - x_b|, h_b) at the
pixel centres (or, with ``normalise``, divided by sum_b m_b/rho_b W: exact for a constant
field, and it extends a field to a free surface); the density is sum_b m_b W. A
**projection** is the line-of-sight integral int A dw = sum_b m_b/rho_b A_b F(q_b)/h_b^2,
F(q) = int W(sqrt(q^2 + z^2)) dz the column kernel (tabulated once per kernel,
:func:`column_table`): of the density, the column density. Both use the run's own kernel
(``&sph kernel``, ``kernel_index``); periodic axes wrap (images in the plane, the minimum
image to the slice plane). In 2D the slice is the 2D interpolation and there is no
projection. The sums run in Fortran (``fortran/render/render.f90``: OpenMP over pixel rows, each
summing its own particles in a fixed order, so a picture does not depend on the thread
count).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from pysph_iad.core.extension import _core
from pysph_iad.core.kinds import KERNEL_IDS
from pysph_iad.geometry.kernels import Kernel

__all__ = ["PLANES", "Image", "column_table", "kernel_table", "render", "plane_axes"]

#: plane -> (horizontal axis, vertical axis, normal axis)
PLANES: dict[str, tuple[int, int, int]] = {"xy": (0, 1, 2), "xz": (0, 2, 1), "yz": (1, 2, 0)}
AXIS_NAMES = "xyz"
_COLUMN_NTAB = 4001
_COLUMN_NZ = 400


@dataclass(frozen=True)
class Image:
    """A rendered picture: ``data[j, i]`` at the pixel centre (u0 + (i + 1/2) du,
    v0 + (j + 1/2) dv); ``extent`` = (u0, u1, v0, v1) as matplotlib's imshow takes it."""

    data: np.ndarray
    extent: tuple[float, float, float, float]
    kind: str
    plane: str
    centre: tuple[float, float, float]
    nsprite: int

    @property
    def axes(self) -> tuple[str, str]:
        a, b, _ = PLANES[self.plane]
        return AXIS_NAMES[a], AXIS_NAMES[b]

    @property
    def normal(self) -> str:
        return AXIS_NAMES[PLANES[self.plane][2]]


def plane_axes(plane: str) -> tuple[int, int, int]:
    """(u, v, w) axis indices of ``plane`` ('xy', 'xz', 'yz')."""
    try:
        return PLANES[plane]
    except KeyError:
        raise ValueError(f"plane must be one of {sorted(PLANES)}, got {plane!r}") from None


@functools.lru_cache(maxsize=8)
def kernel_table(name: str, index: float, ndim: int) -> np.ndarray:
    """W(q) (h = 1, normalised in ndim) and its increments, Fortran-ordered (2, ntab)."""
    k = Kernel.build(name, index, ndim)
    tab = np.asfortranarray(k.table[[0, 2], :])
    tab.flags.writeable = False
    return tab


@functools.lru_cache(maxsize=8)
def column_table(name: str, index: float) -> np.ndarray:
    """F(q) = int W(sqrt(q^2 + z^2)) dz of the 3D kernel (h = 1) on 0 <= q <= 2 and its
    increments, Fortran-ordered (2, ntab); int F 2 pi q dq = 1."""
    if name not in KERNEL_IDS:
        raise ValueError(f"unknown kernel {name!r}; choose from {sorted(KERNEL_IDS)}")
    tab = np.zeros((_COLUMN_NTAB, 2)).T
    _core.render_column(KERNEL_IDS[name], float(index), _COLUMN_NZ, tab)
    tab.flags.writeable = False
    return tab


def _pair(x: float | Sequence[float], what: str) -> tuple[float, float]:
    vals = np.broadcast_to(np.asarray(x, dtype=float), (2,))
    return float(vals[0]), float(vals[1])


def render(pos: np.ndarray, h: np.ndarray, mass: np.ndarray, rho: np.ndarray,
           field: np.ndarray | None = None, *, kind: str = "slice", plane: str = "xy",
           centre: Sequence[float] | None = None, width: float | Sequence[float] | None = None,
           npix: int | Sequence[int] = 512, ndim: int = 3,
           box_lo: Sequence[float] = (0.0, 0.0, 0.0), box_hi: Sequence[float] = (1.0, 1.0, 1.0),
           periodic: Sequence[bool] = (False, False, False), kernel: str = "sinc",
           kernel_index: float = 5.0, normalise: bool = False) -> Image:
    """Render ``field`` (per particle; None: the density) as a slice or a projection.

    Args:
        pos, h, mass, rho: the particles ((n, 3) positions; 2D runs have z = 0).
        field: A_b per particle; None renders the density itself (weights m_b).
        kind: "slice" (through the plane at ``centre``) or "projection" (3D only: the
            integral along the plane's normal through the whole box).
        plane: "xy", "xz" or "yz" (the picture's horizontal and vertical axes).
        centre: the picture's centre (3 values; default the box centre); its normal
            component places the slice.
        width: the picture's width (one value: square pixels, or (width, height)); default
            the box.
        npix: pixels across (one value: along the width, the height's count from the aspect;
            or (nx, ny)).
        box_lo, box_hi, periodic: the domain (periodic axes wrap).
        kernel, kernel_index: the run's kernel (``&sph kernel``, ``kernel_index``).
        normalise: divide by sum_b m_b/rho_b W (pixels no particle reaches are NaN).
    """
    if kind not in ("slice", "projection"):
        raise ValueError(f"kind must be 'slice' or 'projection', got {kind!r}")
    if kind == "projection" and ndim != 3:
        raise ValueError("a projection needs a 3D snapshot")
    iu, iv, iw = plane_axes(plane if ndim == 3 else "xy")
    lo = np.asarray(box_lo, dtype=float).reshape(3)
    hi = np.asarray(box_hi, dtype=float).reshape(3)
    per = np.asarray(periodic, dtype=bool).reshape(3)
    c = 0.5 * (lo + hi) if centre is None else np.asarray(centre, dtype=float).reshape(3)
    wu, wv = _pair(width if width is not None else (hi[iu] - lo[iu], hi[iv] - lo[iv]), "width")
    if width is not None and np.ndim(width) == 0:
        wv = wu
    if not (wu > 0 and wv > 0):
        raise ValueError(f"width must be > 0, got {width!r}")
    if np.ndim(npix) == 0:
        nx = int(npix)
        ny = max(1, int(round(nx * wv / wu)))
    else:
        nx, ny = (int(x) for x in npix)  # type: ignore[union-attr]
    if nx < 1 or ny < 1:
        raise ValueError(f"npix must be >= 1, got {npix!r}")
    pos = np.asarray(pos, dtype=float)
    h = np.ascontiguousarray(h, dtype=float)
    vol = np.ascontiguousarray(np.asarray(mass, dtype=float) / np.asarray(rho, dtype=float))
    wa = np.ascontiguousarray(mass if field is None else vol * np.asarray(field, dtype=float),
                              dtype=float)
    pu = np.ascontiguousarray(pos[:, iu])
    pv = np.ascontiguousarray(pos[:, iv])
    if kind == "slice" and ndim == 3:
        dw = pos[:, iw] - c[iw]
        if per[iw]:
            lw = hi[iw] - lo[iw]
            dw = dw - lw * np.round(dw / lw)
        dw = np.ascontiguousarray(dw)
        tab, hpow = kernel_table(kernel, float(kernel_index), 3), 3
    else:
        dw = np.zeros(pu.size)
        if kind == "projection":
            tab, hpow = column_table(kernel, float(kernel_index)), 2
        else:
            tab, hpow = kernel_table(kernel, float(kernel_index), 2), 2
    u0, v0 = c[iu] - 0.5 * wu, c[iv] - 0.5 * wv
    img = np.zeros((ny, nx))
    nrm = np.zeros((ny, nx))
    nsprite, ierr = _core.render_image(
        pu, pv, dw, h, wa, vol, tab, hpow, u0, v0, wu / nx, wv / ny,
        int(per[iu]), int(per[iv]), hi[iu] - lo[iu], hi[iv] - lo[iv], img.T, nrm.T)
    if ierr != 0:
        raise MemoryError(f"render: out of memory for {nx} x {ny} pixels and {pu.size} particles")
    if normalise:
        with np.errstate(invalid="ignore", divide="ignore"):
            img = np.where(nrm > 0, img / nrm, np.nan)
    return Image(img, (u0, u0 + wu, v0, v0 + wv), kind, plane if ndim == 3 else "xy",
                 (float(c[0]), float(c[1]), float(c[2])), int(nsprite))
