"""SWIFT's HydroTests (SodShock_BCC_3D, KelvinHelmholtz_2D) run by pysph_iad from the files SWIFT's
own scripts write, beside SWIFT: the study command ``python -m pysph_iad peer-suite`` (this file
runs it with the same arguments; see :mod:`pysph_iad.studies.peers` for what it measures).

    .venv/bin/python benchmarks/peer_suite.py --swift-src /path/to/swift [--swift BIN] [--problem kh]
"""
from __future__ import annotations

import sys

from pysph_iad.studies.peers import main

if __name__ == "__main__":
    sys.exit(main())
