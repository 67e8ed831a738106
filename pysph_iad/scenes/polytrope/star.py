"""A self-gravitating polytrope in equilibrium (the paper's section 3.2, Table 2, Figs. 7-9).

Set-up: a Lane-Emden star of index n, mass M and radius R (:mod:`pysph_iad.reference.lane_emden`,
with the run's G), N equal-mass particles placed by its density profile (random radial
sampling as in the paper, or a stretched lattice; :mod:`pysph_iad.scenes.ics.stellar_setup`), each given
the model's u = P/((gamma - 1) rho) at its radius, then relaxed non-radially
(:func:`pysph_iad.scenes.ics.relaxation.relax` with the run's own SPH scheme and gravity: the particles
move only on their spheres, damped, until the rms tangential force falls below relax_tol of
the pressure-force scale). The relaxed star is written to ``relaxed_star.hdf5`` in the output
folder; ``&polytrope relaxed_star = '<that file>'`` starts a later run (or another scene)
from it without placing and relaxing again. The free evolution then starts from rest.

Measurement (``monitor`` every step, ``measure``/``report`` at the end), like for like:

* central density: the mean SPH density of the ``n_centre`` particles nearest the centre of
  mass, against the model's mean density over the same innermost mass (the particles' mass
  coordinates (i - 1/2)/N, i = 1..n_centre) -- so the averaging itself adds no bias;
* surface radius: the mean distance from the centre of mass of the outermost
  ``surface_fraction`` of the particles, against the model's mean radius over the same
  outermost mass coordinates;
* E_kin/E_int, and |E - E_0|/|E_0| with E = E_kin + E_int + E_pot and E_0 that of the first
  evaluation of the free evolution (the run's diagnostics.csv).
"""
from __future__ import annotations

import functools
import json
import math
from pathlib import Path

import numpy as np

from pysph_iad.config.schema import Config
from pysph_iad.core.errors import ConfigError
from pysph_iad.core.fields import field_spec
from pysph_iad.core.state import ParticleState
from pysph_iad.io.diagnostics import conserved, read_diagnostics, read_series
from pysph_iad.io.snapshot import read_snapshot, write_snapshot
from pysph_iad.reference.lane_emden import MSUN_CGS, Polytrope
from pysph_iad.scenes.base import ExactSolution, Picture
from pysph_iad.scenes.ics.relaxation import relax
from pysph_iad.scenes.ics.stellar_setup import random_sampling, stretched_grid, to_state

RELAXED_NAME = "relaxed_star.hdf5"


def model(cfg: Config) -> Polytrope:
    p = cfg.scene
    return Polytrope(p.index, p.mass * MSUN_CGS, p.radius, G=cfg.gravity.gconst)


def centre_of_mass(state: ParticleState) -> np.ndarray:
    return (state.mass[:, None] * state.pos).sum(axis=0) / state.mass.sum()


# ------------------------------------------------------------------ set-up
def place(cfg: Config, star: Polytrope) -> ParticleState:
    """The unrelaxed particles, at rest, with the model's u at their radii."""
    p = cfg.scene
    if p.placement == "random":
        s = random_sampling(star, p.particles, seed=p.seed, nb=cfg.sph.nb)
    else:
        s = stretched_grid(star, p.particles, nb=cfg.sph.nb, rotation_seed=p.seed)
    u = star.specific_internal_energy(s.r, cfg.eos.gamma)
    state = to_state(s, u)
    state.ids = state.ids + 1
    return state


def _step_accelerations(step):
    """accelerations(state) for :func:`relax`: the step puts the particles in tree order, so
    it works on a copy and the results are mapped back by particle id (ids 1..N).

    With ``volume_estimator = 'initial_volume_power'`` X is a particle constant of the free
    evolution, set when it starts: through the relaxation it follows the volumes as
    ``volume_power`` does (``volume_x`` cleared before each evaluation, so the step takes
    X = V^p from the last evaluation's volumes, or from the standard pass at the first), and
    the relaxed star keeps the X of its last evaluation (``volume_x``, in relaxed_star.hdf5
    too): the free evolution starts in the relaxed equilibrium, not with the random
    placement's X."""
    follow = step.volume is not None and step.volume.estimator == "initial_volume_power"

    def acc(st: ParticleState) -> np.ndarray:
        tmp = st.copy()
        if follow and tmp.has("volume_x"):
            tmp.volume_x[:] = 0.0
        step.compute(tmp)
        where = tmp.ids - 1
        out = np.empty_like(tmp.acc)
        out[where] = tmp.acc
        st.ensure_fields(tmp.field_names)   # the step's own fields (generalised volumes: volume)
        for name in tmp.field_names:   # what the evaluation computed (but the rates: returned)
            if field_spec(name).role in ("restart", "derived") and name not in ("acc", "dudt"):
                st.ensure_fields((name,))      # a term's own (the viscosity switch's sources)
                getattr(st, name)[where] = getattr(tmp, name)
        return out
    return acc


def _entropy(cfg: Config, star: Polytrope, r: np.ndarray) -> np.ndarray:
    """A = P/rho^gamma of the model at radii r (the adiabat each particle keeps); theta is
    floored at 1e-3 so that gamma != 1 + 1/n stays finite at the surface."""
    th = np.maximum(star.theta(r), 1e-3)
    return star.p_c / star.rho_c**cfg.eos.gamma * th ** (star.n + 1.0 - star.n * cfg.eos.gamma)


def relax_star(cfg: Config, state: ParticleState, log=print) -> tuple[ParticleState, dict]:
    """Damped relaxation with the run's SPH scheme and gravity; returns the relaxed star and
    what the relaxation did (for the snapshot's metadata).

    'tangential' (the paper's): particles move on their spheres only, u held (the radii, the
    mass profile and the model's u(r) are kept exactly). 'free': every component moves,
    damped on half a dynamical time, each particle's u following its model adiabat,
    u = A rho^(gamma-1)/(gamma-1) with the SPH density, so that the star settles into the
    equilibrium of the discretised equations. 'tangential_free': the one, then the other."""
    from pysph_iad.timestepping.step import Step

    p = cfg.scene
    star = model(cfg)
    forces = _step_accelerations(Step.from_config(cfg))
    info: dict[str, object] = {}
    st = state
    gam = cfg.eos.gamma
    stages = {"tangential": ("tangential",), "free": ("free",),
              "tangential_free": ("tangential", "free")}[p.relax]
    for stage in stages:
        kw: dict = {}
        if stage == "free":
            a_ent = _entropy(cfg, star, np.linalg.norm(st.pos - centre_of_mass(st), axis=1))

            def on_adiabat(s: ParticleState, a_ent=a_ent) -> None:
                s.u = a_ent * s.rho ** (gam - 1.0) / (gam - 1.0)

            t_dyn = math.sqrt(star.radius**3 / (star.G * star.mass))
            kw = {"after_step": on_adiabat, "damping_time": 0.5 * t_dyn}
        tol = p.relax_tol if stage == "tangential" else p.relax_free_tol
        res = relax(st, forces, mode=stage, centre=centre_of_mass(st), tol=tol,
                    max_steps=p.relax_max_steps, courant=cfg.timestep.courant, **kw)
        how = "reached" if res.converged else "did NOT reach"
        what = "rms tangential force" if stage == "tangential" else "rms force"
        log(f"polytrope: {stage} relaxation {how} its tolerance {tol:g} in {res.steps} "
            f"steps ({what} / pressure scale {res.history[0]:.3g} -> {res.residual:.3g})")
        tag = "" if stage == "tangential" else "Free"
        info |= {f"Relax{tag}Steps": int(res.steps), f"Relax{tag}Converged": bool(res.converged),
                 f"Relax{tag}ResidualStart": float(res.history[0]),
                 f"Relax{tag}Residual": float(res.residual)}
        st = res.state
        st.vel[:] = 0.0
    st.acc[:] = 0.0
    st.forces_valid = False
    st.time, st.step, st.dt = 0.0, 0, 0.0
    return st, info


def star_meta(cfg: Config) -> dict[str, object]:
    p = cfg.scene
    return {"PolytropeIndex": float(p.index), "StarMass_Msun": float(p.mass),
            "StarRadius_cm": float(p.radius), "Gamma": float(cfg.eos.gamma),
            "RelaxedWith": cfg.sph.method_label}


def load_relaxed(cfg: Config) -> ParticleState:
    """The star of a relaxed_star snapshot, checked against the namelist's star."""
    p = cfg.scene
    state, meta = read_snapshot(p.relaxed_star)
    path = str(cfg.path or "<namelist>")
    got = meta.meta
    # gamma too: the star's u were set (and relaxed) for its gamma
    for key, want in (("PolytropeIndex", p.index), ("StarMass_Msun", p.mass),
                      ("StarRadius_cm", p.radius), ("Gamma", cfg.eos.gamma)):
        have = got.get(key)
        if have is None or abs(float(have) - want) > 1e-9 * abs(want):
            raise ConfigError(path, "polytrope", "relaxed_star",
                              f"{p.relaxed_star} holds a star with {key} = {have!r}, not {want!r}")
    state.vel[:] = 0.0
    state.time, state.step, state.dt, state.forces_valid = 0.0, 0, 0.0, False
    return state


def setup(cfg: Config, outdir: Path | None = None) -> ParticleState:
    """The star at rest; a new one is also written to ``outdir``/relaxed_star.hdf5 (default:
    the namelist's output folder)."""
    from pysph_iad.scenes.polytrope import SCENE
    SCENE.check(cfg)  # (done by the loader already for a config read from a namelist)
    if cfg.scene.relaxed_star:
        return load_relaxed(cfg)
    star = model(cfg)
    state = place(cfg, star)
    info: dict[str, object] = {"RelaxSteps": 0}
    if cfg.scene.relax != "none":
        state, info = relax_star(cfg, state)
    out = Path(outdir) if outdir is not None else cfg.output_dir
    out.mkdir(parents=True, exist_ok=True)
    d = cfg.domain
    write_snapshot(out / RELAXED_NAME, state, ndim=3, box_lo=d.box_lo, box_hi=d.box_hi,
                   periodic=d.periodic, namelist_text=cfg.text or "", meta=star_meta(cfg) | info)
    return state


def exact(cfg: Config, t: float = 0.0) -> ExactSolution:
    """The Lane-Emden model the star should stay: rho(r), P(r) of the model with the run's u
    = P/((gamma - 1) rho), at rest; the model radius marked."""
    star = model(cfg)
    gam = cfg.eos.gamma

    def profiles(r: np.ndarray) -> dict[str, np.ndarray]:
        rho = star.density(r)
        u = star.specific_internal_energy(r, gam)
        return {"density": rho, "radial velocity": np.zeros_like(rho),
                "pressure": (gam - 1.0) * rho * u, "specific internal energy": u}

    return ExactSolution(f"Lane-Emden model n = {cfg.scene.index:g}", profiles,
                         radius=float(star.radius), marks=(("model R", float(star.radius)),))


# ------------------------------------------------------------------ measurement
@functools.lru_cache(maxsize=64)
def _model_references(index: float, mass: float, radius: float, G: float, n_centre: int,
                      surface_fraction: float, n: int) -> tuple[float, float, int, int]:
    """Model mean density over the innermost n_centre mass coordinates and mean radius over
    the outermost surface_fraction ones: (rho_ref, r_ref, k_centre, k_surface)."""
    star = Polytrope(index, mass * MSUN_CGS, radius, G=G)
    k_c = min(n_centre, n)
    k_s = max(1, int(round(surface_fraction * n)))
    q_c = (np.arange(k_c) + 0.5) / n
    q_s = (np.arange(n - k_s, n) + 0.5) / n
    rho_ref = float(np.mean(star.density(star.radius_of_mass(q_c * star.mass))))
    r_ref = float(np.mean(star.radius_of_mass(q_s * star.mass)))
    return rho_ref, r_ref, k_c, k_s


def references(cfg: Config, n: int) -> tuple[float, float, int, int]:
    p = cfg.scene
    return _model_references(p.index, p.mass, p.radius, cfg.gravity.gconst, p.n_centre,
                             p.surface_fraction, n)


def monitor(cfg: Config, state: ParticleState) -> dict[str, float]:
    rho_ref, r_ref, k_c, k_s = references(cfg, state.n)
    r = np.linalg.norm(state.pos - centre_of_mass(state), axis=1)
    inner = np.argpartition(r, k_c - 1)[:k_c]
    outer = np.argpartition(r, state.n - k_s)[state.n - k_s:]
    return {"rho_c": float(np.mean(state.rho[inner])), "rho_c_model": rho_ref,
            "r_s": float(np.mean(r[outer])), "r_s_model": r_ref}


def measure(cfg: Config, state: ParticleState, e0: float | None = None) -> dict[str, float]:
    """Table 2's columns for the state (``e0``: the total energy at the start)."""
    m = monitor(cfg, state)
    c = conserved(state)
    out = {"time": float(state.time), "n": state.n,
           "drho_c": m["rho_c"] / m["rho_c_model"] - 1.0,
           "dr_s": m["r_s"] / m["r_s_model"] - 1.0,
           "ekin_eint": c["e_kin"] / c["e_int"], "e_tot": c["e_tot"],
           "e_kin": c["e_kin"], "e_int": c["e_int"], "e_pot": c["e_pot"]}
    out.update(m)
    out["de_e0"] = abs(c["e_tot"] - e0) / abs(e0) if e0 else math.nan
    # linear-momentum drift, in units of M v_esc/sqrt(2) = M sqrt(G M / R) of the model
    mtot = float(state.mass.sum())
    v_scale = math.sqrt(cfg.gravity.gconst * mtot / cfg.scene.radius)
    out["momentum_drift"] = math.sqrt(c["px"] ** 2 + c["py"] ** 2 + c["pz"] ** 2) / (mtot * v_scale)
    return out


def report(cfg: Config, state: ParticleState, outdir: Path) -> dict[str, float]:
    """Written at the end of a run: Table 2's row (polytrope_report.json)."""
    diag = read_diagnostics(Path(outdir) / "diagnostics.csv")
    res: dict = measure(cfg, state, float(diag["e_tot"][0]))
    # the end values depend on the phase of the remaining oscillation: also the means over
    # the last tenth of the run
    series = read_series(Path(outdir) / "scene_diagnostics.csv")
    tail = series["time"] >= series["time"][0] + 0.9 * (state.time - series["time"][0])
    res["drho_c_tail"] = float(np.mean(series["rho_c"][tail] / series["rho_c_model"][tail]) - 1)
    res["dr_s_tail"] = float(np.mean(series["r_s"][tail] / series["r_s_model"][tail]) - 1)
    relaxed = Path(outdir) / RELAXED_NAME
    if relaxed.is_file() and not cfg.scene.relaxed_star:
        info = read_snapshot(relaxed)[1].meta
        res["relax_steps"] = int(info.get("RelaxSteps", 0))
        res["relax_residual"] = float(info.get("RelaxResidual", math.nan))
    res.update(scheme=cfg.sph.scheme, method=cfg.sph.method_label, relax=cfg.scene.relax, index=cfg.scene.index, mass=cfg.scene.mass,
               radius=cfg.scene.radius, rho_c_analytic=model(cfg).rho_c)
    (Path(outdir) / "polytrope_report.json").write_text(json.dumps(res, indent=2) + "\n")
    print(f"polytrope n = {cfg.scene.index:g} at t = {res['time']:.4g} s ({cfg.sph.method_label}, "
          f"N = {state.n}): drho_c/rho_c = {res['drho_c']:+.3g}, dR_s/R_s = {res['dr_s']:+.3g}, "
          f"E_kin/E_int = {res['ekin_eint']:.2g}, |dE|/E0 = {res['de_e0']:.2g}")
    return res


def pictures(cfg: Config, state: ParticleState, meta) -> list[Picture]:
    """The star's density slice through its centre of mass (the orbital-plane picture of a
    single star, cgs), with the model radius."""
    c = centre_of_mass(state) if state.n else None
    r = float(cfg.scene.radius)
    return [Picture("slice", "density", units="g cm$^{-3}$", centre=None if c is None else
                    tuple(float(x) for x in c), width=2.6 * r, length_unit=("cm", 1.0),
                    time_unit=("s", 1.0), circles=(("model R", r),))]
