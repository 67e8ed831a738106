"""Two twin polytropes braked into coalescence (the paper's section 3.3, Figs. 10-14).

Set-up: one relaxed star (:mod:`pysph_iad.scenes.polytrope.star`: placed by the Lane-Emden
mass profile and relaxed with the run's own scheme and gravity, or read from the
``relaxed_star`` file, which is built and saved first when it does not exist), copied twice:
star 1 centred at (+a/2, 0, 0), star 2 -- the same particles turned by 180 degrees about z --
at (-a/2, 0, 0), a = separation R_s, so the binary is symmetric under that turn. Every
particle moves with the binary's Keplerian angular velocity Omega = sqrt(G M_tot / a^3) about
z (rigid rotation: v = Omega e_z x r), so the stars start tidally locked. Each particle
carries its star (field ``star``, dataset ``StarID``: 1 or 2). The braking force of eq. 23 is
the scene's term (``Scene.terms``), its work the driver's ``e_work``.

Per-step diagnostics (``scene_diagnostics.csv``, :func:`monitor`):

* ``separation``: the distance between the two stars' centres, each the centre of mass of the
  innermost 90 % of that star's particles (by mass) counted by distance from the star's
  density-weighted centre (sum m rho x / sum m rho over its particles), so that the stripped
  stream and the halo do not drag it;
* ``lz``, ``l_abs`` and their ratios to the first row's; ``p_abs`` = |sum m v|;
* ``braking_rate`` k(t), ``braking_torque`` = -k sum m (x v_y - y v_x) (the z torque of the
  drag: its time integral is what Lz may lose), ``braking_power`` = -k sum m v^2;
* ``e_tot`` (kinetic + internal + potential; diagnostics.csv adds e_work and e_budget =
  e_tot - e_work, the braking work included);
* ``transferred``: mass (Msun) of the particles nearer the other star's centre than their
  own (both stars; Roche-lobe overflow: the first time it exceeds 1 % of the stars' mass);
  ``unbound``: mass with v^2/2 + phi > 0 (v about the centre of mass);
* ``iad_fallbacks`` (particles whose IAD matrix fell back to the vector form),
  ``few_neighbours`` (particles with fewer than half the target nb neighbours).

At the end: ``merger_report.json`` (:func:`report`), the mixing number and the Omega(m)
profile (:func:`mixing`, :func:`omega_profile`), and with ``&output plots`` the figures.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from pysph_iad.config.schema import Config
from pysph_iad.core.state import ParticleState
from pysph_iad.io.diagnostics import conserved, read_diagnostics, read_series
from pysph_iad.io.snapshot import read_snapshot, write_snapshot
from pysph_iad.reference.lane_emden import MSUN_CGS
from pysph_iad.scenes.base import Picture
from pysph_iad.scenes.wd_merger import braking_period, keplerian_period, star_file

RELAXED_NAME = "relaxed_star.hdf5"
#: the paper's separation at Roche-lobe overflow (17,100 km), in cm
PAPER_RL_SEPARATION = 1.71e9
#: what the innermost-mass centres use
INNER_FRACTION = 0.9
#: the fraction of a star's mass on the other side that marks Roche-lobe overflow
RL_TRANSFER = 0.01


# ------------------------------------------------------------------ set-up
def star_config(cfg: Config) -> Config:
    """The polytrope scene's configuration of one star of the binary (its builder's input)."""
    from pysph_iad.scenes.polytrope.params import PolytropeParams
    p = cfg.scene
    star = PolytropeParams(index=p.index, mass=p.mass, radius=p.radius, particles=p.particles,
                           placement=p.placement, seed=p.seed, relax=p.relax,
                           relax_tol=p.relax_tol, relax_free_tol=p.relax_free_tol,
                           relax_max_steps=p.relax_max_steps)
    return replace(cfg, run=replace(cfg.run, scene="polytrope"), scene=star)


def relaxed_path(cfg: Config, outdir: Path | None) -> Path:
    if cfg.scene.relaxed_star:
        return Path(star_file(cfg))
    return (Path(outdir) if outdir is not None else cfg.output_dir) / RELAXED_NAME


def relaxed_star(cfg: Config, outdir: Path | None = None, log=print) -> ParticleState:
    """The single star, at rest: read from relaxed_star, or built, relaxed and saved first
    (into relaxed_star, or <outdir>/relaxed_star.hdf5 with the key empty)."""
    from pysph_iad.scenes.polytrope import star as poly
    scfg = star_config(cfg)
    path = relaxed_path(cfg, outdir)
    if cfg.scene.relaxed_star and path.is_file():
        state, meta = read_snapshot(path)
        got = meta.meta
        for key, want in (("PolytropeIndex", cfg.scene.index), ("StarMass_Msun", cfg.scene.mass),
                          ("StarRadius_cm", cfg.scene.radius), ("Gamma", cfg.eos.gamma)):
            have = got.get(key)
            if have is None or abs(float(have) - want) > 1e-9 * abs(want):
                from pysph_iad.core.errors import ConfigError
                raise ConfigError(str(cfg.path or "<namelist>"), "wd_merger", "relaxed_star",
                                  f"{path} holds a star with {key} = {have!r}, not {want!r}")
        with_ = str(got.get("RelaxedWith", "?"))
        note = "" if with_ == cfg.sph.method_label else \
            f" (NOTE: relaxed with {with_}, this run evolves {cfg.sph.method_label})"
        log(f"wd_merger: star read from {path}: {state.n} particles{note}")
        state.vel[:] = 0.0
        state.time, state.step, state.dt, state.forces_valid = 0.0, 0, 0.0, False
        return state
    t0 = time.perf_counter()
    log(f"wd_merger: {path} does not exist: building and relaxing the star "
        f"({cfg.scene.particles} particles, {cfg.sph.method_label}, relax = '{cfg.scene.relax}')")
    state = poly.place(scfg, poly.model(scfg))
    info: dict[str, object] = {"RelaxSteps": 0}
    if cfg.scene.relax != "none":
        state, info = poly.relax_star(scfg, state, log=log)
    path.parent.mkdir(parents=True, exist_ok=True)
    d = cfg.domain
    write_snapshot(path, state, ndim=3, box_lo=d.box_lo, box_hi=d.box_hi, periodic=d.periodic,
                   namelist_text=cfg.text or "", meta=poly.star_meta(scfg) | info)
    log(f"wd_merger: star built and relaxed in {time.perf_counter() - t0:.1f} s, saved to {path}")
    return state


def binary(cfg: Config, star: ParticleState) -> ParticleState:
    """The two copies of ``star`` on their circular orbit, in rigid rotation."""
    p = cfg.scene
    m = star.mass
    c = (m[:, None] * star.pos).sum(axis=0) / m.sum()
    x = star.pos - c
    a = p.separation * p.radius
    omega = orbital_omega(cfg, 2.0 * float(m.sum()))
    turned = x * np.array([-1.0, -1.0, 1.0])
    pos = np.concatenate([x + [0.5 * a, 0.0, 0.0], turned - [0.5 * a, 0.0, 0.0]])
    vel = omega * np.stack([-pos[:, 1], pos[:, 0], np.zeros(len(pos))], axis=1)
    n = star.n
    return ParticleState(pos=pos, vel=vel, mass=np.concatenate([m, m]),
                         u=np.concatenate([star.u, star.u]), h=np.concatenate([star.h, star.h]),
                         ids=np.arange(1, 2 * n + 1, dtype=np.int64),
                         star=np.repeat(np.array([1, 2], dtype=np.int8), n),
                         extra_fields=("star",))


def orbital_omega(cfg: Config, mtot: float) -> float:
    a = cfg.scene.separation * cfg.scene.radius
    return math.sqrt(cfg.gravity.gconst * mtot / a**3)


def setup(cfg: Config, outdir: Path | None = None) -> ParticleState:
    from pysph_iad.scenes.wd_merger import SCENE
    SCENE.check(cfg)   # (the loader did it already for a config read from a namelist)
    state = binary(cfg, relaxed_star(cfg, outdir))
    print(f"wd_merger: two stars of {cfg.scene.mass:g} Msun, {state.n // 2} particles each, "
          f"{cfg.scene.separation:g} R_s apart, Omega = {orbital_omega(cfg, float(state.mass.sum())):.4g} "
          f"rad/s (Keplerian period {keplerian_period(cfg):.4g} s); braking k0 = "
          f"{cfg.scene.braking_k0:g}, P = {braking_period(cfg):.4g} s", flush=True)
    return state


# ------------------------------------------------------------------ measurement
def star_centre(state: ParticleState, sel: np.ndarray, fraction: float = INNER_FRACTION) -> np.ndarray:
    """The centre of mass of the innermost ``fraction`` of the selected particles' mass, by
    distance from their density-weighted centre."""
    pos, m = state.pos[sel], state.mass[sel]
    w = m * state.rho[sel] if np.any(state.rho[sel] > 0) else m
    c0 = (w[:, None] * pos).sum(axis=0) / w.sum()
    order = np.argsort(np.einsum("ij,ij->i", pos - c0, pos - c0))
    cm = np.cumsum(m[order])
    keep = order[: max(1, int(np.searchsorted(cm, fraction * cm[-1], side="right")))]
    return (m[keep, None] * pos[keep]).sum(axis=0) / m[keep].sum()


def centres(state: ParticleState) -> tuple[np.ndarray, np.ndarray]:
    return star_centre(state, state.star == 1), star_centre(state, state.star == 2)


_REF: dict[str, float] = {}


def monitor_reset(cfg: Config, first: dict | None) -> None:
    """The series opens: a new run (first row still to come) or a restart (its first row)."""
    _REF.clear()
    if first is not None:
        _REF.update(lz0=float(first["lz"]), l0=float(first["l_abs"]))


def monitor(cfg: Config, state: ParticleState) -> dict[str, float]:
    m = state.mass
    c1, c2 = centres(state)
    d12 = float(np.linalg.norm(c1 - c2))
    l = (m[:, None] * np.cross(state.pos, state.vel)).sum(axis=0)
    lz, labs = float(l[2]), float(np.linalg.norm(l))
    if "lz0" not in _REF:
        _REF.update(lz0=lz, l0=labs)
    p = (m[:, None] * state.vel).sum(axis=0)
    from pysph_iad.scenes.wd_merger import SCENE
    terms = SCENE.terms(cfg)
    k = terms[0].rate(state.time) if terms else 0.0
    c = conserved(state)
    # transferred: particles nearer the other star's centre than their own
    d1 = np.einsum("ij,ij->i", state.pos - c1, state.pos - c1)
    d2 = np.einsum("ij,ij->i", state.pos - c2, state.pos - c2)
    moved = ((state.star == 1) & (d2 < d1)) | ((state.star == 2) & (d1 < d2))
    vcom = p / m.sum()
    dv = state.vel - vcom
    unbound = 0.5 * np.einsum("ij,ij->i", dv, dv) + state.phi > 0
    return {"separation": d12, "separation_rs": d12 / cfg.scene.radius,
            "lz": lz, "lz_lz0": lz / _REF["lz0"] if _REF["lz0"] else math.nan,
            "l_abs": labs, "l_l0": labs / _REF["l0"] if _REF["l0"] else math.nan,
            "p_abs": float(np.linalg.norm(p)), "braking_rate": k,
            "braking_torque": -k * lz, "braking_power": -k * float(np.einsum("i,ij,ij->", m, state.vel, state.vel)),
            "e_tot": c["e_tot"],
            "transferred": float(m[moved].sum()) / MSUN_CGS,
            "unbound": float(m[unbound].sum()) / MSUN_CGS,
            "iad_fallbacks": int(np.count_nonzero(state.iad_fallback)),
            "few_neighbours": int(np.count_nonzero(state.nneigh < 0.5 * cfg.sph.nb))}


def core_centre(state: ParticleState) -> np.ndarray:
    """The centre of mass of the densest 1 % of the particles (the merged core's centre)."""
    k = max(1, state.n // 100)
    top = np.argpartition(-state.rho, k - 1)[:k]
    return (state.mass[top, None] * state.pos[top]).sum(axis=0) / state.mass[top].sum()


def core(state: ParticleState, core_mass_msun: float) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the innermost core_mass (by distance from core_centre), and that centre."""
    c = core_centre(state)
    r2 = np.einsum("ij,ij->i", state.pos - c, state.pos - c)
    order = np.argsort(r2)
    cm = np.cumsum(state.mass[order])
    return order[: max(1, int(np.searchsorted(cm, core_mass_msun * MSUN_CGS, side="right")))], c


def star1_fraction(state: ParticleState) -> np.ndarray:
    """Per particle, the mass fraction of star-1 material in its kernel neighbourhood (within
    2h, weighted by the M4 shape (the neighbourhood's own weights; the particle included)."""
    from scipy.spatial import cKDTree
    tree = cKDTree(state.pos)
    out = np.empty(state.n)
    one = (state.star == 1).astype(float)
    for i, nbrs in enumerate(tree.query_ball_point(state.pos, 2.0 * state.h)):
        j = np.asarray(nbrs)
        q = np.linalg.norm(state.pos[j] - state.pos[i], axis=1) / state.h[i]
        w = np.where(q < 1.0, 1.0 - 1.5 * q**2 + 0.75 * q**3, 0.25 * np.clip(2.0 - q, 0, None) ** 3)
        w = w * state.mass[j]
        out[i] = float(np.dot(w, one[j]) / w.sum())
    return out


def mixing(cfg: Config, state: ParticleState) -> dict[str, float]:
    """The mixing number: the mass fraction of the core (innermost core_mass) whose kernel
    neighbourhood holds 40-60 % of each star's material; and the core's mean |f1 - 1/2|."""
    idx, _ = core(state, cfg.scene.core_mass)
    f1 = star1_fraction(state)[idx]
    m = state.mass[idx]
    mixed = (f1 >= 0.4) & (f1 <= 0.6)
    return {"mixing": float(m[mixed].sum() / m.sum()),
            "core_f1_dev": float(np.dot(m, np.abs(f1 - 0.5)) / m.sum())}


def omega_profile(cfg: Config, state: ParticleState, nbins: int = 30) -> dict[str, np.ndarray]:
    """Omega against the mass coordinate in the orbital plane (Fig. 14): particles whose
    kernel reaches the plane z = z_c (|z - z_c| < h) about the core centre, Omega = (x v_y -
    y v_x)/(x^2 + y^2) (velocities about the centre of mass), binned by M_r (the mass inside
    their spherical radius), mass-weighted; with Omega_K = sqrt(G M_r / r^3) at the bins'
    mean radius."""
    c = core_centre(state)
    m = state.mass
    vcom = (m[:, None] * state.vel).sum(axis=0) / m.sum()
    x = state.pos - c
    v = state.vel - vcom
    r = np.linalg.norm(x, axis=1)
    order = np.argsort(r)
    mr = np.empty(state.n)
    mr[order] = np.cumsum(m[order]) - 0.5 * m[order]
    plane = np.abs(x[:, 2]) < state.h
    R2 = x[:, 0] ** 2 + x[:, 1] ** 2
    ok = plane & (R2 > 0)
    om = (x[ok, 0] * v[ok, 1] - x[ok, 1] * v[ok, 0]) / R2[ok]
    edges = np.linspace(0.0, float(m.sum()), nbins + 1)
    which = np.clip(np.searchsorted(edges, mr[ok], side="right") - 1, 0, nbins - 1)
    w = m[ok]
    cnt = np.bincount(which, weights=w, minlength=nbins)
    with np.errstate(invalid="ignore", divide="ignore"):
        om_b = np.bincount(which, weights=w * om, minlength=nbins) / cnt
        r_b = np.bincount(which, weights=w * r[ok], minlength=nbins) / cnt
        mr_b = np.bincount(which, weights=w * mr[ok], minlength=nbins) / cnt
        kep = np.sqrt(cfg.gravity.gconst * mr_b / r_b**3)
    good = cnt > 0
    return {"m_r": mr_b[good] / MSUN_CGS, "r": r_b[good], "omega": om_b[good],
            "omega_kepler": kep[good]}


def rigid_mass(profile: dict[str, np.ndarray], tol: float = 0.1) -> float:
    """The largest M_r up to which Omega stays within ``tol`` of the mean of the inner three
    bins (how far the core rotates rigidly; 0 if not even there)."""
    om = profile["omega"]
    if om.size < 3:
        return math.nan
    ref = float(np.mean(om[:3]))
    bad = np.flatnonzero(np.abs(om - ref) > tol * abs(ref))
    last = int(bad[0]) - 1 if bad.size else om.size - 1
    return float(profile["m_r"][last]) if last >= 0 else 0.0


def measure(cfg: Config, state: ParticleState) -> dict[str, float]:
    """The state's separation, Lz, mixing number and rigid-rotation extent (of the state
    alone: Lz/Lz0 needs the run's series, :func:`report`)."""
    c1, c2 = centres(state)
    d12 = float(np.linalg.norm(c1 - c2))
    m = state.mass
    lz = float(np.sum(m * (state.pos[:, 0] * state.vel[:, 1] - state.pos[:, 1] * state.vel[:, 0])))
    vcom = (m[:, None] * state.vel).sum(axis=0) / m.sum()
    dv = state.vel - vcom
    unbound = 0.5 * np.einsum("ij,ij->i", dv, dv) + state.phi > 0
    prof = omega_profile(cfg, state)
    out = {"time": float(state.time), "n": state.n, "separation": d12,
           "separation_rs": d12 / cfg.scene.radius, "lz": lz,
           "unbound": float(m[unbound].sum()) / MSUN_CGS, "rigid_mass": rigid_mass(prof)}
    out.update(mixing(cfg, state))
    return out


def series_summary(cfg: Config, series: dict[str, np.ndarray], diag: dict[str, np.ndarray]) -> dict:
    """What the time series show: RL overflow, coalescence, Lz through and after the braking,
    the energy budget."""
    p = cfg.scene
    period = braking_period(cfg)
    t = series["time"]
    out: dict[str, object] = {"braking_period": period, "keplerian_period": keplerian_period(cfg),
                              "t_end": float(t[-1]), "t_end_over_p": float(t[-1] / period)}
    sep = series["separation"]
    out["separation_start"] = float(sep[0])
    out["separation_end"] = float(sep[-1])
    out["separation_min"] = float(sep.min())
    # Roche-lobe overflow: the first time 1 % of the stars' mass has crossed to the other star
    # (a few particles at the contact point cross long before, by noise)
    over = np.flatnonzero(series["transferred"] > RL_TRANSFER * 2.0 * p.mass)
    out["t_rl_overflow"] = float(t[over[0]]) if over.size else None
    out["separation_rl_overflow"] = float(sep[over[0]]) if over.size else None
    co = np.flatnonzero(sep < p.coalescence_separation * p.radius)
    out["t_coalescence"] = float(t[co[0]]) if co.size else None
    # Lz: what the braking torque's integral predicts, and conservation after P
    torque = series["braking_torque"]
    lz_pred = series["lz"][0] + np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (torque[1:] + torque[:-1]))])
    lz0 = float(series["lz"][0])
    out["lz_braking_error"] = float(np.max(np.abs(series["lz"] - lz_pred)) / abs(lz0))
    after = t > period
    if after.any():
        i = int(np.flatnonzero(after)[0])
        out["lz_at_p_over_lz0"] = float(series["lz"][i] / lz0)
        out["lz_expected_at_p_over_lz0"] = float(2.0 ** (-p.braking_k0))
        stop = int(over[0]) if over.size and over[0] > i else len(t)
        seg = series["lz"][i:stop]
        out["lz_drift_after_p"] = float(np.max(np.abs(seg / seg[0] - 1.0))) if seg.size else None
        segl = series["l_abs"][i:]
        out["l_drift_after_p_whole"] = float(np.max(np.abs(segl / segl[0] - 1.0)))
    # energy: e_tot - e_work is the constant of the motion
    e0 = float(diag["e_tot"][0])
    out["e_work_end"] = float(diag["e_work"][-1])
    out["energy_budget_error"] = float(np.max(np.abs(diag["e_budget"] - diag["e_budget"][0])) / abs(e0))
    out["energy_error_without_work"] = float(np.max(np.abs(diag["e_tot"] - e0)) / abs(e0))
    out["iad_fallbacks_max"] = int(series["iad_fallbacks"].max())
    out["few_neighbours_max"] = int(series["few_neighbours"].max())
    out["h_max_hits_max"] = int(diag["h_max_hits"].max())
    out["unbound_end"] = float(series["unbound"][-1])
    out["momentum_end"] = float(series["p_abs"][-1])
    out["steps"] = int(diag["step"][-1])
    return out


def report(cfg: Config, state: ParticleState, outdir: Path) -> dict:
    """merger_report.json: the series' summary, the end state's mixing and Omega(m)."""
    outdir = Path(outdir)
    series = read_series(outdir / "scene_diagnostics.csv")
    diag = read_diagnostics(outdir / "diagnostics.csv")
    res = series_summary(cfg, series, diag)
    res.update(measure(cfg, state))
    res["lz_lz0"] = res["lz"] / float(series["lz"][0])
    prof = omega_profile(cfg, state)
    with (outdir / "merger_omega.csv").open("w") as fh:
        fh.write("m_r_msun,r_cm,omega,omega_kepler\n")
        for row in zip(prof["m_r"], prof["r"], prof["omega"], prof["omega_kepler"]):
            fh.write(",".join(repr(float(v)) for v in row) + "\n")
    res.update(scheme=cfg.sph.scheme, method=cfg.sph.method_label, particles_per_star=state.n // 2, mass=cfg.scene.mass,
               radius=cfg.scene.radius, separation_rs_start=cfg.scene.separation)
    (outdir / "merger_report.json").write_text(json.dumps(res, indent=2) + "\n")
    co = res["t_coalescence"]
    print(f"wd_merger at t = {res['time']:.4g} s ({res['t_end_over_p']:.2f} P, {cfg.sph.method_label}, "
          f"N = {state.n}): separation {res['separation_start'] / cfg.scene.radius:.3f} -> "
          f"{res['separation_rs']:.3f} R_s, Lz/Lz0 = {res['lz_lz0']:.4f}, "
          f"coalescence {'at t = %.4g s' % co if co is not None else 'not reached'}, "
          f"mixing {res['mixing']:.3f}, |dE_budget|/E0 = {res['energy_budget_error']:.2g}",
          flush=True)
    return res


# ------------------------------------------------------------------ pictures and figures
def _star1(state: ParticleState) -> np.ndarray:
    return (state.star == 1).astype(np.float64)


def pictures(cfg: Config, state: ParticleState, meta) -> list[Picture]:
    """The orbital-plane density slice (Figs. 10-11) and the star-of-origin map (Fig. 13),
    about the centre of mass."""
    r = float(cfg.scene.radius)
    width = (cfg.scene.separation + 5.0) * r   # the tidal arms reach ~4 R_s
    c = None
    if state.n:
        c = tuple(float(x) for x in (state.mass[:, None] * state.pos).sum(axis=0) / state.mass.sum())
    tu = ("s", 1.0)
    return [Picture("slice", "density", units="g cm$^{-3}$", centre=c, width=width,
                    length_unit=("cm", 1.0), time_unit=tu, log=True),
            Picture("origin", "fraction from star 1", field=_star1, centre=c, width=width,
                    normalise=True, cmap="coolwarm", vmin=0.0, vmax=1.0, log=False,
                    length_unit=("cm", 1.0), time_unit=tu)]


def figures(cfg: Config, state: ParticleState, outdir: Path) -> list[Path]:
    """merger_orbit.png (separation and Lz/Lz0 against t/P, Fig. 12) and merger_omega.png
    (Omega against M_r with the Keplerian curve, Fig. 14)."""
    from matplotlib.figure import Figure
    outdir = Path(outdir)
    series = read_series(outdir / "scene_diagnostics.csv")
    period = braking_period(cfg)
    out = []
    fig = Figure(figsize=(10, 4), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    tp = series["time"] / period
    ax1.plot(tp, series["separation"] / 1e5, label=cfg.sph.method_label)
    ax1.axhline(PAPER_RL_SEPARATION / 1e5, color="grey", ls=":", label="paper's RL overflow")
    ax1.set_xlabel("t / P")
    ax1.set_ylabel("d12 (km)")
    ax1.legend()
    ax2.plot(tp, series["lz_lz0"], label="Lz / Lz0")
    ax2.axvline(1.0, color="grey", ls=":")
    ax2.set_xlabel("t / P")
    ax2.set_ylabel("Lz / Lz0")
    fig.suptitle(f"wd_merger ({cfg.sph.method_label}, N = {state.n}, P = {period:.3g} s)")
    path = outdir / "merger_orbit.png"
    fig.savefig(path, dpi=110)
    out.append(path)
    prof = omega_profile(cfg, state)
    fig = Figure(figsize=(6, 4.5), layout="constrained")
    ax = fig.subplots()
    ax.plot(prof["m_r"], prof["omega"], "o-", ms=3, label=f"{cfg.sph.method_label}, t = {state.time:.4g} s")
    ax.plot(prof["m_r"], prof["omega_kepler"], "k--", label="Keplerian")
    ax.set_xlabel("M_r (Msun)")
    ax.set_ylabel("Omega (rad/s)")
    ax.set_yscale("log")
    ax.legend()
    path = outdir / "merger_omega.png"
    fig.savefig(path, dpi=110)
    out.append(path)
    return out
