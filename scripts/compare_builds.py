"""Run the shipped scenes, shortened, with this checkout and with another one (its own .venv),
and compare the snapshots field by field, bit for bit.

The check behind a refactoring's "results unchanged": each scene runs a few steps at a small
size from the same namelist text in both checkouts, and every particle field of the last
snapshot, read through this checkout's reader (pysph_iad.io.snapshot.read_snapshot, which
also reads the older layout: GADGET names, unshifted Coordinates), is compared bit for bit,
with the time, step and next dt (where not equal, the largest relative difference is printed).

    .venv/bin/python scripts/compare_builds.py /path/to/other/checkout [--steps 6]
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from pysph_iad.io.snapshot import read_snapshot

ROOT = Path(__file__).resolve().parents[1]
# (namelist, {key: value} substitutions that shrink it)
# (each at &sph preset = 'paper', the forms every checkout before the key runs: the default
# preset's cases are compared by running this script between two checkouts that have it, with
# --preset continuity_ve)
CASES = {
    # the shipped block steps replaced by the global steps of the reference builds (an older
    # checkout knows neither key; pysph_iad.scenes.sedov.GLOBAL_STEPS)
    "sedov": ("sedov.nml", {"nside": "12", "courant": "0.2", "force": "0.25", "signal": None,
                            "individual": None}),
    "sedov2d": ("sedov2d.nml", {"nside": "32"}),
    "polytrope_n1.5": ("polytrope_n1.5.nml", {"particles": "1500", "relax": "'none'"}),
    "thermal_wave": ("thermal_wave.nml", {"nside": "12"}),
}


def shrink(text: str, subs: dict[str, str | None]) -> str:
    """The namelist text with each key's value replaced (None: the key's line removed)."""
    for key, value in subs.items():
        if value is None:
            text, n = re.subn(rf"(?m)^\s*{key}\s*=[^\n]*\n", "", text)
        else:
            text, n = re.subn(rf"(?m)^(\s*{key}\s*=\s*)[^,!\n]+", rf"\g<1>{value}", text)
        if not n:
            raise SystemExit(f"key {key} not found in the namelist")
    return text


def knows_preset(checkout: Path) -> bool:
    """Whether the checkout has &sph preset (before it, every scheme ran the paper's forms)."""
    schema = next(p for p in (checkout / "pysph_iad" / "config" / "schema.py",    # the layered package
                              checkout / "pysph_iad" / "config.py") if p.is_file())
    return "PRESETS" in schema.read_text()


def without_preset(text: str) -> str:
    """The text for a checkout before &sph preset: its line removed; refused unless it was
    'paper' (the forms such a checkout runs), so that both checkouts run the same method."""
    m = re.search(r"(?m)^\s*preset\s*=\s*'(\w+)'[^\n]*\n", text)
    if m is None:
        return text
    if m.group(1) != "paper":
        raise SystemExit("the other checkout has no &sph preset: compare with preset = 'paper'")
    return text[:m.start()] + text[m.end():]


def run(checkout: Path, nml: Path, out: Path, steps: int) -> Path:
    cmd = [str(checkout / ".venv/bin/python"), "-m", "pysph_iad", str(nml), "--max-steps",
           str(steps), "--output", str(out), "--quiet", "--threads", "2"]
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=out.parent)
    if res.returncode:
        raise SystemExit(f"{checkout}: {nml.name} failed:\n{res.stderr[-2000:]}")
    return sorted(out.glob("snapshot_[0-9]*.hdf5"))[-1]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("other", type=Path, help="the other checkout (with its own .venv)")
    p.add_argument("--steps", type=int, default=6)
    p.add_argument("--preset", default="paper", choices=("paper", "continuity_ve"),
                   help="&sph preset of every case (the other checkout must know the key "
                   "unless 'paper')")
    a = p.parse_args()
    differ = 0
    with tempfile.TemporaryDirectory() as tmp:
        for name, (file, subs) in CASES.items():
            text = shrink((ROOT / "inputs" / file).read_text(), {**subs, "preset": f"'{a.preset}'"})
            snaps = []
            for i, c in enumerate((ROOT, a.other)):
                nml = Path(tmp) / f"{name}_{i}.nml"
                nml.write_text(text if knows_preset(c) else without_preset(text))
                snaps.append(run(c, nml, Path(tmp) / f"{name}_{i}", a.steps))
            (s0, m0), (s1, m1) = (read_snapshot(p) for p in snaps)
            lines = []
            for key in sorted(set(s0.field_names) | set(s1.field_names)):
                if key not in s0.field_names or key not in s1.field_names:
                    lines.append(f"{key}: only in {'this' if key in s0.field_names else 'the other'}")
                    continue
                x, y = getattr(s0, key), getattr(s1, key)
                if x.dtype != y.dtype or x.tobytes() != y.tobytes():
                    scale = max(float(np.abs(y).max()), 1e-300)
                    lines.append(f"{key}: max |diff| / max |value| = "
                                 f"{float(np.abs(x.astype(float) - y).max()) / scale:.2e}")
            same_t = (m0.time, m0.step, m0.dt) == (m1.time, m1.step, m1.dt)
            ndata = len(s0.field_names)
            # the bounds on h, Omega and the IAD tensor must not act in a shipped scene; the
            # neighbour-count ceiling (nb_ceiling) is meant to act (the blast centre, a star's
            # surface), so its hits are reported, not counted as a difference
            from pysph_iad.io.diagnostics import BOUND_COLUMNS, read_diagnostics
            diag = read_diagnostics(snaps[0].parent / "diagnostics.csv")
            hits = {c: int(diag[c].max()) for c in BOUND_COLUMNS if diag[c].size and diag[c].max() > 0}
            acting = {c: v for c, v in hits.items() if c != "nb_ceiling_hits"}
            if acting:
                lines.append(f"bounds hit in this checkout: {acting}")
            differ += bool(lines) or not same_t
            note = f" (count ceiling acted: {hits['nb_ceiling_hits']} hits)" if "nb_ceiling_hits" in hits else ""
            print(f"{name}: {snaps[0].name}, {ndata} fields: "
                  + ("bit-identical" + note if not lines and same_t else "; ".join(lines) or "times differ"))
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
