"""Thermal conduction (eqs. 24-25) and the thermal-wave scene (the paper's section 4).

The operator: sum m u conserved to round-off, a uniform temperature left exactly alone, heat
flowing from hot to cold (which settles the sign the paper prints unclearly), the Laplacian it
approximates, and the stability of the diffusion step. The scene: the error against eq. 26
falls with resolution, and IAD0 is closer to eq. 26 than STD at small neighbour numbers (the
paper's Figs. 15-16) -- measured, not tuned (the numbers are in the README's table).
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from helpers import clustered_state, lattice_state, solver

from pysph_iad.config.schema import ConductionConfig
from pysph_iad.core.errors import ConfigError
from pysph_iad.core.extension import _core
from pysph_iad.core.state import ParticleState
from pysph_iad.run.driver import run
from pysph_iad.scenes import thermal_wave as tw
from pysph_iad.scenes.loader import config_from_text, load_config
from pysph_iad.timestepping.integrator import kdk_step
from pysph_iad.timestepping.step import Step

ROOT = Path(__file__).resolve().parents[1]
SCHEMES = ["std", "iad0"]


def conduction_solver(scheme: str, nb: float = 50.0, periodic: bool = True, kappa: float = 1.0,
                      c_v: float = 1.0, evolve: str = "energy_only") -> Step:
    return solver(3, scheme=scheme, periodic=periodic, nb=nb, run={"evolve": evolve},
                  conduction={"enabled": True, "kappa": kappa, "c_v": c_v})


def rate(s: Step, state: ParticleState, u: np.ndarray, kappa: np.ndarray | None = None,
         c_v: np.ndarray | None = None) -> np.ndarray:
    """The conduction du/dt of u on the geometry the solver last computed (per-particle kappa
    and c_v through the Fortran interface itself)."""
    n = state.n
    term = s.term("conduction")
    kappa = np.full(n, term.kappa) if kappa is None else np.ascontiguousarray(kappa)
    c_v = np.full(n, term.c_v) if c_v is None else np.ascontiguousarray(c_v)
    dudt = np.zeros(n)
    _core.conduction(3, state.pos.T, state.mass, state.rho, state.h, np.ascontiguousarray(u), c_v,
                     kappa, s.cij, s.search.noff, s.search.nnb, s.search.nlist, s.domain.boxsize, s.domain.periodic,
                     s.kernel.table, s.gradient.id, dudt)
    return dudt


def random_open_state(n: int, seed: int) -> ParticleState:
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-0.5, 0.5, (n, 3))
    return ParticleState(pos=pos, vel=np.zeros((n, 3)), mass=rng.uniform(0.5, 1.5, n) / n,
                         u=np.ones(n), h=np.full(n, 0.1), ids=np.arange(n))


def sets(case: str) -> tuple[ParticleState, bool]:
    if case == "random_open":
        return random_open_state(1500, seed=1), False
    if case == "clustered_open":
        return clustered_state(1500, seed=2), False
    return lattice_state(3, 12, jitter=0.3, seed=3, nb=50), True  # perturbed, periodic


# --- the operator ---------------------------------------------------------------------------

@pytest.mark.parametrize("scheme", SCHEMES + ["iad0_vector"])
@pytest.mark.parametrize("case", ["random_open", "clustered_open", "perturbed_periodic"])
def test_total_thermal_energy_is_conserved(scheme: str, case: str) -> None:
    state, periodic = sets(case)
    s = conduction_solver(scheme, periodic=periodic)
    s.compute(state)
    rng = np.random.default_rng(7)
    u = rng.uniform(1.0, 3.0, state.n)
    kappa = rng.uniform(0.5, 2.0, state.n)     # per particle: the pair terms must stay antisymmetric
    c_v = rng.uniform(0.5, 2.0, state.n)
    dudt = rate(s, state, u, kappa, c_v)
    m = state.mass
    assert np.sum(m * np.abs(dudt)) > 0
    assert abs(np.sum(m * dudt)) / np.sum(m * np.abs(dudt)) < 1e-13


@pytest.mark.parametrize("scheme", SCHEMES)
def test_uniform_temperature_stays_uniform(scheme: str) -> None:
    state, periodic = sets("random_open")
    s = conduction_solver(scheme, periodic=periodic)
    s.compute(state)
    rng = np.random.default_rng(8)
    # same u and c_v everywhere: T_a - T_b is exactly zero
    assert np.all(rate(s, state, np.full(state.n, 2.5)) == 0.0)
    # per-particle c_v, u = c_v T: T equal up to one rounding of u / c_v
    c_v = rng.uniform(0.5, 2.0, state.n)
    kappa = np.ones(state.n)
    ref = np.abs(rate(s, state, c_v * 2.5 * (1.0 + 0.1 * rng.random(state.n)), kappa, c_v)).max()
    assert np.abs(rate(s, state, c_v * 2.5, kappa, c_v)).max() < 1e-13 * ref


@pytest.mark.parametrize("scheme", SCHEMES)
def test_heat_flows_from_hot_to_cold(scheme: str) -> None:
    """The sign: with r_ab = x_a - x_b, du_a/dt has (T_a - T_b) (SPEC); the paper's printed
    (T_b - T_a) would heat the hot side. Particle by particle the hot side cools and the cold
    side warms (the pair weights r_ab . G_ab / r^2 are negative in both schemes), and a run
    stays within the initial temperatures."""
    state, _ = sets("perturbed_periodic")
    s = conduction_solver(scheme, periodic=True)
    hot = np.abs(state.pos[:, 0]) < 0.25
    state.u[:] = np.where(hot, 2.0, 1.0)
    s.compute(state)
    hot = np.abs(state.pos[:, 0]) < 0.25  # (the tree reordered the particles)
    dudt = state.dudt
    assert np.all(dudt[hot] <= 0.0) and np.all(dudt[~hot] >= 0.0)
    assert dudt[hot].sum() < 0.0 < dudt[~hot].sum()
    mean_hot0 = np.average(state.u[hot], weights=state.mass[hot])
    report = s.compute(state)
    state.dt = report.dt
    for _ in range(10):
        state, report = kdk_step(state, s, report.dt)
    assert np.average(state.u[hot], weights=state.mass[hot]) < mean_hot0
    assert state.u.min() >= 1.0 - 1e-12 and state.u.max() <= 2.0 + 1e-12


@pytest.mark.parametrize("nb, scheme, lo, hi", [
    (100, "std", 0.97, 1.0), (100, "iad0", 0.97, 1.0),
    (25, "iad0", 0.97, 1.0),
    (25, "std", 0.3, 0.6),   # measured 0.46: STD's lattice sums are far from the integrals
])
def test_laplacian_on_a_lattice(nb: float, scheme: str, lo: float, hi: float) -> None:
    """du/dt = alpha lap(u) for u = cos(k x) (k h = 0.3-0.6) on a periodic cubic lattice with
    masses for rho = 1. IAD0 normalises by the lattice's own second moment (tau), so it keeps
    the diffusivity with 25 neighbours; STD's kernel-gradient sum loses half of it -- which is
    why STD falls far behind at nb = 25 in Fig. 15."""
    state = lattice_state(3, 16, nb=nb)
    conduction_solver(scheme, nb=nb).compute(state)
    state.mass = state.mass / state.rho   # rho = 1 exactly (a uniform factor on a lattice)
    s = conduction_solver(scheme, nb=nb)
    s.compute(state)
    k = 2.0 * np.pi
    u = np.cos(k * state.pos[:, 0])
    ratio = np.sum(rate(s, state, u) * u) / np.sum(-k * k * u * u)
    assert lo < ratio < hi, ratio


@pytest.mark.parametrize("scheme", SCHEMES)
def test_diffusion_step_is_stable_with_margin(scheme: str) -> None:
    """The documented constant: the largest decay rate lambda of the operator (power
    iteration) on a jittered lattice of equal masses, times the step min(C rho c_v h^2 / kappa)
    with the default C = 0.08, stays near 1 (measured 0.97 for iad0, 0.6 for std): half the
    predictor-corrector's stability limit of 2."""
    state = lattice_state(3, 12, jitter=0.3, seed=5, nb=50)
    s = conduction_solver(scheme, nb=50)
    report = s.compute(state)
    assert report.dt_criterion == "conduction"
    assert report.dt == pytest.approx(0.08 * np.min(state.rho * state.h**2), rel=1e-12)
    v = np.random.default_rng(1).normal(size=state.n)
    for _ in range(150):
        w = -rate(s, state, v)
        lam = np.dot(v, state.mass * w) / np.dot(v, state.mass * v)
        v = w / np.linalg.norm(w)
    assert 0.3 < lam * report.dt < 1.1, lam * report.dt


def test_conduction_joins_the_hydro_step_and_is_off_by_default() -> None:
    """In a full hydro evaluation conduction adds to du/dt after the forces, and its step joins
    the others; without it nothing changes, bit for bit."""
    plain = solver(3, scheme="iad0", nb=40)
    off = solver(3, scheme="iad0", nb=40, conduction={"enabled": False, "kappa": 5.0})
    on = conduction_solver("iad0", nb=40, evolve="full", kappa=1e-3)
    states = [lattice_state(3, 10, jitter=0.3, seed=6, nb=40, vel_scale=0.1) for _ in range(3)]
    reports = [sv.compute(st) for sv, st in zip((plain, off, on), states)]
    assert np.array_equal(states[0].dudt, states[1].dudt) and reports[0].dt == reports[1].dt
    assert np.array_equal(states[0].acc, states[2].acc)
    extra = states[2].dudt - states[0].dudt
    assert np.abs(extra).max() > 0
    assert abs(np.sum(states[2].mass * extra)) < 1e-13 * np.sum(states[2].mass * np.abs(extra))
    strong = conduction_solver("iad0", nb=40, evolve="full", kappa=1e3)
    st = states[0]
    assert strong.compute(st).dt_criterion == "conduction"


def test_energy_only_holds_particles_and_conserves_heat(tmp_path: Path) -> None:
    cfg = load_config(ROOT / "inputs/thermal_wave_perturbed.nml",
                      {"thermal_wave": {"nside": 10}, "sph": {"nb": 30.0},
                       "run": {"t_end": 0.06}, "output": {"plots": False, "dt_snap": 0.01}})
    res = run(cfg, output_dir=tmp_path, quiet=True)
    start = tw.setup(cfg)
    order = np.argsort(res.state.ids)
    assert np.array_equal(res.state.pos[order], start.pos)      # not one bit moved
    assert not res.state.vel.any() and not res.state.acc.any()
    import csv
    rows = list(csv.DictReader((tmp_path / "diagnostics.csv").open()))
    e = np.array([float(r["e_int"]) for r in rows])
    assert abs(e - e[0]).max() < 1e-13 * e[0] and len(rows) == res.steps + 1
    assert {r["dt_criterion"] for r in rows[1:]} <= {"conduction", "output", "t_end"}
    assert json.loads((tmp_path / "thermal_wave_errors.json").read_text())["l2"] == res.report["l2"]


def test_energy_only_restart_is_bit_identical_and_copies_nothing(tmp_path: Path, capfd) -> None:
    """The geometry computed once (tree order included) is rebuilt identically from a snapshot,
    and neither the conduction nor its time step makes f2py copy an array."""
    cfg = load_config(ROOT / "inputs/thermal_wave_perturbed.nml",
                      {"thermal_wave": {"nside": 8}, "sph": {"nb": 30.0}, "run": {"t_end": 0.07},
                       "output": {"plots": False, "dt_snap": 0.01}})
    capfd.readouterr()
    full = run(cfg, output_dir=tmp_path / "a", quiet=True)
    again = run(cfg, output_dir=tmp_path / "b", quiet=True, restart=full.snapshots[1])
    err = capfd.readouterr().err
    assert not [ln for ln in err.splitlines() if ln.startswith(("copied an array", "created an array"))], err
    a, b = np.argsort(full.state.ids), np.argsort(again.state.ids)
    assert np.array_equal(full.state.u[a], again.state.u[b])


# --- the thermal wave against eq. 26 --------------------------------------------------------

def wave(distribution: str, nb: float, scheme: str, nside: int, tmp: Path, t_end: float = 0.12) -> dict:
    nml = "inputs/thermal_wave.nml" if distribution == "lattice" else "inputs/thermal_wave_perturbed.nml"
    cfg = load_config(ROOT / nml, {"thermal_wave": {"nside": nside}, "run": {"t_end": t_end},
                                   "sph": {"nb": float(nb), "scheme": scheme},
                                   "output": {"plots": False, "dt_snap": t_end - 0.04}})
    return run(cfg, output_dir=tmp / f"{distribution}_{nb}_{scheme}_{nside}", quiet=True).report


@pytest.mark.parametrize("scheme", SCHEMES)
def test_error_against_eq26_falls_with_resolution(scheme: str, tmp_path: Path) -> None:
    coarse = wave("lattice", 50, scheme, 12, tmp_path, t_end=0.08)["l2"]
    fine = wave("lattice", 50, scheme, 20, tmp_path, t_end=0.08)["l2"]
    assert fine < 0.7 * coarse, (coarse, fine)


def test_initial_state_is_eq26(tmp_path: Path) -> None:
    cfg = load_config(ROOT / "inputs/thermal_wave.nml", {"thermal_wave": {"nside": 8}})
    state = tw.setup(cfg)
    assert state.time == 0.04 and tw.measure(cfg, state)["l2"] == 0.0
    # A multiplies u: the peak above u0 is A / (4 pi alpha t0)^1.5, a 3% bump on u0 = 1e3
    alpha = 3.9e9 / 9.1e6
    assert tw.u_exact(0.0, 0.04, 1e5, alpha, 1e3) == pytest.approx(1e3 + 1e5 / (4 * np.pi * alpha * 0.04) ** 1.5)


def test_perturbed_lattice_masses_give_uniform_density() -> None:
    cfg = load_config(ROOT / "inputs/thermal_wave_perturbed.nml",
                      {"thermal_wave": {"nside": 12}, "sph": {"nb": 50.0}})
    state = tw.setup(cfg)
    lo = np.array(cfg.domain.box_lo)
    spacing = 60.0 / 12
    lattice = (np.floor((state.pos - lo) / spacing) + 0.5) * spacing + lo
    disp = np.linalg.norm(state.pos - lattice, axis=1)
    assert disp.max() <= 0.3 * spacing * (1 + 1e-12) + 1e-9 and disp.max() > 0.25 * spacing
    _, _, rho = tw.uniform_density_masses(dataclasses.replace(
        cfg, scene=dataclasses.replace(cfg.scene, mass_iterations=0)), state.pos, state.mass, state.h)
    assert abs(rho.mean() - 1.0) < 0.01 and rho.std() < 0.06
    assert state.mass.max() / state.mass.min() < 20


@pytest.mark.parametrize("distribution", ["lattice", "perturbed"])
def test_iad0_closer_to_eq26_than_std_with_25_neighbours(distribution: str, tmp_path: Path) -> None:
    """The paper's finding (Figs. 15-16), and ours: at nb = 25 IAD0 is far closer to eq. 26 than
    STD on both distributions (16^3, t = 0.12 s: lattice L2 0.025 vs 0.52, perturbed 0.15 vs
    0.70)."""
    std = wave(distribution, 25, "std", 16, tmp_path)["l2"]
    iad0 = wave(distribution, 25, "iad0", 16, tmp_path)["l2"]
    assert iad0 < 0.5 * std, (iad0, std)


def test_schemes_agree_on_the_lattice_with_100_neighbours(tmp_path: Path) -> None:
    """The paper: above nb ~ 50 both schemes give similar results on the lattice."""
    std = wave("lattice", 100, "std", 16, tmp_path)["l2"]
    iad0 = wave("lattice", 100, "iad0", 16, tmp_path)["l2"]
    assert abs(iad0 - std) < 0.1 * std, (iad0, std)


def test_study_command_writes_figures_and_tables(tmp_path: Path, capsys) -> None:
    from pysph_iad.cli.main import main
    assert main(["thermal-wave-study", "--quick", "--nside", "10", "--nb", "25",
                 "--distribution", "lattice", "perturbed", "--output", str(tmp_path)]) == 0
    for png in ("thermal_wave_fig15_lattice.png", "thermal_wave_fig16_perturbed.png"):
        assert (tmp_path / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (tmp_path / "thermal_wave_l2.md").read_text()
    assert "| lattice | 25 | 1000 |" in md and "| perturbed | 25 | 1000 |" in md
    rows = (tmp_path / "thermal_wave_l2.csv").read_text().splitlines()
    assert rows[0].startswith("distribution,nb,scheme,n,steps,time,l2") and len(rows) == 5
    assert (tmp_path / "runs/perturbed_nb25_iad0/thermal_wave_errors.json").is_file()


# --- configuration --------------------------------------------------------------------------

TW = "&run scene = 'thermal_wave', t_end = 0.1, evolve = 'energy_only' /\n"
CON = "&conduction enabled = T, kappa = 3.9e9, c_v = 9.1e6 /\n"


def test_conduction_defaults_are_off() -> None:
    cfg = config_from_text("&run scene = 'sedov', t_end = 0.1 /")
    assert cfg.conduction == ConductionConfig()
    assert (cfg.conduction.enabled, cfg.conduction.kappa, cfg.conduction.c_v,
            cfg.conduction.courant) == (False, 0.0, 1.0, 0.08)
    assert cfg.run.evolve == "full"
    cfg = config_from_text(TW + CON)
    assert cfg.conduction.enabled and cfg.conduction.kappa == 3.9e9 and cfg.run.evolve == "energy_only"


@pytest.mark.parametrize("text, group, key, fragment", [
    (TW + "&conduction enabled = T, kappa = -1 /", "conduction", "kappa",
     "-1.0 is out of range: need kappa >= 0"),
    (TW + "&conduction enabled = T, kappa = 1, c_v = 0 /", "conduction", "c_v",
     "0.0 is out of range: need c_v > 0"),
    (TW + "&conduction enabled = T, kappa = 1, courant = 0.2 /", "conduction", "courant",
     "0.2 is out of range: need 0 < courant <= 0.15"),
    (TW + "&conduction enabled = 1, kappa = 1 /", "conduction", "enabled",
     "expected a logical (.true. or .false.), got the integer 1"),
    (TW + "&conduction enabled = T /", "conduction", "kappa", "must be > 0 when enabled"),
    (TW + "&conduction enabled = T, kappa = 1, kapa = 2 /", "conduction", "kapa",
     "did you mean 'kappa'?"),
    ("&run scene = 'thermal_wave', t_end = 0.1, evolve = 'energy' /\n" + CON, "run", "evolve",
     "'energy' is not one of 'full', 'energy_only'"),
    (TW, "run", "evolve", "'energy_only' evolves u by conduction alone"),
    (TW + CON + "&eos kind = 'polytrope', k_polytrope = 1 /", "conduction", "enabled",
     "a barotropic EOS (kind = 'polytrope') fixes u by rho"),
    (TW + CON + "&thermal_wave distribution = 'random' /", "thermal_wave", "distribution",
     "'random' is not one of 'lattice', 'perturbed'"),
    (TW + CON + "&thermal_wave perturb = 0.6 /", "thermal_wave", "perturb",
     "0.6 is out of range: need 0 <= perturb <= 0.5"),
    (TW + CON + "&thermal_wave t0 = 0 /", "thermal_wave", "t0", "need t0 > 0"),
])
def test_conduction_config_errors(text: str, group: str, key: str, fragment: str) -> None:
    with pytest.raises(ConfigError) as info:
        config_from_text(text, "x.nml")
    msg = str(info.value)
    assert msg.startswith(f"x.nml: &{group} {key}: "), msg
    assert fragment in msg and len(msg.splitlines()) == 1, msg


def test_shipped_namelists_load() -> None:
    for name in ("thermal_wave.nml", "thermal_wave_perturbed.nml"):
        cfg = load_config(ROOT / "inputs" / name)
        assert cfg.run.evolve == "energy_only" and cfg.conduction.enabled
        assert cfg.conduction.kappa == 3.9e9 and cfg.conduction.c_v == 9.1e6
        assert not any(cfg.domain.periodic)
