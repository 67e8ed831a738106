"""The speed-against-accuracy study (``python -m pysph_iad accuracy-study``): its cases, its
error-cost front, and a tiny run of all three scenes that writes the charts and the table."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from pysph_iad.core.errors import PysphError
from pysph_iad.studies import accuracy


def test_methods_are_a_scheme_and_modifiers() -> None:
    assert accuracy.parse_method("hybrid+ve+av") == ("hybrid", ("ve", "av"))
    over = accuracy.overrides("sedov", "iad0+ve+av+bs", 12)
    assert over["sph"] == {"scheme": "iad0", "preset": "paper", "volume": "generalised"}
    # every method starts from the paper's forms; +cve takes the default preset
    assert accuracy.overrides("sedov", "iad0+cve", 12)["sph"] == {"scheme": "iad0",
                                                                  "preset": "continuity_ve"}
    assert over["viscosity"] == {"switch": "cullen_dehnen"}
    # the study's Sedov runs at the method tables' global steps; +bs switches block steps on
    from pysph_iad.scenes.sedov import GLOBAL_STEPS
    assert over["timestep"] == {**GLOBAL_STEPS, "individual": True}
    assert accuracy.overrides("sedov", "iad0", 12)["timestep"] == GLOBAL_STEPS
    assert over["sedov"] == {"nside": 12, "deposit": "kernel"}   # the published tables' IC
    with pytest.raises(PysphError, match="unknown scheme 'sph'"):
        accuracy.parse_method("sph")
    with pytest.raises(PysphError, match="unknown modifier 'xx'"):
        accuracy.parse_method("std+xx")
    # a modifier that changes nothing on a scene is a duplicate run there: skipped, with why
    assert accuracy.inert("thermal_wave", "iad0+av") is not None
    # block steps run with self-gravity (pysph_iad.timestepping.blocksteps): not a duplicate on the star
    assert accuracy.inert("polytrope", "std+bs") is None
    assert accuracy.inert("sedov", "std+av+ve+bs") is None
    assert accuracy.inert("polytrope", "iad0+ve") is None
    assert accuracy.inert("thermal_wave", "iad0+cd") is not None
    assert accuracy.overrides("sedov", "iad0+cd", 12)["sph"] == {"scheme": "iad0", "preset": "paper",
                                                                 "density": "continuity"}
    assert accuracy.overrides("sedov", "iad0+cd+dd", 12)["sph"] == {
        "scheme": "iad0", "preset": "paper", "density": "continuity", "continuity_diffusion": 0.5}
    assert accuracy.inert("thermal_wave", "iad0+cve") is not None    # held: the paper's forms
    assert accuracy.inert("thermal_wave", "iad0+cd+dd") is not None


def test_front_keeps_the_runs_nothing_beats_on_both_axes() -> None:
    rows = [{"method": "a", "error": 0.1, "wall_s": 1.0}, {"method": "b", "error": 0.2, "wall_s": 2.0},
            {"method": "c", "error": 0.05, "wall_s": 3.0}, {"method": "d", "error": 0.05, "wall_s": 4.0},
            {"method": "e", "error": math.nan, "wall_s": 0.5}]
    assert [r["method"] for r in accuracy.front(rows)] == ["a", "c"]
    # by CPU time (runs made under different loads): another order, another front
    for r, cpu in zip(rows, (3.0, 0.5, 1.0, 4.0, 0.1)):
        r["cpu_s"] = cpu
    assert [r["method"] for r in accuracy.front(rows, "cpu_s")] == ["b", "c"]


def test_quick_study_writes_a_chart_per_scene_and_reuses_its_runs(tmp_path: Path) -> None:
    sizes = {"sedov": (8,), "thermal_wave": (8,), "polytrope": (300,)}
    out = accuracy.study(tmp_path, methods=("std", "iad0+av"), sizes=sizes, quick=True,
                         threads=2, poly_t_end=1.0)
    names = sorted(p.name for p in out["figures"])
    assert names == ["accuracy_polytrope.png", "accuracy_sedov.png", "accuracy_thermal_wave.png"]
    for p in out["figures"]:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with (tmp_path / "accuracy.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    got = sorted((r["scene"], r["method"]) for r in rows)
    # the switch does nothing to conduction alone: that run is skipped, and said so
    assert got == [("polytrope", "iad0+av"), ("polytrope", "std"), ("sedov", "iad0+av"),
                   ("sedov", "std"), ("thermal_wave", "std")]
    assert any("thermal_wave iad0+av" in n for n in out["notes"])
    assert "## Skipped" in (tmp_path / "accuracy.md").read_text()
    for r in rows:
        share = float(r["cpu_share"])
        assert 0.0 < share <= 1.2, r          # CPU time / (wall x threads): a fraction
        assert float(r["wall_s"]) > 0 and int(r["threads"]) == 2 and r["host"]
        assert math.isfinite(float(r["error"])) and float(r["error"]) > 0
    # the plotted error is the scene's own measurement of that run
    sedov = json.loads((tmp_path / "runs/sedov/std_8/sedov_errors.json").read_text())
    row = next(r for r in rows if r["scene"] == "sedov" and r["method"] == "std")
    assert float(row["error"]) == pytest.approx(sedov["l1_density"], rel=1e-12)
    poly = json.loads((tmp_path / "runs/polytrope/std_300/polytrope_report.json").read_text())
    prow = next(r for r in rows if r["scene"] == "polytrope" and r["method"] == "std")
    assert float(prow["error"]) == pytest.approx(math.hypot(poly["drho_c_tail"], poly["dr_s_tail"]))
    # --reuse: nothing runs again (the files are untouched) and the recorded cost is kept
    snap = sorted((tmp_path / "runs/sedov/std_8").glob("snapshot_*.hdf5"))[-1]
    mtime = snap.stat().st_mtime_ns
    again = accuracy.study(tmp_path, scenes=("sedov",), methods=("std",), sizes=sizes,
                           quick=True, threads=2, reuse=True)
    assert snap.stat().st_mtime_ns == mtime
    assert again["rows"][0]["wall_s"] == pytest.approx(float(row["wall_s"]))
    assert again["rows"][0]["error"] == pytest.approx(float(row["error"]))
    # --replot: the figures and summary again from accuracy.json alone (the last study's
    # rows: the sedov case of the reuse)
    (tmp_path / "accuracy_sedov.png").unlink()
    paths = accuracy.replot(tmp_path)
    assert sorted(p.name for p in paths) == ["accuracy.md", "accuracy_sedov.png"]
    assert (tmp_path / "accuracy_sedov.png").read_bytes()[:4] == b"\x89PNG"
    assert "| std | 8 |" in (tmp_path / "accuracy.md").read_text()
