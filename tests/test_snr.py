"""The supernova-remnant scene (pysph_iad.scenes.snr): the analytic ejecta model, the set-up
against it, the box-size check, and a small remnant run (energy, the forward shock against the
Sedov-Taylor law and against twice the particles, origins through a restart)."""
from __future__ import annotations

import math
import shutil
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from pysph_iad.core.errors import ConfigError
from pysph_iad.io.snapshot import latest_snapshot, read_snapshot
from pysph_iad.reference.sedov_exact import SedovSolution
from pysph_iad.run.driver import run
from pysph_iad.scenes.loader import load_config
from pysph_iad.scenes.snr import model
from pysph_iad.scenes.snr.model import MSUN, PC, YR

ROOT = Path(__file__).resolve().parents[1]
NML = ROOT / "inputs" / "snr.nml"
T_RUN_YR = 200.0        # the small runs' end (age 263 yr, 0.44 of the characteristic time)
SMALL, DOUBLE = 500, 1000   # ejecta particles of the small run and of its double (+ ~9x ambient)


def snr_config(t_end_yr: float = T_RUN_YR, sph: dict | None = None, domain: dict | None = None,
               **snr):
    over = {"snr": {"relax_max_steps": 20, **snr}, "sph": {"nb": 50.0, **(sph or {})},
            "run": {"t_end": t_end_yr * YR},
            "output": {"plots": False, "dt_snap": 0.5 * t_end_yr * YR, "progress_every": 1000}}
    if domain:
        over["domain"] = domain
    return load_config(NML, over)


# ------------------------------------------------------------------ the analytic model
def test_profile_constants_give_m_ch_and_1e51():
    """Eqs. 20-21 at M = M_Ch, E51 = 1: the profile to infinity holds 1.4 Msun (to the
    constants' three digits) and 1e51 erg of kinetic energy."""
    t = model.ejecta_totals(1.4, 1.0, 2e9, 1e30)
    assert abs(t["mass_inf"] / (1.4 * MSUN) - 1) < 6e-3     # 1.0056: A and v_e have 3 digits
    assert abs(t["ekin_inf"] / 1e51 - 1) < 1e-3
    assert t["mass"] == pytest.approx(t["mass_inf"], rel=1e-12)


def test_cut_profile_totals_match_quadrature():
    """M(<R) and E_kin(<R) of the closed forms against direct quadrature of rho(r) at t0."""
    t0, r_ej = 2e9, PC
    t = model.ejecta_totals(1.4, 1.0, t0, r_ej)
    rho = lambda r: t["A"] * math.exp(-r / (t["v_e"] * t0)) / t0 ** 3
    m = quad(lambda r: 4 * math.pi * r * r * rho(r), 0, r_ej, epsabs=0, epsrel=1e-12)[0]
    e = quad(lambda r: 0.5 * (r / t0) ** 2 * 4 * math.pi * r * r * rho(r), 0, r_ej,
             epsabs=0, epsrel=1e-12)[0]
    assert t["mass"] == pytest.approx(m, rel=1e-9)
    assert t["ekin"] == pytest.approx(e, rel=1e-9)
    # the paper: at the ejecta's edge the density matches the ambient medium's 2e-24
    assert 1.5e-24 < t["rho_edge"] < 2.0e-24


def test_sedov_constant():
    assert model.XI_ST == pytest.approx(SedovSolution(5.0 / 3.0, 3).shock_radius(1.0), rel=2e-5)


# ------------------------------------------------------------------ the set-up
@pytest.mark.parametrize("placement", ["random", "stretched"])
def test_setup_matches_the_ejecta_model(placement):
    """Ejecta mass exactly M(<R_ej); kinetic energy E_kin(<R_ej) to 4/sqrt(N) (random radii)
    or 1% (the stretched lattice); ambient at rho_ambient with the requested mass ratio
    (to the rounding to whole cells); zero momentum and the centre of mass at the centre."""
    from pysph_iad.scenes.snr.remnant import setup
    n = 2000
    cfg = snr_config(ejecta_particles=n, ejecta_placement=placement, relax="none",
                     perturb_delta=0.0)
    st = setup(cfg, log=lambda *_: None)
    p = cfg.scene
    tot = model.ejecta_totals(p.ejecta_mass, p.e51, p.t0, p.r_ej * PC)
    ej = st.origin == 1
    assert st.origin.dtype == np.int8 and set(np.unique(st.origin)) == {0, 1}
    assert np.sum(st.mass[ej]) == pytest.approx(tot["mass"], rel=1e-12)
    ekin = 0.5 * np.sum(st.mass[ej] * np.einsum("ij,ij->i", st.vel[ej], st.vel[ej]))
    tol = 4.0 / math.sqrt(n) if placement == "random" else 0.01
    assert abs(ekin / tot["ekin"] - 1) < tol, ekin / tot["ekin"]
    r = np.linalg.norm(st.pos[ej], axis=1)
    assert r.max() <= p.r_ej * PC * (1 + 1e-3)
    box = np.prod(np.array(cfg.domain.box_hi) - np.array(cfg.domain.box_lo))
    cut = 4.0 / 3.0 * math.pi * (p.r_ej * PC) ** 3
    m_am = np.sum(st.mass[~ej])
    spacing = (st.mass[~ej][0] / p.rho_ambient) ** (1 / 3)
    # the cut sphere's lattice points: within a shell of one spacing of its surface
    assert abs(m_am / (p.rho_ambient * (box - cut)) - 1) < 3 * spacing / (p.r_ej * PC) * cut / box
    nside = round(box ** (1 / 3) / (2 * st.mass[~ej][0] / p.rho_ambient) ** (1 / 3))
    assert abs(st.mass[~ej][0] / st.mass[ej][0] / p.mass_ratio - 1) < 3.5 / nside
    mom = np.linalg.norm((st.mass[:, None] * st.vel).sum(axis=0))
    assert mom < 1e-12 * tot["mass"] * tot["v_e"]
    com = (st.mass[:, None] * st.pos).sum(axis=0) / st.mass.sum()
    assert np.linalg.norm(com) < 1e-12 * PC


def test_perturbation_is_eq22():
    """v = (x - c)/t0 + dv_r r_hat, dv_r = delta (1 - exp(-(r/R)^2)) cos(m theta), less its
    mean (the net momentum), for the ejecta; the ambient at rest."""
    from pysph_iad.scenes.snr.remnant import setup
    cfg = snr_config(ejecta_particles=600, relax="none", perturb_delta=500.0, perturb_mode=12)
    st = setup(cfg, log=lambda *_: None)
    ej = st.origin == 1
    x, v = st.pos[ej], st.vel[ej]
    r = np.linalg.norm(x, axis=1)
    theta = np.arccos(x[:, 2] / r)
    dv = 500e5 * (1 - np.exp(-(r / PC) ** 2)) * np.cos(12 * theta)
    resid = v - x / cfg.scene.t0 - dv[:, None] * x / r[:, None]
    mean = resid.mean(axis=0)           # equal masses: the momentum correction, one vector
    assert np.allclose(resid, mean, rtol=0, atol=1e-6 * 500e5)
    assert np.linalg.norm(mean) < 0.1 * 500e5
    assert np.all(st.vel[~ej] == 0.0)


def test_tangential_relaxation_keeps_radii():
    from pysph_iad.scenes.snr.remnant import place_ejecta, relax_ejecta
    cfg = snr_config(ejecta_particles=400, relax_max_steps=5)
    ej = place_ejecta(cfg)
    out, info = relax_ejecta(cfg, ej, log=lambda *_: None)
    assert info["relax_steps"] >= 1
    assert np.allclose(np.linalg.norm(out.pos, axis=1), np.linalg.norm(ej.pos, axis=1),
                       rtol=1e-12, atol=0)
    assert not np.array_equal(out.pos, ej.pos)
    assert info["relax_residual"] < info["relax_residual_start"]


# ------------------------------------------------------------------ the box check
def test_box_check_refuses_a_small_box():
    half = 3.0 * PC      # the Sedov-Taylor radius at 698 yr is 4.36 pc
    with pytest.raises(ConfigError, match=r"&run t_end: the forward shock may reach the box edge"):
        load_config(NML, {"domain": {"box_lo": (-half,) * 3, "box_hi": (half,) * 3}})
    with pytest.raises(ConfigError, match=r"&snr r_ej: the ejecta"):
        load_config(NML, {"snr": {"r_ej": 6.0}})
    load_config(NML)     # the shipped namelist passes (4.36 + h = 4.71 pc < 5 pc)
    # a longer run in the same box: refused
    with pytest.raises(ConfigError, match=r"&run t_end"):
        load_config(NML, {"run": {"t_end": 951 * YR}})


def test_ambient_gap_clears_the_interface_and_the_counts_are_told():
    """ambient_gap = 0.5 removes exactly the lattice points within half an ambient spacing
    outside R_ej (the ejecta unchanged), so no ambient point lies nearer than that to any
    ejecta particle (the paper scale's first-step collapse: an edge particle flying into a
    lattice point); the memory pre-check's count (model.particle_counts, through
    edges.particle_number) is the set-up's to 0.5% for both placements and gaps (measured
    <= 0.12% at 2000 ejecta)."""
    from pysph_iad.run.edges import particle_number
    from pysph_iad.scenes.snr.remnant import centre, setup
    states = {}
    for gap in (0.0, 0.5):
        for placement in ("random", "stretched"):
            cfg = snr_config(ejecta_particles=2000, relax="none", ambient_gap=gap,
                             ejecta_placement=placement)
            st = setup(cfg, log=lambda msg: None)
            assert abs(particle_number(cfg) / st.n - 1) < 5e-3, (gap, placement, st.n)
            states[gap, placement] = (cfg, st)
    cfg, st0 = states[0.0, "random"]
    _, st1 = states[0.5, "random"]
    ej0, ej1 = st0.origin == 1, st1.origin == 1
    assert np.array_equal(st0.pos[ej0], st1.pos[ej1]) and np.array_equal(st0.vel[ej0], st1.vel[ej1])
    c = centre(cfg)
    spacing = (st0.mass[~ej0][0] / cfg.scene.rho_ambient) ** (1.0 / 3.0)
    r_amb0 = np.linalg.norm(st0.pos[~ej0] - c, axis=1)
    kept = r_amb0 >= cfg.scene.r_ej * PC + 0.5 * spacing
    assert 0 < np.count_nonzero(~kept) == (~ej0).sum() - (~ej1).sum()
    assert np.array_equal(np.sort(r_amb0[kept]), np.sort(np.linalg.norm(st1.pos[~ej1] - c, axis=1)))
    # the nearest ejecta-ambient distance: >= half a spacing with the gap, far less without
    from scipy.spatial import cKDTree
    d0 = cKDTree(st0.pos[~ej0]).query(st0.pos[ej0])[0].min()
    d1 = cKDTree(st1.pos[~ej1]).query(st1.pos[ej1])[0].min()
    assert d1 >= 0.5 * spacing > d0, (d1 / spacing, d0 / spacing)


def test_memory_check_refuses_a_paper_scale_remnant_beyond_memory(monkeypatch):
    """The driver's pre-check counts the snr's particles (it knew only particles / nside):
    the paper scale, 1.48e6 particles, needs ~1.5 GiB by the estimate and is refused with
    1 GiB available, accepted with 4."""
    from pysph_iad.core.errors import PysphError
    from pysph_iad.run import edges
    cfg = load_config(NML, {"snr": {"ejecta_particles": 257776, "mass_ratio": 4.7}})
    n = edges.particle_number(cfg)
    # the set-up's with the shipped ambient_gap 0.5 (docs/notes/2026-12-16-snr-paper-scale.md)
    assert abs(n - 1480126) < 0.002 * 1480126, n
    monkeypatch.setattr(edges, "available_bytes", lambda: 2.0 ** 30)
    with pytest.raises(PysphError, match="1480"):
        edges.check_memory(cfg)
    monkeypatch.setattr(edges, "available_bytes", lambda: 4 * 2.0 ** 30)
    edges.check_memory(cfg)


def test_fig5_tau_of_the_lattice_is_eq17_and_of_random_ejecta_is_not():
    """Fig. 5's numbers (remnant.tau_profile): tau of the ambient bcc lattice more than a
    kernel support (2h ~ 1.1 pc here) from the ejecta's edge and the box's is isotropic
    (off-diagonal < 1e-3 of eq. 17's tau_ii; measured 1.5e-6; 5e-3 from 2 pc, where the
    kernels reach the edge) and within 2% of eq. 17 (measured 0.987, at most 1.3% off);
    the unrelaxed random ejecta
    deviate by tens of per cent (measured mean 0.62, spread 0.23, off-diagonal rms 0.16), the
    paper's "large deviation of tau_ii from its analytical estimation"."""
    from pysph_iad.scenes.snr.remnant import setup, tau_profile
    cfg = snr_config(ejecta_particles=2000, relax="none")
    p = tau_profile(cfg, setup(cfg, log=lambda msg: None))
    r, ok, coef = p["r"], p["tensor"], p["tau_coef"]
    lat = ok & (p["origin"] == 0) & (r > 2.5 * PC) & (r < 3.8 * PC)
    d, o = p["diag"][lat] / coef, p["off"][lat] / coef
    assert lat.sum() > 1000 and np.abs(d - 1).max() < 0.02 and np.abs(o).max() < 1e-3
    ej = ok & (p["origin"] == 1) & (r < 0.8 * PC)
    d, o = p["diag"][ej] / coef, p["off"][ej] / coef
    assert abs(d.mean() - 1) > 0.2 and d.std() > 0.1 and np.sqrt((o ** 2).mean()) > 0.05


# ------------------------------------------------------------------ a small remnant
@cache
def snr_run(ejecta: int):
    import tempfile
    cfg = snr_config(ejecta_particles=ejecta)
    out = Path(tempfile.mkdtemp(prefix=f"snr_{ejecta}_"))
    res = run(cfg, output_dir=out, quiet=True, threads=2)
    return cfg, out, res


def test_small_remnant_energy_and_forward_shock():
    """Energy conserved to 1e-3 over the run (measured 2.7e-4; 1.9e-4 at twice the particles;
    5.2e-4 and 3.3e-4 with ambient_gap = 0); the forward shock at 200 yr (age 263 yr) within
    10% of the Sedov-Taylor radius of the ejecta's energy (measured 1.005; 0.961 at twice the
    particles: the coarse kernel, h ~ 0.9 pc, spreads the shock outward by about what the
    young remnant lags behind the law), and within 5% of the run with twice the particles
    (measured 4.4%, inward; 3.5% with ambient_gap = 0)."""
    cfg, out, res = snr_run(SMALL)
    rep = res.report
    assert rep is not None and rep["time_yr"] == pytest.approx(T_RUN_YR)
    assert rep["de_e0_max"] < 1e-3, rep["de_e0_max"]
    assert abs(rep["r_fs"] / rep["r_st"] - 1) < 0.10, rep["r_fs"] / rep["r_st"]
    assert rep["r_rs"] < rep["r_cd"] < rep["r_fs"]
    assert rep["com_drift"] < 1e-10
    _, _, res2 = snr_run(DOUBLE)
    assert abs(res2.report["r_fs"] / rep["r_fs"] - 1) < 0.05, res2.report["r_fs"] / rep["r_fs"]


def test_origins_survive_a_restart_bit_exactly(tmp_path):
    """Restarted from its middle snapshot, the small run ends bit-identically, origins too,
    and every particle keeps the origin it was set up with (ids 1..N_ej are the ejecta)."""
    cfg, out, res = snr_run(SMALL)
    work = tmp_path / "restarted"
    shutil.copytree(out, work)
    mid = work / "snapshot_0001.hdf5"
    assert 0 < read_snapshot(mid)[0].step < res.state.step
    run(cfg, output_dir=work, restart=mid, quiet=True, threads=2)
    a = read_snapshot(latest_snapshot(out))[0]
    b = read_snapshot(latest_snapshot(work))[0]
    for name in ("origin", "pos", "vel", "u", "h", "rho", "ids", "mass"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and np.array_equal(x, y), name
    assert a.origin.dtype == np.int8
    assert np.array_equal(a.origin, (a.ids <= SMALL).astype(np.int8))


def test_snr_study_quick_writes_table1_and_figures(tmp_path):
    """`snr-study --quick --model B` (two schemes here: the paper's B2, B1): Table 1 beside
    the paper's numbers, Figs. 4, 5 and 6 and the growth curves are written, and `--fig5
    SNAPSHOT` draws Fig. 5 of a snapshot alone with the same numbers; a smoke test of the
    study, not a measurement."""
    import json

    from pysph_iad.studies import command
    assert command("snr-study")(["--quick", "--model", "B", "--schemes", "std", "iad0",
                                 "--t-end-yr", "30", "--threads", "2", "--output", str(tmp_path)]) == 0
    rows = {r["case"]: r for r in json.loads((tmp_path / "snr_table1.json").read_text())}
    assert set(rows) == {"std", "iad0"}
    assert rows["iad0"]["paper_de_e0"] == 6.5e-3 and rows["std"]["paper_de_e0"] == 1.3e-2
    assert rows["iad0"]["paper_model"] == "B1" and rows["std"]["paper_model"] == "B2"
    assert rows["iad0"]["paper_l_ratio"] == 5.5e-5
    for r in rows.values():
        assert 0 <= r["de_e0"] < 1e-2 and r["n_ejecta"] == 300 and r["time_yr"] == pytest.approx(30)
    for name in ("snr_table1.md", "snr_fig4.png", "snr_fig6_std.png", "snr_fig6_iad0.png",
                 "snr_fig5_std.png", "snr_fig5_iad0.png", "snr_growth.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    fig5 = json.loads((tmp_path / "snr_fig5.json").read_text())
    snap = latest_snapshot(tmp_path / "runs" / "iad0")
    assert command("snr-study")(["--fig5", str(snap), "--output", str(tmp_path / "f5")]) == 0
    alone = json.loads((tmp_path / "f5" / f"snr_fig5_{snap.stem}.json").read_text())
    assert alone["regions"] == fig5["iad0"]["regions"] and alone["time"] == fig5["iad0"]["time"] > 0
