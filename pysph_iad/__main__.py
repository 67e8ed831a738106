"""``python -m pysph_iad``: the command line of :mod:`pysph_iad.cli.main`."""
import sys

from pysph_iad.cli.main import main

if __name__ == "__main__":
    sys.exit(main())
