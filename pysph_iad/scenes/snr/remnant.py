"""A supernova remnant: set-up, shock radii, Rayleigh-Taylor measures, Table 1 (the scene
object is :data:`pysph_iad.scenes.snr.SCENE`; the analytic model is :mod:`pysph_iad.scenes.snr.model`).

Set-up (cgs; the box centre c is the explosion centre):

* ejecta: the profile of eqs. 19-21 at t0 cut at R_ej, ``ejecta_particles`` equal masses
  M(<R_ej)/N placed by the mass profile (:mod:`pysph_iad.scenes.ics.stellar_setup`: random radii
  and directions, in mirror pairs x, -x so that the centre of mass is c exactly, or Herant's
  stretched lattice, symmetric too), u from ``t_ejecta``; the random set is relaxed
  tangentially at fixed radii under its own SPH pressure forces
  (:func:`pysph_iad.scenes.ics.relaxation.relax`, the run's scheme, no gravity). Then shifted by
  what round-off left of its centre of mass, and given v = (x - c)/t0 plus the perturbation
  of eq. 22, dv_r = delta (1 - exp(-(r/R_ej)^2)) cos(m theta) (theta the polar angle about z),
  less the perturbation's net momentum (zero for mirror pairs but for round-off, and for the
  rotated lattice): the total momentum is 0 to round-off;
* ambient medium: a bcc lattice filling the &domain box at rho_ambient (cells of side
  (2 m_AM/rho)^(1/3), m_AM = mass_ratio m_ej, rounded to whole cells per side: m_AM is then
  rho V / N_cells / 2 exactly), the points within R_ej (+ ambient_gap spacings) of c removed,
  at rest, u from
  ``t_ambient``. Origin 1 ejecta, 0 ambient (field ``origin``); ids 1..N_ej then ambient.

Measures (from radial profiles about c in bins of half the ambient spacing; each bin's mean SPH
density, mass-weighted ejecta fraction f and mean radial velocity):

* forward shock r_fs: the half-height of the density jump: scanning inward from the box's
  half-side to the first bin denser than 1.2 rho_ambient (it must be ambient-dominated,
  f < 1/2, else there is no forward shock yet) and on up the jump to its peak
  rho_pk, then the radius where the bin-mean density falls through (rho_ambient + rho_pk)/2
  outward of the peak (linear between bins; so it does not depend on how far a coarse run
  resolves the compression of 4);
* contact r_cd: scanning inward from r_fs, where f rises through 1/2;
* reverse shock r_rs: scanning outward from the centre over the ejecta's bins (>= 10
  particles), where their mean v_r falls below 0.9 of free expansion, r/(t0 + t);
* Rayleigh-Taylor growth: in the shell r_cd <= r <= r_fs, the amplitude of angular mode m
  (perturb_mode) of the ejecta mass fraction, |2 sum m_i o_i e^(i m theta_i)| / sum m_i (o_i
  the origin), and of the density contrast, |2 sum V_i (rho_i/rho_shell - 1) e^(i m theta_i)|
  / sum V_i (V = m/rho); ``rt_noise`` is the fraction's amplitude expected from random phases
  alone, 2 sqrt(sum m_i^2 o_i) / sum m_i;
* mixing-layer width: the radial extent of the run of adjacent bins about the contact
  (through the bin holding r_cd) where both f and 1 - f exceed mix_threshold (0 when the
  contact's bin and its neighbours are unmixed; a bin holds at least 3 particles);
* Table 1: |E - E0|/E0 (diagnostics.csv), |com - com0|/2.5 pc and |sum L_i| / sum_i (|L_x,i| +
  |L_y,i| + |L_z,i|) about c.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from pysph_iad.config.schema import Config
from pysph_iad.core.state import ParticleState
from pysph_iad.scenes.base import ExactSolution, Picture
from pysph_iad.scenes.snr.model import PC, YR, ambient_cell, ejecta_totals, internal_energy, sedov_radius

R_BAR = 2.5 * PC          # Table 1 normalises the centre-of-mass drift by 2.5 pc
FS_ONSET = 1.2            # forward shock: the jump starts where the density exceeds this x rho_AM
RS_FRACTION = 0.9         # reverse shock: ejecta v_r below this x free expansion
RS_MIN_COUNT = 10         # ... in bins of at least this many ejecta particles (the centre's few
                          # particles' mean v_r is noisy: with 3 it fell below 0.9 at 380 yr)
PAPER_TABLE1 = {          # model: (scheme, perturbation, |dE|/E0), at 698 yr
    "C1": ("iad0", "stretched", 6.5e-3), "C2": ("std", "stretched", 1.3e-2)}


def centre(cfg: Config) -> np.ndarray:
    return 0.5 * (np.array(cfg.domain.box_lo, dtype=float) + np.array(cfg.domain.box_hi, dtype=float))


# ------------------------------------------------------------------ set-up
def ejecta_profile(cfg: Config):
    """The ejecta's density at t0 against radius, cut at R_ej (a RadialProfile of that mass)."""
    from pysph_iad.scenes.ics.stellar_setup import RadialProfile
    p = cfg.scene
    tot = ejecta_totals(p.ejecta_mass, p.e51, p.t0, p.r_ej * PC)
    a, ve, t0 = tot["A"], tot["v_e"], p.t0
    return RadialProfile(lambda r: a * np.exp(-np.asarray(r) / (ve * t0)) / t0 ** 3, p.r_ej * PC,
                         mass=tot["mass"])


def bcc_lattice(lo: np.ndarray, hi: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """A body-centred cubic lattice filling [lo, hi) (whole cells of about ``cell`` per side,
    two points per cell, inversion-symmetric about the box centre): (points, cells per side)."""
    ext = hi - lo
    nc = np.maximum(1, np.round(ext / cell)).astype(int)
    axes = [(np.arange(nc[k]) + 0.25) * ext[k] / nc[k] for k in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    shift = 0.5 * ext / nc
    return lo + np.concatenate([grid, grid + shift]), nc


def place_ejecta(cfg: Config) -> ParticleState:
    """The ejecta particles about the origin, at rest (ids 1..N), before any relaxation."""
    from pysph_iad.scenes.ics.stellar_setup import (
        StarSetup,
        random_sampling,
        smoothing_lengths,
        stretched_grid,
        to_state,
    )
    p = cfg.scene
    prof = ejecta_profile(cfg)
    n = p.ejecta_particles
    if p.ejecta_placement == "random":
        # N/2 random radii and directions and their mirror images (odd N: one more at the
        # centre): the centre of mass is the centre exactly, so v = x/t0 carries no momentum
        # (and nor does the eq. 22 perturbation, even under theta -> pi - theta)
        half = random_sampling(prof, n // 2, seed=p.seed, nb=cfg.sph.nb)
        pos = np.concatenate([half.pos, -half.pos] + ([np.zeros((1, 3))] if n % 2 else []))
        r = np.linalg.norm(pos, axis=1)
        m = prof.mass / n
        s = StarSetup(pos=pos, mass=np.full(n, m), h=smoothing_lengths(prof, r, m, cfg.sph.nb), r=r)
    else:
        s = stretched_grid(prof, p.ejecta_particles, nb=cfg.sph.nb, rotation_seed=p.seed)
    st = to_state(s, internal_energy(p.t_ejecta, p.mu, cfg.eos.gamma))
    st.ids = st.ids + 1
    return st


def relax_ejecta(cfg: Config, ej: ParticleState, log=print) -> tuple[ParticleState, dict]:
    """Tangential relaxation of the ejecta alone (about the origin) with the run's scheme."""
    from pysph_iad.scenes.ics.relaxation import relax, solver_accelerations
    from pysph_iad.timestepping.step import Step
    p = cfg.scene
    shifted = ej.copy()
    shifted.pos = shifted.pos + centre(cfg)          # inside the run's box
    res = relax(shifted, solver_accelerations(Step.from_config(cfg)), mode="tangential",
                centre=centre(cfg), tol=p.relax_tol, max_steps=p.relax_max_steps,
                courant=cfg.timestep.courant)
    how = "reached" if res.converged else "did NOT reach"
    log(f"snr: tangential relaxation of the ejecta {how} its tolerance {p.relax_tol:g} in "
        f"{res.steps} steps (rms tangential force / pressure scale {res.history[0]:.3g} -> "
        f"{res.residual:.3g})")
    out = res.state
    out.pos = out.pos - centre(cfg)
    out.vel[:] = 0.0
    return out, {"relax_steps": int(res.steps), "relax_converged": bool(res.converged),
                 "relax_residual_start": float(res.history[0]), "relax_residual": float(res.residual)}


def perturbation(cfg: Config, x: np.ndarray) -> np.ndarray:
    """dv_r of eq. 22 at positions x (about the explosion centre), cm/s."""
    p = cfg.scene
    r = np.linalg.norm(x, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        theta = np.arccos(np.clip(np.where(r > 0, x[:, 2] / r, 1.0), -1.0, 1.0))
    rej = p.r_ej * PC
    return p.perturb_delta * 1e5 * (1.0 - np.exp(-(r / rej) ** 2)) * np.cos(p.perturb_mode * theta)


def _interface_gap(ej: np.ndarray, amb: np.ndarray, c: np.ndarray, r_ej: float, shell: float) -> float:
    """The smallest distance between an ejecta and an ambient point, among those within
    ``shell`` of the ejecta's edge R_ej (inf when either side has none there)."""
    from scipy.spatial import cKDTree
    re = np.linalg.norm(ej - c, axis=1)
    ra = np.linalg.norm(amb - c, axis=1)
    e, a = ej[re > r_ej - shell], amb[ra < r_ej + shell]
    if not (len(e) and len(a)):
        return math.inf
    return float(cKDTree(a).query(e)[0].min())


def setup(cfg: Config, outdir: Path | None = None, log=print) -> ParticleState:
    """Ejecta and ambient medium (see the module's docstring); the relaxation's outcome is in
    ``setup_info(state)`` terms printed once."""
    from pysph_iad.geometry.kernels import eta_from_nb
    from pysph_iad.scenes.snr import SCENE
    SCENE.check(cfg)
    p = cfg.scene
    c = centre(cfg)
    gamma = cfg.eos.gamma
    ej = place_ejecta(cfg)
    if p.relax == "tangential" and p.ejecta_placement == "random":
        ej, _ = relax_ejecta(cfg, ej, log)
    x = ej.pos - (ej.mass[:, None] * ej.pos).sum(axis=0) / ej.mass.sum()   # com at c exactly
    r = np.linalg.norm(x, axis=1)
    rhat = np.zeros_like(x)
    rhat[r > 0] = x[r > 0] / r[r > 0, None]
    dv = perturbation(cfg, x)[:, None] * rhat
    dv -= (ej.mass[:, None] * dv).sum(axis=0) / ej.mass.sum()
    v_ej = x / p.t0 + dv
    # ambient: bcc cells for m_AM = mass_ratio m_ej, then m_AM exact for the density
    m_ej = float(ej.mass[0])
    cell = (2.0 * p.mass_ratio * m_ej / p.rho_ambient) ** (1.0 / 3.0)
    lo, hi = np.array(cfg.domain.box_lo, dtype=float), np.array(cfg.domain.box_hi, dtype=float)
    amb, nc = bcc_lattice(lo, hi, cell)
    m_am = p.rho_ambient * float(np.prod(hi - lo)) / (2.0 * float(np.prod(nc)))
    spacing = (m_am / p.rho_ambient) ** (1.0 / 3.0)
    gap = p.ambient_gap * spacing
    amb = amb[np.linalg.norm(amb - c, axis=1) >= p.r_ej * PC + gap]
    n_ej, n_am = ej.n, amb.shape[0]
    eta = eta_from_nb(cfg.sph.nb, 3)
    h_am = np.full(n_am, eta * spacing)
    state = ParticleState(
        pos=np.concatenate([x + c, amb]),
        vel=np.concatenate([v_ej, np.zeros((n_am, 3))]),
        mass=np.concatenate([ej.mass, np.full(n_am, m_am)]),
        u=np.concatenate([np.full(n_ej, internal_energy(p.t_ejecta, p.mu, gamma)),
                          np.full(n_am, internal_energy(p.t_ambient, p.mu, gamma))]),
        h=np.concatenate([ej.h, h_am]), ids=np.arange(1, n_ej + n_am + 1, dtype=np.int64),
        extra_fields=("origin",))
    state.origin[:n_ej] = 1
    near = _interface_gap(x + c, amb, c, p.r_ej * PC, gap + 2.0 * spacing) / spacing
    log(f"snr: the nearest ejecta-ambient pair is {near:.3f} ambient spacings apart "
        f"(ambient_gap {p.ambient_gap:g})")
    log(f"snr: {n_ej} ejecta particles of {m_ej:.4g} g + {n_am} ambient of {m_am:.4g} g "
        f"(bcc {nc[0]}x{nc[1]}x{nc[2]} cells; m_AM/m_ej = {m_am / m_ej:.3f}), ejecta "
        f"{ej.mass.sum() / 1.989e33:.4g} Msun, E_kin {0.5 * np.sum(ej.mass * np.einsum('ij,ij->i', v_ej, v_ej)):.4g} erg")
    return state


# ------------------------------------------------------------------ measurement
def ambient_spacing(cfg: Config, state: ParticleState) -> float:
    amb = state.origin == 0
    m_am = float(state.mass[amb][0]) if np.any(amb) else ambient_cell(cfg.scene)["m_am"]
    return (m_am / cfg.scene.rho_ambient) ** (1.0 / 3.0)


def radial_profiles(cfg: Config, state: ParticleState, width: float | None = None) -> dict:
    """Shell means about the explosion centre out to the box's half-side, bins of ``width``
    (default half the ambient spacing): counts, mean SPH density, mass-weighted ejecta
    fraction, mean v_r of all particles and of the ejecta alone."""
    c = centre(cfg)
    d = state.pos - c
    r = np.linalg.norm(d, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        vr = np.where(r > 0, np.einsum("ij,ij->i", d, state.vel) / r, 0.0)
    half = min(0.5 * (cfg.domain.box_hi[k] - cfg.domain.box_lo[k]) for k in range(3))
    dr = width or 0.5 * ambient_spacing(cfg, state)
    edges = np.arange(0.0, half + dr, dr)
    nb = edges.size - 1
    idx = np.minimum(np.digitize(r, edges) - 1, nb)
    ok = idx < nb
    ej = state.origin.astype(bool)

    def bsum(w, sel=ok):
        return np.bincount(idx[sel], weights=w[sel] if w is not None else None, minlength=nb)[:nb]

    n = bsum(None)
    n_ej = bsum(None, ok & ej)
    m = bsum(state.mass)
    m_ej = bsum(state.mass, ok & ej)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = {"edges": edges, "r": 0.5 * (edges[:-1] + edges[1:]), "count": n, "count_ej": n_ej,
               "rho": bsum(state.rho) / n, "frac_ej": m_ej / m,
               "vr": bsum(state.mass * vr) / m, "vr_ej": bsum(state.mass * vr, ok & ej) / m_ej}
    out["radius"], out["v_r"] = r, vr
    return out


def _crossing(r: np.ndarray, y: np.ndarray, k_in: int, k_out: int, level: float) -> float:
    """Linear interpolation of the radius where y passes ``level`` between bins k_in, k_out."""
    y0, y1 = y[k_in], y[k_out]
    if not (np.isfinite(y0) and np.isfinite(y1)) or y0 == y1:
        return float(r[k_in])
    return float(r[k_in] + (level - y0) / (y1 - y0) * (r[k_out] - r[k_in]))


def shock_radii(cfg: Config, state: ParticleState, prof: dict | None = None) -> dict[str, float]:
    """r_fs, r_cd, r_rs (cm; nan where not found; see the module's docstring)."""
    prof = prof or radial_profiles(cfg, state)
    r, rho, f = prof["r"], prof["rho"], prof["frac_ej"]
    filled = prof["count"] > 0
    rho_am = cfg.scene.rho_ambient
    r_fs = r_cd = r_rs = math.nan
    k_fs = None
    # the outermost bin denser than FS_ONSET rho_AM, then inward up the jump to its peak
    # (ambient material only: the swept-up shell, not the ejecta; none before a shock forms)
    ambient = filled & (f < 0.5)
    k_on = next((k for k in range(r.size - 1, 0, -1) if filled[k] and rho[k] >= FS_ONSET * rho_am), None)
    if k_on is not None and ambient[k_on]:
        k_pk = k_on
        for k in range(k_on - 1, -1, -1):
            if not filled[k]:
                continue
            if rho[k] < rho[k_pk] or not ambient[k]:
                break
            k_pk = k
        level = 0.5 * (rho_am + rho[k_pk])
        for k in range(k_pk, r.size):           # outward from the peak to the half-height
            outer = next((j for j in range(k + 1, r.size) if filled[j]), None)
            if outer is None:
                r_fs = float(r[k])
                break
            if rho[outer] < level:
                r_fs = _crossing(r, rho, k, outer, level)
                break
        k_fs = int(np.searchsorted(r, r_fs)) if np.isfinite(r_fs) else None
    if k_fs is not None:
        for k in range(k_fs, -1, -1):
            if filled[k] and f[k] >= 0.5:
                outer = next((j for j in range(k + 1, k_fs + 1) if filled[j]), None)
                r_cd = float(r[k]) if outer is None else _crossing(r, f, k, outer, 0.5)
                break
    age = cfg.scene.t0 + state.time
    ratio = prof["vr_ej"] * age / np.maximum(r, 1e-300)
    good = prof["count_ej"] >= RS_MIN_COUNT
    prev = None
    for k in range(r.size):
        if not good[k]:
            continue
        if ratio[k] < RS_FRACTION:
            r_rs = float(r[k]) if prev is None else _crossing(r, ratio, prev, k, RS_FRACTION)
            break
        prev = k
    return {"r_fs": r_fs, "r_cd": r_cd, "r_rs": r_rs}


def rt_measures(cfg: Config, state: ParticleState, radii: dict, prof: dict) -> dict[str, float]:
    """Mode-m amplitudes of the ejecta fraction and of the density contrast in the shell
    r_cd..r_fs, their random-phase noise level, and the mixing-layer width (cm)."""
    p = cfg.scene
    out = {"rt_mode_fraction": math.nan, "rt_mode_density": math.nan, "rt_noise": math.nan,
           "mix_width": math.nan, "mix_lo": math.nan, "mix_hi": math.nan, "shell_particles": 0}
    r = prof["radius"]
    if np.isfinite(radii["r_cd"]) and np.isfinite(radii["r_fs"]) and radii["r_fs"] > radii["r_cd"]:
        sel = (r >= radii["r_cd"]) & (r <= radii["r_fs"])
        if np.count_nonzero(sel) >= 8:
            d = state.pos[sel] - centre(cfg)
            theta = np.arccos(np.clip(d[:, 2] / r[sel], -1.0, 1.0))
            phase = np.exp(1j * p.perturb_mode * theta)
            m, o = state.mass[sel], state.origin[sel].astype(float)
            v = m / state.rho[sel]
            contrast = state.rho[sel] / (m.sum() / v.sum()) - 1.0
            out["rt_mode_fraction"] = float(abs(2.0 * np.sum(m * o * phase)) / m.sum())
            out["rt_mode_density"] = float(abs(2.0 * np.sum(v * contrast * phase)) / v.sum())
            out["rt_noise"] = float(2.0 * math.sqrt(float(np.sum(m * m * o))) / m.sum())
            out["shell_particles"] = int(np.count_nonzero(sel))
    f, filled = prof["frac_ej"], prof["count"] >= 3
    thr = p.mix_threshold
    mixed = filled & (f >= thr) & (f <= 1.0 - thr)
    if np.isfinite(radii["r_cd"]):
        # the layer about the contact: the run of mixed bins through the contact's bin
        e = prof["edges"]
        k0 = int(np.clip(np.searchsorted(e, radii["r_cd"]) - 1, 0, f.size - 1))
        lo = hi = k0
        while lo > 0 and mixed[lo - 1]:
            lo -= 1
        while hi < f.size - 1 and mixed[hi + 1]:
            hi += 1
        if mixed[k0] or lo != k0 or hi != k0:
            if not mixed[k0]:           # (the contact's bin itself is not mixed: the side run)
                lo, hi = (k0 + 1, hi) if hi > k0 else (lo, k0 - 1)
            out["mix_lo"], out["mix_hi"] = float(e[lo]), float(e[hi + 1])
            out["mix_width"] = out["mix_hi"] - out["mix_lo"]
        else:
            out["mix_lo"] = out["mix_hi"] = float(radii["r_cd"])
            out["mix_width"] = 0.0
    return out


def conservation(cfg: Config, state: ParticleState, com0: np.ndarray | None = None) -> dict[str, float]:
    """Table 1's drift columns: |com - com0| / 2.5 pc (com0 default: the explosion centre, where
    the set-up puts it) and |L| / sum_i (|L_x,i| + |L_y,i| + |L_z,i|) about the centre."""
    c = centre(cfg)
    m = state.mass
    com = (m[:, None] * state.pos).sum(axis=0) / m.sum()
    base = c if com0 is None else np.asarray(com0, dtype=float)
    li = m[:, None] * np.cross(state.pos - c, state.vel)
    denom = float(np.abs(li).sum())
    return {"com_drift": float(np.linalg.norm(com - base) / R_BAR),
            "l_ratio": float(np.linalg.norm(li.sum(axis=0)) / denom) if denom > 0 else 0.0}


def sedov_bound(cfg: Config, t: float) -> float:
    """The Sedov-Taylor radius of the ejecta's energy (kinetic + thermal) at the age t0 + t."""
    p = cfg.scene
    tot = ejecta_totals(p.ejecta_mass, p.e51, p.t0, p.r_ej * PC)
    energy = tot["ekin"] + tot["mass"] * internal_energy(p.t_ejecta, p.mu, cfg.eos.gamma)
    return sedov_radius(energy, p.rho_ambient, p.t0 + t)


def monitor(cfg: Config, state: ParticleState) -> dict[str, float]:
    prof = radial_profiles(cfg, state)
    radii = shock_radii(cfg, state, prof)
    rt = rt_measures(cfg, state, radii, prof)
    return {**radii, "r_st": sedov_bound(cfg, state.time),
            **{k: rt[k] for k in ("rt_mode_fraction", "rt_mode_density", "rt_noise", "mix_width")},
            **conservation(cfg, state)}


def measure(cfg: Config, state: ParticleState, e0: float | None = None,
            com0: np.ndarray | None = None) -> dict[str, float]:
    """Everything of one state: shock radii (cm and pc), RT measures, Table 1's columns
    (``e0``: the total energy at the start, for |dE|/E0)."""
    from pysph_iad.io.diagnostics import conserved
    prof = radial_profiles(cfg, state)
    radii = shock_radii(cfg, state, prof)
    rt = rt_measures(cfg, state, radii, prof)
    c = conserved(state)
    out: dict = {"time": float(state.time), "time_yr": float(state.time / YR),
                 "age_yr": float((cfg.scene.t0 + state.time) / YR), "n": state.n,
                 "n_ejecta": int(np.count_nonzero(state.origin == 1)), **radii, **rt,
                 "r_st": sedov_bound(cfg, state.time), **conservation(cfg, state, com0),
                 "e_tot": c["e_tot"], "e_kin": c["e_kin"], "e_int": c["e_int"]}
    for k in ("r_fs", "r_cd", "r_rs", "r_st", "mix_width"):
        out[f"{k}_pc"] = out[k] / PC
    out["de_e0"] = abs(c["e_tot"] - e0) / abs(e0) if e0 else math.nan
    return out


def report(cfg: Config, state: ParticleState, outdir: Path) -> dict:
    """At t_end: snr_report.json (Table 1's row, the shock radii, the RT measures)."""
    from pysph_iad.io.diagnostics import read_diagnostics
    diag = read_diagnostics(Path(outdir) / "diagnostics.csv")
    com0 = np.array([diag["com_x"][0], diag["com_y"][0], diag["com_z"][0]])
    res = measure(cfg, state, float(diag["e_tot"][0]), com0)
    e = diag["e_tot"]
    res["de_e0_max"] = float(np.max(np.abs(e - e[0])) / abs(e[0]))
    res["steps"] = int(diag["step"][-1])
    res.update(scheme=cfg.sph.scheme, method=cfg.sph.method_label, placement=cfg.scene.ejecta_placement,
               perturb_delta=cfg.scene.perturb_delta, perturb_mode=cfg.scene.perturb_mode)
    (Path(outdir) / "snr_report.json").write_text(json.dumps(res, indent=2) + "\n")
    print(f"snr at t = {res['time_yr']:.4g} yr ({cfg.sph.method_label}, N = {state.n}): R_fs "
          f"{res['r_fs_pc']:.3f} pc (Sedov-Taylor bound {res['r_st_pc']:.3f}), R_cd "
          f"{res['r_cd_pc']:.3f}, R_rs {res['r_rs_pc']:.3f}; |dE|/E0 {res['de_e0']:.2e}, com "
          f"drift {res['com_drift']:.1e}, |L|/sum|L_i| {res['l_ratio']:.1e}; RT mode "
          f"{cfg.scene.perturb_mode} {res['rt_mode_fraction']:.3g} (noise {res['rt_noise']:.2g}), "
          f"mixing width {res['mix_width_pc']:.3f} pc")
    return res


def exact(cfg: Config, t: float) -> ExactSolution:
    """No exact profiles: the Sedov-Taylor bound of the forward shock, marked."""
    rs = sedov_bound(cfg, t)
    return ExactSolution("Sedov-Taylor bound", lambda r: {}, radius=1.3 * rs,
                         marks=(("Sedov-Taylor R", rs),))


def pictures(cfg: Config, state: ParticleState, meta) -> list[Picture]:
    """Fig. 4: the density in the YZ plane through the centre (the whole box, log), and the
    ejecta fraction there."""
    c = tuple(float(x) for x in centre(cfg))
    w = float(min(cfg.domain.box_hi[k] - cfg.domain.box_lo[k] for k in (1, 2)))
    common = dict(plane="yz", centre=c, width=w, length_unit=("pc", PC), time_unit=("yr", YR))
    return [Picture("slice", "density", units="g cm$^{-3}$", log=True, **common),
            Picture("ejecta", "ejecta fraction", field=lambda s: s.origin.astype(float),
                    normalise=True, units="", log=False, vmin=0.0, vmax=1.0, cmap="magma",
                    **common)]


def profile_figure(cfg: Config, state: ParticleState, path: Path, title: str = "") -> Path:
    """Fig. 6: density and radial velocity against radius (particles, ejecta and ambient
    coloured apart, and the shell means) with the forward shock, contact and reverse shock."""
    from matplotlib.figure import Figure
    prof = radial_profiles(cfg, state)
    radii = shock_radii(cfg, state, prof)
    r, vr = prof["radius"] / PC, prof["v_r"] / 1e5
    ej = state.origin == 1
    rng = np.random.default_rng(0)
    show = rng.random(state.n) < min(1.0, 60000 / max(state.n, 1))
    fig = Figure(figsize=(7.0, 7.0))
    axes = fig.subplots(2, 1, sharex=True)
    for ax, y, yb, lab in ((axes[0], state.rho, prof["rho"], r"$\rho$ [g cm$^{-3}$]"),
                           (axes[1], vr, prof["vr"] / 1e5, r"$v_r$ [km s$^{-1}$]")):
        ax.plot(r[show & ~ej], y[show & ~ej], ",", color="C0", alpha=0.5, label="ambient")
        ax.plot(r[show & ej], y[show & ej], ",", color="C3", alpha=0.5, label="ejecta")
        ax.plot(prof["r"] / PC, yb, "k-", lw=1, label="shell mean")
        for key, ls, name in (("r_fs", "--", "forward shock"), ("r_cd", ":", "contact"),
                              ("r_rs", "-.", "reverse shock")):
            if np.isfinite(radii[key]):
                ax.axvline(radii[key] / PC, color="0.3", ls=ls, lw=1,
                           label=f"{name} {radii[key] / PC:.2f} pc")
        ax.set_ylabel(lab)
    axes[0].set_yscale("log")
    axes[0].legend(fontsize=7, markerscale=20)
    axes[1].set_xlabel("r [pc]")
    half = min(0.5 * (cfg.domain.box_hi[k] - cfg.domain.box_lo[k]) for k in range(3))
    axes[1].set_xlim(0.0, 1.05 * half / PC)      # (the box's corners lie beyond: ambient)
    axes[0].set_title(title or f"snr {cfg.sph.method_label}, t = {state.time / YR:.0f} yr")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return Path(path)


def figures(cfg: Config, state: ParticleState, outdir: Path) -> list[Path]:
    return [profile_figure(cfg, state, Path(outdir) / "snr_profiles.png")]


# ------------------------------------------------------------------ Fig. 5: the IAD matrix
_TAU_DIAG = ((0, "xx"), (1, "yy"), (2, "zz"))
_TAU_OFF = ((3, "xy"), (4, "xz"), (5, "yz"))


def iad_tau(cfg: Config, state: ParticleState) -> dict:
    """The IAD0 matrix tau of eq. 5 of every particle of ``state`` (its positions, masses and
    h; a copy is evaluated, ``state`` is left alone), from one evaluation with the tensor
    scheme whatever the run's was: tau = c^-1, c the coefficients the step computes. Returns
    the evaluated copy (in tree order), ``tau`` (n, 6: xx, yy, zz, xy, xz, yz) and ``tensor``:
    False where the step's guard used the vector form instead (too few neighbours or an
    ill-conditioned tau; c is then delta_ij / tau^a and says nothing of tau itself)."""
    import dataclasses

    from pysph_iad.timestepping.step import Step
    st = state.copy()
    tensor_cfg = dataclasses.replace(cfg, sph=dataclasses.replace(cfg.sph, scheme="iad0"))
    step = Step.from_config(tensor_cfg)
    step.compute(st)
    c = np.asarray(step.cij).T                      # (n, 6)
    mat = np.empty((st.n, 3, 3))
    for k, (i, j) in enumerate(((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))):
        mat[:, i, j] = mat[:, j, i] = c[:, k]
    tensor = st.iad_fallback == 0
    tau_m = np.zeros_like(mat)
    tau_m[tensor] = np.linalg.inv(mat[tensor])
    tau = np.stack([tau_m[:, 0, 0], tau_m[:, 1, 1], tau_m[:, 2, 2], tau_m[:, 0, 1],
                    tau_m[:, 0, 2], tau_m[:, 1, 2]], axis=1)
    return {"state": st, "tau": tau, "tensor": tensor, "tau_coef": float(step.kernel.tau_coef)}


def tau_profile(cfg: Config, state: ParticleState) -> dict:
    """Fig. 5's numbers: tau_ii/h^2 and tau_ij/h^2 (i != j) against radius about the centre
    (particles where the tensor form holds), their shell means (bins of the ambient spacing),
    the analytic tau_ii/h^2 of eq. 17 for a uniform medium (the kernel's tau_coef), and per
    region (ejecta inside the reverse shock, the shell between reverse and forward shock, the
    medium outside) the mean of tau_ii/(tau_coef h^2) and the rms of tau_ij/(tau_coef h^2)."""
    res = iad_tau(cfg, state)
    st, tau, ok = res["state"], res["tau"], res["tensor"]
    h2 = st.h ** 2
    r = np.linalg.norm(st.pos - centre(cfg), axis=1)
    diag = tau[:, :3] / h2[:, None]
    off = tau[:, 3:] / h2[:, None]
    half = min(0.5 * (cfg.domain.box_hi[k] - cfg.domain.box_lo[k]) for k in range(3))
    dr = ambient_spacing(cfg, st)
    edges = np.arange(0.0, half + dr, dr)
    idx = np.digitize(r, edges) - 1
    inb = ok & (idx < edges.size - 1)
    nbin = edges.size - 1
    cnt = np.bincount(idx[inb], minlength=nbin)[:nbin]
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_diag = np.bincount(idx[inb], weights=diag[inb].mean(axis=1), minlength=nbin)[:nbin] / cnt
        rms_off = np.sqrt(np.bincount(idx[inb], weights=(off[inb] ** 2).mean(axis=1),
                                      minlength=nbin)[:nbin] / cnt)
    radii = shock_radii(cfg, st)
    coef = res["tau_coef"]
    regions = {}
    r_rs, r_fs = radii["r_rs"], radii["r_fs"]
    for name, sel in (("ejecta_inside_rs", np.isfinite(r_rs) & (r < r_rs)),
                      ("shell_rs_fs", np.isfinite(r_rs) & np.isfinite(r_fs) & (r >= r_rs) & (r <= r_fs)),
                      ("medium_outside_fs", np.isfinite(r_fs) & (r > r_fs) & (r < half))):
        s = sel & ok
        regions[name] = {"particles": int(s.sum()),
                         "tau_ii_over_analytic": float(diag[s].mean() / coef) if s.any() else math.nan,
                         "tau_ii_spread": float(diag[s].std() / coef) if s.any() else math.nan,
                         "tau_ij_rms_over_analytic": float(np.sqrt((off[s] ** 2).mean()) / coef)
                         if s.any() else math.nan}
    return {"r": r, "diag": diag, "off": off, "tensor": ok, "origin": st.origin.copy(),
            "bins_r": 0.5 * (edges[:-1] + edges[1:]), "bins_diag": mean_diag, "bins_off_rms": rms_off,
            "tau_coef": coef, "radii": radii, "regions": regions, "time": float(st.time),
            "vector_fallbacks": int((~ok).sum())}


def tau_figure(cfg: Config, state: ParticleState, path: Path, title: str = "") -> tuple[Path, dict]:
    """Fig. 5: tau_ii/h^2 (upper) and tau_ij/h^2, i != j (lower) of the IAD0 matrix against
    radius, particles (a random subset) and shell means, the analytic tau_ii/h^2 (eq. 17)
    dashed, the forward shock, contact and reverse shock marked. Returns the path and the
    numbers (tau_profile without the per-particle arrays)."""
    from matplotlib.figure import Figure
    prof = tau_profile(cfg, state)
    r = prof["r"] / PC
    ok = prof["tensor"]
    rng = np.random.default_rng(0)
    show = ok & (rng.random(r.size) < min(1.0, 30000 / max(r.size, 1)))
    fig = Figure(figsize=(7.0, 7.0))
    axes = fig.subplots(2, 1, sharex=True)
    for ax, arr, comps, lab in ((axes[0], prof["diag"], _TAU_DIAG, r"$\tau_{ii}/h^2$"),
                                (axes[1], prof["off"], _TAU_OFF, r"$\tau_{ij}/h^2$, $i \neq j$")):
        for k, (_, name) in enumerate(comps):
            ax.plot(r[show], arr[show, k], ",", color=f"C{k}", alpha=0.4, label=name)
        ax.set_ylabel(lab)
    axes[0].plot(prof["bins_r"] / PC, prof["bins_diag"], "k-", lw=1, label="shell mean")
    axes[1].plot(prof["bins_r"] / PC, prof["bins_off_rms"], "k-", lw=1, label="shell rms")
    axes[0].axhline(prof["tau_coef"], color="k", ls="--", lw=1,
                    label=f"analytic (eq. 17) {prof['tau_coef']:.3f}")
    axes[1].axhline(0.0, color="k", ls="--", lw=1)
    for key, ls, name in (("r_fs", "--", "forward shock"), ("r_cd", ":", "contact"),
                          ("r_rs", "-.", "reverse shock")):
        x = prof["radii"][key]
        if np.isfinite(x):
            for ax in axes:
                ax.axvline(x / PC, color="0.4", ls=ls, lw=0.8)
            axes[0].plot([], [], color="0.4", ls=ls, lw=0.8, label=f"{name} {x / PC:.2f} pc")
    axes[0].set_ylim(0.0, 3.0 * prof["tau_coef"])
    lim = 1.5 * prof["tau_coef"]
    axes[1].set_ylim(-lim, lim)
    axes[0].legend(fontsize=7, markerscale=20, ncol=2)
    axes[1].legend(fontsize=7, markerscale=20, ncol=2)
    half = min(0.5 * (cfg.domain.box_hi[k] - cfg.domain.box_lo[k]) for k in range(3))
    axes[1].set_xlim(0.0, 1.05 * half / PC)
    axes[1].set_xlabel("r [pc]")
    axes[0].set_title(title or f"IAD0 matrix, t = {prof['time'] / YR:.0f} yr (the paper's Fig. 5)",
                      fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    keep = {k: v for k, v in prof.items() if k in ("tau_coef", "radii", "regions", "time",
                                                    "vector_fallbacks")}
    return Path(path), keep
