"""The solver on bare arrays: the implementation of :mod:`pysph_iad.lib` (the package's face,
which documents the functions, their conventions and an example; code inside the package
imports this module, never the face).

Every function takes the caller's arrays and returns new ones, in the caller's particle order;
a :class:`Particles` object holds what the particles share (the arrays converted once, the
domain, the kernel, the tree and lists, h, rho, Omega and the IAD coefficients). It is the
solver's own layer, not a second path to the Fortran: the lists and the h/rho solve are
``NeighbourSearch``'s, the IAD coefficients ``Step.iad``'s, the hydro forces the ``Hydro``
term's, gravity ``Gravity``'s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pysph_iad.config.schema import SphConfig
from pysph_iad.core.errors import RuntimeFailure
from pysph_iad.core.extension import _core
from pysph_iad.core.state import ParticleState
from pysph_iad.geometry.kernel_norms import central_value, nb_min, nb_problem
from pysph_iad.geometry.kernels import Kernel, eta_from_nb
from pysph_iad.geometry.neighbours import Domain
from pysph_iad.physics.eos import EquationOfState
from pysph_iad.physics.gravity import G_CGS, Gravity
from pysph_iad.physics.terms.base import Geometry
from pysph_iad.physics.terms.hydro import Hydro
from pysph_iad.timestepping.step import GradientScheme, Step

__all__ = ["Particles", "HydroForces", "neighbours", "density", "gradient", "divergence", "curl",
           "hydro_forces", "gravity", "SCHEMES"]

#: Gradient schemes: standard SPH (grad W) and the IAD0 forms (tensor, vector, hybrid).
SCHEMES = ("std", "iad0", "iad0_vector", "hybrid")
_GRAVITY_METHODS = ("octree", "kdtree", "direct")


# --- input checks: one message naming the argument -----------------------------------------
def _real(name: str, value: Any) -> np.ndarray:
    """``value`` as a float64 C-ordered array (one conversion); non-real dtypes and
    non-finite values are refused."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "fiu":
        raise TypeError(f"{name}: dtype {arr.dtype} is not a real number type (float or int)")
    arr = np.asarray(arr, dtype=np.float64, order="C")
    bad = ~np.isfinite(arr)
    if bad.any():
        first = np.unravel_index(int(np.flatnonzero(bad)[0]), arr.shape)
        raise ValueError(f"{name}: {int(bad.sum())} NaN or infinite value(s), first at index "
                         f"{tuple(int(i) for i in first)}")
    return arr


def _positions(pos: Any) -> tuple[np.ndarray, int]:
    """(N, 3) float64 positions (z = 0 in 2D) and the dimension d from ``pos``'s (N, d)."""
    p = _real("pos", pos)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or p.shape[0] < 1:
        raise ValueError(f"pos: shape {p.shape}, expected (N, 3) or (N, 2) with N >= 1")
    ndim = p.shape[1]
    if ndim == 3:
        return p, 3
    out = np.zeros((p.shape[0], 3))
    out[:, :2] = p
    return out, 2


def _per_particle(name: str, value: Any, n: int, positive: bool = True,
                  scalar: bool = False) -> np.ndarray:
    """An (N,) float64 array; a scalar is broadcast when ``scalar``."""
    arr = _real(name, value)
    if scalar and arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name}: shape {arr.shape}, expected ({n},) (one value per particle of pos)")
    if positive and np.any(arr <= 0.0):
        i = int(np.flatnonzero(arr <= 0.0)[0])
        raise ValueError(f"{name}: must be positive; {name}[{i}] = {arr[i]:.6g}")
    return arr


def _field(name: str, value: Any, n: int) -> tuple[np.ndarray, bool]:
    """An (N, k) float64 field and whether it was a scalar (N,) one."""
    arr = _real(name, value)
    if arr.ndim == 1 and arr.shape[0] == n:
        return arr[:, None], True
    if arr.ndim == 2 and arr.shape[0] == n and arr.shape[1] >= 1:
        return arr, False
    raise ValueError(f"{name}: shape {arr.shape}, expected ({n},) or ({n}, k) (one row per particle of pos)")


def _choice(name: str, value: str, options: tuple[str, ...]) -> str:
    if value not in options:
        raise ValueError(f"{name}: {value!r} is not one of {', '.join(options)}")
    return value


def _kernel_args(kernel: str, index: Any, ntab: Any) -> tuple[str, float, int]:
    """The kernel's name, index and table size, checked: sinc's index within the documented
    2-12 (the namelist's range), ntab an integer >= 100."""
    _choice("kernel", kernel, ("sinc", "m4"))
    try:
        idx = float(index)
    except (TypeError, ValueError):
        raise TypeError(f"index: {index!r} is not a number") from None
    if kernel == "sinc" and not (2.0 <= idx <= 12.0):
        raise ValueError(f"index: {index!r} is outside the sinc kernel's range 2 <= index <= 12")
    if isinstance(ntab, bool) or not isinstance(ntab, (int, np.integer)) or ntab < 100:
        raise ValueError(f"ntab: {ntab!r}, expected an integer >= 100 (table nodes)")
    return kernel, idx, int(ntab)


def _positive_number(name: str, value: Any, allow_zero: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name}: {value!r} is not a number") from None
    if not math.isfinite(x) or x < 0.0 or (x == 0.0 and not allow_zero):
        raise ValueError(f"{name}: must be a finite number {'>=' if allow_zero else '>'} 0, got {value!r}")
    return x


def _solvable(pos: np.ndarray, ndim: int, mass: np.ndarray, kernel: str, index: float,
              nb: float, open_box: bool) -> None:
    """Refuse, before the h solve, the sets it cannot solve (pysph_iad/geometry/kernel_norms.py): nb at
    or below the kernel's nb_min (every particle's own kernel value holds the relation), a
    group of coincident particles heavy enough to hold it alone, and in an open box a set too
    light to hold it at any h (N = 1 among them)."""
    why = nb_problem(kernel, index, ndim, nb)
    if why:
        raise ValueError(f"nb: {why}")
    w0 = central_value(kernel, index, ndim)
    eta_d = eta_from_nb(nb, ndim) ** ndim
    n = mass.shape[0]
    if open_box and mass.sum() * w0 <= mass.max() * eta_d:
        raise ValueError(
            f"pos: {n} particle(s) in an open box cannot hold nb = {nb:g}: even with every "
            f"particle inside the kernel rho h^d = m eta^d has no solution (it needs more than "
            f"nb / nb_min = {nb / nb_min(kernel, index, ndim):.3g} equal masses); pass h, lower "
            f"nb, or use a periodic box")
    # coincident particles: a 64-bit hash of each position's bits, sorted (np.unique of the rows
    # themselves took 3.2 s at 1e6 particles, more than the solve), then the exact rows of the
    # few whose hash repeats
    bits = np.ascontiguousarray(pos[:, :ndim] + 0.0).view(np.uint64)      # + 0.0: -0.0 is 0.0
    key = bits[:, 0].copy()
    for k in range(1, ndim):
        key = key * np.uint64(0x9E3779B97F4A7C15) ^ bits[:, k]
    order = np.argsort(key, kind="stable")
    repeat = np.flatnonzero(key[order][1:] == key[order][:-1])
    if repeat.size == 0:
        return
    cand = np.unique(order[np.concatenate([repeat, repeat + 1])])
    _, inverse, counts = np.unique(pos[cand, :ndim], axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    group_mass = np.bincount(inverse, weights=mass[cand])
    bad = group_mass[inverse] * w0 >= mass[cand] * eta_d
    if bad.any():
        j = int(np.flatnonzero(bad)[0])
        i = int(cand[j])
        raise ValueError(
            f"pos: {int(counts[inverse[j]])} particles coincide at {pos[i, :ndim].tolist()} "
            f"(particle {i} among them): their kernel values at zero distance hold rho h^d = "
            f"m eta^d alone and the h solve would collapse to h -> 0; separate them, or pass h")


def _domain(box: Any, ndim: int, pos: np.ndarray) -> Domain:
    """The open domain (bounding box) or the periodic one ``box`` describes."""
    if box is None:
        return Domain.make(ndim, pos.min(axis=0), pos.max(axis=0), (False, False, False))
    b = _real("box", box)
    if b.shape == (ndim,):
        lo, hi = np.zeros(ndim), b
    elif b.shape == (2, ndim):
        lo, hi = b[0], b[1]
    else:
        raise ValueError(f"box: shape {b.shape}, expected ({ndim},) side lengths or ({ndim}, 2) "
                         f"as (lo, hi) rows, i.e. shape (2, {ndim})")
    if np.any(hi <= lo):
        raise ValueError(f"box: every side must be positive (lo {lo.tolist()}, hi {hi.tolist()})")
    lo3, hi3 = np.zeros(3), np.ones(3)
    lo3[:ndim], hi3[:ndim] = lo, hi
    return Domain.make(ndim, lo3, hi3, (True, True, ndim == 3))


@dataclass(frozen=True)
class HydroForces:
    """The hydro term's output, per particle in the caller's order."""

    acc: np.ndarray       # (N, d) acceleration, length / time^2 (pressure and viscosity)
    dudt: np.ndarray      # (N,) du/dt, energy / mass / time
    pressure: np.ndarray  # (N,) P = (gamma - 1) rho u
    cs: np.ndarray        # (N,) sound speed
    dt: np.ndarray        # (N,) the particle's time-step limit (Courant, force, energy criteria)


class Particles:
    """One particle set, with its tree, lists, h, rho, Omega and IAD coefficients.

    Parameters (arrays of any real dtype and order, converted once):

    * ``pos`` (N, 3) or (N, 2): positions, length.
    * ``mass`` (N,) or a scalar: masses (default 1; only ``neighbours`` works without).
    * ``h`` (N,), ``rho`` (N,): smoothing lengths and densities. ``h=None`` (default) solves
      both, with Omega, for ``nb`` neighbours (the solver's density pass); a given ``h`` is
      used as it is (Omega = 1), and ``rho`` must be given with it for anything but
      ``neighbours``.
    * ``box``: None (open) or the periodic box (module doc).
    * ``nb``, ``kernel``, ``index``, ``h_tol``, ``ntab``, ``nb_floor``, ``nb_ceiling``: as
      the namelist's &sph group (``None``: the namelist's default; ``nb_floor=0``: no count
      floor, ``nb_ceiling=0``: no count ceiling);
      ``iad_cond_min``, ``beta0``: the IAD fall-back threshold and the hybrid's beta0.
    * ``iad_guard`` (test-only): False inverts every IAD tensor as it is, with no fall-back
      (a particle alone or on a plane then gets Inf/NaN coefficients: what the guard prevents).

    Attributes in the caller's order: :attr:`h`, :attr:`rho`, :attr:`omega` (N,);
    :attr:`order` maps the internal (tree) order to the caller's: internal particle i is
    caller particle ``order[i]``.

    Example::

        p = Particles(pos, mass)               # (N, 3), (N,)
        rho, h = p.rho, p.h
        grad_T = p.gradient(T)                 # (N, 3), IAD0
        grad_T_std = p.gradient(T, scheme="std")
    """

    def __init__(self, pos: Any, mass: Any = None, h: Any = None, rho: Any = None, *,
                 box: Any = None, nb: float = 100.0, kernel: str = "sinc", index: float = 5.0,
                 h_tol: float = 1e-5, ntab: int = 20000, iad_cond_min: float = 1e-3,
                 beta0: float = 0.9, nb_floor: float | None = None,
                 nb_ceiling: float | None = None, iad_guard: bool = True) -> None:
        pos3, ndim = _positions(pos)
        n = pos3.shape[0]
        m = np.ones(n) if mass is None else _per_particle("mass", mass, n, scalar=True)
        hh = None if h is None else _per_particle("h", h, n)
        if rho is not None and hh is None:
            raise ValueError("rho: given without h (pass both, or neither to solve them)")
        rr = None if rho is None else _per_particle("rho", rho, n)
        nb = _positive_number("nb", nb)
        kernel, index, ntab = _kernel_args(kernel, index, ntab)
        h_tol = _positive_number("h_tol", h_tol)
        self.ndim, self.n = ndim, n
        self.domain = _domain(box, ndim, pos3)
        if hh is None:
            _solvable(pos3, ndim, m, kernel, index, nb, self.domain.is_open)
        if hh is not None and hh.max() > self.domain.hmax():
            raise ValueError(f"h: max {hh.max():.6g} exceeds a quarter of the periodic box "
                             f"({self.domain.hmax():.6g}): the minimum image cannot serve it")
        self.kernel = Kernel.build(kernel, index, ndim, ntab)
        self._kernel_args = (kernel, float(index), int(ntab))
        self._iad_args = (float(beta0), float(iad_cond_min))
        # the solver's step with no terms: its search (tree, lists, h) and its IAD pass
        sph = SphConfig()   # the namelist's defaults for the bounds the IAD pass applies
        self._step = Step(self.kernel, self.domain, GradientScheme("iad0", *self._iad_args), nb,
                          h_tol, EquationOfState("ideal", 5.0 / 3.0), [], h_max=sph.h_max,
                          omega_min=sph.omega_min, iad_min_neigh=sph.iad_min_neigh,
                          nb_floor=sph.nb_floor if nb_floor is None else float(nb_floor),
                          nb_ceiling=sph.nb_ceiling if nb_ceiling is None else float(nb_ceiling))
        self._step.iad_guard = bool(iad_guard)
        zeros3 = np.zeros((n, 3))
        state = ParticleState(pos=self.domain.wrap(pos3), vel=zeros3, mass=m, u=np.zeros(n),
                              h=hh if hh is not None else self._h_guess(pos3, m),
                              ids=np.arange(n))
        if rr is not None:
            state.rho = rr
        state.omega[:] = 1.0
        search = self._step.search
        self.order = search.sort(state)          # internal i <- caller order[i]
        self._inverse = np.empty(n, dtype=np.intp)
        self._inverse[self.order] = np.arange(n)
        self._have_rho = rr is not None
        if hh is None:
            nfail = search.density(state)
            if nfail:
                raise RuntimeFailure(f"smoothing length did not converge for {nfail} particles "
                                     f"(h limited to {self.domain.hmax():.3g} by the periodic box?)")
            self._have_rho = True
        search.lists(state)                      # exact symmetric lists of the final h
        self._state = state
        self._cij: dict[str, tuple[np.ndarray, np.ndarray, int]] = {}
        self._gravity: dict[tuple[float, float, bool], Gravity] = {}

    def _h_guess(self, pos: np.ndarray, mass: np.ndarray) -> np.ndarray:
        """A start for the h solve: the mean spacing of the set's bounding (or periodic) box."""
        d = self.ndim
        ext = self.domain.boxsize[:d] if not self.domain.is_open else np.ptp(pos[:, :d], axis=0)
        ext = np.where(ext > 0, ext, max(float(ext.max()), 1.0))
        spacing = (float(np.prod(ext)) / self.n) ** (1.0 / d)
        return np.full(self.n, min(eta_from_nb(self._step.nb, d) * spacing, 0.5 * self.domain.hmax()))

    # --- results in the caller's order ---------------------------------------------------
    def _out(self, arr: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(arr[self._inverse])

    def _in(self, arr: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(arr[self.order])

    def _need_rho(self, what: str) -> None:
        if not self._have_rho:
            raise ValueError(f"rho: {what} needs the densities: pass rho with h, or h=None to solve both")

    @property
    def h(self) -> np.ndarray:
        """(N,) smoothing lengths (the support is 2h), length."""
        return self._out(self._state.h)

    @property
    def rho(self) -> np.ndarray:
        """(N,) densities, mass / length^d (sum_b m_b W_ab(h_a), self included, when solved)."""
        self._need_rho("rho")
        return self._out(self._state.rho)

    @property
    def omega(self) -> np.ndarray:
        """(N,) the grad-h term Omega (1 when h was given)."""
        return self._out(self._state.omega)

    # --- neighbours ------------------------------------------------------------------------
    def neighbours(self) -> tuple[np.ndarray, np.ndarray]:
        """The symmetric neighbour lists: every b /= a with |x_a - x_b| < 2 max(h_a, h_b)
        (minimum image in a periodic box), as CSR arrays ``indptr`` (N + 1,) and ``indices``
        (sum of counts,), int64, 0-based, caller's order, each row sorted: particle a's
        neighbours are ``indices[indptr[a]:indptr[a + 1]]``.

        Example::

            indptr, idx = Particles(pos, h=h).neighbours()
            counts = np.diff(indptr)
        """
        s = self._step.search
        rows = self._inverse                               # internal row of each caller particle
        counts = s.nnb[rows].astype(np.int64)
        indptr = np.zeros(self.n + 1, dtype=np.int64)
        np.cumsum(counts, out=indptr[1:])
        flat = np.repeat(s.noff[:-1][rows] - indptr[:-1], counts) + np.arange(indptr[-1])
        indices = self.order[s.nlist[flat] - 1].astype(np.int64)
        row_of = np.repeat(np.arange(self.n, dtype=np.int64), counts)
        indices = indices[np.lexsort((indices, row_of))]
        return indptr, indices

    # --- gradients -------------------------------------------------------------------------
    def coefficients(self, scheme: str = "iad0") -> tuple[np.ndarray, np.ndarray]:
        """The IAD coefficients c_a = tau_a^-1 of ``scheme`` (internal order, Fortran (6, N):
        xx, yy, zz, xy, xz, yz; length^-2) and the fall-back flags (N,) in the caller's order
        (1: tau_a was singular or ill-conditioned and the vector form was used; the gradient
        there is not exact on linear fields). Computed once per scheme (``Step.iad``)."""
        _choice("scheme", scheme, SCHEMES)
        self._need_rho(f"the {scheme} gradient")
        if scheme not in self._cij:
            step, state = self._step, self._state
            step.gradient = GradientScheme(scheme, *self._iad_args)
            step.cij = np.zeros((self.n, 6)).T               # a fresh array per scheme
            nfall = step.iad(state, filter_lists=False)
            self._cij[scheme] = (step.cij, state.iad_fallback.copy(), nfall)
        cij, fallback, _ = self._cij[scheme]
        return cij, self._out(fallback)

    def gradient(self, field: Any, scheme: str = "iad0") -> np.ndarray:
        """The SPH gradient of a field (``fortran/hydro/interpolate.f90``; the paper's eqs. 5-7, 15):

            (d f_k / d x_i)_a = sum_b (m_b / rho_b) (f_k,b - f_k,a) G_i(a, b)

        with G = grad_a W_ab(h_a) (``scheme='std'``) or c_a (x_b - x_a) W_ab(h_a) (IAD0,
        eq. 6). IAD0 is exact on linear fields (where no particle fell back: see
        :meth:`coefficients`); standard SPH is not. Both give zero on a constant field.

        ``field`` (N,) -> (N, d), the gradient; ``field`` (N, k) -> (N, k, d) with
        ``out[a, k, i] = d f_k / d x_i`` (for a velocity, the velocity-gradient tensor).
        Units: field units / length.

        Example::

            grad_T = p.gradient(T)               # (N, 3)
            dv = p.gradient(vel, scheme="std")   # (N, 3, 3)
        """
        f, scalar = _field("field", field, self.n)
        cij, _ = self.coefficients(scheme)
        s, d, st = self._step.search, self.domain, self._state
        fin = self._in(f)                                   # (N, k) C: its transpose is (k, N) F
        grad = np.zeros((self.n, f.shape[1], 3))
        _core.field_gradient(self.ndim, st.pos.T, st.mass, st.rho, st.h, fin.T, cij, s.noff, s.nnb,
                             s.nlist, d.boxsize, d.periodic, self.kernel.table,
                             GradientScheme(scheme, *self._iad_args).id, grad.T)
        out = self._out(grad)[:, :, : self.ndim]
        return np.ascontiguousarray(out[:, 0, :]) if scalar else np.ascontiguousarray(out)

    def _tensor(self, v: Any, scheme: str, what: str) -> np.ndarray:
        arr, scalar = _field("v", v, self.n)
        if scalar or arr.shape[1] != self.ndim:
            raise ValueError(f"v: shape {np.shape(v)}, expected ({self.n}, {self.ndim}) for the {what}")
        return self.gradient(arr, scheme)

    def divergence(self, v: Any, scheme: str = "iad0") -> np.ndarray:
        """div v (N,) of a vector field ``v`` (N, d): the trace of :meth:`gradient`'s tensor;
        units of v / length.

        Example: ``p.divergence(vel)`` (IAD0), ``p.divergence(vel, scheme='std')``."""
        g = self._tensor(v, scheme, "divergence")
        return np.einsum("aii->a", g)

    def curl(self, v: Any, scheme: str = "iad0") -> np.ndarray:
        """curl v of a vector field ``v`` (N, d): (N, 3) in 3D, the scalar dv_y/dx - dv_x/dy
        (N,) in 2D; units of v / length (for a velocity, the vorticity).

        Example: ``omega = p.curl(vel)``."""
        g = self._tensor(v, scheme, "curl")             # g[a, k, i] = d v_k / d x_i
        if self.ndim == 2:
            return g[:, 1, 0] - g[:, 0, 1]
        return np.stack([g[:, 2, 1] - g[:, 1, 2], g[:, 0, 2] - g[:, 2, 0],
                         g[:, 1, 0] - g[:, 0, 1]], axis=1)

    # --- forces ------------------------------------------------------------------------------
    def hydro_forces(self, vel: Any, u: Any, gamma: float = 5.0 / 3.0, alpha: float = 1.0,
                     beta: float = 2.0, scheme: str = "iad0") -> HydroForces:
        """Pressure and artificial-viscosity accelerations and du/dt (the paper's eqs. 8-9,
        12-13: the solver's ``Hydro`` term) for an ideal gas P = (gamma - 1) rho u.

        ``vel`` (N, d), velocity; ``u`` (N,), specific internal energy (>= 0). Returns
        :class:`HydroForces` in the caller's order. With a given h, Omega = 1 (no grad-h term).

        Example::

            f = Particles(pos, mass).hydro_forces(vel, u)
            f.acc, f.dudt          # (N, 3), (N,)
        """
        vel_arr = _real("vel", vel)
        if vel_arr.shape != (self.n, self.ndim):
            raise ValueError(f"vel: shape {vel_arr.shape}, expected ({self.n}, {self.ndim})")
        uu = _per_particle("u", u, self.n, positive=False)
        if np.any(uu < 0.0):
            raise ValueError(f"u: must be >= 0; u[{int(np.flatnonzero(uu < 0)[0])}] < 0")
        if not gamma > 1.0:
            raise ValueError(f"gamma: must be > 1, got {gamma}")
        cij, _ = self.coefficients(scheme)
        st = self._state
        st.vel_pred[:] = 0.0
        st.vel_pred[:, : self.ndim] = self._in(vel_arr)
        st.u_pred[:] = self._in(uu)
        EquationOfState("ideal", float(gamma)).update(st, st.u_pred)
        geo = Geometry(self.kernel, self.domain, self._step.search, cij,
                       GradientScheme(scheme, *self._iad_args).id)
        hydro = Hydro(alpha=float(alpha), beta=float(beta), courant=0.3, force=0.25, energy=0.3)
        hydro.apply(st, geo, {})
        dt_part = np.full(self.n, np.finfo(np.float64).max)
        hydro.limit_timestep(st, geo, dt_part)
        return HydroForces(acc=self._out(st.acc)[:, : self.ndim].copy(), dudt=self._out(st.dudt),
                           pressure=self._out(st.pressure), cs=self._out(st.cs), dt=self._out(dt_part))

    def gravity(self, theta: float = 0.5, G: float = G_CGS, method: str = "octree",
                quadrupole: bool = True, softening: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Gravitational accelerations (N, 3), length / time^2, and potentials (N,) per unit
        mass (self-interaction excluded; potential energy 0.5 sum m phi), softened with the
        kernel over ``softening`` (default: the set's h; a scalar or (N,) array). ``method``:
        'octree' (Barnes-Hut, monopole + quadrupole), 'kdtree' (the same walk on this set's
        tree) or 'direct' (O(N^2)). 3D, open box only. ``G`` in the caller's units
        (default cgs). The adaptive-softening correction term is not included.

        Example: ``acc, phi = Particles(pos, mass).gravity(theta=0.5, G=1.0)``."""
        if self.ndim != 3 or not self.domain.is_open:
            raise ValueError("box: gravity needs 3D positions in an open box (no Ewald summation)")
        _choice("method", method, _GRAVITY_METHODS)
        theta = _positive_number("theta", theta, allow_zero=True)
        G = _positive_number("G", G, allow_zero=True)
        st = self._state
        h = st.h if softening is None else self._in(
            _per_particle("softening", softening, self.n, scalar=True))
        key = (float(theta), float(G), bool(quadrupole))
        if key not in self._gravity:
            name, index, ntab = self._kernel_args
            kernel = self.kernel if self.ndim == 3 else Kernel.build(name, index, 3, ntab)
            self._gravity[key] = Gravity(kernel, G=float(G), theta=float(theta), quadrupole=bool(quadrupole))
        grav = self._gravity[key]
        if method == "octree":
            res = grav.tree(st.pos, st.mass, h)
        elif method == "kdtree":
            res = grav.kdtree(st.pos, st.mass, h, self._step.search)
        else:
            res = grav.direct(st.pos, st.mass, h)
        return self._out(res.acc), self._out(res.phi)


# --- one-call wrappers ----------------------------------------------------------------------
def neighbours(pos: Any, h: Any, box: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Symmetric neighbour lists of ``pos`` (N, d) with smoothing lengths ``h`` (N,): every
    b /= a with |x_a - x_b| < 2 max(h_a, h_b), as CSR ``(indptr (N+1,), indices)``, 0-based,
    rows sorted (see :meth:`Particles.neighbours`).

    Example::

        indptr, idx = neighbours(pos, np.full(len(pos), 0.05), box=[1, 1, 1])
        nb_of_7 = idx[indptr[7]:indptr[8]]
    """
    return Particles(pos, h=h, box=box).neighbours()


def density(pos: Any, mass: Any, nb: float = 100.0, kernel: str = "sinc", index: float = 5.0,
            box: Any = None, nb_floor: float | None = None,
            nb_ceiling: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Densities rho (N,) (mass / length^d), smoothing lengths h (N,) and the grad-h term
    Omega (N,), solved together for ``nb`` neighbours: rho_a = sum_b m_b W(|x_a - x_b|, h_a)
    (self included) with h_a = eta (m_a / rho_a)^(1/d), nb = (32 pi / 3) eta^3 in 3D; a
    particle left with fewer than ``nb_floor * nb`` within 2h gets the h that holds that many,
    one with more than ``nb_ceiling * nb`` (default 2) the h that holds that many (Omega = 1
    there; &sph nb_floor, nb_ceiling).

    Example: ``rho, h, omega = density(pos, mass, nb=60, kernel='m4')``."""
    p = Particles(pos, mass, box=box, nb=nb, kernel=kernel, index=index, nb_floor=nb_floor,
                  nb_ceiling=nb_ceiling)
    return p.rho, p.h, p.omega


def gradient(field: Any, pos: Any, mass: Any, rho: Any, h: Any, scheme: str = "iad0",
             box: Any = None, kernel: str = "sinc", index: float = 5.0) -> np.ndarray:
    """The SPH gradient of ``field`` (N,) -> (N, d), or (N, k) -> (N, k, d) with
    ``out[a, k, i] = d f_k / d x_i``, at the particles ``pos`` (N, d) with masses, densities
    and smoothing lengths (N,) (see :meth:`Particles.gradient` for the formula and schemes).

    Example::

        rho, h, _ = density(pos, mass)
        g_iad = gradient(T, pos, mass, rho, h)               # exact for linear T
        g_std = gradient(T, pos, mass, rho, h, scheme="std")
    """
    return Particles(pos, mass, h, rho, box=box, kernel=kernel, index=index).gradient(field, scheme)


def divergence(v: Any, pos: Any, mass: Any, rho: Any, h: Any, scheme: str = "iad0",
               box: Any = None) -> np.ndarray:
    """div v (N,) of ``v`` (N, d) (see :meth:`Particles.divergence`).

    Example: ``divergence(vel, pos, mass, rho, h, scheme='std')``."""
    return Particles(pos, mass, h, rho, box=box).divergence(v, scheme)


def curl(v: Any, pos: Any, mass: Any, rho: Any, h: Any, scheme: str = "iad0",
         box: Any = None) -> np.ndarray:
    """curl v of ``v`` (N, d): (N, 3) in 3D, (N,) in 2D (see :meth:`Particles.curl`).

    Example: ``vorticity = curl(vel, pos, mass, rho, h)``."""
    return Particles(pos, mass, h, rho, box=box).curl(v, scheme)


def hydro_forces(pos: Any, vel: Any, mass: Any, u: Any, gamma: float = 5.0 / 3.0,
                 alpha: float = 1.0, beta: float = 2.0, scheme: str = "iad0", nb: float = 100.0,
                 box: Any = None, kernel: str = "sinc", index: float = 5.0) -> HydroForces:
    """Hydrodynamic accelerations and du/dt of an ideal gas (positions (N, d), velocities
    (N, d), masses and specific internal energies (N,)), with h, rho and Omega solved for
    ``nb`` neighbours first (see :meth:`Particles.hydro_forces`).

    Example: ``f = hydro_forces(pos, vel, mass, u); f.acc, f.dudt``."""
    p = Particles(pos, mass, box=box, nb=nb, kernel=kernel, index=index)
    return p.hydro_forces(vel, u, gamma=gamma, alpha=alpha, beta=beta, scheme=scheme)


def gravity(pos: Any, mass: Any, h: Any = None, theta: float = 0.5, G: float = G_CGS,
            method: str = "octree", quadrupole: bool = True, nb: float = 100.0,
            kernel: str = "sinc", index: float = 5.0) -> tuple[np.ndarray, np.ndarray]:
    """Gravitational accelerations (N, 3) and potentials (N,) of an N-body set ``pos``
    (N, 3), ``mass`` (N,) (see :meth:`Particles.gravity`). Softening ``h``: None (the SPH
    smoothing lengths for ``nb`` neighbours: adaptive), a scalar (fixed) or (N,).

    Example::

        acc, phi = gravity(pos, mass, h=0.01, G=1.0)         # fixed softening, N-body units
        epot = 0.5 * np.dot(mass, phi)
    """
    if h is None:
        return Particles(pos, mass, nb=nb, kernel=kernel, index=index).gravity(theta, G, method, quadrupole)
    pos3, ndim = _positions(pos)
    n = pos3.shape[0]
    m = _per_particle("mass", mass, n, scalar=True)
    hh = _per_particle("h", h, n, scalar=True)
    if ndim != 3:
        raise ValueError("pos: gravity needs 3D positions, shape (N, 3)")
    _choice("method", method, _GRAVITY_METHODS)
    theta = _positive_number("theta", theta, allow_zero=True)
    G = _positive_number("G", G, allow_zero=True)
    kernel, index, _ = _kernel_args(kernel, index, 20000)
    if method == "kdtree":
        return Particles(pos3, m, kernel=kernel, index=index, nb=nb).gravity(theta, G, method, quadrupole, hh)
    grav = Gravity(Kernel.build(kernel, index, 3), G=float(G), theta=float(theta), quadrupole=bool(quadrupole))
    res = grav.tree(pos3, m, hh) if method == "octree" else grav.direct(pos3, m, hh)
    return res.acc, res.phi
