"""Paper I's 2D tests as scenes: the Noh wall-heating shock against its exact solution, the
Kelvin-Helmholtz and Rayleigh-Taylor modes against linear theory (and unseeded boxes that stay
quiet), the terms they add (uniform gravity, frozen walls) and the linear-theory solvers.

The runs are small versions of the shipped namelists; each tolerance is the measurement at
this size with its margin, stated where it is asserted (README "Paper I's 2D tests" has the
shipped-size numbers)."""
from __future__ import annotations

import shutil
import tempfile
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from helpers import lattice_state, solver

from pysph_iad.io.diagnostics import conserved
from pysph_iad.physics.terms.external import Frozen, UniformGravity
from pysph_iad.reference.linear_modes import kh_rate, kh_sharp_rate, rt_rate, rt_sharp_rate
from pysph_iad.studies.common import case_config, run_case
from pysph_iad.timestepping.integrator import kdk_step


# ---------------------------------------------------------------- the terms
def test_uniform_gravity_accelerates_the_box_and_its_work_closes_the_energy() -> None:
    """A periodic 2D box of gas (random velocities, jittered lattice) in g along -y, against
    the same box without g, both with the same fixed steps: the internal forces are
    antisymmetric, so the total momentum changes by exactly -g M t (to round-off); the field is
    uniform, so the gas's internal motion is the same with and without it (Galilean
    invariance: u the same to round-off), and e_kin + e_int changes by the work sum m v.g
    integrated over the steps (trapezoid rule) plus the same time-integration error as without
    g (1.3e-4 here, 3% of the work): closed to 1e-6 of the work (measured 1e-9)."""
    g = 0.7
    base = solver(2, nb=30)
    runs = {}
    for label, terms in (("g", [*base.terms, UniformGravity((0.0, -g, 0.0))]), ("free", base.terms)):
        s = base.with_terms(list(terms))
        st = lattice_state(2, 16, jitter=0.2, seed=2, nb=30, vel_scale=0.05)
        first = s.compute(st).dt
        dt = 0.5 * first if label == "g" else runs["g"][3]
        p0, c0, work = (st.mass[:, None] * st.vel).sum(axis=0), conserved(st), 0.0
        for _ in range(20):
            w0 = s.energy_rate(st)
            st, _ = kdk_step(st, s, dt)
            work += 0.5 * (w0 + s.energy_rate(st)) * dt
        c1 = conserved(st)
        de = (c1["e_kin"] + c1["e_int"]) - (c0["e_kin"] + c0["e_int"])
        runs[label] = (st, p0, de, dt, work)
    st, p0, de, dt, work = runs["g"]
    m = st.mass.sum()
    p1 = (st.mass[:, None] * st.vel).sum(axis=0)
    np.testing.assert_allclose(p1[1] - p0[1], -g * m * st.time, rtol=1e-10)
    assert abs(p1[0] - p0[0]) < 1e-12 * m
    free = runs["free"]
    assert free[4] == 0.0 and abs(work) > 0
    o1, o2 = np.argsort(st.ids), np.argsort(free[0].ids)
    np.testing.assert_allclose(st.u[o1], free[0].u[o2], rtol=1e-9)
    assert abs(de - free[2] - work) < 1e-6 * abs(work), (de, free[2], work)


def test_frozen_particles_keep_their_state_bit_for_bit_and_push_the_gas() -> None:
    """A quarter of a moving, jittered box frozen: after 10 steps their positions, velocities
    (zero) and u are exactly the set-up's, while the gas moved; the frozen term zeroes their
    rates only (the gas next to them feels their pressure: its rates differ from a run in which
    they are gas too only near them, not everywhere)."""
    base = solver(2, nb=30)
    s = base.with_terms([*base.terms, UniformGravity((0.0, -0.5, 0.0)), Frozen()])
    st = lattice_state(2, 16, jitter=0.2, seed=4, nb=30, vel_scale=0.05)
    st.ensure_fields(("frozen",))
    held = st.pos[:, 1] < -0.25
    st.frozen[held] = 1
    st.vel[held] = 0.0
    ids = st.ids[held]
    pos0, u0 = st.pos[held].copy(), st.u[held].copy()
    order0 = np.argsort(ids)
    rep = s.compute(st)
    for _ in range(10):
        st, rep = kdk_step(st, s, rep.dt)
    now = np.isin(st.ids, ids)
    order = np.argsort(st.ids[now])
    np.testing.assert_array_equal(st.pos[now][order], pos0[order0])
    np.testing.assert_array_equal(st.u[now][order], u0[order0])
    assert np.all(st.vel[now] == 0.0) and np.all(st.acc[now] == 0.0)
    assert np.abs(st.vel[~now, 1]).mean() > 0.01          # the gas falls


# ---------------------------------------------------------------- linear theory
def test_rt_eigenvalue_solver_tends_to_sqrt_akg_as_the_interface_sharpens() -> None:
    """The smoothed interface's rate rises towards sqrt(A k g) as delta -> 0 (measured: 1.147,
    1.302, 1.399 at delta = 0.025, 0.01, 0.003 against 1.447; 800 points agree with 400 to 1e-6)
    and the grid has converged: a linear extrapolation in delta of the two smallest widths is
    within 1% of the sharp rate."""
    k, g = 4 * np.pi, 0.5
    sharp = rt_sharp_rate(k, g, 2.0, 1.0)
    assert sharp == pytest.approx(np.sqrt(k * g / 3))
    rates = [rt_rate(k, g, lambda y, d=d: 1 + 1 / (1 + np.exp(-(y - 0.5) / d)), 0.0, 1.0, 400)
             for d in (0.025, 0.01, 0.005)]
    assert rates[0] < rates[1] < rates[2] < sharp
    extrap = rates[2] + (rates[2] - rates[1]) * 0.005 / 0.005
    assert extrap == pytest.approx(sharp, rel=0.01), (rates, sharp)


def test_kh_eigenvalue_solver_tends_to_the_sharp_layer_rate() -> None:
    """McNally's profile (k = 4 pi, rho 1 | 2, dv = 1): the rates rise towards k dv sqrt(rho1
    rho2)/(rho1 + rho2) = 5.924 as delta -> 0 (measured with 800-1600 points: 3.025 at delta =
    0.025, 4.481 at 0.01, 5.140 at 0.005, 5.513 at 0.0025), nearly linearly in k delta at small
    widths: the linear extrapolation from 0.01 and 0.005 (400 points) is within 4% of the sharp
    rate (measured 2.5% below; 0.005 and 0.0025 extrapolate to 1%, too slow here)."""
    from pysph_iad.scenes.kelvin_helmholtz.shear import profile

    k = 4 * np.pi
    sharp = kh_sharp_rate(k, 1.0, 1.0, 2.0)
    r = [kh_rate(k, lambda y, d=d: profile(1.0, 2.0, d, y, 0.0, 1.0),
                 lambda y, d=d: profile(0.5, -0.5, d, y, 0.0, 1.0), 0.0, 1.0, 400) for d in (0.01, 0.005)]
    assert r[0] < r[1] < sharp
    extrap = 2 * r[1] - r[0]
    assert extrap == pytest.approx(sharp, rel=0.04), (r, sharp)


# ---------------------------------------------------------------- the scenes, small
@cache
def scene_run(filename: str, key: str, overrides: tuple) -> tuple:
    """Run a shipped namelist with overrides (a tuple of (group, key, value)) once per session:
    (cfg, folder, report)."""
    over: dict = {}
    for g, k, v in overrides:
        over.setdefault(g, {})[k] = list(v) if isinstance(v, tuple) else v
    cfg = case_config(filename, over)
    out = Path(tempfile.mkdtemp(prefix=f"scenes2d_{key}_"))
    case = run_case(cfg, out, threads=2)
    return cfg, out, case.report


#: Noh at nside 60 over a disc of R = 1.1 (4,000 particles) to t = 0.6: the gas's edge ends
#: at 0.5, 4 smoothing lengths beyond the measured r < 0.3
NOH_SMALL = (("noh", "nside", 66), ("noh", "radius", 1.1), ("domain", "box_lo", (-1.1, -1.1)),
             ("domain", "box_hi", (1.1, 1.1)))


def test_noh_small_post_shock_density_and_shock_position() -> None:
    """iad0 at 66 points across 2.2 (5/3 of the shipped spacing): measured plateau density
    (median over 0.3-0.9 r_s) 13.1 of 16, shock radius 13.7% beyond t/3, centre density 5.2
    (the wall-heating dip, 68%) with u 3.8 u_post; at the shipped size (nside 100) 14.5, +7.6%,
    dip 63%: the errors shrink with resolution, as SPH's Noh does (the dip's missing mass is
    what puts the shock ahead: our reading). Bounds: plateau within 25% of 16 and below it, shock within
    0-20% ahead, a dip of 40-85% with u at the centre above u_post (wall heating is there:
    a centre at 16 or a cold centre would be a different code), and the pre-shock gas
    (1.25-1.5 r_s) within 20% of rho0 (1 + t/r) (measured 13%: the shock's foot, two smoothing
    lengths wide here, reaches into it)."""
    cfg, out, rep = scene_run("noh2d.nml", "noh", NOH_SMALL)
    assert rep["edge_margin_h"] > 3.0, rep["edge_margin_h"]
    assert 0.75 * 16 < rep["rho_plateau"] < 16.0, rep["rho_plateau"]
    assert 0.0 < rep["shock_radius_error"] < 0.20, rep["shock_radius_error"]
    assert 0.40 < rep["centre_dip"] < 0.85 and rep["u_centre_excess"] > 0.5, rep
    assert rep["l1_pre"] < 0.20, rep["l1_pre"]
    assert (out / "noh_errors.json").is_file()


#: KH scaled by 2 in length (one wavelength of 1 in the unit box, layers 0.05 wide, 32 particles
#: per unit length at rho1: the shipped run's resolution per wavelength and per layer width,
#: a quarter of its particles); the fit over t = 0.6-2.0 (the shipped 0.3-1.0, doubled)
KH_SMALL = (("kelvin_helmholtz", "nside", 32), ("kelvin_helmholtz", "wavelength", 1.0),
            ("kelvin_helmholtz", "delta", 0.05), ("kelvin_helmholtz", "fit_start", 0.6),
            ("kelvin_helmholtz", "fit_end", 2.0), ("run", "t_end", 2.0))


def test_kh_seeded_mode_grows_at_a_fraction_of_the_linear_rate() -> None:
    """Measured at this size (iad0, Cullen-Dehnen switch): rate 0.90 against the smoothed
    layer's incompressible 1.585 (ratio 0.57; the sharp layer's 2.96); the shipped run (nside 64,
    two wavelengths) gives 1.61 against 3.02 (0.53), std 0.55. The SPH layer is the profile
    smoothed again by the kernel (h = 1.2 delta here), and compressibility (Mach 0.25-0.35)
    lowers the rate too, so the measured rate is below the linear one; the bounds, 0.3-1.1 of
    it, say: it grows, at the linear rate's order, and never faster than linear theory allows
    (a numerical instability would). The amplitude must also have grown 3x over the seed."""
    cfg, out, rep = scene_run("kelvin_helmholtz.nml", "kh", KH_SMALL)
    assert rep["rate_smooth"] == pytest.approx(1.585, rel=0.01)
    assert 0.3 < rep["rate_over_smooth"] < 1.1, rep
    assert rep["amplitude"] > 3 * cfg.scene.amplitude, rep["amplitude"]
    assert rep["fit_residual"] < 0.1, rep["fit_residual"]


def test_kh_unseeded_box_stays_at_noise_level() -> None:
    """The same box without the seed: the mode's amplitude stays at the lattice's noise, 3.3e-5
    at most (measured), against 0.035 seeded; bound 1e-3 (a tenth of the seed). A set-up out
    of pressure balance across the layers (u from the wrong density), or a layer the lattice
    does not follow, would drive it to the seed's order."""
    cfg, out, rep = scene_run("kelvin_helmholtz.nml", "kh_unseeded",
                              KH_SMALL + (("kelvin_helmholtz", "amplitude", 0.0),))
    assert rep["amplitude_max"] < 1e-3, rep["amplitude_max"]


#: RT scaled by 2 in length: the unit box with one wavelength of 1, an interface 0.05 wide,
#: 32 particles per unit length in the light gas (the shipped resolution per wavelength and per
#: interface width; 1,540 gas and 870 frozen particles), walls half a wavelength away (the
#: linear rate includes them), to t = 3, the fit over 1-3
RT_SMALL = (("domain", "box_hi", (1.0, 1.0)), ("rayleigh_taylor", "nside", 32),
            ("rayleigh_taylor", "wavelength", 1.0), ("rayleigh_taylor", "delta", 0.05),
            ("rayleigh_taylor", "fit_start", 1.0), ("rayleigh_taylor", "fit_end", 3.0),
            ("run", "t_end", 3.0))


def test_rt_seeded_mode_grows_at_a_fraction_of_the_linear_rate() -> None:
    """Measured at this size (iad0, Cullen-Dehnen switch): rate 0.57 against the smoothed,
    walled interface's incompressible 0.808 (ratio 0.70; sqrt(A k g) = 1.02), the amplitude
    3.6x its start by t = 3 (bound 2.5x); the shipped run (nside 64, two wavelengths) 0.50 against 1.147 (0.44), std 0.41,
    generalised volumes 0.50 (the shipped box, k = 4 pi, lags more: consistent with SPH's
    spurious surface tension at the density jump, whose weight against A g k grows with k at
    a fixed number of particles per wavelength; README). The kernel smooths the interface
    further (h = 1.25 delta in the light gas, here and shipped) and slows the rate; the bounds,
    0.3-1.1 of the linear rate, say: it grows at the linear rate's order and never faster.
    The walls stay where they were."""
    cfg, out, rep = scene_run("rayleigh_taylor.nml", "rt", RT_SMALL)
    assert rep["rate_smooth"] == pytest.approx(0.808, rel=0.01)
    assert 0.3 < rep["rate_over_smooth"] < 1.1, rep
    assert rep["amplitude"] > 2.5 * rep["amplitude_0"], rep
    assert rep["fit_residual"] < 0.1, rep["fit_residual"]
    from pysph_iad.io.snapshot import latest_snapshot, read_snapshot
    first = read_snapshot(out / "snapshot_0000.hdf5", ("frozen",))[0]
    last = read_snapshot(latest_snapshot(out), ("frozen",))[0]
    assert rep["n_frozen"] == int(first.frozen.sum()) > 0
    f0, f1 = first.frozen == 1, last.frozen == 1
    o0, o1 = np.argsort(first.ids[f0]), np.argsort(last.ids[f1])
    np.testing.assert_array_equal(first.pos[f0][o0], last.pos[f1][o1])


def test_rt_unseeded_box_stays_at_noise_level() -> None:
    """The same box without the seed, to t = 2.5: the hydrostatic set-up's own imbalance seeds
    the mode at the lattice's noise, which then grows at the instability's rate (measured:
    0.66, the seeded 0.57) to 2.3e-5 by t = 2.5 (5.6e-5 by t = 4), against 0.012 seeded at
    t = 2.5; bound 1e-3. A pressure that is not
    hydrostatic (u from the wrong density, or walls that do not hold the column) would set
    the whole box moving at the seed's order or more."""
    cfg, out, rep = scene_run("rayleigh_taylor.nml", "rt_unseeded",
                              RT_SMALL + (("rayleigh_taylor", "amplitude", 0.0),
                                          ("rayleigh_taylor", "fit_end", 2.5), ("run", "t_end", 2.5)))
    assert rep["amplitude_max"] < 1e-3, rep["amplitude_max"]


def test_rt_restart_is_bit_exact_with_walls_and_gravity(tmp_path: Path) -> None:
    """A tiny RT box (nside 16) to t = 0.2, and the same restarted from its t = 0.1 snapshot:
    the scene's terms (gravity, frozen walls) and its field (frozen) come back from the
    namelist and the snapshot, so the two end bit for bit alike, the amplitude series too."""
    from pysph_iad.io.snapshot import read_snapshot
    from pysph_iad.run.driver import run
    cfg = case_config("rayleigh_taylor.nml", {"rayleigh_taylor": {"nside": 16},
                                              "run": {"t_end": 0.2}, "output": {"dt_snap": 0.1}})
    a, b = tmp_path / "a", tmp_path / "b"
    run(cfg, output_dir=a, quiet=True)
    shutil.copytree(a, b)
    run(cfg, output_dir=b, restart=b / "snapshot_0001.hdf5", quiet=True)
    sa = read_snapshot(a / "snapshot_0002.hdf5", ("frozen", "alpha"))[0]
    sb = read_snapshot(b / "snapshot_0002.hdf5", ("frozen", "alpha"))[0]
    assert sa.step == sb.step and sa.frozen.sum() > 0
    for f in ("pos", "vel", "u", "rho", "h", "frozen", "alpha"):
        np.testing.assert_array_equal(getattr(sa, f), getattr(sb, f))
    assert (a / "scene_diagnostics.csv").read_text() == (b / "scene_diagnostics.csv").read_text()


def test_instability_study_quick_writes_its_figures_and_table(tmp_path: Path) -> None:
    """``instability-study --quick`` (17 tiny runs, 17 s on the idle machine before the five
    ``iad0_cve`` ones were added; in the default
    suite so that the README's command is checked): every run reaches t_end and the
    three figures and the table are written, one row per run."""
    import json

    from pysph_iad.studies import command
    assert command("instability-study")(["--quick", "--threads", "2", "--output", str(tmp_path)]) == 0
    for name in ("noh_profiles.png", "kh_growth.png", "rt_growth.png", "instability_study.md"):
        assert (tmp_path / name).is_file(), name
    rows = json.loads((tmp_path / "instability_study.json").read_text())
    assert len(rows) == 17 and {r["scene"] for r in rows} == {"noh", "kelvin_helmholtz", "rayleigh_taylor"}


# ---------------------------------------------------------------- the set-up checks
@pytest.mark.parametrize("nml, over, key", [
    ("kelvin_helmholtz.nml", {"kelvin_helmholtz": {"wavelength": 0.3}}, "&kelvin_helmholtz wavelength: 0.3 does not divide"),
    ("kelvin_helmholtz.nml", {"domain": {"periodic": [True, False, False]}}, "&domain periodic: the shear layer"),
    ("rayleigh_taylor.nml", {"rayleigh_taylor": {"wavelength": 0.3}}, "&rayleigh_taylor wavelength: 0.3 does not divide"),
    ("rayleigh_taylor.nml", {"domain": {"periodic": [True, True, False]}}, "&domain periodic: periodic in x, walls"),
])
def test_growth_scenes_refuse_a_box_their_mode_does_not_fit(nml, over, key) -> None:
    # GrowthScene's checks: the mode must divide the box width; KH is periodic in x and y,
    # RT in x only (walls in y) -- refused before any set-up, naming the key
    from pysph_iad.config.shipped import shipped_namelist
    from pysph_iad.core.errors import ConfigError
    from pysph_iad.scenes.loader import load_config
    with pytest.raises(ConfigError, match=key):
        load_config(shipped_namelist(nml), over)
    load_config(shipped_namelist(nml))       # the shipped namelist itself passes
