"""Kernel-interpolated pictures (pysph_iad.analysis.render, pysph_iad.analysis.pictures): no holes on a uniform
lattice, the column density is rho x depth, the Sedov shell where the exact solution puts it,
pixel counts and colour limits as asked, frames of a run."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread
from sedov_runs import sedov_run

from pysph_iad.analysis.pictures import colour_limits, render_frames, render_picture, snapshot_pictures
from pysph_iad.analysis.render import column_table, render
from pysph_iad.core.state import ParticleState
from pysph_iad.io.snapshot import read_snapshot, write_snapshot
from pysph_iad.scenes.base import Picture


def lattice(nside: int, lo: float = 0.0, hi: float = 1.0) -> np.ndarray:
    x = lo + (np.arange(nside) + 0.5) / nside * (hi - lo)
    g = np.meshgrid(x, x, x, indexing="ij")
    return np.stack([a.ravel() for a in g], axis=1)


def uniform(nside: int, rho0: float = 1.0, eta: float = 1.44):
    pos = lattice(nside)
    n = pos.shape[0]
    return pos, np.full(n, eta / nside), np.full(n, rho0 / n), np.full(n, rho0)


BOX = dict(box_lo=(0.0, 0.0, 0.0), box_hi=(1.0, 1.0, 1.0))
PERIODIC = dict(BOX, periodic=(True, True, True))


def test_column_kernel_is_normalised() -> None:
    """int F(q) 2 pi q dq = int W d^3r = 1; F(0) = 2 int_0^2 W(z) dz."""
    for kern in ("sinc", "m4"):
        tab = column_table(kern, 5.0)
        q = np.linspace(0.0, 2.0, tab.shape[1])
        assert np.trapezoid(tab[0] * 2 * np.pi * q, q) == pytest.approx(1.0, abs=1e-6)
    # M4: F(0) = 2/pi int_0^2 f(z) dz (B = 1/pi), int_0^2 f = 3/4
    assert column_table("m4", 5.0)[0, 0] == pytest.approx(2.0 / np.pi * 0.75, rel=1e-9)


@pytest.mark.parametrize("kern", ["sinc", "m4"])
@pytest.mark.parametrize("plane, centre", [("xy", (0.5, 0.5, 0.5)), ("xz", (0.3, 0.517, 0.9)),
                                           ("yz", (0.02, 0.1, 0.97))])
def test_uniform_periodic_lattice_slice_has_no_holes(kern: str, plane: str, centre) -> None:
    """Every pixel of a slice through a uniform periodic lattice, through any plane and
    centre (also across the box edge: the periodic images), is rho0 to the kernel's
    normalisation error on the lattice (the SPH summation density of the same particles)."""
    nside = 16
    pos, h, m, rho = uniform(nside, rho0=2.5)
    img = render(pos, h, m, rho, kind="slice", plane=plane, centre=centre, npix=97,
                 kernel=kern, **PERIODIC)
    assert img.data.shape == (97, 97)
    # the summation density at the particles themselves, brute force with the same kernel
    one = render(pos, h, m, rho, kind="slice", plane="xy", centre=pos[0], width=1e-6, npix=1,
                 kernel=kern, **PERIODIC).data[0, 0]
    err = abs(one / 2.5 - 1.0)
    assert err < 2e-3
    assert np.all(np.abs(img.data / 2.5 - 1.0) < max(4 * err, 2e-4)), (img.data.min(), img.data.max())
    # normalised form: exact for a constant field
    norm = render(pos, h, m, rho, np.full(rho.size, 7.0), kind="slice", plane=plane, centre=centre,
                  npix=33, kernel=kern, normalise=True, **PERIODIC)
    assert np.allclose(norm.data, 7.0, rtol=1e-12)


def test_open_box_slice_falls_off_outside() -> None:
    """Open box: no images; beyond 2h of every particle the picture is zero (NaN normalised)."""
    pos, h, m, rho = uniform(8)
    img = render(pos, h, m, rho, kind="slice", centre=(0.5, 0.5, 0.5), width=3.0, npix=60,
                 **BOX, periodic=(False,) * 3)
    assert img.data[0, 0] == 0.0 and img.data[30, 30] > 0.9
    nimg = render(pos, h, m, rho, kind="slice", centre=(0.5, 0.5, 0.5), width=3.0, npix=60,
                  normalise=True, **BOX, periodic=(False,) * 3)
    assert np.isnan(nimg.data[0, 0])


@pytest.mark.parametrize("periodic", [True, False])
def test_projection_of_uniform_box_is_rho_times_depth(periodic: bool) -> None:
    """Column density of a uniform box = rho0 x depth (periodic: every pixel; open: away from
    the box's sides, where the particles' own columns are whole)."""
    nside, rho0 = 16, 3.0
    pos, h, m, rho = uniform(nside, rho0)
    img = render(pos, h, m, rho, kind="projection", plane="xz", npix=80, **BOX,
                 periodic=(periodic,) * 3)
    inner = img.data if periodic else img.data[20:60, 20:60]
    assert np.all(np.abs(inner / rho0 - 1.0) < 2e-3), (inner.min(), inner.max())
    # any field: the projection of u = 5 is 5 x depth
    img = render(pos, h, m, rho, np.full(rho.size, 5.0), kind="projection", npix=40, **BOX,
                 periodic=(True,) * 3)
    assert np.allclose(img.data, 5.0, rtol=2e-3)


def test_pixel_count_and_thread_independence() -> None:
    pos, h, m, rho = uniform(10)
    rng = np.random.default_rng(2)
    pos = pos + rng.uniform(-0.03, 0.03, pos.shape)
    a = render(pos, h, m, rho, kind="slice", npix=(64, 24), width=(1.0, 0.375), **PERIODIC)
    assert a.data.shape == (24, 64)
    assert a.extent == pytest.approx((0.0, 1.0, 0.3125, 0.6875))
    b = render(pos, h, m, rho, kind="slice", npix=50, width=(1.0, 0.5), **PERIODIC)
    assert b.data.shape == (25, 50)
    with pytest.raises(ValueError, match="plane"):
        render(pos, h, m, rho, plane="xx", **PERIODIC)
    with pytest.raises(ValueError, match="3D"):
        render(pos, h, m, rho, kind="projection", ndim=2, **PERIODIC)


def test_sedov_slice_shows_the_shell_at_the_exact_radius() -> None:
    """A real 16^3 run (the session's shared run), its snapshot at t = 0.05 (at t = 0.1 the
    shell of this small box meets its periodic images): the azimuthal mean of the density
    slice through the blast peaks at the exact shock radius (to the run's own shock error
    plus a smoothing length), every pixel of the cavity has a (low) value, and the ring on
    the exact radius is dense. (The particles' own binned profile has empty bins there.)"""
    cfg, out, _ = sedov_run(16, "iad0")
    snap = out / "snapshot_0001.hdf5"
    state, meta = read_snapshot(snap)
    cfg2, pics = snapshot_pictures(state, meta)
    assert [p.name for p in pics] == ["slice", "projection"]
    rs = pics[0].circles[0][1]
    assert meta.time == pytest.approx(0.05)
    assert rs == pytest.approx(1.15167 * (0.05**2) ** 0.2, rel=1e-3)
    r = render_picture(state, meta, pics[0], cfg2, npix=200)
    img = r.data
    assert np.all(np.isfinite(img)) and img.min() > 0  # every pixel has a value
    u0, u1, v0, v1 = r.image.extent
    x = u0 + (np.arange(200) + 0.5) * (u1 - u0) / 200
    y = v0 + (np.arange(200) + 0.5) * (v1 - v0) / 200
    rr = np.hypot(*np.meshgrid(x, y))
    edges = np.linspace(0.0, 0.5, 26)
    idx = np.digitize(rr.ravel(), edges) - 1
    ok = idx < 25
    prof = np.bincount(idx[ok], img.ravel()[ok], 25) / np.bincount(idx[ok], minlength=25)
    mid = 0.5 * (edges[1:] + edges[:-1])
    r_peak = mid[np.argmax(prof)]
    h_shell = float(np.median(state.h[np.abs(np.linalg.norm(state.pos, axis=1) - rs) < 0.05]))
    assert abs(r_peak - rs) < max(0.05 * rs, 0.02) + h_shell, (r_peak, rs, h_shell)
    assert prof.max() > 1.3 * cfg.scene.rho0
    assert 0 < prof[mid < 0.4 * rs].max() < 0.3 * cfg.scene.rho0
    on_ring = img[np.abs(rr - rs) < 0.01]
    assert on_ring.mean() > 1.2 * cfg.scene.rho0


def test_colour_limits_as_asked() -> None:
    pic = Picture("slice")
    a, b = np.array([[1.0, 2.0]]), np.array([[0.5, 1000.0]])
    assert colour_limits(pic, [a]) == (1.0, 2.0, False)
    assert colour_limits(pic, [a, b]) == (0.5, 1000.0, True)  # > 2 decades: log, over both
    assert colour_limits(Picture("s", log=False), [b]) == (0.5, 1000.0, False)
    assert colour_limits(Picture("s", vmin=0.1, vmax=7.0, log=True), [a, b]) == (0.1, 7.0, True)
    lo, hi, _ = colour_limits(pic, [np.array([[1.0, 1.0 + 1e-6]])])
    assert lo == pytest.approx(0.99, rel=1e-5) and hi == pytest.approx(1.01, rel=1e-5)


def write_blast(path: Path, t: float, nside: int = 12) -> Path:
    """A Sedov-like snapshot: a low-density cavity of radius ~t in a periodic unit box."""
    pos = lattice(nside, -0.5, 0.5)
    n = pos.shape[0]
    r = np.linalg.norm(pos, axis=1)
    rho = np.where(r < t, 0.05, 1.0) + np.where(np.abs(r - t) < 0.1, 2.0, 0.0)
    st = ParticleState(pos=pos, vel=np.zeros((n, 3)), mass=rho / n, u=np.ones(n),
                       h=np.full(n, 1.44 / nside), ids=np.arange(1, n + 1), time=t, step=int(100 * t),
                       dt=1e-3, rho=rho, pressure=np.ones(n))
    return write_snapshot(path, st, ndim=3, box_lo=[-0.5] * 3, box_hi=[0.5] * 3,
                          periodic=[True] * 3,
                          namelist_text="&run scene='sedov' t_end=0.1 /\n&sedov nside=12 /\n",
                          meta={"Scheme": "iad0"})


def test_frames_fixed_limits_and_note(tmp_path: Path, monkeypatch) -> None:
    import pysph_iad.analysis.pictures as pictures
    for k, t in enumerate((0.1, 0.2, 0.3)):
        write_blast(tmp_path / f"snapshot_{k:04d}.hdf5", t)
    write_blast(tmp_path / "snapshot_last_good.hdf5", 0.4)   # not a frame
    monkeypatch.setattr(pictures, "_ffmpeg_writer", lambda: None)
    seen = []
    orig = pictures.picture_figure
    monkeypatch.setattr(pictures, "picture_figure",
                        lambda r, meta, title, limits=None: seen.append((r.picture.name, limits))
                        or orig(r, meta, title, limits))
    frames, movies, note = render_frames(tmp_path, npix=48)
    assert movies == [] and "imageio-ffmpeg" in note
    assert [p.name for p in frames] == [f"snapshot_{k:04d}_{n}.png" for k in range(3)
                                        for n in ("slice", "projection")]
    shapes = {imread(p).shape for p in frames}
    assert len(shapes) == 1  # same frame size
    for name in ("slice", "projection"):
        lims = {lim for n, lim in seen if n == name}
        assert len(lims) == 1, lims  # one colour scale for the whole run


def test_frames_movie_when_ffmpeg_is_installed(tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg")
    for k, t in enumerate((0.1, 0.2)):
        write_blast(tmp_path / f"snapshot_{k:04d}.hdf5", t)
    frames, movies, note = render_frames(tmp_path, tmp_path / "f", npix=32)
    assert [m.name for m in movies] == ["slice.mp4", "projection.mp4"]
    assert all(m.stat().st_size > 1000 for m in movies)


def test_picture_of_a_function_of_the_state(tmp_path: Path) -> None:
    """The merger's star-of-origin colouring (Fig. 13) through the hook: a normalised slice of
    an indicator is the local mass fraction, 1 and 0 far from the contact, between at it."""
    snap = write_blast(tmp_path / "snapshot_0000.hdf5", 0.2)
    state, meta = read_snapshot(snap)
    pic = Picture("origin", "fraction from star 1", field=lambda s: (s.pos[:, 0] < 0).astype(float),
                  normalise=True, log=False, vmin=0.0, vmax=1.0, units="1", npix=40)
    r = render_picture(state, meta, pic)
    assert r.data.shape == (40, 40)
    row = r.data[20]
    assert np.allclose(row[8:12], 1.0) and np.allclose(row[28:32], 0.0)
    assert 0.2 < row[19] < 0.8 and np.all((r.data >= -1e-12) & (r.data <= 1 + 1e-12))
    assert colour_limits(pic, [r.data]) == (0.0, 1.0, False)
