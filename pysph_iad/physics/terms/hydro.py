"""Pressure and artificial viscosity (the paper's eqs. 8-9 and 12-13) with the run's gradient
scheme, and the signal-speed, force and energy time-step criteria
(``fortran/hydro/forces.f90``, ``fortran/hydro/timestep.f90``).

The pair loop assigns the accelerations and du/dt whole (``sets_rates``): this term comes
first, and the others add to what it wrote. It reads the predicted velocities
(``state.vel_pred``) for the viscosity, as the integrator evaluates the forces at the new
time. The force criterion acts on the total acceleration, so its limit is taken after every
term has added its own.

With ``&viscosity switch = 'cullen_dehnen'`` every particle carries its own alpha (the state's
``alpha``, evolved): the pairs use the mean of their two, and, after every term has added its
acceleration (``finish``), ``fortran/hydro/av_switch.f90`` computes the switch's sources from the
evaluation's velocities and total accelerations (div v, d(div v)/dt = div a - (grad v):(grad
v)^T, the shear limiter, alpha_loc and the decay rate). The integrator then evolves alpha over
the step it has just taken (``advance``): alpha jumps to alpha_loc where that is larger, and
otherwise relaxes to max(alpha_loc, alpha_min) exactly as the linear decay d alpha/dt =
-(alpha - alpha_loc)/tau does over dt with alpha_loc held (unconditionally stable, never below
its target). The next evaluation uses that alpha, so a snapshot holds all an exact restart
needs. The Courant criterion takes max(alpha, alpha_loc) per particle: the step is safe for the
alpha the next evaluation will have. ``&viscosity direction = 'radial'`` turns the viscous pair
force along r_ab (heating >= 0 per pair and particle).

With continuity density and ``&sph continuity_diffusion = kappa > 0`` the integrated rho's
particle-scale drift from the kernel sum, ell = ln(rho/rho_sum), is diffused: d ln rho/dt and
du/dt gain rate and (P/rho) rate (summed in the force pass, ``_add_diffusion``), whose energy sum m (P/rho) rate is zero
pair by pair, so the energy is conserved and u stays on its adiabat.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pysph_iad.core.extension import _core
from pysph_iad.core.fields import AV_SWITCH_FIELDS
from pysph_iad.core.state import ParticleState
from pysph_iad.physics.terms.base import Geometry, Term, TimestepLimit

_CRITERIA = {1: "courant", 2: "force", 3: "energy"}


@dataclass
class Hydro(Term):
    alpha: float
    beta: float
    courant: float
    force: float
    energy: float
    #: the viscosity switch: 'none' (alpha everywhere) or 'cullen_dehnen'
    switch: str = "none"
    alpha_min: float = 0.05
    alpha_max: float = 1.0
    decay: float = 0.1
    beta_scaling: bool = False
    #: the viscous pair force along the scheme's mean gradient ('gradient') or along r_ab
    direction: str = "gradient"
    #: 'pair': dt = C h / (max(alpha, 1) vsig) with the largest pair signal velocity
    #: vsig_ab = max(c_a, c_b) - beta min(v_ab . r_ab / r_ab, 0) (Monaghan 1997, Phantom);
    #: 'particle': the former C h / (c + 1.2 (alpha c + beta mu_max)) (Monaghan 1992)
    signal: str = "particle"
    #: continuity density: the diffusion kappa of ln(rho/rho_sum) (0: none)
    diffusion: float = 0.0
    #: continuity density: the relaxation of ln(rho/rho_sum) at fixed u over K h/c (0: none)
    relaxation: float = 0.0

    name = "hydro"
    phase = "forces"
    sets_rates = True
    filters_lists = True

    def __post_init__(self) -> None:
        if self.switch not in ("none", "cullen_dehnen"):
            raise ValueError(f"unknown viscosity switch {self.switch!r}")
        if self.direction not in ("gradient", "radial"):
            raise ValueError(f"unknown viscosity direction {self.direction!r}")
        self.mumax = np.zeros(0)
        self._ones = np.zeros(0)
        self._unused = np.zeros(0)     # the force pass's diffusion arrays when it is off
        self._alpha_dt = np.zeros(0)
        self.vsig = np.zeros(0)
        self.drhodt = np.zeros(0)
        if self.switched:
            self.fields = AV_SWITCH_FIELDS

    @property
    def switched(self) -> bool:
        return self.switch != "none"

    @classmethod
    def from_config(cls, cfg) -> "Hydro":
        v = cfg.viscosity
        return cls(alpha=v.alpha, beta=v.beta, courant=cfg.timestep.courant,
                   force=cfg.timestep.force, energy=cfg.timestep.energy, switch=v.switch,
                   alpha_min=v.alpha_min, alpha_max=v.alpha_max, decay=v.decay,
                   beta_scaling=v.beta_scaling, direction=v.direction, signal=cfg.timestep.signal,
                   diffusion=cfg.sph.continuity_diffusion,
                   relaxation=cfg.sph.continuity_relaxation)

    def initialise(self, state: ParticleState, new: tuple[str, ...]) -> None:
        if "alpha" in new:      # a new run: every particle starts at the floor
            state.alpha[:] = self.alpha_min

    def _alphas(self, state: ParticleState) -> tuple[float, np.ndarray]:
        """The scalar alpha and the per-particle factor the Fortran multiplies it by."""
        if self.switched:
            return 1.0, state.alpha
        if self._ones.shape != (state.n,):
            self._ones = np.ones(state.n)
        return self.alpha, self._ones

    def apply(self, state: ParticleState, geo: Geometry, t: dict[str, float]) -> None:
        if self.mumax.shape != (state.n,):
            self.mumax = np.zeros(state.n)
            self.vsig = np.zeros(state.n)
            self.drhodt = np.zeros(state.n)
        drhodt = state.drhodt if state.has("drhodt") else self.drhodt
        s, d = geo.search, geo.domain
        alpha, alphas = self._alphas(state)
        if geo.continuity:
            # the generalised-volume loop with X = m/rho and crossed weights is exactly the
            # pair form m_b (P_a G_a + P_b G_b)/(rho_a rho_b) with drho_a/dt = rho_a sum_b
            # (m_b/rho_b) v_ab . G_a (Omega = 1): the rate is the particle's own divergence
            # times its own rho, so an integrated rho cannot run away from its neighbours'
            # (generalised volumes: X the frozen estimator, the IAD tensor summed with the
            # weights X_b V_a/X_a: Step.iad)
            vmode, xv, amin, amax = 1, geo.continuity_x(state), -1.0, -1.0
        elif geo.volume is None:
            vmode, xv, amin, amax = 0, state.mass, 0.0, 0.0
        else:
            vmode, xv = 1, geo.xv
            amin, amax = geo.volume.atwood_bounds
        # the ell diffusion (continuity density) in the same pass over the pairs
        diffuse = geo.continuity and self.diffusion > 0.0
        if diffuse:
            q = state.pressure / state.rho
            rho_sum, rate = state.rho_sum, np.zeros(state.n)
        else:                                   # unused (kappa = 0): never read or written
            if self._unused.shape != (state.n,):
                self._unused = np.zeros(state.n)
            q = rho_sum = rate = self._unused
        _core.forces(d.ndim, state.pos.T, state.vel_pred.T, state.mass, state.rho, state.h,
                     state.omega, state.pressure, state.cs, geo.cij, s.noff, s.nnb, s.nlist,
                     d.boxsize, d.periodic, geo.kernel.table, geo.scheme_id, alpha,
                     self.beta, state.acc.T, state.dudt, self.mumax, alphas,
                     int(self.switched and self.beta_scaling), int(self.direction == "radial"),
                     vmode, xv, amin, amax, self.vsig, geo.active(state.n), drhodt,
                     self.diffusion if diffuse else 0.0, rho_sum, q, rate, int(geo.filter_lists))
        geo.filter_lists = False
        if geo.continuity and (self.diffusion > 0.0 or self.relaxation > 0.0):
            extra = np.zeros(state.n)
            if diffuse:
                self._add_diffusion(state, geo, q, rate, extra)
            if self.relaxation > 0.0:
                # d ln rho/dt -= ell c/(K h), u untouched: E_int is unchanged, the entropy moves
                a = geo.active(state.n) - 1
                ell = np.log(state.rho[a] / state.rho_sum[a])
                extra[a] -= state.rho[a] * ell * state.cs[a] / (self.relaxation * state.h[a])
            a = geo.active(state.n) - 1      # only the active particles' rates change
            drhodt[a] += extra[a]
            geo.extra_drhodt = extra

    def _add_diffusion(self, state: ParticleState, geo: Geometry, q: np.ndarray,
                       rate: np.ndarray, drhodt: np.ndarray) -> None:
        """Continuity density: drho/dt += rho rate and du/dt += (P/rho) rate, rate the
        diffusion of ell = ln(rho/rho_sum) that the force pass summed (``fortran/hydro/density.f90``
        continuity_diffusion is the same sum alone: sum m (P/rho) rate = 0, so the energy and
        every particle's entropy are kept)."""
        a = geo.active(state.n) - 1
        drhodt[a] += state.rho[a] * rate[a]
        state.dudt[a] += q[a] * rate[a]

    def finish(self, state: ParticleState, geo: Geometry, t: dict[str, float]) -> None:
        """The switch's sources from the evaluation's total acceleration (every term applied)."""
        if not self.switched:
            return
        s, d = geo.search, geo.domain
        _core.av_switch(d.ndim, state.pos.T, state.vel_pred.T, state.acc.T, state.mass, state.rho,
                        state.h, state.cs, geo.cij, s.noff, s.nnb, s.nlist, d.boxsize, d.periodic,
                        geo.kernel.table, geo.scheme_id, self.alpha_max, self.decay, state.divv,
                        state.ddivvdt, state.alpha_loc, state.alpha_rate)

    def advance(self, state: ParticleState, dt: float) -> None:
        """alpha over the step of length dt just taken, from the evaluation at its end."""
        if not self.switched:
            return
        target = np.maximum(state.alpha_loc, self.alpha_min)
        decayed = target + (state.alpha - target) * np.exp(-dt * state.alpha_rate)
        state.alpha = np.where(state.alpha <= target, target, decayed)

    def limit_timestep(self, state: ParticleState, geo: Geometry,
                       dt_part: np.ndarray) -> TimestepLimit:
        alpha, alphas = self._alphas(state)
        h = geo.search.timestep_h(state)
        if self.signal == "pair":
            # the switch's alpha is <= 1 (alpha_max): the factor max(alpha, 1) is 1 with it
            dt, iwhich, imin = _core.timestep_signal(h, self.vsig, state.acc.T, state.u_pred,
                                                     state.dudt, alpha, self.courant, self.force,
                                                     self.energy, dt_part, geo.active(state.n))
            return TimestepLimit(float(dt), _CRITERIA.get(int(iwhich), "?"), int(imin) - 1)
        if self.switched:       # the larger of this evaluation's alpha and the next one's
            if self._alpha_dt.shape != (state.n,):
                self._alpha_dt = np.zeros(state.n)
            alphas = np.maximum(state.alpha, state.alpha_loc, out=self._alpha_dt)
        dt, iwhich, imin = _core.timestep(h, state.cs, self.mumax, state.acc.T,
                                          state.u_pred, state.dudt, alpha, self.beta,
                                          self.courant, self.force, self.energy, dt_part, alphas,
                                          int(self.switched and self.beta_scaling))
        return TimestepLimit(float(dt), _CRITERIA.get(int(iwhich), "?"), int(imin) - 1)
