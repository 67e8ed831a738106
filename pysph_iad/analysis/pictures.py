"""The scenes' pictures: kernel-rendered slices and projections (:mod:`pysph_iad.analysis.render`) of a
snapshot, drawn with colour bars in the scene's units, and a run's frames and movie.

What to draw comes from the snapshot's scene (``Scene.pictures(cfg, state, meta)``, a list of
:class:`pysph_iad.scenes.base.Picture`); a snapshot without a namelist gets the default
(density slice, column density). Figures are :class:`matplotlib.figure.Figure` (no pyplot
state), saved as PNG.
"""
from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from pysph_iad.analysis.render import PLANES, Image, render
from pysph_iad.core.state import ParticleState
from pysph_iad.io.snapshot import SnapshotMeta, read_snapshot
from pysph_iad.scenes.base import Picture, default_pictures, find_scene
from pysph_iad.scenes.loader import config_from_text

__all__ = ["Rendered", "snapshot_pictures", "render_picture", "colour_limits", "picture_figure",
           "draw_snapshot", "run_snapshots", "render_frames"]

_DPI = 120
_FIGSIZE = (6.4, 5.6)   # 768 x 672 pixels at 120 dpi: even, as an H.264 movie needs
LOG_DECADES = 2.0       # auto scaling: log when the positive values span more than this
LOG_RANGE = 1e-8        # log scale: no lower limit below this x the maximum (kernel tails)


@dataclass(frozen=True)
class Rendered:
    """A picture rendered in its units (``data`` = image x ``picture.scale``)."""

    picture: Picture
    image: Image
    data: np.ndarray
    npix: tuple[int, int]


def _config(meta: SnapshotMeta) -> Any | None:
    if not meta.namelist_text.strip():
        return None
    try:
        return config_from_text(meta.namelist_text, "<snapshot namelist>")
    except Exception as exc:  # ConfigError, or a scene this install does not know
        warnings.warn(f"default pictures: the snapshot's namelist does not parse ({exc})",
                      stacklevel=3)
        return None


def snapshot_pictures(state: ParticleState, meta: SnapshotMeta) -> tuple[Any | None, list[Picture]]:
    """(config or None, the pictures of the snapshot's scene)."""
    cfg = _config(meta)
    scene = find_scene(cfg.run.scene) if cfg is not None else None
    if scene is None:
        return cfg, default_pictures(meta.ndim)
    return cfg, list(scene.pictures(cfg, state, meta))


def _width(pic: Picture, state: ParticleState, meta: SnapshotMeta, centre: np.ndarray) -> float:
    if pic.width is not None:
        return float(pic.width)
    iu, iv, _ = PLANES[pic.plane if meta.ndim == 3 else "xy"]
    lo, hi = np.array(meta.box_lo), np.array(meta.box_hi)
    box = max(hi[iu] - lo[iu], hi[iv] - lo[iv])
    if all(meta.periodic[k] for k in (iu, iv)) or not state.n:
        return float(box)
    # an open box: the particles' extent about the centre (and their kernels), within the box
    reach = max(float(np.max(np.abs(state.pos[:, k] - centre[k]))) for k in (iu, iv))
    return float(min(2.0 * reach + 4.0 * float(np.median(state.h)), box) or box)


def render_picture(state: ParticleState, meta: SnapshotMeta, pic: Picture, cfg: Any | None = None,
                   npix: int | None = None) -> Rendered:
    """Render ``pic`` of a snapshot's particles (``npix`` overrides the picture's)."""
    kernel, index = ("sinc", 5.0) if cfg is None else (cfg.sph.kernel, cfg.sph.kernel_index)
    lo, hi = np.array(meta.box_lo), np.array(meta.box_hi)
    centre = 0.5 * (lo + hi) if pic.centre is None else np.asarray(pic.centre, dtype=float)
    if callable(pic.field):
        values = np.asarray(pic.field(state), dtype=float)
    elif pic.field == "rho":
        values = None
    else:
        values = np.asarray(getattr(state, pic.field), dtype=float)
    img = render(state.pos, state.h, state.mass, state.rho, values, kind=pic.kind,
                 plane=pic.plane, centre=centre, width=_width(pic, state, meta, centre),
                 npix=npix or pic.npix, ndim=meta.ndim, box_lo=lo, box_hi=hi,
                 periodic=meta.periodic, kernel=kernel, kernel_index=index,
                 normalise=pic.normalise)
    return Rendered(pic, img, img.data * pic.scale, (img.data.shape[1], img.data.shape[0]))


def _use_log(pic: Picture, data: np.ndarray) -> bool:
    """The picture's choice, else: the positive values' 0.5-99.5 percentiles span more than
    LOG_DECADES (so the thin kernel tails at a free surface do not decide it)."""
    if pic.log is not None:
        return bool(pic.log)
    pos = data[np.isfinite(data) & (data > 0)]
    if not pos.size:
        return False
    lo, hi = np.percentile(pos, [0.5, 99.5])
    return bool(lo > 0 and np.log10(hi / lo) > LOG_DECADES)


def colour_limits(pic: Picture, datas: Sequence[np.ndarray]) -> tuple[float, float, bool]:
    """(vmin, vmax, log) over one or more images of ``pic``: the picture's fixed limits where
    it has them, else the images' range (log: of their positive values), widened to at least
    +-1% of its middle so that a uniform field draws as one colour, not as amplified noise;
    a log scale spans at most 1/LOG_RANGE (pixels below draw in the lowest colour, zero ones
    grey)."""
    allv = np.concatenate([np.ravel(d) for d in datas]) if datas else np.zeros(0)
    fin = allv[np.isfinite(allv)]
    log = _use_log(pic, fin)
    sel = fin[fin > 0] if log else fin
    lo = float(sel.min()) if sel.size else (1.0 if log else 0.0)
    hi = float(sel.max()) if sel.size else (10.0 if log else 1.0)
    if log:
        lo = max(lo, hi * LOG_RANGE)
    mid = 0.5 * (lo + hi)
    if hi - lo < 0.02 * abs(mid):
        lo, hi = mid - 0.01 * abs(mid), mid + 0.01 * abs(mid)
    if hi <= lo:
        lo, hi = lo - 0.5, hi + 0.5
    vmin = pic.vmin if pic.vmin is not None else lo
    vmax = pic.vmax if pic.vmax is not None else hi
    if log and vmin <= 0:
        vmin = vmax * 1e-6 if vmax > 0 else 1e-6
    return float(vmin), float(vmax), log


def _time_text(pic: Picture, t: float) -> str:
    name, per = pic.time_unit
    return f"t = {t / per:.4g} {name}".rstrip() if name else f"t = {t:.4g} (code units)"


def picture_figure(r: Rendered, meta: SnapshotMeta, title: str,
                   limits: tuple[float, float, bool] | None = None) -> Figure:
    """The figure of one rendered picture: image, colour bar in the picture's units, circles."""
    pic, img = r.picture, r.image
    vmin, vmax, log = limits if limits is not None else colour_limits(pic, [r.data])
    norm = LogNorm(vmin, vmax, clip=True) if log else Normalize(vmin, vmax, clip=True)
    fig = Figure(figsize=_FIGSIZE, dpi=_DPI, layout="constrained")
    ax = fig.add_subplot()
    data = np.where(r.data > 0, r.data, np.nan) if log else r.data
    lu, lper = pic.length_unit
    ext = tuple(x / lper for x in img.extent)
    cmap = __import__("matplotlib").colormaps[pic.cmap].with_extremes(bad="0.8")
    art = ax.imshow(data, origin="lower", extent=ext, norm=norm, cmap=cmap,
                    interpolation="nearest")
    what = "integrated along " + img.normal if img.kind == "projection" else (
        f"slice {img.normal} = {img.centre['xyz'.index(img.normal)] / lper:.3g}"
        if meta.ndim == 3 else "2D")
    cbar = fig.colorbar(art, ax=ax, shrink=0.9)
    cbar.set_label(f"{pic.label} [{pic.units}]" + (" (log scale)" if log else ""))
    a, b = img.axes
    c = np.asarray(img.centre)
    for label, rad in pic.circles:
        iu, iv, _ = PLANES[img.plane]
        ax.add_patch(Circle((c[iu] / lper, c[iv] / lper), rad / lper, fill=False, ec="w",
                            ls="--", lw=1.2, label=f"{label} = {rad / lper:.3g}"))
    if pic.circles:
        ax.legend(loc="upper right", fontsize=8, framealpha=0.6)
    unit = f" [{lu}]" if lu else ""
    ax.set_xlabel(a + unit)
    ax.set_ylabel(b + unit)
    ax.set_title(f"{title}, {_time_text(pic, meta.time)}\n{pic.label}: {what}, "
                 f"{r.npix[0]} x {r.npix[1]} pixels, kernel-interpolated", fontsize=9)
    return fig


def draw_snapshot(snapshot: Path, out_dir: Path, title: str, npix: int | None = None) -> list[Path]:
    """The pictures of one snapshot as ``<stem>_<picture>.png`` in ``out_dir``."""
    state, meta = read_snapshot(snapshot)
    cfg, pics = snapshot_pictures(state, meta)
    paths = []
    for pic in pics:
        path = out_dir / f"{snapshot.stem}_{pic.name}.png"
        picture_figure(render_picture(state, meta, pic, cfg, npix), meta, title).savefig(path, dpi=_DPI)
        paths.append(path)
    return paths


def run_snapshots(run_dir: Path, prefix: str = "snapshot") -> list[Path]:
    """A run's regular snapshots ``<prefix>_NNNN.hdf5``, in index order."""
    pattern = re.compile(re.escape(prefix) + r"_(\d+)\.hdf5")
    found = [(int(m.group(1)), p) for p in Path(run_dir).iterdir()
             if (m := pattern.fullmatch(p.name)) and p.is_file()] if Path(run_dir).is_dir() else []
    return [p for _, p in sorted(found)]


def _rgb(fig: Figure) -> np.ndarray:
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()


def _ffmpeg_writer():
    """imageio-ffmpeg's ``write_frames``, or None when it is not installed."""
    try:
        import imageio_ffmpeg  # type: ignore[import-not-found]
    except ImportError:
        return None
    return imageio_ffmpeg.write_frames


def render_frames(run_dir: Path, out_dir: Path | None = None, npix: int | None = None,
                  fps: float = 5.0, movie: bool = True) -> tuple[list[Path], list[Path], str]:
    """Every snapshot of a run drawn the same way, one PNG per picture and snapshot, with the
    colour limits of each picture fixed over the run; an MP4 per picture where imageio-ffmpeg
    is installed. Returns (frames, movies, note)."""
    run_dir = Path(run_dir)
    snaps = run_snapshots(run_dir)
    if not snaps:
        raise FileNotFoundError(f"{run_dir}: no snapshot_NNNN.hdf5 in it")
    out = Path(out_dir) if out_dir is not None else run_dir / "frames"
    out.mkdir(parents=True, exist_ok=True)
    # render everything first (float32: limits over the run), then draw
    rendered: list[tuple[Path, SnapshotMeta, list[Rendered]]] = []
    for snap in snaps:
        state, meta = read_snapshot(snap)
        cfg, pics = snapshot_pictures(state, meta)
        rs = [render_picture(state, meta, p, cfg, npix) for p in pics]
        rendered.append((snap, meta, [Rendered(r.picture, r.image, r.data.astype(np.float32),
                                               r.npix) for r in rs]))
    names = [r.picture.name for r in rendered[-1][2]]
    limits = {}
    for k, name in enumerate(names):
        per = [rs[k] for _, _, rs in rendered if k < len(rs) and rs[k].picture.name == name]
        limits[name] = colour_limits(per[0].picture, [r.data for r in per])
    frames: list[Path] = []
    rgb: dict[str, list[np.ndarray]] = {name: [] for name in names}
    for snap, meta, rs in rendered:
        for r in rs:
            if r.picture.name not in limits:
                continue
            fig = picture_figure(r, meta, f"{run_dir.name}/{snap.name}", limits[r.picture.name])
            path = out / f"{snap.stem}_{r.picture.name}.png"
            fig.savefig(path, dpi=_DPI)
            frames.append(path)
            if movie:
                rgb[r.picture.name].append(_rgb(fig))
    movies: list[Path] = []
    write_frames = _ffmpeg_writer() if movie else None
    if not movie:
        note = "no movie asked for"
    elif write_frames is None:
        note = ("no MP4: imageio-ffmpeg is not installed (pip install imageio-ffmpeg); "
                f"the {len(frames)} PNG frames are in {out}")
    else:
        for name, imgs in rgb.items():
            path = out / f"{name}.mp4"
            h, w = imgs[0].shape[:2]
            gen = write_frames(str(path), (w, h), fps=fps, quality=8, macro_block_size=1)
            gen.send(None)
            for im in imgs:
                gen.send(np.ascontiguousarray(im))
            gen.close()
            movies.append(path)
        note = f"{len(movies)} MP4 movie(s), {len(frames)} PNG frames in {out}"
    return frames, movies, note


def frames_main(argv: list[str]) -> int:
    """``python -m pysph_iad frames RUN_DIR [--output DIR] [--npix N] [--fps F] [--no-movie]``."""
    import argparse
    p = argparse.ArgumentParser(
        prog="python -m pysph_iad frames",
        description="Every snapshot of a run drawn as the scene's pictures with fixed colour "
        "limits (PNG frames), and an MP4 per picture where imageio-ffmpeg is installed.")
    p.add_argument("run_dir", type=Path)
    p.add_argument("--output", type=Path, default=None, metavar="DIR",
                   help="where to write (default RUN_DIR/frames)")
    p.add_argument("--npix", type=int, default=None, metavar="N", help="pixels across (default 512)")
    p.add_argument("--fps", type=float, default=5.0, help="movie frames per second (default 5)")
    p.add_argument("--no-movie", action="store_true", help="PNG frames only")
    a = p.parse_args(argv)
    if a.npix is not None and a.npix < 1:
        p.error("--npix must be >= 1")
    from pysph_iad.core.errors import PysphError
    try:
        frames, movies, note = render_frames(a.run_dir, a.output, a.npix, a.fps, not a.no_movie)
    except FileNotFoundError as exc:
        raise PysphError(str(exc)) from None
    for path in movies:
        print(path)
    print(note)
    return 0
