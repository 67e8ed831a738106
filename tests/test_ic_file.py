"""The IC-file scene (``&run scene = 'ic_file'``): GADGET/SWIFT-layout initial conditions,
written here by a small independent writer (h5py only), read back to the same particles in
each supported variant; a malformed file of each kind gives its message naming the dataset;
a run from a file; a snapshot of ours as initial conditions."""
from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from pysph_iad.core.errors import ConfigError, SnapshotError
from pysph_iad.run.driver import Run
from pysph_iad.scenes.ic_file.reader import setup
from pysph_iad.scenes.loader import config_from_text

ROOT = Path(__file__).resolve().parents[1]


def write_ic(path: Path, pos, *, vel=None, mass=None, mass_table=0.0, h=None, u=None, ids=None,
             box=1.0, dim=3, entropy=False, part_type=0, numpart=None, units=None,
             gadget_units=None) -> Path:
    """A GADGET/SWIFT HDF5 initial-conditions file, written the way those codes' makeIC
    scripts write them (independent of our snapshot writer)."""
    n = len(pos)
    counts = [0] * 6
    counts[part_type] = n if numpart is None else numpart
    table = [0.0] * 6
    table[part_type] = mass_table
    with h5py.File(path, "w") as f:
        hdr = f.create_group("Header")
        hdr.attrs["BoxSize"] = box
        hdr.attrs["NumPart_ThisFile"] = np.array(counts, dtype=np.uint32)
        hdr.attrs["NumPart_Total"] = np.array(counts, dtype=np.uint32)
        hdr.attrs["NumPart_Total_HighWord"] = np.zeros(6, dtype=np.uint32)
        hdr.attrs["MassTable"] = np.array(table)
        hdr.attrs["Time"] = 0.0
        hdr.attrs["Flag_Entropy_ICs"] = int(entropy)
        hdr.attrs["Dimension"] = dim
        if gadget_units is not None:
            for k, v in zip(("UnitLength_in_cm", "UnitMass_in_g", "UnitVelocity_in_cm_per_s"), gadget_units):
                hdr.attrs[k] = v
        if units is not None:
            g = f.create_group("Units")
            for k, v in zip(("Unit length in cgs (U_L)", "Unit mass in cgs (U_M)", "Unit time in cgs (U_t)",
                             "Unit current in cgs (U_I)", "Unit temperature in cgs (U_T)"), (*units, 1.0, 1.0)):
                g.attrs[k] = np.array([v])
        gas = f.create_group(f"PartType{part_type}")
        gas.create_dataset("Coordinates", data=np.asarray(pos, dtype=np.float64))
        for name, arr in (("Velocities", vel), ("Masses", mass), ("SmoothingLength", h),
                          ("InternalEnergy", u), ("ParticleIDs", ids)):
            if arr is not None:
                gas.create_dataset(name, data=np.asarray(arr))
    return path


def lattice(nside: int, dim: int = 3, box: float = 1.0) -> np.ndarray:
    g = (np.arange(nside) + 0.5) * box / nside
    mesh = np.meshgrid(*([g] * dim), indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def config(path: Path, dim: int = 3, periodic: bool = True, extra: str = "", box=(0.0, 1.0),
           t_end: float = 0.05, nb: float = 50.0):
    lo, hi = box
    axes = 3 if dim == 3 else 2
    flags = ", ".join([".true." if periodic else ".false."] * axes)
    text = f"""&run scene = 'ic_file', t_end = {t_end} /
&domain ndim = {dim}, box_lo = {', '.join([str(lo)] * axes)}, box_hi = {', '.join([str(hi)] * axes)},
        periodic = {flags} /
&sph nb = {nb} /
&output dt_snap = {t_end}, plots = .false. /
&ic_file file = '{path}' {extra} /
"""
    return config_from_text(text, "<ic_file test>")


def test_a_full_file_is_read_back_to_the_same_particles(tmp_path: Path) -> None:
    """Every dataset given (3D, periodic, per-particle masses, h, u, IDs): the particles come
    back exactly, placed at &domain box_lo (the files' coordinates start at 0)."""
    rng = np.random.default_rng(1)
    pos = lattice(10)
    n = len(pos)
    vel, mass, h, u = rng.normal(size=(n, 3)), rng.uniform(1, 2, n) / n, rng.uniform(0.1, 0.2, n), rng.random(n)
    ids = rng.permutation(n) + 100
    path = write_ic(tmp_path / "full.hdf5", pos, vel=vel, mass=mass, h=h, u=u, ids=ids)
    st = setup(config(path, box=(-0.5, 0.5)))
    np.testing.assert_array_equal(st.pos, pos - 0.5)
    for got, want in ((st.vel, vel), (st.mass, mass), (st.h, h), (st.u, u), (st.ids, ids)):
        np.testing.assert_array_equal(got, want)


def test_a_mass_table_and_no_h_nor_ids(tmp_path: Path) -> None:
    """GADGET's MassTable instead of Masses, no SmoothingLength, no ParticleIDs, no
    velocities: the table's mass, IDs 1..N, zero velocities and h = eta x the mean spacing
    (the first evaluation solves it)."""
    pos = lattice(8)
    n = len(pos)
    path = write_ic(tmp_path / "table.hdf5", pos, mass_table=1.0 / n, u=np.ones(n))
    cfg = config(path)
    st = setup(cfg)
    assert np.all(st.mass == 1.0 / n) and np.all(st.vel == 0.0)
    np.testing.assert_array_equal(st.ids, np.arange(1, n + 1))
    from pysph_iad.geometry.kernels import eta_from_nb
    assert st.h == pytest.approx(np.full(n, eta_from_nb(50.0, 3) / 8))


def test_entropy_ics_give_u_from_the_solved_density(tmp_path: Path) -> None:
    """Flag_Entropy_ICs = 1: the energy dataset holds A = P/rho^gamma, and u = A rho^(gamma-1)
    /(gamma-1) with rho of a density solve at the set-up (the run's kernel and nb): on a uniform
    lattice of unit density rho = 1.0045 (the kernel's lattice error at nb = 50), so u = 1.5 A
    rho^(2/3) (gamma 5/3), 3.009 for A = 2."""
    from pysph_iad import lib
    pos = lattice(10)
    n = len(pos)
    path = write_ic(tmp_path / "entropy.hdf5", pos, mass_table=1.0 / n, u=np.full(n, 2.0), entropy=True)
    st = setup(config(path))
    rho, _, _ = lib.density(pos, np.full(n, 1.0 / n), nb=50.0, box=[1, 1, 1])
    assert np.abs(rho - 1.0).max() < 0.01
    np.testing.assert_allclose(st.u, 1.5 * 2.0 * rho ** (2.0 / 3.0), rtol=1e-12)


def test_a_2d_file(tmp_path: Path) -> None:
    """Dimension = 2 with (N, 2) coordinates and velocities: read into the 2D run (z = 0)."""
    pos = lattice(12, dim=2)
    n = len(pos)
    vel = np.random.default_rng(2).normal(size=(n, 2))
    path = write_ic(tmp_path / "two.hdf5", pos, vel=vel, mass_table=1.0 / n, u=np.ones(n), dim=2)
    st = setup(config(path, dim=2))
    np.testing.assert_array_equal(st.pos[:, :2], pos)
    np.testing.assert_array_equal(st.vel[:, :2], vel)
    assert np.all(st.pos[:, 2] == 0.0) and np.all(st.vel[:, 2] == 0.0)


def test_units_from_the_file(tmp_path: Path) -> None:
    """&ic_file units = 'file': SWIFT's /Units (U_L = 2 cm, U_M = 3 g, U_t = 5 s) or GADGET's
    /Header unit attributes convert the values to cgs: positions x 2, velocities x 2/5, masses
    x 3, u x (2/5)^2; the BoxSize too (the &domain is 2 cm)."""
    pos = lattice(6)
    n = len(pos)
    vel = np.ones((n, 3))
    for kw in ({"units": (2.0, 3.0, 5.0)}, {"gadget_units": (2.0, 3.0, 0.4)}):
        path = write_ic(tmp_path / "units.hdf5", pos, vel=vel, mass_table=1.0, u=np.ones(n), **kw)
        st = setup(config(path, box=(0.0, 2.0), extra=", units = 'file'"))
        np.testing.assert_allclose(st.pos, 2.0 * pos)
        np.testing.assert_allclose(st.vel, 0.4)
        np.testing.assert_allclose(st.mass, 3.0)
        np.testing.assert_allclose(st.u, 0.16)


@pytest.mark.parametrize("case, words", [
    ("shape", "/PartType0/Velocities has shape (216, 4)"),
    ("nan", "/PartType0/InternalEnergy holds 1 NaN"),
    ("outside", "/PartType0/Coordinates: 1 particle(s) outside the periodic box on axis 0"),
    ("duplicate", "/PartType0/ParticleIDs: 1 duplicate ID"),
    ("count", "/PartType0/Coordinates holds 216 particles, /Header NumPart of type 0 says 200"),
    ("nomass", "/PartType0/Masses is missing and /Header MassTable[0] is 0"),
    ("boxsize", "/Header BoxSize is 2 on axis 0"),
    ("dimension", "/Header Dimension is 2, but &domain ndim = 3"),
    ("noenergy", "/PartType0/InternalEnergy is missing"),
    ("negmass", "/PartType0/Masses: masses must be positive"),
    ("type", "group /PartType1 is missing"),
])
def test_a_malformed_file_names_its_dataset(tmp_path: Path, case: str, words: str) -> None:
    pos = lattice(6)
    n = len(pos)
    kw: dict = dict(mass=np.full(n, 1.0 / n), u=np.ones(n), ids=np.arange(n))
    extra = ""
    if case == "shape":
        kw["vel"] = np.zeros((n, 4))
    elif case == "nan":
        kw["u"] = np.ones(n)
        kw["u"][7] = np.nan
    elif case == "outside":
        pos = pos.copy()
        pos[3, 0] = 1.2
    elif case == "duplicate":
        kw["ids"] = np.arange(n)
        kw["ids"][5] = 4
    elif case == "count":
        kw["numpart"] = 200
    elif case == "nomass":
        kw.pop("mass")
    elif case == "boxsize":
        kw["box"] = 2.0
    elif case == "dimension":
        kw["dim"] = 2
    elif case == "noenergy":
        kw.pop("u")
    elif case == "negmass":
        kw["mass"] = np.full(n, 1.0 / n)
        kw["mass"][9] = -1.0
    elif case == "type":
        extra = ", part_type = 1"
    path = write_ic(tmp_path / f"{case}.hdf5", pos, **kw)
    with pytest.raises(SnapshotError) as err:
        setup(config(path, extra=extra))
    assert words in str(err.value) and str(path) in str(err.value)


def test_a_missing_file_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="&ic_file file"):
        config(tmp_path / "nope.hdf5")


def test_a_run_from_an_ic_file_and_from_our_snapshot(tmp_path: Path) -> None:
    """A sound wave in a periodic box written as an IC file (a 12^3 lattice, v_x = 0.01 c
    sin(2 pi x)), run to t = 0.05 with the default scheme: energy kept to 1e-4; then the run's
    last snapshot as the initial conditions of another: read back to the same particles
    (the exact coordinates of our layout), and run on."""
    pos = lattice(12)
    n = len(pos)
    gamma, u0 = 5.0 / 3.0, 1.0
    c = np.sqrt(gamma * (gamma - 1.0) * u0)
    vel = np.zeros((n, 3))
    vel[:, 0] = 0.01 * c * np.sin(2 * np.pi * pos[:, 0])
    path = write_ic(tmp_path / "wave.hdf5", pos, vel=vel, mass_table=1.0 / n, u=np.full(n, u0))
    res = Run(config(path), tmp_path / "run", quiet=True).execute()
    assert res.state.time == pytest.approx(0.05)
    from pysph_iad.io.diagnostics import read_diagnostics
    d = read_diagnostics(tmp_path / "run" / "diagnostics.csv")
    e = d["e_tot"]
    assert np.max(np.abs(e - e[0])) < 1e-4 * abs(e[0])
    last = sorted((tmp_path / "run").glob("snapshot_0*.hdf5"))[-1]
    st = setup(config(last))
    o, o2 = np.argsort(st.ids), np.argsort(res.state.ids)
    np.testing.assert_array_equal(st.pos[o], res.state.pos[o2])
    np.testing.assert_array_equal(st.u[o], res.state.u[o2])
    res2 = Run(config(last), tmp_path / "run2", quiet=True).execute()
    assert res2.state.time == pytest.approx(0.05) and np.all(np.isfinite(res2.state.u))


def test_the_shipped_namelist_runs_from_its_file(tmp_path: Path) -> None:
    """inputs/ic_file.nml reads 'ics.hdf5' from the working folder: written here, it runs."""
    import subprocess
    import sys
    pos = lattice(8)
    n = len(pos)
    write_ic(tmp_path / "ics.hdf5", pos - 0.0, mass_table=1.0 / n, u=np.ones(n))
    p = subprocess.run([sys.executable, "-m", "pysph_iad", ROOT / "inputs" / "ic_file.nml",
                        "--output", tmp_path / "out", "--quiet", "--max-steps", "3"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "out" / "snapshot_0001.hdf5").is_file()


def swift_sod_bcc_ic(path: Path, n: int) -> Path:
    """SWIFT's examples/HydroTests/SodShock_BCC_3D initial conditions, written as its
    makeGlass.py (generate_two_cube: a cube of n/2 per side and its copy shifted by 1/n) and
    makeIC.py do (the glasses halved, doubled along x, the dense one (n) left of x = 0 and the
    thin one (n/2) right, shifted by x_min = -1, float32 datasets, /Units): our own writing of
    their recipe (the same positions, in another order), so that the suite needs no copy of
    theirs (benchmarks/peer_suite.py runs their scripts themselves)."""
    def two_cube(k: int) -> np.ndarray:
        g = np.linspace(0.0, 1.0, k // 2 + 1)[:-1]
        cube = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
        return np.concatenate([cube, cube + 1.0 / k])
    pos_l, pos_r = two_cube(n) * 0.5, two_cube(n // 2) * 0.5
    pos_ll = np.append(pos_l, pos_l + [0.5, 0, 0], axis=0)
    pos_rr = np.append(pos_r, pos_r + [0.5, 0, 0], axis=0)
    pos = np.append(pos_ll - [1.0, 0, 0], pos_rr, axis=0)
    nl, nr = len(pos_ll), len(pos_rr)
    gamma = 5.0 / 3.0
    left = pos[:, 0] < 0
    u = np.where(left, 1.0 / (1.0 * (gamma - 1)), 0.1 / (0.125 * (gamma - 1)))
    m = np.where(left, 1.0 * 0.25 / nl, 0.125 * 0.25 / nr)
    pos[:, 0] += 1.0
    with h5py.File(path, "w") as f:
        hdr = f.create_group("Header")
        hdr.attrs["BoxSize"] = [2.0, 0.5, 0.5]
        hdr.attrs["NumPart_Total"] = [len(pos), 0, 0, 0, 0, 0]
        hdr.attrs["NumPart_ThisFile"] = [len(pos), 0, 0, 0, 0, 0]
        hdr.attrs["MassTable"] = [0.0] * 6
        hdr.attrs["Flag_Entropy_ICs"] = 0
        hdr.attrs["Dimension"] = 3
        un = f.create_group("Units")
        for k in ("Unit length in cgs (U_L)", "Unit mass in cgs (U_M)", "Unit time in cgs (U_t)"):
            un.attrs[k] = 1.0
        g = f.create_group("PartType0")
        g.create_dataset("Coordinates", data=pos, dtype="d")
        g.create_dataset("Velocities", data=np.zeros((len(pos), 3)), dtype="f")
        g.create_dataset("Masses", data=m, dtype="f")
        g.create_dataset("InternalEnergy", data=u, dtype="f")
        g.create_dataset("ParticleIDs", data=np.arange(1, len(pos) + 1), dtype="L")
    return path


def test_a_peers_sod_ic_runs_as_ours(tmp_path: Path) -> None:
    """SWIFT's SodShock_BCC_3D at makeGlass -n 32 (16,384 + 2,048 particles, float32 fields,
    no h) through inputs/peers/sodshock_bcc_3d.nml to its t = 0.2: L1 of the density in
    |x - 1| < 0.5 against the exact solution below 0.02 (measured 0.0110 from SWIFT's own
    scripts' file, README "Initial conditions from a file"), energy kept to 1e-4."""
    from pysph_iad.config.shipped import shipped_file
    from pysph_iad.io.diagnostics import read_diagnostics
    from pysph_iad.scenes.loader import load_config
    from pysph_iad.studies.peers import PROBLEMS, sod_l1
    ic = swift_sod_bcc_ic(tmp_path / "sodShock.hdf5", 32)
    cfg = load_config(shipped_file(*PROBLEMS["sod"].namelist.split("/")), {"ic_file": {"file": str(ic)}})
    res = Run(cfg, tmp_path / "run", quiet=True).execute()
    st = res.state
    assert st.n == 18432 and st.time == pytest.approx(0.2)
    l1 = sod_l1(st.pos[:, 0], st.rho, st.time)
    assert l1 < 0.02, l1
    e = read_diagnostics(tmp_path / "run" / "diagnostics.csv")["e_tot"]
    assert np.max(np.abs(e - e[0])) < 1e-4 * abs(e[0])


def swift_kh_2d_ic(path: Path, l2: int) -> Path:
    """SWIFT's examples/HydroTests/KelvinHelmholtz_2D initial conditions, written as its makeIC.py
    does (our own writing of its recipe, at L2 particles per side of the thin gas): two square
    lattices of equal-mass particles, the dense band (rho 2, v_x +0.5) at |y - 1/2| < 1/4 and the
    thin gas (rho 1, v_x -0.5) outside, P = 2.5, the seed v_y = 0.1 sin(4 pi x) times Gaussians of
    width 0.05/sqrt(2) at y = 1/4, 3/4; its per-particle scalars stored as (N, 1) columns and its
    BoxSize [1, 1, 0.1] with Dimension 2, as SWIFT's script writes them."""
    gamma, sigma = 5.0 / 3.0, 0.05 / np.sqrt(2.0)
    l1 = int(np.sqrt(l2 * l2 * 2.0))

    def lattice(k: int) -> np.ndarray:
        g = (np.arange(k) + 0.5) / k
        return np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    p1, p2 = lattice(l1), lattice(l2)
    p1, p2 = p1[np.abs(p1[:, 1] - 0.5) < 0.25], p2[np.abs(p2[:, 1] - 0.5) > 0.25]
    pos = np.zeros((len(p1) + len(p2), 3))
    pos[:, :2] = np.concatenate([p1, p2])
    band = np.arange(len(pos)) < len(p1)
    vel = np.zeros_like(pos)
    vel[:, 0] = np.where(band, 0.5, -0.5)
    y = pos[:, 1]
    vel[:, 1] = 0.1 * np.sin(4 * np.pi * pos[:, 0]) * (np.exp(-(y - 0.25) ** 2 / (2 * sigma**2))
                                                      + np.exp(-(y - 0.75) ** 2 / (2 * sigma**2)))
    u = np.where(band, 2.5 / (2.0 * (gamma - 1)), 2.5 / (1.0 * (gamma - 1)))
    n = len(pos)
    with h5py.File(path, "w") as f:
        hdr = f.create_group("Header")
        hdr.attrs["BoxSize"] = [1.0, 1.0, 0.1]
        hdr.attrs["NumPart_Total"] = [n, 0, 0, 0, 0, 0]
        hdr.attrs["NumPart_ThisFile"] = [n, 0, 0, 0, 0, 0]
        hdr.attrs["MassTable"] = [0.0] * 6
        hdr.attrs["Flag_Entropy_ICs"] = [0] * 6
        hdr.attrs["Dimension"] = 2
        g = f.create_group("PartType0")
        g.create_dataset("Coordinates", data=pos, dtype="d")
        g.create_dataset("Velocities", data=vel, dtype="f")
        g.create_dataset("Masses", data=np.full((n, 1), 1.5 / n), dtype="f")
        g.create_dataset("SmoothingLength", data=np.where(band, 1.2348 / l1, 1.2348 / l2)[:, None], dtype="f")
        g.create_dataset("InternalEnergy", data=u[:, None], dtype="f")
        g.create_dataset("ParticleIDs", data=np.arange(1, n + 1)[:, None], dtype="L")
    return path


def test_a_peers_kh_ic_grows_its_mode(tmp_path: Path) -> None:
    """SWIFT's KelvinHelmholtz_2D at L2 = 32 (1,547 particles, the (N, 1) columns of its script)
    through inputs/peers/kelvin_helmholtz_2d.nml with the default scheme to t = 0.5: the
    particles read as written, and the seeded mode grows over the fit window at a positive rate
    below the sharp layer's linear rate 5.92 (a layer smoothed over the kernel grows slower;
    measured 1.50 here over t in [0.1, 0.5], 2.34 at L2 = 64, 3.18 at L2 = 128: docs "Initial
    conditions from a file"; a viscosity that damps the shear, alpha = 1 everywhere, gives a
    negative rate in our own KH scene)."""
    from pysph_iad.config.shipped import shipped_file
    from pysph_iad.io.snapshot import read_snapshot
    from pysph_iad.scenes.loader import load_config
    from pysph_iad.studies.peers import PROBLEMS, kh_amplitude, kh_growth, kh_linear_rate
    ic = swift_kh_2d_ic(tmp_path / "kh.hdf5", 32)
    with h5py.File(ic, "r") as f:
        n, vy = f["Header"].attrs["NumPart_Total"][0], f["PartType0/Velocities"][:, 1]
    cfg = load_config(shipped_file(*PROBLEMS["kh"].namelist.split("/")),
                      {"ic_file": {"file": str(ic)}, "run": {"t_end": 0.5}})
    Run(cfg, tmp_path / "run", quiet=True).execute()
    times, amps = [], []
    for k, path in enumerate(sorted((tmp_path / "run").glob("snapshot_*.hdf5"))):
        st, _ = read_snapshot(path)
        if k == 0:
            assert st.n == n and np.array_equal(np.sort(st.vel[:, 1]), np.sort(vy.astype(float)))
        times.append(st.time)
        amps.append(kh_amplitude(st.pos, st.vel, st.mass, st.rho))
    g = kh_growth(np.array(times), np.array(amps))
    assert times[-1] == pytest.approx(0.5)
    assert 0.5 < g["rate"] < kh_linear_rate(), g
