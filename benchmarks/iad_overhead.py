"""The paper's Table 3 (the cost of IAD0 against standard SPH in a self-gravitating star): the
study command ``python -m pysph_iad iad-overhead-study`` (:mod:`pysph_iad.studies.iad_overhead`
says what it measures), its results kept in benchmarks/results/iad_overhead.json.

    .venv/bin/python benchmarks/iad_overhead.py [--quick] [--sizes ...] [--threads 1,2] ...
"""
from __future__ import annotations

import sys
from pathlib import Path

from pysph_iad.studies.iad_overhead import main

if __name__ == "__main__":
    args = sys.argv[1:]
    if not any(a == "--json" or a.startswith("--json=") for a in args):
        args += ["--json", str(Path(__file__).resolve().parent / "results" / "iad_overhead.json")]
    sys.exit(main(args))
