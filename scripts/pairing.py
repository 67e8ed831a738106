"""The pairing instability (issue 13; the paper's section 2.2): Fig. 2 and the box table.

    .venv/bin/python scripts/pairing.py fig2 [--output examples/pairing_fig2.png] [--nb 25,50,100]
    .venv/bin/python scripts/pairing.py box  [--nb 120] [--t-end 6] [--nside 32] [--jitter 0.1]

``fig2``: the kernel-gradient profile at the centre of a 2D periodic square lattice, as laid
(left) and perturbed by up to 0.3 spacings (right), for the cubic spline M4 and sinc n = 3, 5
(rows) and several neighbour numbers: the standard scheme's analytic |dW/dr| h^3 (line),
the solver's own pair gradients for std (small dots) and IAD0 (circles), from
:func:`pysph_iad.studies.pairing.gradient_profile`, and on the square lattice the IAD0 profile's
continuous form r W(r)/tau (dashed: there c_a = 1/tau). It prints the peak positions r0/h and
heights. ``box``: the dynamic measure (:func:`pysph_iad.studies.pairing.box_run`), the fraction of
particles whose nearest neighbour is closer than half the mean spacing, for M4, sinc 3 and
sinc 5 under std and iad0.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from pysph_iad.studies import pairing as P

ROOT = Path(__file__).resolve().parents[1]


def fig2(output: Path, nbs: list[float]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kernels = ("m4", "sinc3", "sinc5")
    labels = {"m4": "cubic spline M4", "sinc3": "sinc n = 3", "sinc5": "sinc n = 5"}
    fig, axes = plt.subplots(3, 2, figsize=(10, 11), sharex=True)
    v = np.linspace(0.0, 2.0, 801)
    colours = plt.cm.viridis(np.linspace(0.0, 0.85, len(nbs)))
    print(f"{'kernel':7} {'lattice':9} {'nb':>5} | {'std r0/h':>8} {'|G|max':>7} | {'iad0 r0/h':>9} "
          f"{'|G|max':>7} | analytic: std r0/h, iad0 (r W) r0/h")
    for row, k in enumerate(kernels):
        dw = P.analytic_gradient(k, v)
        w, _ = P.Kernel.build(*P.KERNELS[k], 2).closed_form(v)
        v_std = P.analytic_peak(k)
        v_iad = float(v[np.argmax(v * w)])
        for col, pert in enumerate((0.0, 0.3)):
            ax = axes[row, col]
            ax.plot(v, dw, "k-", lw=1.2, label=f"STD analytic (r0/h = {v_std:.3f})")
            for c, nb in zip(colours, nbs):
                ps = P.gradient_profile(k, nb, "std", pert)
                pi = P.gradient_profile(k, nb, "iad0", pert)
                ax.plot(ps.v, ps.g, ".", color=c, ms=3)
                ax.plot(pi.v, pi.g, "o", mfc="none", color=c, ms=5, label=f"IAD0, nb = {nb:g}")
                if pert == 0.0:
                    # the square lattice: c_a = I / tau, |G| h^3 = v W(v) (c h^2): one constant
                    scale = float(np.median(pi.g / (pi.v * np.interp(pi.v, v, w))))
                    ax.plot(v, scale * v * w, "--", color=c, lw=0.8)
                print(f"{k:7} {'square' if pert == 0 else 'perturbed':9} {nb:5g} | {ps.v_peak:8.3f} "
                      f"{ps.g_peak:7.3f} | {pi.v_peak:9.3f} {pi.g_peak:7.3f} | {v_std:.3f}, {v_iad:.3f}")
            ax.axvline(v_std, color="k", lw=0.5, ls=":")
            ax.axvline(v_iad, color="C3", lw=0.5, ls=":")
            ax.set_title(f"{labels[k]}, {'square lattice' if pert == 0 else 'perturbed by 0.3 spacing'}",
                         fontsize=10)
            ax.set_ylabel("|grad W| h^3")
            if row == 0 and col == 0:
                ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("r / h")
    fig.suptitle("Kernel-gradient profile at the centre of a 2D lattice (the paper's Fig. 2): "
                 "STD analytic, IAD0 numeric\n(dots: std numeric; dashed: r W(r)/tau, IAD0 on the "
                 "square lattice; dotted: the peaks r0 of STD (black) and IAD0 (red))", fontsize=10)
    fig.tight_layout()
    output.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(output, dpi=90)
    print(f"wrote {output}")


def box(nbs: list[float], t_end: float, nside: int, jitter: float) -> None:
    print(f"uniform 2D periodic box, {nside}^2 particles, square lattice jittered by {jitter} "
          f"spacings, at rest, u = 1; to t = {t_end}; fraction with a neighbour closer than 0.5 spacing")
    print(f"{'nb':>5} {'kernel':7} {'scheme':6} {'steps':>5} | {'fraction':>8} {'min d/spacing':>13} | "
          f"min d/spacing at t = 0, 1/3, 2/3, 1 of t_end")
    for nb in nbs:
        for k in ("m4", "sinc3", "sinc5"):
            for sc in ("std", "iad0"):
                r = P.box_run(k, sc, nb, nside=nside, t_end=t_end, jitter=jitter)
                idx = [int(round(q * (len(r.t) - 1))) for q in (0, 1 / 3, 2 / 3, 1)]
                print(f"{nb:5g} {k:7} {sc:6} {r.steps:5d} | {r.fraction[-1]:8.3f} {min(r.dmin):13.3f} | "
                      + " ".join(f"{r.dmin[i]:.3f}" for i in idx), flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=("fig2", "box"))
    ap.add_argument("--output", type=Path, default=ROOT / "examples" / "pairing_fig2.png")
    ap.add_argument("--nb", default="")
    ap.add_argument("--t-end", type=float, default=6.0)
    ap.add_argument("--nside", type=int, default=32)
    ap.add_argument("--jitter", type=float, default=0.1)
    a = ap.parse_args(argv)
    if a.what == "fig2":
        fig2(a.output, [float(x) for x in (a.nb or "25,50,100").split(",")])
    else:
        box([float(x) for x in (a.nb or "120").split(",")], a.t_end, a.nside, a.jitter)
    return 0


if __name__ == "__main__":
    sys.exit(main())
