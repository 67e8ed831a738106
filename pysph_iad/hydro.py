"""One hydrodynamic force evaluation: tree, density and h, neighbour lists, EOS, IAD0 terms,
momentum and energy, thermal conduction, time-step criteria. Every loop over particles runs in
Fortran; this module owns the arrays and sequences the calls.

With ``evolve = 'energy_only'`` the particles are held at rest and only the conduction term
evolves u: no hydro forces are computed, and the geometry (tree, lists, h, rho, Omega, the IAD
matrices) is computed once, at the first evaluation, and reused while the positions stay
bit-identical (and the masses too). Nothing it depends on changes (h and rho depend on
positions and masses only), so this is exact, not an approximation, and a step costs one
conduction pass instead of a tree, list, density and IAD pass each."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from pysph_iad import _core
from pysph_iad.errors import RuntimeFailure
from pysph_iad.kernels import Kernel, eta_from_nb
from pysph_iad.state import ParticleState

SCHEME_IDS = {"std": 1, "iad0": 2, "iad0_vector": 3, "hybrid": 4}
EOS_IDS = {"ideal": 1, "polytrope": 2}
LEAFSIZE = 16
#: Neighbour lists are built once per step as a superset, r < 2 SLACK max(h_a, h_b) with the
#: h of the previous step; the density solve reads its candidates from them and, unless some h
#: grew by more than SLACK, they are filtered down to the exact lists (one tree walk per step).
SLACK = 1.06


@dataclass(frozen=True)
class Domain:
    ndim: int
    box_lo: np.ndarray
    box_hi: np.ndarray
    periodic: np.ndarray  # int32 (3,), 1 on periodic axes

    @classmethod
    def make(cls, ndim: int, box_lo, box_hi, periodic) -> "Domain":
        lo = np.array(list(box_lo)[:3], dtype=np.float64)
        hi = np.array(list(box_hi)[:3], dtype=np.float64)
        per = np.array([1 if p else 0 for p in list(periodic)[:3]], dtype=np.int32)
        if ndim == 2:
            per[2] = 0
        return cls(ndim, lo, hi, per)

    @property
    def boxsize(self) -> np.ndarray:
        return self.box_hi - self.box_lo

    def wrap(self, pos: np.ndarray) -> np.ndarray:
        """Periodic axes folded back into the box (a new array)."""
        out = pos.copy()
        for k in range(3):
            if self.periodic[k]:
                out[:, k] = self.box_lo[k] + np.mod(pos[:, k] - self.box_lo[k], self.boxsize[k])
        return out

    def hmax(self) -> float:
        """Largest h the minimum-image search can serve: 2h < L/2 on periodic axes."""
        sizes = [self.boxsize[k] for k in range(self.ndim) if self.periodic[k]]
        return 0.25 * min(sizes) * (1.0 - 1e-12) if sizes else np.inf


@dataclass(frozen=True)
class HydroParams:
    scheme: str = "iad0"
    nb: float = 100.0
    h_tol: float = 1e-5
    beta0: float = 0.9
    iad_cond_min: float = 1e-3
    alpha: float = 1.0
    beta: float = 2.0
    eos: str = "ideal"
    eos_params: tuple[float, ...] = (5.0 / 3.0, 0.0, 0.0, 0.0)
    courant: float = 0.3
    force: float = 0.25
    energy: float = 0.3
    conduction: bool = False
    kappa: float = 0.0           # conductivity (uniform here; the Fortran takes it per particle)
    c_v: float = 1.0             # specific heat capacity, T = u / c_v
    conduction_courant: float = 0.08
    evolve: str = "full"         # or "energy_only": particles at rest, only conduction
    gravity: bool = False        # self-gravity by the octree (open boxes only)
    grav_G: float = 6.674e-8
    grav_theta: float = 0.5
    grav_quadrupole: bool = True
    grav_correction: bool = True  # Price & Monaghan (2007) term for h-adaptive softening


@dataclass
class ForceReport:
    dt: float
    dt_criterion: str
    n_fallback: int
    nneigh_min: int
    nneigh_mean: float
    nneigh_max: int
    pairs: int
    timings: dict[str, float] = field(default_factory=dict)


_CRITERIA = {1: "courant", 2: "force", 3: "energy"}
EVOLVE_MODES = ("full", "energy_only")


@dataclass
class _FrozenGeometry:
    """What an energy_only run computes once: valid while the positions and masses are these."""
    pos: np.ndarray
    mass: np.ndarray
    rho: np.ndarray
    h: np.ndarray
    omega: np.ndarray
    nneigh: np.ndarray
    iad_fallback: np.ndarray
    n_fallback: int


class HydroSolver:
    """Holds the reusable work arrays (tree, lists) between evaluations; no physics state."""

    def __init__(self, kernel: Kernel, domain: Domain, params: HydroParams) -> None:
        if params.scheme not in SCHEME_IDS:
            raise ValueError(f"unknown scheme {params.scheme!r}")
        if params.evolve not in EVOLVE_MODES:
            raise ValueError(f"unknown evolve mode {params.evolve!r}")
        self.kernel = kernel
        self.domain = domain
        self.params = params
        self.eta = eta_from_nb(params.nb, domain.ndim)
        self._n = -1
        self._nlist = np.zeros(0, dtype=np.int32)
        self.gravity = None
        if params.gravity:
            if any(domain.periodic[: domain.ndim]):
                raise ValueError("self-gravity needs an open box (no periodic axis)")
            from pysph_iad.gravity import Gravity
            self.gravity = Gravity(kernel, G=params.grav_G, theta=params.grav_theta,
                                   quadrupole=params.grav_quadrupole)
        self._frozen: _FrozenGeometry | None = None

    def _alloc(self, n: int) -> None:
        if n == self._n:
            return
        self._n = n
        self.maxnode = 4 * (n // max(LEAFSIZE // 2, 1) + 1) + 16
        self.order = np.zeros(n, dtype=np.int32)
        self.node_lo = np.zeros((self.maxnode, 3)).T
        self.node_hi = np.zeros((self.maxnode, 3)).T
        self.node_start = np.zeros(self.maxnode, dtype=np.int32)
        self.node_end = np.zeros(self.maxnode, dtype=np.int32)
        self.node_child = np.zeros((self.maxnode, 2), dtype=np.int32).T
        self.node_hmax = np.zeros(self.maxnode)
        self.noff = np.zeros(n + 1, dtype=np.int64)
        self.nnb = np.zeros(n, dtype=np.int32)
        self.walk_counts = np.zeros(n, dtype=np.int32)  # last walk's counts: next capacities
        self.cij = np.zeros((n, 6)).T
        self.mumax = np.zeros(n)
        self.dt_part = np.zeros(n)
        self.kappa = np.full(n, float(self.params.kappa))
        self.c_v = np.full(n, float(self.params.c_v))

    @property
    def barotropic(self) -> bool:
        """Whether the EOS fixes u from rho (P = K rho^gamma): then du/dt is not integrated and
        the energy dissipated by the artificial viscosity leaves the books."""
        return self.params.eos == "polytrope"

    # --- the phases, each usable alone (tests and benchmarks call them) -----------------
    def build_tree(self, state: ParticleState, carry: tuple[np.ndarray, ...] = ()) -> tuple[np.ndarray, ...]:
        """Tree over the particles; reorders the state (and `carry`) into tree order."""
        n = state.n
        self._alloc(n)
        nnode, ierr = _core.build_tree(self.domain.ndim, state.pos.T, LEAFSIZE, self.order,
                                       self.node_lo, self.node_hi, self.node_start, self.node_end,
                                       self.node_child)
        if ierr:
            raise RuntimeFailure("tree build ran out of nodes or stack (coincident particles?)")
        self.nnode = int(nnode)
        perm = self.order - 1
        self.walk_counts = np.ascontiguousarray(self.walk_counts[perm])
        for name in ("pos", "vel", "mass", "u", "h", "ids", "acc", "dudt", "rho", "omega",
                     "pressure", "cs", "nneigh", "iad_fallback", "phi"):
            setattr(state, name, np.ascontiguousarray(getattr(state, name)[perm]))
        return tuple(np.ascontiguousarray(a[perm]) for a in carry)

    def density(self, state: ParticleState, use_lists: bool = False) -> int:
        """rho, h, Omega; with use_lists the candidates come from the superset lists built by
        neighbour_lists(slack=SLACK) with the previous h. Returns the number of failures;
        self.hratio_max is max(h_new/h_old)."""
        if not use_lists:
            self.nnb[:] = 0
        nfail, ratio = _core.density(
            self.domain.ndim, state.pos.T, state.mass, state.h, state.rho, state.omega,
            state.nneigh, self.nnode, self.node_lo, self.node_hi, self.node_start, self.node_end,
            self.node_child, self.domain.boxsize, self.domain.periodic, self.kernel.table, self.eta, self.params.h_tol, self.domain.hmax(), int(use_lists),
            self.noff, self.nnb, self._nlist if self._nlist.size else np.zeros(1, np.int32), SLACK)
        self.hratio_max = float(ratio)
        return int(nfail)

    def _set_capacity(self, counts: np.ndarray) -> None:
        """Segments of the padded CSR lists: each particle's count plus 1/8 and 4 spare."""
        caps = counts.astype(np.int64)
        caps += caps // 8 + 4
        np.cumsum(caps, out=self.noff[1:])
        need = int(self.noff[-1])
        if self._nlist.size < need or self._nlist.size > 1.5 * need:
            self._nlist = np.zeros(int(need * 1.05) + 16, dtype=np.int32)

    def neighbour_lists(self, state: ParticleState, slack: float = 1.0) -> None:
        """Symmetric lists r < 2 slack max(h_a, h_b) for the current h (slack 1: exact)."""
        _core.update_hmax(state.h, self.nnode, self.node_start, self.node_end,
                          self.node_child, self.node_hmax)
        args = (state.pos.T, state.h, self.nnode, self.node_lo, self.node_hi, self.node_start,
                self.node_end, self.node_child, self.node_hmax, self.domain.boxsize, self.domain.periodic,
                slack, self.noff, self.nnb)
        self._set_capacity(self.walk_counts)
        novf = int(_core.neighbour_lists(*args, self._nlist))
        if novf:
            # some particles gained neighbours beyond their segment: resize from the true counts
            self._set_capacity(self.nnb)
            novf = int(_core.neighbour_lists(*args, self._nlist))
            if novf:
                raise RuntimeFailure(f"neighbour lists overflowed twice ({novf} particles)")
        self.walk_counts[:] = self.nnb

    def filter_lists(self, state: ParticleState) -> None:
        _core.filter_lists(state.pos.T, state.h, self.domain.boxsize, self.domain.periodic,
                           self.noff, self.nnb, self._nlist)

    def neighbours(self, a: int) -> np.ndarray:
        """0-based indices of particle a's symmetric neighbours (for tests and tools)."""
        return self._nlist[self.noff[a]:self.noff[a] + self.nnb[a]] - 1

    @property
    def nlist(self) -> np.ndarray:
        return self._nlist

    def eos(self, state: ParticleState) -> int:
        params = np.zeros(4)
        params[: len(self.params.eos_params)] = self.params.eos_params
        return int(_core.eos(EOS_IDS[self.params.eos], params, state.rho, state.u, state.pressure, state.cs))

    def iad(self, state: ParticleState) -> int:
        return int(_core.iad_coefficients(
            self.domain.ndim, state.pos.T, state.mass, state.rho, state.h, self.noff, self.nnb, self._nlist,
            self.domain.boxsize, self.domain.periodic, self.kernel.table,
            SCHEME_IDS[self.params.scheme], self.kernel.tau_coef, self.params.beta0,
            self.params.iad_cond_min, self.cij, state.iad_fallback))

    def forces(self, state: ParticleState) -> None:
        _core.forces(self.domain.ndim, state.pos.T, state.vel.T, state.mass, state.rho, state.h, state.omega,
                     state.pressure, state.cs, self.cij, self.noff, self.nnb, self._nlist, self.domain.boxsize,
                     self.domain.periodic, self.kernel.table,
                     SCHEME_IDS[self.params.scheme], self.params.alpha, self.params.beta,
                     state.acc.T, state.dudt, self.mumax)

    def conductivity(self, state: ParticleState) -> tuple[np.ndarray, np.ndarray]:
        """Per-particle kappa and c_v (uniform for now: a temperature-dependent kappa would be
        computed here from state.u / c_v)."""
        return self.kappa, self.c_v

    def conduction(self, state: ParticleState) -> None:
        """Adds the conductive heating rate (eq. 24 for std, eq. 25 otherwise) to state.dudt."""
        kappa, c_v = self.conductivity(state)
        _core.conduction(self.domain.ndim, state.pos.T, state.mass, state.rho, state.h, state.u,
                         c_v, kappa, self.cij, self.noff, self.nnb, self._nlist, self.domain.boxsize,
                         self.domain.periodic, self.kernel.table, SCHEME_IDS[self.params.scheme],
                         state.dudt)

    def timestep(self, state: ParticleState) -> tuple[float, str, int]:
        p = self.params
        if p.evolve == "energy_only":
            # nothing moves: no signal-speed or force limit; only diffusion limits the step
            self.dt_part[:] = np.finfo(np.float64).max
            dt, which, imin = float(self.dt_part[0]), "none", 0
        else:
            dt, iwhich, imin = _core.timestep(state.h, state.cs, self.mumax, state.acc.T, state.u,
                                              state.dudt, p.alpha, p.beta, p.courant, p.force,
                                              p.energy, self.dt_part)
            dt, which, imin = float(dt), _CRITERIA.get(int(iwhich), "?"), int(imin) - 1
        if p.conduction:
            kappa, c_v = self.conductivity(state)
            dtc, iminc, limited = _core.conduction_timestep(state.rho, state.h, c_v, kappa,
                                                            p.conduction_courant, self.dt_part)
            if limited:
                dt, which, imin = float(dtc), "conduction", int(iminc) - 1
        return dt, which, imin

    # --- the whole evaluation -----------------------------------------------------------
    def compute(self, state: ParticleState, carry: tuple[np.ndarray, ...] = ()) -> tuple[ForceReport, tuple[np.ndarray, ...]]:
        """Forces and du/dt for the state at its positions; returns the report and `carry`
        reordered like the particles. Raises RuntimeFailure on an unphysical state."""
        t: dict[str, float] = {}
        if self.params.evolve == "energy_only":
            nfall, carry = self._frozen_geometry(state, carry, t)
        else:
            carry = self._geometry(state, carry, t)
            nfall = -1  # after the EOS, as always
        t0 = time.perf_counter()
        nbad = self.eos(state)
        t["eos"] = time.perf_counter() - t0
        if nbad:
            bad = np.flatnonzero(~((state.rho > 0) & (state.u >= 0)))
            raise RuntimeFailure(f"{nbad} particles have negative or NaN density or internal energy "
                                 f"(first id {int(state.ids[bad[0]])}: rho={state.rho[bad[0]]:.3g}, "
                                 f"u={state.u[bad[0]]:.3g})")
        if nfall < 0:
            nfall = self._iad_pass(state, t)
        t0 = time.perf_counter()
        if self.params.evolve == "energy_only":
            state.acc[:] = 0.0
            state.dudt[:] = 0.0
            self.mumax[:] = 0.0
        else:
            self.forces(state)
            if self.barotropic:
                state.dudt[:] = 0.0   # u is a function of rho: the EOS has set it
        t["forces"] = time.perf_counter() - t0
        if self.gravity is not None and self.params.evolve != "energy_only":
            t0 = time.perf_counter()
            g = self.gravity.tree(state.pos, state.mass, state.h)
            state.acc += g.acc
            if self.params.grav_correction:
                state.acc += self.gravity.correction_from_solver(state, self)[0]
            state.phi[:] = g.phi
            t["gravity"] = time.perf_counter() - t0
        if self.params.conduction:
            t0 = time.perf_counter()
            self.conduction(state)
            t["conduction"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        dt, which, imin = self.timestep(state)
        t["timestep"] = time.perf_counter() - t0
        if not (np.isfinite(dt) and np.all(np.isfinite(state.acc)) and np.all(np.isfinite(state.dudt))):
            raise RuntimeFailure("non-finite acceleration or du/dt")
        state.forces_valid = True
        nn = state.nneigh
        report = ForceReport(dt=dt, dt_criterion=which, n_fallback=nfall, nneigh_min=int(nn.min()),
                             nneigh_mean=float(nn.mean()), nneigh_max=int(nn.max()),
                             pairs=int(self.nnb.sum()), timings=t)
        return report, carry

    def _geometry(self, state: ParticleState, carry: tuple[np.ndarray, ...],
                  t: dict[str, float]) -> tuple[np.ndarray, ...]:
        """Tree (reordering state and carry), superset lists, density and h, exact lists."""
        t0 = time.perf_counter()
        carry = self.build_tree(state, carry)
        t["tree"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        self.neighbour_lists(state, SLACK)
        t["lists"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        nfail = self.density(state, use_lists=True)
        t["density"] = time.perf_counter() - t0
        if nfail:
            raise RuntimeFailure(f"smoothing length did not converge for {nfail} particles "
                                 f"(h limited to {self.domain.hmax():.3g} by the periodic box?)")
        t0 = time.perf_counter()
        if self.hratio_max > SLACK:
            self.neighbour_lists(state)      # some h grew past the slack: walk again, exactly
        elif self.params.scheme == "std":
            self.filter_lists(state)
        # else: the IAD pass below shrinks the superset lists to the exact ones as it goes
        t["lists"] += time.perf_counter() - t0
        return carry

    def _iad_pass(self, state: ParticleState, t: dict[str, float]) -> int:
        t0 = time.perf_counter()
        nfall = self.iad(state) if self.params.scheme != "std" else 0
        if self.params.scheme == "std":
            state.iad_fallback[:] = 0
        t["iad"] = time.perf_counter() - t0
        return nfall

    def _frozen_geometry(self, state: ParticleState, carry: tuple[np.ndarray, ...],
                         t: dict[str, float]) -> tuple[int, tuple[np.ndarray, ...]]:
        """energy_only: the geometry of the first evaluation, recomputed only if the particles
        are not exactly where they were, or their masses changed (a new set, or a caller that
        moved them)."""
        g = self._frozen
        if (g is None or g.pos.shape != state.pos.shape or not np.array_equal(g.pos, state.pos)
                or not np.array_equal(g.mass, state.mass)):
            carry = self._geometry(state, carry, t)
            nfall = self._iad_pass(state, t)
            self._frozen = _FrozenGeometry(
                pos=state.pos.copy(), mass=state.mass.copy(), rho=state.rho.copy(), h=state.h.copy(),
                omega=state.omega.copy(), nneigh=state.nneigh.copy(),
                iad_fallback=state.iad_fallback.copy(), n_fallback=nfall)
            return nfall, carry
        for name in ("rho", "h", "omega", "nneigh", "iad_fallback"):
            getattr(state, name)[:] = getattr(g, name)
        return g.n_fallback, carry


def set_threads(n: int) -> int:
    """Set the OpenMP thread count (0 keeps the default); returns the count in force."""
    return int(_core.omp_threads(int(n)))
