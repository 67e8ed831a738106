"""One force evaluation: the geometry once, then each force term of the run.

``Step.compute(state)``:

1. geometry: the tree (the state is put in tree order with ``state.permute``, explicitly,
   before anything else reads it), the superset neighbour lists, the density and h solve,
   the exact lists; skipped (kept from the last evaluation) when no term moves the particles
   and they are exactly where they were;
2. the EOS (pressure and sound speed from rho and the predicted u);
3. the IAD coefficients of the run's gradient scheme (shrinking the superset lists to the
   exact ones in the same pass);
4. the terms in order (hydro first when present: it assigns the rates the others add to);
5. the time step: each term lowers the per-particle limit, the smallest sets dt.

Every field the terms need is allocated in the state (``Step.fields``), so snapshots and
restarts carry it. The step holds only work arrays (tree, lists, IAD coefficients) between
evaluations: no physics state.

With no term that moves the particles (``&run evolve = 'energy_only'``: conduction alone),
nothing the geometry depends on changes (h and rho depend on positions and masses only), so
keeping it is exact, not an approximation, and a step costs one conduction pass.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from pysph_iad.core.errors import RuntimeFailure
from pysph_iad.core.extension import _core
from pysph_iad.core.fields import CONTINUITY_FIELDS
from pysph_iad.core.kinds import SCHEME_IDS
from pysph_iad.core.state import ParticleState
from pysph_iad.geometry.kernels import Kernel, eta_from_nb
from pysph_iad.geometry.neighbours import SLACK, Domain, NeighbourSearch
from pysph_iad.physics.eos import EquationOfState
from pysph_iad.physics.terms.base import Geometry, Term, TimestepLimit


@dataclass(frozen=True)
class GradientScheme:
    """The &sph choices the geometry needs: scheme name, the hybrid's beta0, the IAD matrix's
    conditioning floor below which a particle falls back to the vector form."""

    scheme: str
    beta0: float
    iad_cond_min: float

    def __post_init__(self) -> None:
        if self.scheme not in SCHEME_IDS:
            raise ValueError(f"unknown scheme {self.scheme!r}; choose from {sorted(SCHEME_IDS)}")

    @property
    def id(self) -> int:
        return SCHEME_IDS[self.scheme]


@dataclass(frozen=True)
class VolumeElements:
    """Generalised volume elements (``&sph volume = 'generalised'``; Cabezon, Garcia-Senz &
    Figueira 2017, SPHYNX; Hopkins 2013): V_a = X_a/k_a with k_a = sum_b X_b W_ab(h_a), h_a =
    eta V_a^(1/d), rho_a = m_a/V_a, Omega_a = 1 - (dh_a/dk_a) sum_b X_b dW_ab/dh_a, used in the
    density, the IAD tensor (its volumes m_b/rho_b are then V_b) and the momentum and energy
    equations (``fortran/hydro/forces.f90``). The estimator X is the mass (X = m: standard SPH) or
    the power p of the previous evaluation's volume, X = (m/rho)^p (the state's ``volume``
    field, kept across steps and restarted). With no previous volume (a new state) a standard
    density pass gives it first: X = (m/rho_std)^p is then the same estimator the later
    steps use, from the best density there is, and costs one extra solve per run."""

    estimator: str = "volume_power"
    exponent: float = 0.7
    weights: str = "atwood"
    atwood_min: float = 0.1
    atwood_max: float = 0.2

    def __post_init__(self) -> None:
        if self.estimator not in ("mass", "volume_power", "sph_volume_power", "initial_volume_power"):
            raise ValueError(f"unknown volume estimator {self.estimator!r}")
        if self.weights not in ("atwood", "crossed", "uncrossed"):
            raise ValueError(f"unknown volume weights {self.weights!r}")
        if not 0.0 <= self.exponent <= 1.0:
            raise ValueError(f"volume exponent {self.exponent!r} is not in [0, 1]")

    @classmethod
    def from_config(cls, sph) -> "VolumeElements | None":
        """The &sph keys' volume elements; None for standard volumes."""
        if sph.volume == "standard":
            return None
        return cls(sph.volume_estimator, sph.volume_exponent, sph.volume_weights,
                   sph.atwood_min, sph.atwood_max)

    @property
    def atwood_bounds(self) -> tuple[float, float]:
        """The Atwood numbers (amin, amax) the force loop blends the pair weights between:
        crossed everywhere is (-1, -1), uncrossed everywhere (2, 2)."""
        if self.weights == "crossed":
            return (-1.0, -1.0)
        if self.weights == "uncrossed":
            return (2.0, 2.0)
        return (float(self.atwood_min), float(self.atwood_max))

    @property
    def needs_previous(self) -> bool:
        return self.estimator in ("volume_power", "initial_volume_power")

    @property
    def fields(self) -> tuple[str, ...]:
        """The per-particle fields the volumes carry (and a restart needs)."""
        return ("volume", "volume_x") if self.estimator == "initial_volume_power" else ("volume",)

    def estimator_of(self, state: ParticleState) -> np.ndarray:
        """X of this evaluation: the masses, or the last volumes to the power p (with
        ``sph_volume_power`` the caller has put this evaluation's standard volumes m/rho_sph
        in ``state.volume`` first)."""
        if self.estimator == "mass":
            return state.mass.copy()
        if self.estimator == "initial_volume_power":
            new = ~(state.volume_x > 0.0)       # a particle's first evaluation: X is set once
            if new.any():
                state.volume_x[new] = state.volume[new] ** self.exponent
            return state.volume_x.copy()
        if self.exponent == 1.0:
            return state.volume.copy()
        out = np.empty(state.n)      # numpy's v ** p, by the threads (fortran field_power)
        _core.field_power(state.volume, float(self.exponent), out)
        return out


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
    #: particles held at a bound this evaluation: h at h_max, Omega at omega_min, IAD tensor
    #: refused for too few neighbours
    h_max_hits: int = 0
    omega_min_hits: int = 0
    iad_min_neigh_hits: int = 0
    #: particles whose h the neighbour-count floor (&sph nb_floor) raised this evaluation, and
    #: those the ceiling (&sph nb_ceiling) lowered
    nb_floor_hits: int = 0
    nb_ceiling_hits: int = 0
    #: particles a tabulated EOS held at its table's edge this evaluation, per axis
    eos_clamp_rho: int = 0
    eos_clamp_temp: int = 0
    eos_clamp_ye: int = 0


@dataclass
class _KeptGeometry:
    """What a step whose terms move nothing computes once: valid while the positions and
    masses are these."""
    pos: np.ndarray
    mass: np.ndarray
    saved: dict[str, np.ndarray]
    n_fallback: int


#: block steps' substeps refit the tree of the block's last build to the current positions
#: and build it again only when the leaves' padded box volumes (what the neighbour walk
#: scans) have grown by this factor since (``NeighbourSearch.refit``); at 1.25 the 32^3 Sedov
#: builds once per block and its tree time falls from 3.0 to 0.06 s, of which the looser
#: leaves' walks take part back (docs "Performance": "Time to solution"; the factor itself not tuned)
TREE_GROW = 1.25

_GEOMETRY_FIELDS = ("rho", "h", "omega", "nneigh", "iad_fallback")


def continuity_volume_problem(volume: "VolumeElements", scheme: str) -> str:
    """Why an integrated density cannot take these generalised volumes ('' if it can). The
    continuity form with an estimator X integrates drho_a/dt = (m_a/X_a) sum_b X_b v_ab . G_a
    (the generalised loop's own rate, Omega = 1) with crossed weights; it is the continuity
    equation only if the IAD tensor is summed with the pair weights X_b V_a/X_a, which the
    tensor scheme's normalisation makes linear-exact (``Step.iad``), and X must be a particle
    constant ('initial_volume_power', 'mass'): an X that follows a summation would tie the
    integrated rho back to it."""
    if volume.estimator == "sph_volume_power":
        return ("volume_estimator = 'sph_volume_power' follows a summation density; use "
                "'volume_power' (X = V^p of the integrated rho), 'initial_volume_power' or 'mass'")
    if volume.weights != "crossed":
        return f"volume_weights = {volume.weights!r}; use 'crossed' (the Lagrangian pair weights)"
    if scheme != "iad0":
        return (f"scheme = {scheme!r}; use 'iad0' (the tensor scheme, whose normalisation makes "
                "the X-weighted divergence linear-exact)")
    return ""


class Step:
    """The geometry and the terms of a run; built from its configuration by :meth:`from_config`."""

    def __init__(self, kernel: Kernel, domain: Domain, gradient: GradientScheme, nb: float,
                 h_tol: float, eos: EquationOfState, terms: list[Term], *, h_max: float,
                 omega_min: float, iad_min_neigh: int, nb_floor: float,
                 volume: VolumeElements | None = None, density: str = "summation",
                 nb_ceiling: float = 2.0, continuity_h: str = "auto",
                 halo: str = "auto") -> None:
        if density not in ("summation", "continuity"):
            raise ValueError(f"unknown density {density!r}; choose 'summation' or 'continuity'")
        if density == "continuity" and volume is not None:
            bad = continuity_volume_problem(volume, gradient.scheme)
            if bad:
                raise ValueError(f"continuity density with generalised volumes: {bad}")
        setters = [i for i, term in enumerate(terms) if term.sets_rates]
        if setters and setters != [0]:
            raise ValueError("a term that assigns the rates (hydro) must be the first and only such term")
        self.kernel, self.domain, self.gradient, self.eos = kernel, domain, gradient, eos
        self.nb = float(nb)
        self.eta = eta_from_nb(nb, domain.ndim)
        self.search = NeighbourSearch(kernel, domain, self.eta, h_tol)
        if h_max > 0:
            self.search.h_cap = float(h_max)
        elif domain.is_open:      # else h runs away for an isolated particle (no bound at all)
            self.search.h_cap = float(np.max(domain.boxsize[:domain.ndim]))
        self.h_tol, self.h_max = float(h_tol), float(h_max)
        self.omega_min = float(omega_min)
        self.iad_min_neigh = int(iad_min_neigh)
        self.nb_floor = float(nb_floor)
        self.search.nmin = int(np.ceil(nb_floor * nb)) if nb_floor > 0 else 0
        if 0 < nb_ceiling <= 1:
            raise ValueError(f"nb_ceiling {nb_ceiling!r} must exceed 1 (or be 0: none)")
        self.nb_ceiling = float(nb_ceiling)
        self.search.nmax = int(np.floor(nb_ceiling * nb)) if nb_ceiling > 0 else 0
        if continuity_h not in ("auto", "count", "density"):
            raise ValueError(f"unknown continuity_h {continuity_h!r}; choose 'auto', 'count' or "
                             "'density'")
        softened = any(getattr(t, "correction", False) for t in terms if t.name == "gravity")
        if continuity_h == "auto":     # the softening's continuity form assumes h follows rho
            continuity_h = "density" if softened else "count"
        if halo not in ("auto", "predicted", "solved"):
            raise ValueError(f"unknown halo {halo!r}; choose 'auto', 'predicted' or 'solved'")
        self.terms = list(terms)
        self.volume = volume
        #: &sph density = 'continuity': the integrator's evaluations (``predicted``) take rho
        #: as it has integrated it and Omega = 1, h from the neighbour count (the summation
        #: solve, ``continuity_h = 'count'``) or from that rho (``'density'``); the others
        #: (set-up, relaxation) solve the summation density, with Omega = 1 too, so that a
        #: relaxed state is in equilibrium under the forces the run evaluates
        self.continuity = density == "continuity"
        self.continuity_h = continuity_h
        self.xv = np.zeros(0)      # the estimator X of the last evaluation (generalised volumes)
        self.cij = np.zeros((0, 6)).T
        self.dt_part = np.zeros(0)
        self._kept: _KeptGeometry | None = None
        self.eos_clamps: dict[str, int] = {}
        #: test-only (no namelist key): False inverts every IAD tensor as it is, with no
        #: conditioning or neighbour-count fall-back, to show what the guard prevents
        #: (tests/test_iad_singular.py: NaN/Inf for a particle alone or on a plane)
        self.iad_guard = True
        #: the particles of this evaluation (1-based int32), None for all: block time steps
        #: (``partial`` evaluations) update only the active ones
        self.act: np.ndarray | None = None
        #: partial evaluations (&timestep halo = 'solved'): also solve h, rho, Omega and the
        #: IAD coefficients of the inactive particles in the active ones' lists (the *halo*),
        #: so that the pairs the active particles sum over read a neighbour's geometry at the
        #: current positions; False ('predicted', the default) reads the neighbours' drifted
        #: geometry, as Phantom and GADGET do (docs "Performance": "Time to solution against Phantom and SWIFT")
        if halo == "auto":      # the softening correction sums the neighbours' zeta
            halo = "solved" if softened else "predicted"
        self.halo = halo == "solved"
        #: this evaluation's IAD0 sums came from the h solve (``fused_tau``), and the active
        #: particles' lists are still supersets for the first term to shrink
        self._tau = np.zeros((0, 6)).T
        self._tau_ready = False
        self._filter_pending = False
        #: the particles whose geometry the last partial evaluation solved (active + halo,
        #: 1-based int32; None outside partial evaluations)
        self.geo_act: np.ndarray | None = None
        #: a run across ranks (``pysph_iad.run.distributed``): the state holds the rank's own
        #: particles (evaluated: ``state.active``, a partial evaluation) and ghost copies of
        #: the other ranks' that their pairs reach,
        #: and this object refreshes the ghosts between the phases (``geometry`` after the h
        #: solve, ``coefficients`` after the IAD pass, ``accelerations`` before the terms'
        #: ``finish``); None in a run on one rank
        self.halo_hook = None
        #: a run across ranks: what the block steps' limiter and tick need of the other ranks
        #: (``new_limits``, ``wake_needs``, ``tick_min``: :mod:`pysph_iad.run.distributed`);
        #: None on one rank
        self.ranks = None

    @classmethod
    def from_config(cls, cfg, scene_terms: Sequence[Term] = ()) -> "Step":
        """The step a configuration describes: kernel, box, gradient scheme, EOS and the terms
        its groups switch on (hydro unless ``evolve = 'energy_only'``; self-gravity with
        &gravity enabled; conduction with &conduction enabled), then ``scene_terms``, the
        scene's own (an external force: :func:`pysph_iad.scenes.base.step_for` passes the
        scene's ``terms(cfg)``; this layer knows no scenes), with ``evolve = 'full'`` only."""
        from pysph_iad.physics.terms.conduction import Conduction
        from pysph_iad.physics.terms.gravity import SelfGravity
        from pysph_iad.physics.terms.hydro import Hydro

        d, sph = cfg.domain, cfg.sph
        kernel = Kernel.build(sph.kernel, sph.kernel_index, d.ndim, sph.ntab)
        domain = Domain.make(d.ndim, d.box_lo, d.box_hi, d.periodic)
        terms: list[Term] = []
        if cfg.run.evolve == "full":
            terms.append(Hydro.from_config(cfg))
            if cfg.gravity.enabled:
                if not domain.is_open:
                    raise ValueError("self-gravity needs an open box (no periodic axis)")
                terms.append(SelfGravity.from_config(cfg, kernel))
        if cfg.conduction.enabled:
            terms.append(Conduction.from_config(cfg))
        if cfg.run.evolve == "full":   # the scene's own terms (an external force), last
            terms.extend(scene_terms)
        return cls(kernel, domain, GradientScheme(sph.scheme, sph.beta0, sph.iad_cond_min),
                   sph.nb, sph.h_tol, EquationOfState.from_config(cfg), terms, h_max=sph.h_max,
                   omega_min=sph.omega_min, iad_min_neigh=sph.iad_min_neigh, nb_floor=sph.nb_floor,
                   volume=VolumeElements.from_config(sph), density=sph.density,
                   nb_ceiling=sph.nb_ceiling, continuity_h=sph.continuity_h,
                   halo=cfg.timestep.halo)

    def with_terms(self, terms: list[Term]) -> "Step":
        """The same geometry settings (kernel, box, scheme, nb, bounds, EOS) with other terms:
        how code outside the configuration adds a force term (an external force, say)."""
        return Step(self.kernel, self.domain, self.gradient, self.nb, self.h_tol, self.eos, terms,
                    h_max=self.h_max, omega_min=self.omega_min, iad_min_neigh=self.iad_min_neigh,
                    nb_floor=self.nb_floor, volume=self.volume,
                    density="continuity" if self.continuity else "summation",
                    nb_ceiling=self.nb_ceiling, continuity_h=self.continuity_h,
                    halo="solved" if self.halo else "predicted")

    # --- what the terms need -----------------------------------------------------------------
    @property
    def fields(self) -> tuple[str, ...]:
        """Fields beyond the base set that the terms and the EOS need."""
        return tuple(dict.fromkeys([*(f for term in self.terms for f in term.fields),
                                    *self.eos.fields,
                                    *(self.volume.fields if self.volume is not None else ()),
                                    *(CONTINUITY_FIELDS if self.continuity else ())]))

    @property
    def moves_particles(self) -> bool:
        return any(term.moves_particles for term in self.terms)

    def term(self, name: str) -> Term | None:
        return next((t for t in self.terms if t.name == name), None)

    @property
    def geometry(self) -> Geometry:
        return Geometry(self.kernel, self.domain, self.search, self.cij, self.gradient.id,
                        self.volume, self.xv if self.volume is not None else None, self.act,
                        self.geo_act, self.continuity, filter_lists=self._filter_pending,
                        halo=self.halo_hook)

    @property
    def fused_tau(self) -> bool:
        """Whether the integrator's evaluations sum the IAD0 matrix in the h solve instead of a
        pass of its own over the lists: the integrated density with generalised volumes and h
        from the count (its volumes X_b are known before the solve, and the solve holds each
        particle's candidates at the solved h: ``fortran/hydro/density.f90`` use_w2 = 2, the same
        sums as the IAD pass's), a tensor scheme, no solved halo (the force pass, which then
        shrinks the superset lists, visits the active particles only) and a first term whose
        pair loop can shrink them (the hydro term). Measured on the 32^3 Sedov: the IAD pass
        cost 24 ms of a 166 ms global evaluation, 15 of them its walk over the lists."""
        return (self.continuity and self.continuity_h == "count" and self.volume is not None
                and self.gradient.scheme in ("iad0", "hybrid") and not self.halo
                and bool(self.terms) and self.terms[0].filters_lists)

    # --- the phases, each usable alone (tests and benchmarks call them) -----------------
    def iad(self, state: ParticleState, filter_lists: bool = True) -> int:
        """The IAD coefficients; with ``filter_lists`` the same pass shrinks the superset lists
        to the exact ones (the neighbour module's filter, pair by pair), saving a pass. Returns
        the number of fall-backs (an ill-conditioned tau, or fewer than ``iad_min_neigh``
        particles in the exact list it is summed over). The std scheme needs no coefficients."""
        if self.cij.shape[1] != state.n:
            self.cij = np.zeros((state.n, 6)).T
        if self.gradient.scheme == "std":
            state.iad_fallback[:] = 0
            return 0
        s, d = self.search, self.domain
        act = self.geo_act          # a partial evaluation's active particles and halo
        if act is None:
            act = np.arange(1, state.n + 1, dtype=np.int32)
        weighted = self.continuity and self.volume is not None
        if weighted:
            # continuity with generalised volumes: tau_a summed with the pair weights
            # w_ab = X_b V_a/X_a of the generalised loop's rate (m_a/X_a) sum_b X_b v_ab . G_a,
            # so that sum_b w_ab v_ab . A_ab is the exact divergence of a linear v: the tensor
            # with volumes X_b, its inverse times X_a/V_a (the vector fall-back keeps 1/tau^a)
            xv = self.continuity_x(state)
            mass, rho = xv, np.ones(state.n)
        else:
            mass, rho = state.mass, state.rho
        nfall = int(_core.iad_coefficients(
            d.ndim, state.pos.T, mass, rho, state.h, s.noff, s.nnb, s.nlist,
            d.boxsize, d.periodic, self.kernel.table, self.gradient.id, self.kernel.tau_coef,
            self.gradient.beta0, self.gradient.iad_cond_min if self.iad_guard else -1.0,
            self.iad_min_neigh if self.iad_guard else 0, int(filter_lists),
            self.cij, state.iad_fallback, act))
        if weighted:
            sel = act - 1
            sel = sel[state.iad_fallback[sel] == 0]
            self.cij[:, sel] *= xv[sel] * state.rho[sel] / state.mass[sel]
        return nfall

    def continuity_x(self, state: ParticleState) -> np.ndarray:
        """The pair weights X of the continuity form: m/rho with standard volumes (then the
        form is m_b (P_a G_a + P_b G_b)/(rho_a rho_b)), else the estimator X of this evaluation
        (a particle constant: ``continuity_volume_problem``)."""
        if self.volume is None:
            return state.mass / state.rho
        return self.xv          # set by this evaluation's geometry, in the state's order

    def _lists(self, state: ParticleState, slack: float) -> np.ndarray | None:
        """The neighbour lists at ``slack`` (SLACK: supersets for the h solve; 1: exact) of
        every particle, or in a partial evaluation those of the active particles and, with the
        halo, of every particle in their lists (the active ones' kept). Returns the particles
        listed (1-based int32), None for all."""
        s = self.search
        if self.act is None:
            s.lists(state, slack)
            return None
        mask = np.zeros(state.n, dtype=np.int32)
        mask[self.act - 1] = 1
        if not self.halo:
            s.lists(state, slack, mask)
            return self.act
        s.lists(state, slack, mask, reserve=True)
        member = s.list_members(self.act) >= 0
        member[self.act - 1] = False
        s.extend(state, slack, np.flatnonzero(member), mask)
        return (np.flatnonzero(mask) + 1).astype(np.int32)

    def _geometry(self, state: ParticleState, t: dict[str, float], sorted_: bool = False) -> bool:
        """Tree (the state put in its order), superset lists, density and h, exact lists."""
        s = self.search
        if not sorted_:
            t0 = time.perf_counter()
            s.sort(state)
            t["tree"] = time.perf_counter() - t0
        if self.volume is not None and self.volume.needs_previous:
            self._first_volumes(state, t)
        t0 = time.perf_counter()
        self.geo_act = geo_act = self._lists(state, SLACK)
        t["lists"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        if self.volume is None:
            nfail = s.density(state, use_lists=True, act=geo_act)
        else:
            nfail = self._generalised_density(state)
        # Omega divides the pressure force: near 0 for an isolated particle or a tiny group
        np.maximum(state.omega, self.omega_min, out=state.omega)
        if self.continuity:          # the summation that starts (or relaxes) an integrated rho
            state.omega[:] = 1.0
            state.rho_sum[:] = state.rho
        t["density"] = time.perf_counter() - t0
        if nfail:
            raise RuntimeFailure(f"smoothing length did not converge for {nfail} particles "
                                 f"(h limited to {self.search.hmax:.3g} by the periodic box?)")
        self._halo_geometry(state)
        t0 = time.perf_counter()
        exact = False
        if s.hratio_max > SLACK:       # some h grew past the slack: walk again, exactly
            mask = None
            if geo_act is not None:     # the particles listed above (active and halo)
                mask = np.zeros(state.n, dtype=np.int32)
                mask[geo_act - 1] = 1
            s.lists(state, 1.0, mask)
            exact = True
        elif self.gradient.scheme == "std":
            s.filter(state)
            exact = True
        # else: the IAD pass shrinks the superset lists to the exact ones as it goes
        t["lists"] += time.perf_counter() - t0
        return exact

    def _continuity_geometry(self, state: ParticleState, t: dict[str, float],
                             sorted_: bool = False) -> bool:
        """Continuity density: rho is the integrator's; tree (the state put in its order), h =
        eta (m/rho)^(1/d) (bounded by the solve's h_max), Omega = 1, the exact lists, and the
        summation density at that h with the neighbour count in one pass. No h solve. A partial
        evaluation (block steps: ``self.act``, the tree refitted by the caller) lists the
        active particles and their halo, and gives those their rho_sum and count; every h
        follows its particle's (predicted) rho."""
        s, d = self.search, self.domain
        if not sorted_:
            t0 = time.perf_counter()
            s.sort(state)
            t["tree"] = time.perf_counter() - t0
        if not (np.all(np.isfinite(state.rho)) and state.rho.min() > 0.0):
            raise RuntimeFailure("continuity density: a non-positive or non-finite integrated rho")
        if self.continuity_h == "count":
            return self._continuity_geometry_count(state, t)
        t0 = time.perf_counter()
        np.minimum(self.eta * (state.mass / state.rho) ** (1.0 / d.ndim), s.hmax, out=state.h)
        state.omega[:] = 1.0
        s.hratio_max, s.nfloor = 1.0, 0
        self.geo_act = geo_act = self._lists(state, 1.0)
        t["lists"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        # generalised volumes: the kernel sum is the generalised one, rho_sum = m k/X with
        # k = sum_b X_b W_ab(h_a) (what started the integrated rho)
        xv = state.mass
        if self.volume is not None:      # 'volume_power': X = V^p of this integrated rho
            state.volume[:] = state.mass / state.rho
            self.xv = xv = self.volume.estimator_of(state)
        if geo_act is None:
            _core.density_at_h(d.ndim, state.pos.T, xv, state.h, s.noff, s.nnb, s.nlist,
                               d.boxsize, d.periodic, self.kernel.table, state.rho_sum, state.nneigh)
            if self.volume is not None:
                state.rho_sum *= state.mass / xv
        else:       # the others have no list here: they keep their last sum and count
            rho_sum, nneigh = state.rho_sum.copy(), state.nneigh.copy()
            _core.density_at_h(d.ndim, state.pos.T, xv, state.h, s.noff, s.nnb, s.nlist,
                               d.boxsize, d.periodic, self.kernel.table, rho_sum, nneigh)
            sel = geo_act - 1
            state.rho_sum[sel] = rho_sum[sel] * (state.mass[sel] / xv[sel])
            state.nneigh[sel] = nneigh[sel]
        t["density"] = time.perf_counter() - t0
        self._halo_geometry(state)
        return True

    def _continuity_geometry_count(self, state: ParticleState, t: dict[str, float]) -> bool:
        """Continuity density with h from the neighbour count (``continuity_h = 'count'``):
        the summation solve of the other densities (superset lists with the last h, Newton on
        their candidates, the count ceiling) gives the listed particles' h, and in the same
        pass their kernel sum at it, rho_sum (with generalised volumes m k/X, k = sum X W, X
        the estimator of this integrated rho); the integrated rho is kept, Omega = 1. The
        others (block steps' inactive particles) keep their drifted h and last rho_sum."""
        s = self.search
        t0 = time.perf_counter()
        self.geo_act = geo_act = self._lists(state, SLACK)
        t["lists"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        rho_int = state.rho.copy()
        sel = slice(None) if geo_act is None else geo_act - 1
        if self.volume is not None:     # 'volume_power': X = V^p of this integrated rho
            state.volume[:] = state.mass / rho_int
            self.xv = xv = self.volume.estimator_of(state)
            k = np.zeros(state.n)
            tau = None
            if self.fused_tau:          # the IAD0 sums with the volumes X, in the same pass
                if self._tau.shape != (6, state.n):
                    self._tau = np.zeros((state.n, 6)).T
                tau = self._tau
            nfail = s.density(state, use_lists=True, act=geo_act, second=(xv, k), tau=tau)
            self._tau_ready = tau is not None
            state.rho_sum[sel] = k[sel] * (state.mass[sel] / xv[sel])
        else:
            nfail = s.density(state, use_lists=True, act=geo_act)
            state.rho_sum[sel] = state.rho[sel]
        state.rho[:] = rho_int
        state.omega[:] = 1.0
        t["density"] = time.perf_counter() - t0
        if nfail:
            raise RuntimeFailure(f"smoothing length did not converge for {nfail} particles "
                                 f"(h limited to {self.search.hmax:.3g} by the periodic box?)")
        self._halo_geometry(state)
        t0 = time.perf_counter()
        exact = False
        if s.hratio_max > SLACK:       # some h grew past the slack: walk again, exactly
            mask = None
            if geo_act is not None:
                mask = np.zeros(state.n, dtype=np.int32)
                mask[geo_act - 1] = 1
            s.lists(state, 1.0, mask)
            exact = True
        t["lists"] += time.perf_counter() - t0
        return exact

    def _first_volumes(self, state: ParticleState, t: dict[str, float]) -> None:
        """Particles with no previous volume (a new state): a standard density solve (tree
        walk, before the step's lists are built, so they follow the h it finds) gives them
        V = m/rho_std to take the estimator from."""
        new = ~(state.volume > 0.0)
        if self.act is not None:        # a partial evaluation sets its own particles' only
            own = np.zeros(state.n, dtype=bool)
            own[self.act - 1] = True
            new &= own
        # across ranks the solve and the refresh below are collective: decided alike
        if not (new.any() if self.halo_hook is None else self.halo_hook.any_rank(new.any())):
            return
        t0 = time.perf_counter()
        nfail = self.search.density(state, use_lists=False, act=self.act)
        if nfail:
            raise RuntimeFailure(f"smoothing length did not converge for {nfail} particles "
                                 "(the standard pass that starts the generalised volumes)")
        state.volume[new] = state.mass[new] / state.rho[new]
        if self.halo_hook is not None:     # the ghosts' first volumes are their owners'
            self.halo_hook.refresh(state, ("volume",))
        t["density"] = t.get("density", 0.0) + time.perf_counter() - t0

    def _generalised_density(self, state: ParticleState) -> int:
        """The density and h solve with generalised volumes: the Fortran solve with X in place
        of the masses gives k = sum X W, Omega of k and h = eta (X/k)^(1/d); then rho = m k/X
        and the volumes V = X/k the next evaluation's estimator reads."""
        if self.volume.estimator == "sph_volume_power":
            # the standard solve at these positions first (from the h the lists were built
            # with), X from its volumes; the generalised solve then starts again from that h,
            # so the lists' slack check (hratio_max) is its own
            h0 = state.h.copy()
            nfail = self.search.density(state, use_lists=True)
            if nfail:
                return nfail
            state.volume[:] = state.mass / state.rho
            state.h[:] = h0
        xv = self.volume.estimator_of(state)
        nfail = self.search.density(state, use_lists=True, weights=xv)
        k = state.rho
        if self.volume.estimator != "mass":      # X = m: rho is k itself, bit for bit
            state.volume[:] = xv / k
            state.rho[:] = state.mass * k / xv
        else:
            state.volume[:] = state.mass / k
        self.xv = xv
        return nfail

    def _halo_geometry(self, state: ParticleState) -> None:
        """Across ranks: the ghosts' new h, rho, Omega (and what the volumes and the integrated
        density add) from their owners, and the largest h growth of any rank's particles (whether
        the lists must be walked again is decided for all ranks alike)."""
        if self.halo_hook is not None:
            self.search.hratio_max = self.halo_hook.geometry(state, self.search.hratio_max)

    def _iad_pass(self, state: ParticleState, t: dict[str, float], exact: bool) -> int:
        if state.has("cij"):     # block steps: the coefficients live in the state (tree order)
            self.cij = state.cij.T
        t0 = time.perf_counter()
        if self._tau_ready:
            nfall = self._iad_from_tau(state)
            self._filter_pending = not exact       # the hydro term's pair loop shrinks them
        else:
            nfall = self.iad(state, filter_lists=not exact)
        t["iad"] = time.perf_counter() - t0
        return nfall

    def _iad_from_tau(self, state: ParticleState) -> int:
        """``iad``'s coefficients from the sums of the h solve (``fused_tau``): the inversion
        and the fall-backs, with the tiny-group test on the particles in each sum (the
        solve's count: itself and those within 2 h_a, the pairs tau has)."""
        if self.cij.shape[1] != state.n:
            self.cij = np.zeros((state.n, 6)).T
        act = self.geo_act
        if act is None:
            act = np.arange(1, state.n + 1, dtype=np.int32)
        nfall = int(_core.iad_from_tau(
            self.domain.ndim, state.h, self._tau, state.nneigh, self.gradient.id,
            self.kernel.tau_coef, self.gradient.beta0,
            self.gradient.iad_cond_min if self.iad_guard else -1.0,
            self.iad_min_neigh if self.iad_guard else 0, self.cij, state.iad_fallback, act))
        xv = self.xv            # the weights X_b V_a/X_a, as in iad()
        sel = act - 1
        sel = sel[state.iad_fallback[sel] == 0]
        self.cij[:, sel] *= xv[sel] * state.rho[sel] / state.mass[sel]
        return nfall

    def _kept_geometry(self, state: ParticleState, t: dict[str, float]) -> int:
        """No term moves the particles: the geometry of the first evaluation, recomputed only
        if the particles are not exactly where they were, or their masses changed (a new set,
        or a caller that moved them). Returns the IAD fall-back count."""
        g = self._kept
        if (g is None or g.pos.shape != state.pos.shape or not np.array_equal(g.pos, state.pos)
                or not np.array_equal(g.mass, state.mass)):
            exact = self._geometry(state, t)
            self._eos(state, t)
            nfall = self._iad_pass(state, t, exact)
            self._kept = _KeptGeometry(state.pos.copy(), state.mass.copy(),
                                       {k: getattr(state, k).copy() for k in _GEOMETRY_FIELDS}, nfall)
            return nfall
        for name, saved in g.saved.items():
            getattr(state, name)[:] = saved
        self._eos(state, t)
        return g.n_fallback

    def _eos(self, state: ParticleState, t: dict[str, float]) -> None:
        t0 = time.perf_counter()
        self.eos_clamps = self.eos.update(state, state.u_pred)
        t["eos"] = time.perf_counter() - t0

    # --- the whole evaluation -----------------------------------------------------------
    def compute(self, state: ParticleState, predicted: bool = False,
                partial: bool = False, refit: bool = False, sort: bool = False) -> ForceReport:
        """Accelerations and du/dt for the state at its positions. The forces are evaluated
        with ``state.vel_pred`` and ``state.u_pred``: the integrator's predicted values when
        ``predicted``, else (a state at rest in time: set-up, restart, relaxation) copies of
        vel and u. Puts the state in tree order. Raises RuntimeFailure on an unphysical state.
        ``partial`` (block time steps, :mod:`pysph_iad.timestepping.blocksteps`): only the particles with
        ``state.active`` set get lists, h, rho, Omega, IAD coefficients (kept in
        ``state.cij``), rates and a new step limit; the others keep theirs (the tree, the EOS
        and the lists' reach use every particle's current values). ``refit`` (partial
        evaluations inside a block): the tree of the last one is refitted to the current
        positions instead of built again, unless it has degraded (``NeighbourSearch.refit``,
        ``TREE_GROW``), and the state keeps its order. ``sort`` (a partial evaluation that no
        refit will follow: a rank's own particles among its ghosts): the tree built as a global
        evaluation builds it, its boxes tight (a refit's are padded for the drift to come)."""
        new = tuple(f for f in self.eos.fields if not state.has(f))
        new_terms = tuple(f for f in self.fields if not state.has(f))
        state.ensure_fields(self.fields)
        self.eos.initialise(state, new)
        for term in self.terms:
            term.initialise(state, new_terms)
        if not predicted:
            state.vel_pred[:] = state.vel
            state.u_pred[:] = state.u
        t: dict[str, float] = {}
        self.act = self.geo_act = None
        self._tau_ready = self._filter_pending = False
        if partial:
            t0 = time.perf_counter()
            # the state in tree order before the active list
            if sort:
                self.search.sort(state)
            else:
                self.search.refit(state, 2.0 * SLACK * float(np.mean(state.h)), TREE_GROW,
                                  rebuild=not refit)
            t["tree"] = time.perf_counter() - t0
            self.act = (np.flatnonzero(state.active) + 1).astype(np.int32)
            if self.continuity and predicted:     # (block steps' substeps are all predicted)
                exact = self._continuity_geometry(state, t, sorted_=True)
            else:
                exact = self._geometry(state, t, sorted_=True)
            self._eos(state, t)
            nfall = self._iad_pass(state, t, exact)
        elif self.moves_particles:
            if self.continuity and predicted:
                exact = self._continuity_geometry(state, t)
            else:
                exact = self._geometry(state, t)
            self._eos(state, t)
            nfall = self._iad_pass(state, t, exact)
        else:
            nfall = self._kept_geometry(state, t)
        if not predicted and self.eos.barotropic:
            state.u[:] = state.u_pred     # the EOS has set u from rho
        if self.halo_hook is not None:    # the ghosts' IAD coefficients from their owners
            self.halo_hook.coefficients(state)
        geo = self.geometry
        if not (self.terms and self.terms[0].sets_rates):
            state.acc[:] = 0.0
            state.dudt[:] = 0.0
        for term in self.terms:
            t0 = time.perf_counter()
            term.apply(state, geo, t)
            key = term.phase or term.name
            t[key] = t.get(key, 0.0) + time.perf_counter() - t0
        if self.eos.barotropic:
            state.dudt[:] = 0.0   # u is a function of rho: the EOS sets it, nothing integrates it
        if self.halo_hook is not None:    # what finish reads of the neighbours' rates
            self.halo_hook.accelerations(state)
        for term in self.terms:   # what a term derives from the total acceleration
            t0 = time.perf_counter()
            term.finish(state, geo, t)
            key = term.phase or term.name
            t[key] = t.get(key, 0.0) + time.perf_counter() - t0
        t0 = time.perf_counter()
        limit = self.timestep(state, geo)
        t["timestep"] = time.perf_counter() - t0
        if not (np.isfinite(limit.dt) and np.all(np.isfinite(state.acc)) and np.all(np.isfinite(state.dudt))):
            raise RuntimeFailure("non-finite acceleration or du/dt")
        state.forces_valid = True
        nn = state.nneigh
        return ForceReport(dt=limit.dt, dt_criterion=limit.criterion, n_fallback=nfall,
                           nneigh_min=int(nn.min()), nneigh_mean=float(nn.mean()),
                           nneigh_max=int(nn.max()), pairs=self.search.pairs, timings=t,
                           **self.bound_hits(state), **self.eos_clamps)

    def bound_hits(self, state: ParticleState) -> dict[str, int]:
        """How many particles sit at each bound: h at h_max (the solve stops within h_tol of
        it), Omega at omega_min, fewer (symmetric) neighbours than the IAD tensor needs (of the
        particles this evaluation listed: a partial evaluation's others have no list, not too
        few neighbours)."""
        cap = self.search.h_cap
        hits = int(np.count_nonzero(state.h >= cap * (1.0 - 2.0 * self.search.h_tol))) \
            if np.isfinite(cap) else 0
        few = 0
        if self.gradient.scheme in ("iad0", "hybrid") and self.search.nnb.shape == (state.n,):
            nnb = self.search.nnb if self.act is None else self.search.nnb[self.act - 1]
            few = int(np.count_nonzero(nnb + 1 < self.iad_min_neigh))
        return {"h_max_hits": hits, "omega_min_hits": int(np.count_nonzero(state.omega <= self.omega_min)),
                "iad_min_neigh_hits": few, "nb_floor_hits": self.search.nfloor,
                "nb_ceiling_hits": self.search.nceil}

    def timestep(self, state: ParticleState, geo: Geometry | None = None) -> TimestepLimit:
        """The smallest of the terms' limits (per particle in ``self.dt_part``); with no
        limit at all (nothing moves, nothing diffuses) the largest float, criterion 'none'."""
        geo = geo or self.geometry
        if self.dt_part.shape != (state.n,):
            self.dt_part = np.zeros(state.n)
        self.dt_part[:] = np.finfo(np.float64).max
        limit = TimestepLimit(float(self.dt_part[0]) if state.n else np.inf, "none", 0)
        for term in self.terms:
            lim = term.limit_timestep(state, geo, self.dt_part)
            if lim is not None:
                limit = lim
        return limit

    def advance(self, state: ParticleState, dt: float) -> None:
        """The integrator has completed a step of length dt (``state`` at its end): the terms
        evolve the per-particle quantities they own (the viscosity switch's alpha)."""
        for term in self.terms:
            term.advance(state, dt)

    @property
    def has_energy_rate(self) -> bool:
        """Whether a term exchanges energy with the gas (overrides Term.energy_rate)."""
        return any(type(t).energy_rate is not Term.energy_rate for t in self.terms)

    def energy_rate(self, state: ParticleState) -> float:
        """The power the external terms exchange with the gas (0 for a closed system)."""
        return float(sum(term.energy_rate(state) for term in self.terms))


def set_threads(n: int) -> int:
    """Set the OpenMP thread count (0 keeps the default); returns the count in force."""
    return int(_core.omp_threads(int(n)))
