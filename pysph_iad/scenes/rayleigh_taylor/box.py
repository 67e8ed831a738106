"""The Rayleigh-Taylor box: set-up, terms, the mode amplitude and its growth rate against
linear theory (the scene object is :data:`pysph_iad.scenes.rayleigh_taylor.SCENE`).

The gas fills the &domain box (x periodic, y from box_lo to box_hi); below and above it the
same profile continues into two layers of frozen particles (``frozen`` = 1, zero velocity,
u and position fixed: the walls), each thicker than two kernel supports so that every gas
particle's neighbours, and their own neighbours, are all there. Equal-mass particles in rows
(:func:`pysph_iad.scenes.ics.strata.strata`), density rho(y) = rho_l + (rho_h - rho_l)/(1 +
exp(-(y - y0)/delta)) with y0 the middle of the box, pressure hydrostatic, P(y) = p_interface +
g int_y^y0 rho dy, u = P / ((gamma - 1) rho(y)). The mode: v_y = A cos(k x) exp(-k |y - y0|)
and its divergence-free v_x (the sharp interface's eigenfunction shape); the amplitude is
McNally's Fourier integral about y0 over the gas (:mod:`pysph_iad.scenes.mode_growth`), so
this seed starts at M = A/2.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from pysph_iad.config.schema import Config
from pysph_iad.core.state import ParticleState
from pysph_iad.geometry.kernels import eta_from_nb
from pysph_iad.reference.linear_modes import rt_rate, rt_sharp_rate
from pysph_iad.scenes.base import Picture
from pysph_iad.scenes.ics.strata import strata
from pysph_iad.scenes.mode_growth import add_growth_fit, growth_figure, mode_amplitude, series, write_report


def _box(cfg: Config) -> tuple[float, float, float, float]:
    d = cfg.domain
    return d.box_lo[0], d.box_hi[0], d.box_lo[1], d.box_hi[1]


def interface(cfg: Config) -> float:
    x_lo, x_hi, y_lo, y_hi = _box(cfg)
    return 0.5 * (y_lo + y_hi)


def density(cfg: Config, y: np.ndarray) -> np.ndarray:
    p = cfg.scene
    y = np.asarray(y, dtype=float)
    if p.delta <= 0:
        return np.where(y >= interface(cfg), p.rho_heavy, p.rho_light)
    with np.errstate(over="ignore"):
        return p.rho_light + (p.rho_heavy - p.rho_light) / (1.0 + np.exp(-(y - interface(cfg)) / p.delta))


def wall_width(cfg: Config) -> float:
    """The frozen layers' thickness: &rayleigh_taylor wall_width, or 4h of the light gas
    (its h is the larger, sqrt(2) that of the heavy gas), plus one spacing."""
    p = cfg.scene
    if p.wall_width > 0:
        return p.wall_width
    dx = 1.0 / p.nside
    return 4.0 * eta_from_nb(cfg.sph.nb, 2) * dx + dx


def wavenumber(cfg: Config) -> float:
    return 2.0 * np.pi / cfg.scene.wavelength


def pressure(cfg: Config, y: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Hydrostatic P(y) = p_interface + g int_y^y0 rho dy' on [lo, hi]."""
    p = cfg.scene
    ys = np.linspace(lo, hi, 40001)
    r = density(cfg, ys)
    mu = np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(ys))])
    mu0 = np.interp(interface(cfg), ys, mu)
    return p.p_interface - p.g * (np.interp(y, ys, mu) - mu0)


def setup(cfg: Config, outdir: Path | None = None) -> ParticleState:
    p = cfg.scene
    x_lo, x_hi, y_lo, y_hi = _box(cfg)
    w = wall_width(cfg)
    mass0 = p.rho_light / p.nside**2
    pos, _, mass = strata(lambda y: density(cfg, y), x_lo, x_hi, y_lo - w, y_hi + w, mass0)
    n = pos.shape[0]
    y = pos[:, 1]
    frozen = ((y < y_lo) | (y > y_hi)).astype(np.int8)
    gas = frozen == 0
    k = wavenumber(cfg)
    y0 = interface(cfg)
    shape = np.exp(-k * np.abs(y - y0))
    vel = np.zeros((n, 3))
    vel[gas, 1] = p.amplitude * np.cos(k * (pos[gas, 0] - x_lo)) * shape[gas]
    vel[gas, 0] = p.amplitude * np.sin(k * (pos[gas, 0] - x_lo)) * np.sign(y[gas] - y0) * shape[gas]
    rho = density(cfg, y)
    u = pressure(cfg, y, y_lo - w, y_hi + w) / ((cfg.eos.gamma - 1.0) * rho)
    h = eta_from_nb(cfg.sph.nb, 2) * np.sqrt(mass / rho)
    return ParticleState(pos=pos, vel=vel, mass=np.full(n, mass), u=u, h=h, ids=np.arange(1, n + 1),
                         frozen=frozen)


def terms(cfg: Config) -> list:
    """Uniform gravity along -y, then the frozen walls (last: they zero their rates after
    every other term)."""
    from pysph_iad.physics.terms.external import Frozen, UniformGravity
    return [UniformGravity((0.0, -cfg.scene.g, 0.0)), Frozen()]


def amplitude(cfg: Config, state: ParticleState) -> float:
    return mode_amplitude(state.pos, state.vel, state.mass, state.rho, wavenumber(cfg),
                          (interface(cfg),), x0=_box(cfg)[0], select=state.frozen == 0)


def monitor(cfg: Config, state: ParticleState) -> dict[str, float]:
    """The amplitude, the kinetic energy of the vertical motion of the gas, and ``work``
    = -sum m g y over the gas: its change from the start is the work gravity has done (the
    potential energy released), which with e_kin + e_int closes the energy budget."""
    gas = state.frozen == 0
    return {"amplitude": amplitude(cfg, state),
            "e_kin_y": 0.5 * float(np.sum(state.mass[gas] * state.vel[gas, 1] ** 2)),
            "work": -cfg.scene.g * float(np.sum(state.mass[gas] * state.pos[gas, 1]))}


def linear_rates(cfg: Config) -> dict[str, float]:
    p = cfg.scene
    k = wavenumber(cfg)
    x_lo, x_hi, y_lo, y_hi = _box(cfg)
    sharp = rt_sharp_rate(k, p.g, p.rho_heavy, p.rho_light)
    if p.delta > 0:
        smooth = rt_rate(k, p.g, lambda y: density(cfg, y), y_lo, y_hi, 800)
    else:
        smooth = sharp
    return {"rate_sharp": sharp, "rate_smooth": smooth,
            "atwood": (p.rho_heavy - p.rho_light) / (p.rho_heavy + p.rho_light)}


def measure(cfg: Config, state: ParticleState, outdir: Path | None = None) -> dict[str, float]:
    p = cfg.scene
    out: dict[str, float] = {"time": float(state.time), "n": state.n,
                             "n_frozen": int(np.count_nonzero(state.frozen)),
                             "amplitude": amplitude(cfg, state)}
    out.update(linear_rates(cfg))
    return add_growth_fit(out, outdir, p.fit_start, p.fit_end, state.time)


def report(cfg: Config, state: ParticleState, outdir: Path) -> dict[str, float]:
    result = write_report(measure(cfg, state, outdir), cfg, outdir, "rt_growth.json",
                          "Rayleigh-Taylor", ("linear, smoothed interface", "sqrt(A k g)"))
    return result


def figures(cfg: Config, state: ParticleState, outdir: Path) -> list[Path]:
    p = cfg.scene
    t, a = series(outdir)
    r = linear_rates(cfg)
    path = growth_figure([(f"{cfg.sph.method_label}", t, a)],
                         [("linear, smoothed interface", r["rate_smooth"]), ("sqrt(A k g)", r["rate_sharp"])],
                         max(float(a[0]), 1e-6), (p.fit_start, min(p.fit_end, float(state.time))),
                         f"Rayleigh-Taylor, A = {r['atwood']:.3g}, g = {p.g:g}, delta = {p.delta:g}, "
                         f"N = {state.n}", Path(outdir) / "rt_growth.png")
    return [path]


def pictures(cfg: Config, state: ParticleState, meta) -> list[Picture]:
    x_lo, x_hi, y_lo, y_hi = _box(cfg)
    w = wall_width(cfg)
    return [Picture("slice", "density", centre=(0.5 * (x_lo + x_hi), 0.5 * (y_lo + y_hi), 0.0),
                    width=y_hi - y_lo + 2 * w)]
