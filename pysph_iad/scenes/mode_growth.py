"""What the 2D instability scenes (Kelvin-Helmholtz, Rayleigh-Taylor) share: the seeded
mode's amplitude (McNally, Lyra & Passy 2012, eqs. 10-13, with SPH volumes m/rho in place of
cells), the fit of its growth rate, and the amplitude-against-time figure.

The amplitude of mode k at layers y_L (each particle counted for the nearest layer):

    s = sum V v_y sin(k x) exp(-k |y - y_L|),  c = the same with cos,
    d = sum V exp(-k |y - y_L|),               M = 2 sqrt((s/d)^2 + (c/d)^2),

so that v_y = A sin(k x), uniform in y, has M = A. The growth rate is the least-squares slope
of ln M against t over a window of the linear phase.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np


def mode_amplitude(pos: np.ndarray, vel: np.ndarray, mass: np.ndarray, rho: np.ndarray, k: float,
                   layers: Sequence[float], x0: float = 0.0,
                   select: np.ndarray | None = None) -> float:
    """M of the module doc; ``select`` a mask of the particles counted (the gas, not walls)."""
    x, y, vy = pos[:, 0] - x0, pos[:, 1], vel[:, 1]
    vol = mass / rho
    if select is not None:
        x, y, vy, vol = x[select], y[select], vy[select], vol[select]
    lay = np.asarray(layers, dtype=float)
    dist = np.min(np.abs(y[:, None] - lay[None, :]), axis=1)
    w = vol * np.exp(-k * dist)
    d = float(w.sum())
    s = float(np.sum(w * vy * np.sin(k * x)))
    c = float(np.sum(w * vy * np.cos(k * x)))
    return 2.0 * float(np.hypot(s / d, c / d))


def fit_rate(t: np.ndarray, amp: np.ndarray, t0: float, t1: float) -> tuple[float, float]:
    """The slope of ln M against t over t0 <= t <= t1 (least squares) and the rms residual of
    the fit in ln M; (nan, nan) with fewer than 3 points."""
    t, amp = np.asarray(t, dtype=float), np.asarray(amp, dtype=float)
    sel = (t >= t0) & (t <= t1) & (amp > 0)
    if sel.sum() < 3:
        return float("nan"), float("nan")
    coef = np.polyfit(t[sel], np.log(amp[sel]), 1)
    resid = np.log(amp[sel]) - np.polyval(coef, t[sel])
    return float(coef[0]), float(np.sqrt(np.mean(resid**2)))


def series(outdir: Path) -> tuple[np.ndarray, np.ndarray]:
    """(time, amplitude) from a run's scene_diagnostics.csv."""
    from pysph_iad.io.diagnostics import read_series
    s = read_series(Path(outdir) / "scene_diagnostics.csv")
    return s["time"], s["amplitude"]


def growth_figure(curves: Sequence[tuple[str, np.ndarray, np.ndarray]], rates: Sequence[tuple[str, float]],
                  a0: float, window: tuple[float, float], title: str, path: Path) -> Path:
    """ln M against t for each (label, t, M), with the lines a0 exp(sigma t) of the linear
    rates (label, sigma) and the fit window shaded."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    tmax = max(float(np.max(t)) for _, t, _ in curves) if curves else 1.0
    for label, t, m in curves:
        ax.semilogy(t, np.maximum(m, 1e-12), label=label)
    tt = np.linspace(0.0, tmax, 50)
    for (label, sigma), ls in zip(rates, ("--", ":", "-.")):
        if np.isfinite(sigma):
            ax.semilogy(tt, a0 * np.exp(sigma * tt), "k" + ls, lw=1, label=f"{label}: sigma = {sigma:.3g}")
    ax.axvspan(*window, color="0.9", zorder=0, label="fit window")
    lo = min(float(np.min(m[m > 0])) for _, _, m in curves if np.any(m > 0)) if curves else a0 / 10
    ax.set_ylim(max(lo / 2, 1e-8), None)
    hi = max(float(np.max(m)) for _, _, m in curves) if curves else a0
    ax.set_ylim(top=3 * max(hi, a0))
    ax.set_xlabel("t")
    ax.set_ylabel("mode amplitude M (McNally et al. 2012)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def add_growth_fit(out: dict, outdir: Path | None, fit_start: float, fit_end: float,
                   time: float) -> dict:
    """With a run's series (``outdir``: its scene_diagnostics.csv), the growth rate fitted over
    [fit_start, min(fit_end, time)] into ``out`` (which holds the linear ``rate_sharp`` and
    ``rate_smooth``): rate, fit_residual, the ratios to both linear rates, the first and the
    largest amplitude of the series. ``out`` unchanged without a series; returns it."""
    if outdir is None or not (Path(outdir) / "scene_diagnostics.csv").is_file():
        return out
    t, a = series(outdir)
    rate, resid = fit_rate(t, a, fit_start, min(fit_end, float(time)))
    out.update(amplitude_0=float(a[0]), rate=rate, fit_residual=resid,
               rate_over_sharp=rate / out["rate_sharp"], rate_over_smooth=rate / out["rate_smooth"],
               amplitude_max=float(np.max(a)))
    return out


def write_report(result: dict, cfg, outdir: Path, filename: str, title: str = "",
                 linear: tuple[str, str] = ("linear, smoothed", "sharp")) -> dict:
    """A growth scene's report: ``result`` with the run's scheme and volume, as JSON, and (with
    a ``title``) one line: the amplitude, the fitted rate over its window against the two
    linear rates (named by ``linear``: the smoothed and the sharp one) and their ratios."""
    import json

    result["scheme"] = cfg.sph.scheme
    result["volume"] = cfg.sph.volume
    (Path(outdir) / filename).write_text(json.dumps(result, indent=2) + "\n")
    if title:
        nan = float("nan")
        p = cfg.scene
        print(f"{title} at t={result['time']:.4g}: mode amplitude {result['amplitude']:.4g} "
              f"(seed {result.get('amplitude_0', nan):.4g}); growth rate {result.get('rate', nan):.3f} "
              f"over t in [{p.fit_start:g}, {min(p.fit_end, result['time']):g}] against "
              f"{result['rate_smooth']:.3f} ({linear[0]}) and {result['rate_sharp']:.3f} "
              f"({linear[1]}): ratios {result.get('rate_over_smooth', nan):.3f}, "
              f"{result.get('rate_over_sharp', nan):.3f}")
    return result
