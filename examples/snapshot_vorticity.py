"""The IAD0 and standard-SPH divergence and vorticity of a snapshot's velocity field.

Reads any HDF5 file in the GADGET/SWIFT layout (ours, or a SWIFT/GADGET-4/Phantom-converted
one): /PartType0/Coordinates, Velocities, Masses, and /Header BoxSize when the box is
periodic (its Periodic flags, or --periodic); SmoothingLength and Density are read if present, else solved for ``--nb``
neighbours. Draws div v and the vorticity (curl v: its z component in 2D, its magnitude in
3D, in the slab |z - z_mid| < 0.05 box) for both schemes, side by side.

    .venv/bin/python examples/snapshot_vorticity.py run/snapshot_0001.hdf5 [--out fig.png]
        [--periodic] [--nb 50]

The README's figure: a 64^2 run of inputs/sedov2d.nml to t = 0.05 (nside = 64, t_end = 0.05).
"""
from __future__ import annotations

import argparse

import h5py
import numpy as np

from pysph_iad import lib


def read(path: str, periodic: bool) -> dict[str, np.ndarray]:
    """Positions, velocities, masses (and h, rho when stored) of /PartType0, as stored: float32
    or float64, C order; lib converts once. 2D files (ours store z = 0) become (N, 2)."""
    with h5py.File(path, "r") as f:
        gas, hdr = f["PartType0"], f["Header"].attrs
        ndim = int(hdr.get("Dimension", 3))
        out = {k: gas[d][...] for k, d in (("pos", "Coordinates"), ("vel", "Velocities"),
                                            ("mass", "Masses"))}
        for k, d in (("h", "SmoothingLength"), ("rho", "Density")):
            if d in gas:
                out[k] = gas[d][...]
        out["pos"], out["vel"] = out["pos"][:, :ndim], out["vel"][:, :ndim]
        periodic = periodic or bool(np.any(hdr.get("Periodic", 0)))
        if periodic:
            lo = np.asarray(hdr.get("BoxOrigin", np.zeros(3)), dtype=float)[:ndim]
            out["box"] = np.stack([lo, lo + np.asarray(hdr["BoxSize"], dtype=float).reshape(-1)[:ndim]])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("snapshot")
    ap.add_argument("--out", default="vorticity.png")
    ap.add_argument("--periodic", action="store_true", help="periodic box (when /Header has no Periodic flags)")
    ap.add_argument("--nb", type=float, default=50.0, help="neighbours, when h is not stored")
    a = ap.parse_args()
    s = read(a.snapshot, a.periodic)

    # one Particles: tree, lists, h and rho (stored or solved), IAD coefficients reused
    if "h" in s and "rho" in s:
        p = lib.Particles(s["pos"], s["mass"], s["h"], s["rho"], box=s.get("box"))
    else:
        p = lib.Particles(s["pos"], s["mass"], box=s.get("box"), nb=a.nb)
    res = {scheme: (p.divergence(s["vel"], scheme), p.curl(s["vel"], scheme))
           for scheme in ("iad0", "std")}

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pos = np.asarray(s["pos"], dtype=float)
    sel = np.ones(len(pos), bool)
    if p.ndim == 3:
        z = pos[:, 2]
        sel = np.abs(z - 0.5 * (z.min() + z.max())) < 0.05 * np.ptp(z)
    fig, axes = plt.subplots(2, 2, figsize=(7.2, 6.4), sharex=True, sharey=True)
    dmax = max(np.abs(res[k][0][sel]).max() for k in res)
    wmax = max(np.abs(res[k][1][sel] if p.ndim == 2 else np.linalg.norm(res[k][1][sel], axis=1)).max()
               for k in res)
    for col, scheme in enumerate(("iad0", "std")):
        div, curl = res[scheme]
        w = curl if p.ndim == 2 else np.linalg.norm(curl, axis=1)
        for row, (q, label, vmin, vmax, cmap) in enumerate(
                ((div, "div v", -dmax, dmax, "RdBu_r"),
                 (w, "curl v" if p.ndim == 2 else "|curl v|", -wmax if p.ndim == 2 else 0, wmax,
                  "PuOr_r" if p.ndim == 2 else "magma"))):
            ax = axes[row, col]
            im = ax.scatter(pos[sel, 0], pos[sel, 1], c=q[sel], s=5, vmin=vmin, vmax=vmax,
                            cmap=cmap, rasterized=True, linewidths=0)
            rms = float(np.sqrt(np.mean(q[sel] ** 2)))
            ax.set_title(f"{scheme.upper()}: {label} (rms {rms:.3g})", fontsize=9)
            ax.set_aspect("equal")
            fig.colorbar(im, ax=ax, shrink=0.8)
    fig.suptitle(f"{a.snapshot.split('/')[-1]}: N = {p.n}", fontsize=10)
    fig.tight_layout()
    fig.savefig(a.out, dpi=72)
    print(f"wrote {a.out}")
    for scheme, (div, curl) in res.items():
        w = curl if p.ndim == 2 else np.linalg.norm(curl, axis=1)
        print(f"{scheme:5s} rms div v {np.sqrt(np.mean(div ** 2)):.4g}  rms vorticity "
              f"{np.sqrt(np.mean(w ** 2)):.4g}")


if __name__ == "__main__":
    main()
