"""Plots: snapshot slice + profiles (with the exact Sedov overlay), diagnostics, end-of-run."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from pysph_iad.analysis.plots import plot_diagnostics, plot_run, plot_snapshot
from pysph_iad.core.state import ParticleState
from pysph_iad.io.diagnostics import COLUMNS
from pysph_iad.io.snapshot import write_snapshot
from pysph_iad.reference.sedov_exact import SedovSolution
from pysph_iad.scenes.loader import config_from_text

GAMMA = 5.0 / 3.0
T = 0.05
NML_3D = "&run scene='sedov' t_end=0.1 /\n&sedov nside=20 /\n"
NML_2D = ("&run scene='sedov' t_end=0.1 /\n&domain ndim=2 box_lo=-0.5,-0.5 box_hi=0.5,0.5 "
          "periodic=T,T /\n&sedov nside=40 /\n")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def sedov_state(ndim: int, nside: int, uniform: bool = False) -> ParticleState:
    """Cell-centred lattice in [-0.5, 0.5]^ndim with the exact Sedov fields at t = T (or, with
    ``uniform``, the ambient state everywhere)."""
    x = (np.arange(nside) + 0.5) / nside - 0.5
    grids = np.meshgrid(*([x] * ndim), indexing="ij")
    pos = np.zeros((nside**ndim, 3))
    for k in range(ndim):
        pos[:, k] = grids[k].ravel()
    n = pos.shape[0]
    r = np.linalg.norm(pos[:, :ndim], axis=1)
    if uniform:
        rho, v, p = np.ones(n), np.zeros(n), np.full(n, 1e-5)
    else:
        rho, v, p = SedovSolution(GAMMA, ndim, rho0=1.0, energy=1.0).profile(r, T)
        p = p + 1e-5
    vel = np.zeros((n, 3))
    vel[:, :ndim] = (v / r)[:, None] * pos[:, :ndim]
    # masses for the density (cell volume 1/n): the kernel-interpolated density is then rho
    return ParticleState(pos=pos, vel=vel, mass=rho / n, u=p / ((GAMMA - 1) * rho),
                         h=np.full(n, 1.3 / nside), ids=np.arange(1, n + 1), time=T, step=42,
                         dt=1e-4, rho=rho, pressure=p)


def write(path: Path, state: ParticleState, ndim: int, nml: str) -> Path:
    return write_snapshot(path, state, ndim=ndim, box_lo=[-0.5] * ndim, box_hi=[0.5] * ndim,
                          periodic=[True] * ndim, namelist_text=nml,
                          meta={"Scheme": "iad0", "Scene": "sedov", "SnapshotIndex": 3})


def assert_png(path: Path, min_bytes: int = 10_000) -> np.ndarray:
    assert path.is_file(), path
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, f"{path} is not a PNG"
    assert len(data) > min_bytes, f"{path}: only {len(data)} bytes"
    return imread(path)


def map_window_variance(img: np.ndarray) -> float:
    """Largest per-channel pixel variance (exactly 0 for one colour) of a patch well inside the density map (left of the
    colour bar, clear of the title and axis labels)."""
    h, w = img.shape[:2]
    patch = img[int(0.40 * h):int(0.62 * h), int(0.30 * w):int(0.52 * w), :3]
    return float(patch.astype(np.float64).var(axis=(0, 1)).max())


@pytest.mark.parametrize("ndim, nside, nml", [(3, 20, NML_3D), (2, 40, NML_2D)])
def test_plot_snapshot_sedov(tmp_path: Path, ndim: int, nside: int, nml: str) -> None:
    snap = write(tmp_path / "snapshot_0003.hdf5", sedov_state(ndim, nside), ndim, nml)
    out = tmp_path / "figs"
    paths = plot_snapshot(snap, out)
    pictures = ["slice", "projection"] if ndim == 3 else ["slice"]
    assert paths == [out / f"snapshot_0003_{p}.png" for p in (*pictures, "profiles")]
    slice_img = assert_png(paths[0])
    for p in paths[1:]:
        assert_png(p)
    assert slice_img.var() > 0
    # the blast must show in the map itself, not only in the labels around it
    assert map_window_variance(slice_img) > 1e-3


def test_slice_of_uniform_state_is_flat(tmp_path: Path) -> None:
    """Control for the test above: a uniform density gives a single-colour map patch (the
    kernel interpolation's lattice ripple, 5e-4 here, stays within a few colours of the
    colour scale, which is never narrower than +-1%)."""
    snap = write(tmp_path / "snapshot_0000.hdf5", sedov_state(3, 20, uniform=True), 3, NML_3D)
    img = assert_png(plot_snapshot(snap, exact=None)[0])
    assert (tmp_path / "snapshot_0000_profiles.png").is_file()  # default out_dir
    assert map_window_variance(img) < 1e-4  # (the blast above: > 1e-3)


def test_exact_overlay_changes_profiles(tmp_path: Path) -> None:
    snap = write(tmp_path / "snapshot_0003.hdf5", sedov_state(3, 20), 3, NML_3D)
    with_exact = plot_snapshot(snap, tmp_path / "auto")[-1].read_bytes()
    forced = plot_snapshot(snap, tmp_path / "forced", exact="sedov")[-1].read_bytes()
    without = plot_snapshot(snap, tmp_path / "none", exact=None)[-1].read_bytes()
    assert with_exact == forced
    assert with_exact != without


def test_exact_overlay_needs_a_sedov_namelist(tmp_path: Path) -> None:
    snap = write(tmp_path / "s_0001.hdf5", sedov_state(3, 8), 3, "")
    with pytest.warns(UserWarning, match="no namelist"):
        assert len(plot_snapshot(snap, exact="auto")) == 3  # slice, projection, profiles
    with pytest.raises(ValueError, match="no namelist"):
        plot_snapshot(snap, exact="sedov")
    with pytest.raises(ValueError, match="exact must be"):
        plot_snapshot(snap, exact="kepler")


def write_csv(path: Path, nrows: int = 60) -> Path:
    rng = np.random.default_rng(3)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for i in range(nrows):
            t = 1e-3 * (i + 1)
            row = {"step": i + 1, "time": t, "dt": 1e-3 * (1 + 0.5 * np.sin(i / 5)),
                   "dt_criterion": ("courant", "force", "energy")[i % 7 // 3],
                   "e_kin": 0.3 * t / 0.06, "e_int": 1.0 - 0.3 * t / 0.06 + 1e-6 * i, "e_pot": 0.0,
                   "px": 1e-17 * rng.standard_normal(), "py": 0.0, "pz": 0.0,
                   "lx": 0.0, "ly": 0.0, "lz": 1e-16 * i,
                   "com_x": 0.0, "com_y": 0.0, "com_z": 0.0,
                   "nneigh_min": 80 + i % 5, "nneigh_mean": 100.0, "nneigh_max": 120 - i % 4,
                   "iad_fallback": i // 20, "wall": 0.1 * i}
            row["e_tot"] = row["e_kin"] + row["e_int"]
            w.writerow([row.get(c, 0) for c in COLUMNS])  # bound hits: 0
    return path


def test_plot_diagnostics(tmp_path: Path) -> None:
    csv_path = write_csv(tmp_path / "diagnostics.csv")
    out = plot_diagnostics(csv_path)
    assert out == tmp_path / "diagnostics.png"
    img = assert_png(out, 30_000)
    assert img.var() > 0
    other = plot_diagnostics(csv_path, tmp_path / "sub" / "d.png")
    assert other == tmp_path / "sub" / "d.png"
    assert_png(other, 30_000)
    assert_png(plot_diagnostics(write_csv(tmp_path / "one.csv", 1), tmp_path / "one.png"), 5_000)


def test_plot_diagnostics_empty_csv(tmp_path: Path) -> None:
    path = tmp_path / "diagnostics.csv"
    path.write_text(",".join(COLUMNS) + "\n")
    with pytest.raises(ValueError, match="no rows"):
        plot_diagnostics(path)


def test_plot_run_uses_newest_snapshot(tmp_path: Path) -> None:
    cfg = config_from_text(NML_3D)
    state = sedov_state(3, 10)
    write(tmp_path / "snapshot_0001.hdf5", state, 3, NML_3D)
    write(tmp_path / "snapshot_0012.hdf5", state, 3, NML_3D)
    write(tmp_path / "snapshot_last_good.hdf5", state, 3, NML_3D)
    assert plot_run(tmp_path, cfg, state) == [tmp_path / "snapshot_0012_slice.png",
                                              tmp_path / "snapshot_0012_projection.png",
                                              tmp_path / "snapshot_0012_profiles.png"]
    write_csv(tmp_path / "diagnostics.csv")
    paths = plot_run(tmp_path, cfg, state)
    assert paths[0] == tmp_path / "diagnostics.png"
    for p in paths:
        assert_png(p, 5_000)
    assert not (tmp_path / "snapshot_0001_slice.png").exists()
    assert plot_run(tmp_path / "missing", cfg, state) == []
