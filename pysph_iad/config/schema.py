"""The core groups of a run's configuration: frozen, typed dataclasses, one per namelist group.

Each key is declared once with :func:`pysph_iad.config.namelist.param`; the scenes contribute their own
groups (:mod:`pysph_iad.config.groups`), and :mod:`pysph_iad.scenes.loader` joins both into a :class:`Config`.
This module imports neither the scenes nor the loader.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from pysph_iad.config.groups import registered_scenes
from pysph_iad.config.namelist import param

_T = "code time"


# kw_only: required keys need not come first, so fields keep the order the namelist reference shows.
@dataclass(frozen=True, kw_only=True)
class RunConfig:
    """What to simulate and when to stop."""
    scene: str = param(doc="Scene to set up; its parameters go in the group named after it.",
                       choices=registered_scenes)
    t_end: float = param(doc="Time at which the run stops.", units=_T, min=0, min_exclusive=True)
    max_steps: int = param(0, doc="Stop after this many steps (0: no limit).", min=0)
    dt_floor: float = param(1e-12, doc="A step below this stops the run as a failure.", units=_T,
                            min=0, min_exclusive=True)
    threads: int = param(0, doc="OpenMP threads (0: the OpenMP default).", min=0)
    evolve: str = param("full", choices=("full", "energy_only"),
                        doc="What evolves: 'full' hydrodynamics, or 'energy_only': particles held "
                        "at rest, no hydro forces, u changed by conduction alone (needs "
                        "&conduction enabled).")


@dataclass(frozen=True, kw_only=True)
class DomainConfig:
    """The simulation box."""
    ndim: int = param(3, doc="Number of spatial dimensions.", choices=(2, 3))
    box_lo: tuple[float, float, float] = param((-0.5, -0.5, -0.5), units="code length",
        doc="Lower corner of the box (the third value is ignored in 2D).", per_dim=True)
    box_hi: tuple[float, float, float] = param((0.5, 0.5, 0.5), units="code length",
        doc="Upper corner of the box; must exceed box_lo in every dimension.", per_dim=True)
    periodic: tuple[bool, bool, bool] = param((True, True, True), per_dim=True,
                                              doc="Whether each axis is periodic.")

    def cross_check(self) -> list[tuple[str, str]]:
        """Problems involving several keys, as (key, message); only the first ndim axes count."""
        bad = [i for i in range(self.ndim) if not self.box_hi[i] > self.box_lo[i]]
        return [("box_hi", "must exceed box_lo in every dimension: " + "; ".join(
            f"box_hi({i + 1}) = {self.box_hi[i]!r} <= box_lo({i + 1}) = {self.box_lo[i]!r}"
            for i in bad))] if bad else []


#: &sph preset values; the first is the default
PRESETS = ("continuity_ve", "paper")

#: the keys 'continuity_ve' sets with scheme = 'iad0' (each only if the namelist leaves it out)
CONTINUITY_VE = dict(density="continuity", volume="generalised", volume_weights="crossed",
                     continuity_diffusion=0.5, continuity_relaxation=50.0)

_PRESET_NOTES = {
    "density": "`'continuity'` with scheme `'iad0'` in a run that moves its particles (preset "
               "`'continuity_ve'`), else `'summation'`",
    "volume": "`'generalised'` where the preset gives `'continuity'`, else `'standard'`",
    "volume_weights": "`'crossed'` where the preset gives `'continuity'` and the volumes are "
                      "generalised, else `'atwood'`",
    "continuity_diffusion": "`0.5` where the preset's or the namelist's density is "
                            "`'continuity'` with scheme `'iad0'` (preset `'continuity_ve'`), else `0.0`",
    "continuity_relaxation": "`50.0` where the preset's or the namelist's density is "
                             "`'continuity'` with scheme `'iad0'` (preset `'continuity_ve'`), else `0.0`",
}


def preset_values(preset: str, scheme: str, density: str | None = None,
                  volume: str | None = None, moving: bool = True) -> dict[str, Any]:
    """The keys ``preset`` sets for ``scheme`` (``density``, ``volume``: the namelist's own, if
    it gives them), as {key: value}; the keys it does not set keep their field defaults (the
    paper's: summation density, standard volumes, no diffusion or relaxation).

    'continuity_ve' with 'iad0': the integrated density with generalised volumes, its diffusion
    and relaxation; if the namelist chooses density = 'continuity' with standard volumes, the
    diffusion and relaxation still come with it; density = 'summation' gives the paper's iad0.
    Every other scheme (and preset 'paper') keeps the summation density and standard volumes,
    and so does a run that holds its particles (``moving`` False: &run evolve = 'energy_only',
    where no density is integrated and the paper's iad0 measures better: docs "Thermal
    wave").
    """
    if preset not in PRESETS:
        return {}  # the key's own check reports it
    if (preset == "paper" or scheme != "iad0" or not moving
            or (density or "continuity") != "continuity"):
        return {}
    out = dict(CONTINUITY_VE)
    if (volume or "generalised") != "generalised":
        del out["volume_weights"]  # standard volumes: the weights are unused
    return out


@dataclass(frozen=True, kw_only=True)
class SphConfig:
    """Kernel, gradient scheme and smoothing-length solve.

    ``preset`` fills the density and volume keys a namelist leaves out (:func:`preset_values`);
    built directly, the dataclass takes its field defaults (the paper's forms) whatever
    ``preset`` says: use :meth:`from_keys` to apply it from Python.
    """
    kernel: str = param("sinc", choices=("sinc", "m4"),
                        doc="Smoothing kernel: 'sinc' (sinc^n family) or 'm4' (cubic B-spline).")
    kernel_index: float = param(5.0, doc="Index n of the sinc kernel (unused by 'm4').", min=2,
                                max=12)
    nb: float = param(100.0, doc="Target number of neighbours, which sets h.", min=4,
                      min_exclusive=True, max=1000)
    scheme: str = param("iad0", choices=("std", "iad0", "iad0_vector", "hybrid"),
                        doc="Gradient scheme: 'std' (kernel gradients), 'iad0' (integral "
                        "approach), 'iad0_vector' (IAD0, vector form) or 'hybrid'.")
    preset: str = param("continuity_ve", choices=PRESETS,
        doc="Defaults of the density and volume keys that the namelist leaves out (a key it "
        "sets always wins). 'continuity_ve' (the default): with scheme = 'iad0', density = "
        "'continuity', volume = 'generalised' (X = V^0.7 of the integrated rho), volume_weights "
        "= 'crossed', continuity_diffusion = 0.5, continuity_relaxation = 50: the variant that "
        "measures best over Sedov, the stars and the thermal wave (docs \"Presets: which to use, and "
        "the default\"); the other schemes, and a run that holds its particles (&run evolve = "
        "'energy_only'), keep the summation density and standard volumes, and density = "
        "'summation' keeps the paper's iad0. 'paper': the summation density and "
        "standard volumes for every scheme, so that scheme = 'iad0' is the paper's IAD0 "
        "(Garcia-Senz et al. 2012).")
    beta0: float = param(0.9, doc="Parameter of the 'hybrid' scheme (unused by the others).", min=0)
    iad_cond_min: float = param(1e-3, min=0, min_exclusive=True, max=1, max_exclusive=True,
        doc="Smallest eigenvalue of the normalised IAD matrix tau below which a particle falls "
        "back to the vector scheme.")
    h_tol: float = param(1e-5, doc="Relative tolerance of the Newton-Raphson solve for h.", min=0,
                         min_exclusive=True, max=0.1)
    ntab: int = param(20000, doc="Number of points of the kernel table.", min=1000, max=1000000)
    h_max: float = param(0.0, min=0, units="code length",
        doc="Largest smoothing length (0: the largest side of the box on an open box); a "
        "particle with too few neighbours even there keeps h = h_max and is counted "
        "(diagnostics.csv h_max_hits). Periodic boxes are also bound by 2h < L/2.")
    omega_min: float = param(0.2, min=0, min_exclusive=True, max=1,
        doc="Floor of the grad-h term Omega (it divides the pressure force): an isolated "
        "particle or a tiny group has Omega near 0; counted in omega_min_hits.")
    iad_min_neigh: int = param(8, min=1,
        doc="Fewest particles (itself and its neighbours r < 2 max(h_a, h_b), the list the "
        "tensor is summed over) with which a particle uses the IAD tensor; with fewer it falls "
        "back to the vector scheme (counted in iad_fallback and iad_min_neigh_hits).")
    nb_ceiling: float = param(2.0, min=0, max=10,
        doc="Neighbour-count ceiling: a particle whose solved h holds more than nb_ceiling*nb "
        "particles (itself included) within 2h gets the h that holds that many (2 h midway to "
        "the next particle; Omega = 1 there), so no neighbour count runs away (a blast's "
        "hollow centre, a kernel reaching into a dense shell). 0: none. Must exceed 1.")
    continuity_h: str = param("auto", choices=("auto", "count", "density"),
        doc="With density = 'continuity', where h comes from: 'count', the summation solve of "
        "every other density (h_a = eta (m_a/rho_sum)^(1/d) with the kernel sum, bounded by "
        "nb_ceiling; the integrated rho is kept for the equations); 'density', h = eta "
        "(m/rho)^(1/d) of the integrated rho (no solve; neighbour counts unbounded where rho "
        "no longer follows the particles, 1,437 at a Sedov blast's centre); 'auto': 'density' "
        "with self-gravity's softening correction (its continuity form, the energy's exact "
        "closure, assumes h follows rho), else 'count'.")
    nb_floor: float = param(0.0, min=0, max=1,
        doc="Neighbour-count floor, a fraction of nb (0: none, the default): a particle whose "
        "solved h leaves fewer than nb_floor*nb particles (itself included) within 2h, as "
        "close clumps of a random or disordered set do with a peaked kernel, gets the smallest "
        "h that holds that many (Omega = 1 there: h no longer follows from rho; its time step "
        "uses eta (m/rho)^(1/d)); counted in nb_floor_hits. 0.25 is the tested value.")
    density: str = param("summation", choices=("summation", "continuity"),
        doc="Density: 'summation' (rho = sum m W, h solved with it, the grad-h term Omega) or "
        "'continuity' (rho integrated in time with the scheme's own divergence, drho_a/dt = "
        "rho_a sum_b (m_b/rho_b) v_ab . G_a, the pressure terms paired as m_b (P_a G_a + P_b "
        "G_b)/(rho_a rho_b), so that du = (P/rho^2) drho: adiabatic; h = eta (m/rho)^(1/d), "
        "Omega = 1; the summation density starts it (set-up, relaxation) and is written as "
        "SummationDensities). Meant for scheme = 'iad0', whose divergence is linear-exact (std, "
        "iad0_vector and hybrid lose a blast with it), and for blasts, shocks and instabilities: "
        "alone it does not hold a star over many periods, with continuity_diffusion it holds the "
        "n = 3/2 one (docs \"Continuity density\"). With volume = 'generalised' (scheme 'iad0', "
        "crossed weights, X = V^p of the integrated rho or a particle constant) the pair form "
        "takes the weights X and the IAD tensor the rate's weights X_b V_a/X_a; on block steps (&timestep individual) each particle's ln rho has its own "
        "kick-drift-kick, as u.")
    continuity_diffusion: float = param(0.0, min=0, max=3,
        doc="Diffusion kappa of ell = ln(rho/rho_sum) with density = 'continuity' (0: none; the "
        "default preset gives iad0 0.5): d ln rho_a/dt gains (1/q_a) sum_b m_b q_ab Wbar/rhobar (kappa c_ab/hbar) "
        "(ell_b - ell_a), q = P/rho (q_ab, c_ab the pair's harmonic means), and du/dt q times it, so the entropy is kept exactly and "
        "the energy too (the pair terms of m q d ln rho cancel); it damps the particle-scale "
        "drift of the integrated rho from the kernel sum (at rate ~kappa c/h), which otherwise "
        "grows and takes a star apart, and leaves the smooth part (docs \"Continuity "
        "density\").")
    continuity_relaxation: float = param(0.0, min=0, max=1e6,
        doc="With density = 'continuity': pull the integrated rho back to the kernel sum at "
        "fixed u, d ln rho_a/dt -= ln(rho_a/rho_sum_a) c_a/(K h_a), K this key (in kernel "
        "sound-crossing times h/c; 0: off; the default preset gives iad0 50). The energy is unchanged (u is not); "
        "each particle's entropy moves by (1 - gamma) times the correction, which removes the "
        "slow smooth drift of rho from the kernel sum that the diffusion cannot (docs "
        "\"Continuity density\").")
    volume: str = param("standard", choices=("standard", "generalised"),
        doc="Volume elements: 'standard' (V = m/rho, rho = sum m W) or 'generalised' (V_a = X_a/k_a, "
        "k_a = sum_b X_b W_ab(h_a), rho_a = m_a/V_a: Cabezon et al. 2017, SPHYNX), used in the "
        "density and h, the IAD tensor and the momentum and energy equations of every scheme.")
    volume_estimator: str = param("volume_power", choices=("mass", "volume_power", "sph_volume_power",
                                                           "initial_volume_power"),
        doc="Estimator X of the 'generalised' volumes: 'mass' (X = m: standard SPH), "
        "'volume_power' (X = (m/rho)^p with the previous evaluation's rho; the first evaluation "
        "takes rho from a standard density pass; with density = 'continuity' the integrated rho "
        "of this evaluation), 'sph_volume_power' (X = (m/rho_sph)^p with "
        "rho_sph the standard summation density at this evaluation's positions, solved first: "
        "no memory of the last step, as SPH-EXA's m/rho0; one more density solve) or "
        "'initial_volume_power' (X = (m/rho_std)^p of the particle's first evaluation, then "
        "constant like its mass: the equations are those of a fixed Lagrangian, so with crossed "
        "weights and kernel gradients the entropy is conserved; a relaxed star's X follows the "
        "volumes through the relaxation, as 'volume_power', and is frozen at the relaxed state).")
    volume_exponent: float = param(0.7, min=0, max=1,
        doc="Exponent p of volume_estimator = 'volume_power', 'sph_volume_power' or "
        "'initial_volume_power' (0: X = 1; 1: X = the last volume, or the standard one).")
    volume_weights: str = param("atwood", choices=("atwood", "crossed", "uncrossed"),
        doc="Pair weights of the pressure terms with 'generalised' volumes: 'crossed' X_a X_b (the "
        "Lagrangian form), 'uncrossed' X_a^2 / X_b^2, or 'atwood': uncrossed where the pair's "
        "Atwood number abs(rho_a - rho_b)/(rho_a + rho_b) < atwood_min, crossed above atwood_max, a ramp between.")
    atwood_min: float = param(0.1, min=0, max=1,
        doc="Atwood number below which volume_weights = 'atwood' uses the uncrossed weights.")
    atwood_max: float = param(0.2, min=0, max=1,
        doc="Atwood number above which volume_weights = 'atwood' uses the crossed weights.")

    @classmethod
    def preset_defaults(cls, given: Mapping[str, Any], moving: bool = True) -> dict[str, Any]:
        """The values ``preset`` gives the keys absent from ``given`` (the namelist's keys);
        ``moving``: the run moves its particles (not &run evolve = 'energy_only')."""
        return {k: v for k, v in preset_values(
            given.get("preset", PRESETS[0]), given.get("scheme", "iad0"),
            given.get("density"), given.get("volume"), moving).items() if k not in given}

    @classmethod
    def from_keys(cls, moving: bool = True, **keys: Any) -> "SphConfig":
        """The group a namelist with these keys gives (the preset applied, then checked);
        ``moving``: as &run evolve = 'full' (False: 'energy_only')."""
        obj = cls(**keys, **cls.preset_defaults(keys, moving))
        for key, message in obj.cross_check():
            raise ValueError(f"&sph {key}: {message}")
        return obj

    @property
    def method_label(self) -> str:
        """The scheme with what sets its density and volumes apart, for file names and records:
        'iad0' (summation density, standard volumes), 'iad0_gv' (generalised volumes), 'iad0_cd'
        (integrated density), 'iad0_cve' (both: the default preset's iad0)."""
        tag = {("summation", "standard"): "", ("summation", "generalised"): "_gv",
               ("continuity", "standard"): "_cd", ("continuity", "generalised"): "_cve"}
        return self.scheme + tag[(self.density, self.volume)]

    @classmethod
    def preset_note(cls, name: str) -> str | None:
        """How ``preset`` sets key ``name``'s default, for the namelist reference (None: it does not)."""
        return _PRESET_NOTES.get(name)

    def cross_check(self) -> list[tuple[str, str]]:
        if 0 < self.nb_ceiling <= 1:
            return [("nb_ceiling", f"must exceed 1 (or be 0: no ceiling): {self.nb_ceiling!r} "
                     "would hold fewer neighbours than nb itself")]
        if self.nb_floor > 0 and self.nb_ceiling > 0 and self.nb_floor >= self.nb_ceiling:
            return [("nb_floor", f"must be below nb_ceiling ({self.nb_ceiling!r})")]
        if self.volume_weights == "atwood" and not self.atwood_max > self.atwood_min:
            return [("atwood_max", f"must exceed atwood_min ({self.atwood_min!r}) when "
                     "volume_weights = 'atwood'")]
        if self.continuity_relaxation > 0 and self.density != "continuity":
            return [("continuity_relaxation", "pulls an integrated rho to the kernel sum: set "
                     "density = 'continuity' (or continuity_relaxation = 0)")]
        if self.continuity_diffusion > 0 and self.density != "continuity":
            return [("continuity_diffusion", "diffuses ln(rho/rho_sum) of an integrated density: "
                     "set density = 'continuity' (or continuity_diffusion = 0)")]
        if self.density == "continuity" and self.volume != "standard":
            if self.volume_estimator == "sph_volume_power":
                return [("volume_estimator", "with density = 'continuity' X cannot follow a "
                         "summation density: use 'volume_power' (X = V^p of the integrated rho), "
                         "'initial_volume_power' or 'mass' (or volume = 'standard')")]
            if self.volume_weights != "crossed":
                return [("volume_weights", "with density = 'continuity' and generalised volumes "
                         "use 'crossed' (the Lagrangian pair weights)")]
            if self.scheme != "iad0":
                return [("scheme", "density = 'continuity' with generalised volumes needs the "
                         "tensor scheme 'iad0' (its normalisation makes the X-weighted divergence "
                         "linear-exact)")]
        return []


@dataclass(frozen=True, kw_only=True)
class ViscosityConfig:
    """Artificial viscosity."""
    alpha: float = param(1.0, doc="Linear artificial-viscosity coefficient (the same for every "
                         "particle; unused with switch = 'cullen_dehnen').", min=0)
    beta: float = param(2.0, doc="Quadratic artificial-viscosity coefficient.", min=0)
    switch: str = param("none", choices=("none", "cullen_dehnen"),
                        doc="Per-particle alpha: 'none' (alpha everywhere) or 'cullen_dehnen' "
                        "(Cullen & Dehnen 2010: alpha_a jumps to alpha_loc = alpha_max 4h^2 A / "
                        "(v_sig^2 + 4h^2 A), A = xi max(-d(div v)/dt, 0), when the flow starts to "
                        "compress, and decays to max(alpha_loc, alpha_min) on tau = h / (decay "
                        "v_sig) elsewhere; xi = (div v)_-^2 / ((div v)_-^2 + (curl v)^2) limits "
                        "it in shear; pairs use the mean of their two alphas).")
    alpha_min: float = param(0.05, min=0,
                             doc="Smallest alpha of switch = 'cullen_dehnen' (the value particles "
                             "start with and decay to away from shocks).")
    alpha_max: float = param(1.0, min=0, min_exclusive=True,
                             doc="Largest alpha of switch = 'cullen_dehnen' (reached in strong "
                             "compression).")
    decay: float = param(0.1, min=0, min_exclusive=True, max=1,
                         doc="Decay constant l of switch = 'cullen_dehnen': alpha relaxes to "
                         "its local value on tau = h / (l v_sig), i.e. within 1/l signal-crossing "
                         "times of a smoothing length (Phantom: 0.1, with c_s for v_sig; Cullen & "
                         "Dehnen's tau = h_CD / (2 l v_sig) with l = 0.05 and their h_CD = 2 h is "
                         "0.05 here).")
    beta_scaling: bool = param(False,
                               doc="With switch = 'cullen_dehnen': scale beta with the pair's "
                               "alpha (beta_ab = beta alpha_ab, as Cullen & Dehnen) instead of a "
                               "constant beta (Phantom).")
    direction: str = param("gradient", choices=("gradient", "radial"),
                           doc="Direction of the viscous pair force: 'gradient', along the "
                           "scheme's mean pair gradient Gbar (eqs. 8-9; with the IAD gradients "
                           "v_ab.Gbar can have the other sign than v_ab.r_ab, so a particle's "
                           "viscous heating can be negative); 'radial', along r_ab with Gbar's "
                           "radial component (r_ab.Gbar / r_ab^2) r_ab: a central force whose "
                           "heating is >= 0 for every pair and particle, energy and momentum "
                           "conserved as before (identical to 'gradient' for 'std' up to "
                           "round-off).")

    def cross_check(self) -> list[tuple[str, str]]:
        if self.switch != "none" and self.alpha_min > self.alpha_max:
            return [("alpha_min", f"must not exceed alpha_max = {self.alpha_max!r}")]
        return []


@dataclass(frozen=True, kw_only=True)
class EosConfig:
    """Equation of state."""
    kind: str = param("ideal", choices=("ideal", "polytrope", "table"),
                      doc="Equation of state: 'ideal' gas, P = (gamma - 1) rho u (u evolves); "
                      "'polytrope', P = K rho^gamma with K = k_polytrope (barotropic: u = P/((gamma - 1) rho) follows "
                      "rho, and viscous heating is not kept); 'table', a stellarcollapse.org "
                      "HDF5 table (key table; cgs units; per-particle Ye and T).")
    gamma: float = param(5.0 / 3.0, doc="Adiabatic index (unused by 'table').", min=1,
                         min_exclusive=True)
    k_polytrope: float = param(0.0, doc="Polytropic constant K of kind = 'polytrope' (unused by 'ideal').",
                     units="P / rho^gamma", min=0)
    table: str = param("", is_path=True,
                       doc="The EOS table of kind = 'table': an HDF5 file in the "
                       "stellarcollapse.org format (LS220, SFHo, ...), checked before the run.")
    ye_init: float = param(0.5, min=0, max=1,
                           doc="Electron fraction Ye given to every particle at set-up "
                           "(kind = 'table'; a restart reads Ye from the snapshot).")
    clamp_max_fraction: float = param(0.05, min=0, max=1,
        doc="kind = 'table': the run stops (the last good state written) when more than this "
        "fraction of the particles is clamped to the table's edge in rho, T or Ye in one "
        "evaluation (1: never); any clamping prints a warning line with the count and the worst "
        "excursion when it starts and each time the count doubles.")

    def cross_check(self) -> list[tuple[str, str]]:
        if self.kind == "polytrope" and not self.k_polytrope > 0:
            return [("k_polytrope", "must be > 0 when kind = 'polytrope' (the pressure is K rho^gamma)")]
        if self.kind == "table" and not self.table:
            return [("table", "must name the table file when kind = 'table'")]
        return []


@dataclass(frozen=True, kw_only=True)
class TimestepConfig:
    """Time-step criteria (the step is the smallest of them)."""
    courant: float = param(0.3, doc="Courant factor of the signal-velocity criterion.", min=0,
                           min_exclusive=True, max=1)
    force: float = param(0.25, doc="Safety factor of the acceleration criterion.", min=0,
                         min_exclusive=True, max=1)
    energy: float = param(0.3, doc="Safety factor of the internal-energy criterion.", min=0,
                          min_exclusive=True, max=1)
    dt_max: float = param(0.0, doc="Largest step allowed (0: no maximum).", units=_T, min=0)
    individual: bool = param(False, doc="Individual (block) time steps: each particle on a "
                             "power-of-two fraction of the block (at most dt_max, up to the next "
                             "output time), kick-drift-kick per bin, the Saitoh & Makino (2009) "
                             "limiter; only the active particles are evaluated. Hydro alone: a run "
                             "with gravity, conduction or a barotropic EOS uses global steps.")
    signal: str = param("particle", choices=("pair", "particle"),
                        doc="Signal velocity of the Courant criterion: 'pair', dt = C h / "
                            "(max(alpha, 1) v_sig) with v_sig the largest over the particle's "
                            "pairs of max(c_a, c_b) - beta min(v_ab . r_ab / r_ab, 0) (Monaghan "
                            "1997, as Phantom); 'particle', the former dt = C h / (c + 1.2 "
                            "(alpha c + beta mu_max)) (Monaghan 1992).")
    limiter: float = param(2.0, min=1, max=8,
        doc="Individual time steps, the limiter gathered: a particle's step limit is at most this "
        "factor times the smallest limit among its neighbours (2: a neighbour at most one level "
        "coarser, as Phantom's; the scattered limiter wakes a particle more than two levels "
        "coarser than an active neighbour).")
    limiter_dlnrho: float = param(0.05, min=0, max=1,
        doc="Individual time steps: where either particle of a pair would change its density by "
        "more than this fraction over its step (abs(d ln rho/dt) dt_limit), the pair's factor is 1 "
        "instead of limiter: the two take the same level (0: never). The young blast's energy "
        "error is made by such pairs on neighbouring levels (docs \"Performance\": \"Time to solution against Phantom and SWIFT\").")
    halo: str = param("auto", choices=("auto", "predicted", "solved"),
        doc="Individual time steps, the inactive neighbours an active particle reads: "
        "'predicted' (h, rho and the IAD coefficients drifted with the particle's last drho/dt, "
        "v and u predicted: Phantom's and GADGET's practice), 'solved' (lists, h, rho, Omega "
        "and IAD coefficients solved afresh at the current positions each substep, the former "
        "way: about twice the geometry's cost) or 'auto': 'solved' where self-gravity's "
        "softening correction reads the neighbours' zeta, else 'predicted'.")
    energy_error_max: float = param(0.05, min=0,
        doc="Stability guard: a step after which the energy budget no longer closes, abs(E - E0 "
        "- W) / (E_kin + E_int + abs(E_pot))_0 > energy_error_max (E0 at the run's start, W the "
        "external terms' work), is refused and the run stops as unstable (a time step too long "
        "for the flow), the state before it written as snapshot_last_good (0: no check). The "
        "shipped scenes stay below 2e-3.")


@dataclass(frozen=True, kw_only=True)
class ConductionConfig:
    """Thermal conduction (the paper's eqs. 24-25), off unless a scene asks for it."""
    enabled: bool = param(False, doc="Whether heat is conducted: du_a/dt += sum_b m_b/(rho_a "
                          "rho_b) (kappa_a + kappa_b)(T_a - T_b) r_ab.G_ab/r_ab^2, G_ab the "
                          "&sph scheme's gradient.")
    kappa: float = param(0.0, doc="Thermal conductivity kappa (uniform).",
                         units="erg s^-1 cm^-1 K^-1", min=0)
    c_v: float = param(1.0, doc="Specific heat capacity; the temperature is T = u / c_v.",
                       units="erg g^-1 K^-1", min=0, min_exclusive=True)
    courant: float = param(0.08, doc="Safety factor C of the diffusion step dt = C rho c_v h^2 / "
                           "kappa (measured stability limit: about 0.16).", min=0,
                           min_exclusive=True, max=0.15)

    def cross_check(self) -> list[tuple[str, str]]:
        if self.enabled and self.kappa <= 0:
            return [("kappa", "must be > 0 when enabled = .true. (kappa = 0 conducts nothing)")]
        return []


@dataclass(frozen=True, kw_only=True)
class GravityConfig:
    """Self-gravity by a Barnes-Hut octree (fortran/gravity/), off unless a scene asks."""
    enabled: bool = param(False, doc="Whether the particles attract each other (open boxes only: "
                          "there are no periodic images of gravity).")
    gconst: float = param(6.674e-8, doc="Gravitational constant G.", units="cm^3 g^-1 s^-2", min=0,
                     min_exclusive=True)
    theta: float = param(0.5, doc="Opening angle of the tree walk (smaller: more accurate, "
                         "slower).", min=0, min_exclusive=True, max=1.5)
    quadrupole: bool = param(True, doc="Whether tree nodes carry quadrupole moments (else "
                             "monopoles only).")
    correction: bool = param(True, doc="Whether to add the Price & Monaghan (2007) term that "
                             "makes the h-adaptive softening conservative (with &sph density = "
                             "'continuity', where h follows the integrated rho, its exact "
                             "counterpart: a continuity pair form with P_g = rho^2 (G/2) zeta).")
    tree: str = param("octree", choices=("octree", "shared"),
                      doc="Which tree the gravity walk uses: 'octree' (built for gravity each "
                      "step) or 'shared' (the step's neighbour k-d tree, no second build; more "
                      "accurate at equal theta, faster on the 2e4 polytrope, ~10% slower on a "
                      "Plummer sphere at theta = 0.7: see fortran/gravity/NOTES.md).")


@dataclass(frozen=True, kw_only=True)
class OutputConfig:
    """Snapshots, plots and progress output."""
    dir: str = param("", doc="Output directory (empty: output/<scene>).")
    dt_snap: float = param(0.0, doc="Time between snapshots (0: t_end/10).", units=_T, min=0)
    prefix: str = param("snapshot", doc="File-name prefix of the snapshots.")
    plots: bool = param(True, doc="Whether to make plots.")
    progress_every: int = param(10, doc="Print a progress line every this many steps.", min=1)


#: The groups every run has, in the order they are written.
CORE_GROUPS: Mapping[str, type] = {
    "run": RunConfig, "domain": DomainConfig, "sph": SphConfig, "viscosity": ViscosityConfig,
    "eos": EosConfig, "timestep": TimestepConfig, "output": OutputConfig,
    "conduction": ConductionConfig, "gravity": GravityConfig}


@dataclass(frozen=True)
class Config:
    """A validated run configuration; ``path`` and ``text`` (where it came from) aren't compared."""
    run: RunConfig
    domain: DomainConfig
    sph: SphConfig
    viscosity: ViscosityConfig
    eos: EosConfig
    timestep: TimestepConfig
    output: OutputConfig
    conduction: ConductionConfig
    gravity: GravityConfig
    scene: Any  # the params dataclass registered for run.scene
    path: str = field(default="<string>", compare=False)
    text: str = field(default="", compare=False, repr=False)  # as read, before any overrides

    @property
    def output_dir(self) -> Path:
        """The output directory (relative ones are relative to the working directory)."""
        return Path(self.output.dir) if self.output.dir else Path("output") / self.run.scene

    @property
    def dt_snap(self) -> float:
        """Time between snapshots, with 0 resolved to t_end/10."""
        return self.output.dt_snap if self.output.dt_snap > 0 else self.run.t_end / 10

    def groups(self) -> dict[str, Any]:
        """Group name -> its dataclass instance, the scene group last."""
        return {**{g: getattr(self, g) for g in CORE_GROUPS}, self.run.scene: self.scene}
