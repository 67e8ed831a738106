"""The kernels' central values and the neighbour numbers their h solve needs, in plain Python
(the namelist's checks run before the compiled extension is loaded).

The h solve (fortran/hydro/density.f90) finds h_a with rho_a h_a^d = m_a eta^d, rho_a = sum_b m_b
W_tab(r_ab/h_a)/h_a^d. Multiplied by h^d it reads

    F(h) = sum_b m_b W_tab(r_ab/h) - m_a eta^d = 0,

and since W_tab falls with its argument, F rises with h: from (sum of the masses at zero
distance from a, itself included) W_tab(0) - m_a eta^d as h -> 0, to (the whole mass within
reach) W_tab(0) - m_a eta^d as h grows. So the root is unique when it exists, and it exists
above h = 0 only if the particle alone does not already hold the relation: W_tab(0) < eta^d.
With nb = C_d eta^d (C_3 = 32 pi/3, C_2 = 4 pi: nb particles in the sphere of radius 2h) that
is

    nb > nb_min = C_d W_tab(0).

Below it F > 0 at every h and the solve runs h down to nothing: the "self-contribution root"
(h ~ 1e-21, rho ~ 1e58), which the namelist and the library now refuse. The same holds for k
coincident particles, whose k W_tab(0) holds the relation once k >= nb / nb_min; and in an open
box a set whose whole mass M has M W_tab(0) <= m_a eta^d (N <= nb / nb_min equal masses: N = 1
always) has no root at any h.
"""
from __future__ import annotations

import math
from functools import lru_cache

#: C_d of nb = C_d eta^d
VOLUME_FACTOR = {3: 32.0 * math.pi / 3.0, 2: 4.0 * math.pi}


def _sinc_power(v: float, index: float) -> float:
    x = 0.5 * math.pi * v
    s = 1.0 if x == 0.0 else math.sin(x) / x
    return s ** index


@lru_cache(maxsize=64)
def central_value(kernel: str, index: float, ndim: int) -> float:
    """W_tab(0) of the normalised kernel with support 2 (h = 1): 'm4' 1/pi (3D), 10/(7 pi)
    (2D); 'sinc' of index n: 1 / int_0^2 S(pi v/2)^n A_d v^(d-1) dv with S(x) = sin(x)/x
    (Simpson's rule on 4000 intervals: 1e-12 relative)."""
    if ndim not in VOLUME_FACTOR:
        raise ValueError(f"ndim: {ndim}, expected 2 or 3")
    if kernel == "m4":
        return 1.0 / math.pi if ndim == 3 else 10.0 / (7.0 * math.pi)
    if kernel != "sinc":
        raise ValueError(f"kernel: {kernel!r} is not one of sinc, m4")
    if not (math.isfinite(index) and index > 0):
        raise ValueError(f"kernel_index: {index} must be a positive number")
    area = 4.0 * math.pi if ndim == 3 else 2.0 * math.pi
    m = 4000
    step = 2.0 / m
    total = 0.0
    for i in range(m + 1):
        v = i * step
        w = 1.0 if i in (0, m) else (4.0 if i % 2 else 2.0)
        total += w * _sinc_power(v, index) * area * v ** (ndim - 1)
    return 1.0 / (total * step / 3.0)


def nb_min(kernel: str, index: float, ndim: int) -> float:
    """The neighbour number at and below which the h solve has no root above h = 0 (module
    doc): C_d W_tab(0)."""
    return VOLUME_FACTOR[ndim] * central_value(kernel, index, ndim)


def nb_problem(kernel: str, index: float, ndim: int, nb: float) -> str | None:
    """Why ``nb`` cannot be solved for with this kernel, or None."""
    low = nb_min(kernel, index, ndim)
    if nb > low:
        return None
    what = "m4" if kernel == "m4" else f"sinc index {index:g}"
    return (f"{nb:g} is at or below {low:.4g}, the {ndim}D {what} kernel's nb_min = C_d W(0): the "
            f"particle's own kernel value then holds rho h^d = m eta^d alone, and the h solve "
            f"collapses to h -> 0 (raise nb, or lower the kernel index)")
