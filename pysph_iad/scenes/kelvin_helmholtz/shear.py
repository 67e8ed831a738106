"""The Kelvin-Helmholtz shear layer: set-up, the mode amplitude, the growth-rate fit against
linear theory (the scene object is :data:`pysph_iad.scenes.kelvin_helmholtz.SCENE`).

Set-up (McNally et al. 2012, their eqs. 1-4, on any box): with y measured from box_lo in units
of the box height L_y, rho = rho1 - rho_m exp((y - 1/4)/delta) for y < 1/4, rho2 + rho_m
exp((1/4 - y)/delta) for 1/4 <= y < 1/2, and mirrored about 1/2 (rho_m = (rho1 - rho2)/2;
delta in box units), v_x likewise between v1 and v2; P uniform; v_y = A sin(k x). Equal-mass
particles in rows (:func:`pysph_iad.scenes.ics.strata.strata`): square cells of side sqrt(m/rho)
in each layer, nside per unit length at rho1, so a density ratio of 2 is sqrt(2) more
particles per length in the band, and the rows follow the smoothed profile. u = P / ((gamma -
1) rho(y)) from the profile at each particle.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from pysph_iad.config.schema import Config
from pysph_iad.core.state import ParticleState
from pysph_iad.geometry.kernels import eta_from_nb
from pysph_iad.reference.linear_modes import kh_rate, kh_sharp_rate
from pysph_iad.scenes.base import Picture
from pysph_iad.scenes.ics.strata import strata
from pysph_iad.scenes.mode_growth import add_growth_fit, growth_figure, mode_amplitude, series, write_report


def _box(cfg: Config) -> tuple[float, float, float, float]:
    d = cfg.domain
    return d.box_lo[0], d.box_hi[0], d.box_lo[1], d.box_hi[1]


def profile(a1: float, a2: float, delta: float, y: np.ndarray, y_lo: float, height: float) -> np.ndarray:
    """McNally's smoothed two-layer profile between a1 (outer) and a2 (band) at heights y."""
    s = np.mod((np.asarray(y, dtype=float) - y_lo) / height, 1.0)
    am = 0.5 * (a1 - a2)
    if delta <= 0:
        return np.where((s >= 0.25) & (s < 0.75), a2, a1)
    dl = delta / height
    with np.errstate(over="ignore"):
        return np.select([s < 0.25, s < 0.5, s < 0.75],
                         [a1 - am * np.exp((s - 0.25) / dl), a2 + am * np.exp((0.25 - s) / dl),
                          a2 + am * np.exp((s - 0.75) / dl)],
                         a1 - am * np.exp((0.75 - s) / dl))


def density(cfg: Config, y: np.ndarray) -> np.ndarray:
    p = cfg.scene
    x_lo, x_hi, y_lo, y_hi = _box(cfg)
    return profile(p.rho1, p.rho2, p.delta, y, y_lo, y_hi - y_lo)


def velocity(cfg: Config, y: np.ndarray) -> np.ndarray:
    p = cfg.scene
    x_lo, x_hi, y_lo, y_hi = _box(cfg)
    return profile(p.v1, p.v2, p.delta, y, y_lo, y_hi - y_lo)


def wavenumber(cfg: Config) -> float:
    return 2.0 * np.pi / cfg.scene.wavelength


def layers(cfg: Config) -> tuple[float, float]:
    x_lo, x_hi, y_lo, y_hi = _box(cfg)
    return (y_lo + 0.25 * (y_hi - y_lo), y_lo + 0.75 * (y_hi - y_lo))


def setup(cfg: Config, outdir: Path | None = None) -> ParticleState:
    p = cfg.scene
    x_lo, x_hi, y_lo, y_hi = _box(cfg)
    mass0 = p.rho1 / p.nside**2
    pos, _, mass = strata(lambda y: density(cfg, y), x_lo, x_hi, y_lo, y_hi, mass0)
    n = pos.shape[0]
    vel = np.zeros((n, 3))
    vel[:, 0] = velocity(cfg, pos[:, 1])
    vel[:, 1] = p.amplitude * np.sin(wavenumber(cfg) * (pos[:, 0] - x_lo))
    rho = density(cfg, pos[:, 1])
    u = p.pressure / ((cfg.eos.gamma - 1.0) * rho)
    h = eta_from_nb(cfg.sph.nb, 2) * np.sqrt(mass / rho)
    return ParticleState(pos=pos, vel=vel, mass=np.full(n, mass), u=u, h=h, ids=np.arange(1, n + 1))


def amplitude(cfg: Config, state: ParticleState) -> float:
    return mode_amplitude(state.pos, state.vel, state.mass, state.rho, wavenumber(cfg), layers(cfg),
                          x0=_box(cfg)[0])


def monitor(cfg: Config, state: ParticleState) -> dict[str, float]:
    return {"amplitude": amplitude(cfg, state),
            "e_kin_y": 0.5 * float(np.sum(state.mass * state.vel[:, 1] ** 2))}


def linear_rates(cfg: Config) -> dict[str, float]:
    """The sharp-layer rate k |dv| sqrt(rho1 rho2)/(rho1 + rho2) and the smoothed profile's
    incompressible rate (the eigenvalue problem of :mod:`pysph_iad.reference.linear_modes`)."""
    p = cfg.scene
    k = wavenumber(cfg)
    x_lo, x_hi, y_lo, y_hi = _box(cfg)
    sharp = kh_sharp_rate(k, p.v1 - p.v2, p.rho1, p.rho2)
    if p.delta > 0:
        n = int(min(1600, max(400, 10 * (y_hi - y_lo) / p.delta)))
        smooth = kh_rate(k, lambda y: density(cfg, y), lambda y: velocity(cfg, y), y_lo, y_hi, n)
    else:
        smooth = sharp
    return {"rate_sharp": sharp, "rate_smooth": smooth}


def measure(cfg: Config, state: ParticleState, outdir: Path | None = None) -> dict[str, float]:
    """The amplitude now; with the run's series (``outdir``: its scene_diagnostics.csv) the
    growth rate fitted over [fit_start, min(fit_end, t)] and its ratios to the linear rates."""
    p = cfg.scene
    out: dict[str, float] = {"time": float(state.time), "n": state.n,
                             "amplitude": amplitude(cfg, state), "amplitude_0": p.amplitude}
    out.update(linear_rates(cfg))
    add_growth_fit(out, outdir, p.fit_start, p.fit_end, state.time)
    out["amplitude_0"] = p.amplitude          # the seed (the series' first value is after it)
    return out


def report(cfg: Config, state: ParticleState, outdir: Path) -> dict[str, float]:
    result = write_report(measure(cfg, state, outdir), cfg, outdir, "kh_growth.json",
                          "Kelvin-Helmholtz", ("linear, smoothed layer", "sharp layer"))
    return result


def figures(cfg: Config, state: ParticleState, outdir: Path) -> list[Path]:
    p = cfg.scene
    t, a = series(outdir)
    r = linear_rates(cfg)
    path = growth_figure([(f"{cfg.sph.method_label}", t, a)],
                         [("linear, smoothed layer", r["rate_smooth"]), ("linear, sharp layer", r["rate_sharp"])],
                         max(p.amplitude, 1e-6), (p.fit_start, min(p.fit_end, float(state.time))),
                         f"Kelvin-Helmholtz, rho2/rho1 = {p.rho2 / p.rho1:g}, delta = {p.delta:g}, "
                         f"N = {state.n}", Path(outdir) / "kh_growth.png")
    return [path]


def pictures(cfg: Config, state: ParticleState, meta) -> list[Picture]:
    return [Picture("slice", "density")]
