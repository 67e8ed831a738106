"""Spherical thermal wave through particles at rest (the paper's section 4, Figs. 15-16).

The medium (rho0 = 1 g cm^-3) starts from the analytic solution of the heat equation for a
point release (Landau & Lifshitz 1959; the paper's eq. 26) at t0 = 0.04 s,

    u(r, t) = A / (4 pi alpha t)^(3/2) exp(-r^2 / (4 alpha t)) + u0,   alpha = kappa / (c_v rho0),

and evolves by conduction alone (``&run evolve = 'energy_only'``). A multiplies u, not T: the
paper gives it in erg cm^3 g^-1, the units of the volume integral of u - u0, and the captions
of Figs. 15-16 say "the profile of internal energy is shown" (with A = 1e5 the wave is a 3%
bump on u0 = 1e3 at t0; were A to multiply T, the bump in u would be c_v x 31.6 K = 2.9e8
erg/g, 3e5 times u0). The particles sit on a cubic lattice, or on the lattice
perturbed by at most 0.3 spacings (the paper's "maximum perturbation amplitude 0.3 Delta":
each particle moves in a random direction, uniformly within a ball of that radius). Masses:
rho0 times the cell volume (the lattice cell; on the perturbed lattice the particle's Voronoi
cell), then a few iterations of m_a <- m_a rho0 / rho_a with the run's kernel and nb, in a
periodic copy of the box, so that the summation density is rho0 (on the lattice one iteration
gives every particle the same factor: identical particles, as in the paper). On the perturbed
lattice the two aims of the paper pull apart: Voronoi masses keep neighbours within a factor
2.4 of each other, but their summation density is 1.56 on average at nb = 25 (1.07 at 50,
1.02 at 100); three iterations bring it to 1 +- 3% (rms) at the price of neighbour mass ratios
up to 10 at nb = 25 (7 at 50, 5 at 100; 99% of particles below 4.9, 3.4, 2.7). The default
favours rho = 1, which is what eq. 26 assumes. The box itself is open: heat that
reaches its faces stays in (no flux out), so the box must be large enough for the wave -- the
shipped one still holds 99% of the heat at t = 0.12 s.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, Voronoi

from pysph_iad.config.schema import Config
from pysph_iad.core.state import ParticleState
from pysph_iad.geometry.kernels import Kernel, eta_from_nb
from pysph_iad.geometry.neighbours import SLACK, Domain, NeighbourSearch
from pysph_iad.scenes.base import ExactSolution, Picture
from pysph_iad.scenes.ics.lattice import cubic


def diffusivity(cfg: Config) -> float:
    """alpha = kappa / (c_v rho0), cm^2 s^-1."""
    return cfg.conduction.kappa / (cfg.conduction.c_v * cfg.scene.rho0)


def u_exact(r: np.ndarray, t: float, amplitude: float, alpha: float, u0: float) -> np.ndarray:
    """Eq. 26 in d = 3."""
    s = 4.0 * alpha * t
    return amplitude / (np.pi * s) ** 1.5 * np.exp(-np.asarray(r) ** 2 / s) + u0


def centre(cfg: Config) -> np.ndarray:
    return 0.5 * (np.array(cfg.domain.box_lo, dtype=float) + np.array(cfg.domain.box_hi, dtype=float))


def radius(cfg: Config, pos: np.ndarray) -> np.ndarray:
    return np.linalg.norm(pos - centre(cfg), axis=1)


def voronoi_volumes(pos: np.ndarray, lo: np.ndarray, hi: np.ndarray, layer: float) -> np.ndarray:
    """Volume of each point's Voronoi cell in the periodic box [lo, hi): the cells of the
    points themselves, bounded by periodic copies of the points within ``layer`` of the box."""
    ext = hi - lo
    ghosts = [pos]
    for shift in np.stack(np.meshgrid(*[[-1, 0, 1]] * 3, indexing="ij"), -1).reshape(-1, 3):
        if not shift.any():
            continue
        q = pos + shift * ext
        ghosts.append(q[np.all((q > lo - layer) & (q < hi + layer), axis=1)])
    vor = Voronoi(np.vstack(ghosts))
    vol = np.empty(pos.shape[0])
    for i in range(pos.shape[0]):
        region = vor.regions[vor.point_region[i]]
        if -1 in region:
            raise RuntimeError("thermal_wave set-up: an unbounded Voronoi cell (ghost layer too thin)")
        vol[i] = ConvexHull(vor.vertices[region]).volume
    return vol


def uniform_density_masses(cfg: Config, pos: np.ndarray, mass: np.ndarray,
                           h: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """m_a <- m_a rho0 / rho_a, mass_iterations times, with the run's kernel and nb in a
    periodic copy of the box (so that the faces of the open box do not bias it). Returns the
    masses, h and the final summation density, in the order of ``pos``."""
    p = cfg.scene
    ndim = cfg.domain.ndim
    n = pos.shape[0]
    kernel = Kernel.build(cfg.sph.kernel, cfg.sph.kernel_index, ndim, cfg.sph.ntab)
    domain = Domain.make(ndim, cfg.domain.box_lo, cfg.domain.box_hi, [True, True, True])
    search = NeighbourSearch(kernel, domain, eta_from_nb(cfg.sph.nb, ndim), cfg.sph.h_tol)
    state = ParticleState(pos=pos, vel=np.zeros((n, 3)), mass=mass, u=np.ones(n), h=h,
                          ids=np.arange(n))
    for it in range(p.mass_iterations + 1):
        search.sort(state)
        search.lists(state, SLACK)
        nfail = search.density(state, use_lists=True)
        if nfail or search.hratio_max > SLACK:
            nfail = search.density(state)  # h moved past the lists' slack: walk the tree
        if nfail:
            raise RuntimeError(f"thermal_wave set-up: h did not converge for {nfail} particles")
        if it < p.mass_iterations:
            state.mass = state.mass * (p.rho0 / state.rho)
    back = np.argsort(state.ids)
    return state.mass[back], state.h[back], state.rho[back]


def setup(cfg: Config, outdir: Path | None = None) -> ParticleState:
    from pysph_iad.scenes.thermal_wave import SCENE
    SCENE.check(cfg)  # (3D: done by the loader for a config read from a namelist)
    p = cfg.scene
    lo = np.array(cfg.domain.box_lo, dtype=float)
    hi = np.array(cfg.domain.box_hi, dtype=float)
    pos = cubic(3, p.nside, lo, hi)
    n = pos.shape[0]
    spacing = float(np.prod(hi - lo)) ** (1.0 / 3.0) / p.nside
    mass = np.full(n, p.rho0 * float(np.prod(hi - lo)) / n)
    if p.distribution == "perturbed" and p.perturb > 0:
        rng = np.random.default_rng(p.seed)
        direction = rng.normal(size=(n, 3))
        direction /= np.linalg.norm(direction, axis=1)[:, None]
        dist = p.perturb * spacing * rng.random(n) ** (1.0 / 3.0)  # uniform in the ball
        pos = lo + np.mod(pos + direction * dist[:, None] - lo, hi - lo)
        mass = p.rho0 * voronoi_volumes(pos, lo, hi, 3.0 * spacing)
    h = np.full(n, eta_from_nb(cfg.sph.nb, 3) * spacing)
    mass, h, _ = uniform_density_masses(cfg, pos, mass, h)
    u = u_exact(radius(cfg, pos), p.t0, p.amplitude, diffusivity(cfg), p.u0)
    return ParticleState(pos=pos, vel=np.zeros((n, 3)), mass=mass, u=u, h=h,
                         ids=np.arange(1, n + 1), time=p.t0)


def exact(cfg: Config, t: float) -> ExactSolution:
    """Eq. 26's u(r, t) about the box centre."""
    if not t > 0.0:
        raise ValueError(f"t = {t:g}: eq. 26 needs t > 0")
    p = cfg.scene
    alpha = diffusivity(cfg)
    return ExactSolution("eq. 26", lambda r: {"specific internal energy":
                                               u_exact(r, t, p.amplitude, alpha, p.u0)})


def measure(cfg: Config, state: ParticleState) -> dict[str, float]:
    """Errors against eq. 26 at the state's time, over all particles, mass-weighted:
    l2 = ||u - u_exact||_2 / ||u_exact - u0||_2 (relative to the wave, not to u0), and
    linf = max |u - u_exact| / (peak of u_exact - u0)."""
    p = cfg.scene
    alpha = diffusivity(cfg)
    r = radius(cfg, state.pos)
    ue = u_exact(r, state.time, p.amplitude, alpha, p.u0)
    err = state.u - ue
    m = state.mass
    peak = float(u_exact(0.0, state.time, p.amplitude, alpha, 0.0))
    c = int(np.argmin(r))
    return {"time": float(state.time), "n": state.n,
            "l2": float(np.sqrt(np.sum(m * err**2) / np.sum(m * (ue - p.u0) ** 2))),
            "linf": float(np.max(np.abs(err)) / peak),
            "u_centre": float(state.u[c]), "u_centre_exact": float(ue[c]),
            "heat": float(np.sum(m * (state.u - p.u0))),
            "heat_exact": float(p.amplitude * p.rho0)}


def report(cfg: Config, state: ParticleState, outdir: Path) -> dict[str, float]:
    """Written at the end of a run: the errors against eq. 26 (thermal_wave_errors.json)."""
    result: dict = measure(cfg, state)
    result.update(scheme=cfg.sph.scheme, method=cfg.sph.method_label, nb=cfg.sph.nb, distribution=cfg.scene.distribution,
                  nside=cfg.scene.nside)
    (Path(outdir) / "thermal_wave_errors.json").write_text(json.dumps(result, indent=2) + "\n")
    print(f"thermal wave at t = {result['time']:.4g} s ({cfg.sph.method_label}, nb {cfg.sph.nb:g}, "
          f"{cfg.scene.distribution}, N = {state.n}): L2 error {result['l2']:.4f} of the wave, "
          f"max error {100 * result['linf']:.2f}% of its peak")
    return result


def pictures(cfg: Config, state: ParticleState, meta) -> list[Picture]:
    """The specific internal energy (the wave) and the density, sliced through the centre
    (cgs: the box is in cm, t in s)."""
    c = tuple(float(x) for x in centre(cfg))
    common = dict(centre=c, length_unit=("cm", 1.0), time_unit=("s", 1.0))
    return [Picture("slice", "specific internal energy", field="u", units="erg g$^{-1}$",
                    normalise=True, cmap="inferno", **common),
            Picture("density", "density", units="g cm$^{-3}$", **common)]
