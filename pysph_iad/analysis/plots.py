"""Figures of snapshots (the scene's kernel-rendered pictures, radial profiles with the scene's
exact solution) and of the diagnostics time series. Nothing here knows a scene: the overlay is what the snapshot's
scene returns from ``exact(cfg, t)`` (:class:`pysph_iad.scenes.base.ExactSolution`).

Figures are built with :class:`matplotlib.figure.Figure` and saved through the Agg renderer: no
display is needed and pyplot's global backend / figure list is never touched, so calling these
from a notebook or a batch run is equally safe.
"""
from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from pysph_iad.core.state import ParticleState
from pysph_iad.io.diagnostics import read_diagnostics
from pysph_iad.io.snapshot import SnapshotMeta, latest_snapshot, read_snapshot
from pysph_iad.scenes.base import QUANTITIES, ExactSolution, Scene, find_scene, scenes
from pysph_iad.scenes.loader import config_from_text

__all__ = ["plot_snapshot", "plot_diagnostics", "plot_run", "exact_for", "radial_fields"]

_DPI = 120


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=_DPI)
    return path


def _binned_mean(x: np.ndarray, y: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bin centres and mean of ``y`` per bin of ``x`` (empty bins dropped)."""
    idx = np.digitize(x, edges) - 1
    ok = (idx >= 0) & (idx < edges.size - 1)
    counts = np.bincount(idx[ok], minlength=edges.size - 1)
    sums = np.bincount(idx[ok], weights=y[ok], minlength=edges.size - 1)
    has = counts > 0
    return 0.5 * (edges[:-1] + edges[1:])[has], sums[has] / counts[has]


def scenes_with_exact() -> list[str]:
    """The registered scenes that define ``exact``."""
    return sorted(n for n, sc in scenes().items() if type(sc).exact is not Scene.exact)


def exact_for(cfg: Any, t: float) -> ExactSolution | None:
    """The exact solution of ``cfg``'s scene at t, or None (no scene object, no solution);
    ValueError from the scene says why it cannot be had."""
    scene = find_scene(cfg.run.scene)
    return scene.exact(cfg, t) if scene is not None else None


def _exact_solution(meta: SnapshotMeta, exact: str | None) -> ExactSolution | None:
    """The exact solution to overlay, or None. ``exact``: "auto" (the snapshot's scene's, if
    it has one), a scene's name (required: raise if the snapshot is not of that scene or the
    solution cannot be had) or None / "none" (never)."""
    if exact is None or exact == "none":
        return None
    if exact != "auto" and exact not in scenes_with_exact():
        raise ValueError(f"exact must be 'auto', None or the name of a scene with an exact "
                         f"solution ({', '.join(scenes_with_exact())}), got {exact!r}")
    why = None
    cfg = None
    if not meta.namelist_text.strip():
        why = "the snapshot holds no namelist text"
    else:
        try:
            cfg = config_from_text(meta.namelist_text, "<snapshot namelist>")
        except Exception as exc:  # ConfigError, or an unknown scene
            why = f"its namelist does not parse ({exc})"
    sol = None
    if cfg is not None and exact != "auto" and cfg.run.scene != exact:
        why = f"the scene is {cfg.run.scene!r}, not {exact!r}"
    elif cfg is not None:
        try:
            sol = exact_for(cfg, meta.time)
        except ValueError as exc:
            why = str(exc)
        if sol is None and why is None:
            if exact == "auto":
                return None
            why = f"scene {cfg.run.scene!r} gives no exact solution"
    if why is not None:
        if exact != "auto":
            raise ValueError(f"cannot overlay the exact solution: {why}")
        warnings.warn(f"no exact-solution overlay: {why}", stacklevel=3)
        return None
    return sol


def radial_fields(state: ParticleState, ndim: int, box_lo, box_hi) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Distance of each particle from the box centre and the quantities of :data:`QUANTITIES`
    (density, radial velocity, pressure, specific internal energy) per particle."""
    centre = 0.5 * (np.array(box_lo) + np.array(box_hi))
    d = state.pos[:, :ndim] - centre[:ndim]
    r = np.linalg.norm(d, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        vr = np.where(r > 0, np.einsum("ij,ij->i", state.vel[:, :ndim], d) / r, 0.0)
    values = (state.rho, vr, state.pressure, state.u)
    return r, dict(zip(QUANTITIES, values))


def _title(snapshot: Path, meta: SnapshotMeta) -> str:
    scheme = meta.meta.get("Method", meta.meta.get("Scheme", "?"))
    return f"{snapshot.name}: t = {meta.time:.4g} (step {meta.step}), scheme {scheme}"


def _profiles_figure(state: ParticleState, meta: SnapshotMeta, title: str,
                     exact: ExactSolution | None) -> Figure:
    nd = meta.ndim
    r, by_name = radial_fields(state, nd, meta.box_lo, meta.box_hi)
    fields = list(by_name.items())
    rmax = float(r.max()) if r.size else 1.0
    nbins = int(np.clip(1.5 * state.n ** (1.0 / nd), 10, 200)) if state.n else 10
    edges = np.linspace(0.0, rmax * (1 + 1e-9) or 1.0, nbins + 1)
    exact_vals: dict[str, np.ndarray] = {}
    if exact is not None:
        extent = max(rmax, 1.2 * exact.radius) if exact.radius is not None else rmax
        rx = np.linspace(0.0, extent, 2000)
        exact_vals = dict(exact.profiles(rx))
    fig = Figure(figsize=(10, 7.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True).ravel()
    for k, (ax, (name, q)) in enumerate(zip(axes, fields)):
        ax.plot(r, q, ".", ms=2, color="0.5", alpha=0.5, rasterized=True, label="particles")
        rb, qb = _binned_mean(r, q, edges)
        ax.plot(rb, qb, "o-", ms=2.5, lw=1.2, color="C0", label="binned mean")
        pos_q = q[np.isfinite(q) & (q > 0)]
        if name == "specific internal energy" and pos_q.size and pos_q.max() > 100 * pos_q.min():
            ax.set_yscale("log")
            ax.set_ylim(pos_q.min() / 2, pos_q.max() * 2)  # the exact u diverges at r = 0
        if exact is not None and (name in exact_vals or exact.marks):
            ylim = ax.get_ylim() if ax.get_yscale() == "log" else None
            if name in exact_vals:
                ax.plot(rx, exact_vals[name], "-", lw=1.5, color="C3", label=exact.label)
            for what, where in exact.marks:
                ax.axvline(where, color="C3", ls=":", lw=1, label=f"{what} = {where:.3g}")
            if ylim is not None:
                ax.set_ylim(ylim)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
        if k >= 2:
            ax.set_xlabel(f"r (distance from the box centre, {nd}D)")
    axes[0].legend(fontsize=8, markerscale=3)
    fig.suptitle(title, fontsize=10)
    return fig


def plot_snapshot(snapshot: Path, out_dir: Path | None = None,
                  exact: str | None = "auto", npix: int | None = None) -> list[Path]:
    """The scene's pictures and the radial profiles of one snapshot.

    Writes ``<stem>_<picture>.png`` for each picture of the snapshot's scene
    (``Scene.pictures``: kernel-interpolated slices and projections, :mod:`pysph_iad.analysis.pictures`;
    by default ``_slice`` (the density through the box centre) and, in 3D, ``_projection``
    (the column density)), then ``<stem>_profiles.png`` (density, radial velocity, pressure
    and specific internal energy against the distance from the box centre: particles plus
    binned means).

    Args:
        snapshot: the HDF5 snapshot.
        out_dir: where to write (default: the snapshot's folder).
        exact: "auto": overlay the exact solution of the snapshot's scene (its ``exact(cfg,
            t)``, from the namelist the snapshot holds) when it has one; a scene's name
            (e.g. "sedov"): the same, but raise ValueError if the snapshot is not of that
            scene or the solution cannot be had; None: no overlay.
        npix: pixels across the pictures (default: each picture's, 512).

    Returns:
        The paths written.
    """
    snapshot = Path(snapshot)
    state, meta = read_snapshot(snapshot)
    out = Path(out_dir) if out_dir is not None else snapshot.parent
    out.mkdir(parents=True, exist_ok=True)
    solution = _exact_solution(meta, exact)
    title = _title(snapshot, meta)
    from pysph_iad.analysis.pictures import draw_snapshot
    pic_title = f"{snapshot.name} (step {meta.step}, scheme {meta.meta.get('Method', meta.meta.get('Scheme', '?'))})"
    pictures = draw_snapshot(snapshot, out, pic_title, npix)
    return [*pictures,
            _save(_profiles_figure(state, meta, title, solution), out / f"{snapshot.stem}_profiles.png")]


def _log_if_positive(ax: Any) -> None:
    """Log y axis when the plotted data have a positive value (non-positive ones are masked)."""
    ys = np.concatenate([np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()])
    if np.any(np.isfinite(ys) & (ys > 0)):
        ax.set_yscale("log")


def plot_diagnostics(csv_path: Path, out_png: Path | None = None) -> Path:
    """Time series of a run's ``diagnostics.csv``: relative total-energy error, kinetic and
    internal energy, |linear| and |angular momentum|, the time step (marked by the criterion that
    set it), the IAD fall-back count and the neighbour number (min / mean / max).

    Returns the PNG written (default ``<csv dir>/diagnostics.png``).
    """
    csv_path = Path(csv_path)
    d = read_diagnostics(csv_path)
    if d["time"].size == 0:
        raise ValueError(f"{csv_path}: no rows to plot")
    out = Path(out_png) if out_png is not None else csv_path.parent / "diagnostics.png"
    t = d["time"]
    fig = Figure(figsize=(11, 9), layout="constrained")
    ax = fig.subplots(3, 2, sharex=True)

    e0 = d["e_tot"][0]
    a = ax[0, 0]
    if e0 != 0.0:
        err = (d["e_tot"] - e0) / abs(e0)
        a.set_ylabel("(E - E0) / |E0|")
    else:
        err = d["e_tot"] - e0
        a.set_ylabel("E - E0  (E0 = 0)")
    a.plot(t, err, color="C0")
    a.axhline(0.0, color="0.5", lw=0.8)
    big = float(np.nanmax(np.abs(err)))
    if big > 0:  # symlog spanning 4 decades; only the side(s) the error actually visits
        a.set_yscale("symlog", linthresh=max(big * 1e-4, 1e-15), linscale=0.5)
        a.set_ylim(1.5 * min(float(np.nanmin(err)), 0.0), 1.5 * max(float(np.nanmax(err)), 0.0))
    a.set_title(f"total energy error (final {err[-1]:.3g})", fontsize=9)

    a = ax[0, 1]
    a.plot(t, d["e_kin"], label="kinetic")
    a.plot(t, d["e_int"], label="internal")
    a.plot(t, d["e_tot"], "k--", lw=0.8, label="total")
    a.set_ylabel("energy")
    a.legend(fontsize=8)

    a = ax[1, 0]
    a.plot(t, np.linalg.norm(np.stack([d["px"], d["py"], d["pz"]]), axis=0), label="|P|")
    a.plot(t, np.linalg.norm(np.stack([d["lx"], d["ly"], d["lz"]]), axis=0), label="|L|")
    _log_if_positive(a)
    a.set_ylabel("|momentum|")
    a.legend(fontsize=8)

    a = ax[1, 1]
    a.plot(t, d["dt"], color="0.6", lw=0.8)
    for k, crit in enumerate(np.unique(d["dt_criterion"])):
        m = d["dt_criterion"] == crit
        a.plot(t[m], d["dt"][m], "os^vDx+"[k % 7], ls="none", ms=3, color=f"C{k}",
               label=f"{crit} ({int(m.sum())})")
    _log_if_positive(a)
    a.set_ylabel("dt")
    a.legend(fontsize=8, title="limited by", title_fontsize=8)

    a = ax[2, 0]
    a.step(t, d["iad_fallback"], where="post", color="C3")
    a.yaxis.set_major_locator(MaxNLocator(integer=True))
    a.set_ylabel("IAD fall-backs (particles)")
    a.set_xlabel("time")

    a = ax[2, 1]
    a.fill_between(t, d["nneigh_min"], d["nneigh_max"], color="C0", alpha=0.25, label="min - max")
    a.plot(t, d["nneigh_mean"], color="C0", label="mean")
    a.set_ylabel("neighbour number")
    a.set_xlabel("time")
    a.legend(fontsize=8)

    for a in ax.ravel():
        a.grid(alpha=0.3)
    fig.suptitle(f"{csv_path}: {t.size} steps, t = {t[0]:.4g} .. {t[-1]:.4g}", fontsize=10)
    out.parent.mkdir(parents=True, exist_ok=True)
    return _save(fig, out)


def plot_run(outdir: Path, cfg: Any, state: ParticleState | None = None) -> list[Path]:
    """End-of-run figures: the diagnostics of ``<outdir>/diagnostics.csv`` (if it has rows) and
    the pictures and profiles of the newest snapshot ``<outdir>/<cfg.output.prefix>_NNNN.hdf5``.
    ``state`` is accepted for the driver's convenience; the figures are made from the files, so
    they show exactly what was written. Returns the paths written."""
    outdir = Path(outdir)
    paths: list[Path] = []
    csv_path = outdir / "diagnostics.csv"
    if csv_path.is_file() and read_diagnostics(csv_path)["time"].size:
        paths.append(plot_diagnostics(csv_path))
    snap = latest_snapshot(outdir, cfg.output.prefix)
    if snap is not None:
        paths.extend(plot_snapshot(snap))
    return paths
