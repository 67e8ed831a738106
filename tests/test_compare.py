"""`python -m pysph_iad compare`: two runs of one scene side by side (PNG and table)."""
from __future__ import annotations

from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
from sedov_runs import sedov_text

from pysph_iad.run.driver import run
from pysph_iad.scenes.loader import config_from_text
from pysph_iad.studies.compare import compare


def test_compare_two_schemes(tmp_path: Path) -> None:
    dirs = []
    for scheme in ("std", "iad0"):
        text = sedov_text(10, scheme, nb=40.0).replace("t_end = 0.1", "t_end = 0.01")
        out = tmp_path / scheme
        run(config_from_text(text, f"<{scheme}>"), output_dir=out, quiet=True)
        dirs.append(out)
    png, table = compare(dirs, tmp_path / "cmp.png")
    rows = table.splitlines()[2:]
    assert len(rows) == 2 and "| std |" in rows[0] and "| iad0 |" in rows[1]
    for row in rows:
        l1 = float(row.split("|")[6])
        assert 0 < l1 < 1
    img = mpimg.imread(png)
    assert img.shape[0] > 300 and np.var(img[..., :3]) > 0
