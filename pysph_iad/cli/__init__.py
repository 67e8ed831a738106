"""The command line (``python -m pysph_iad`` and the ``pysph-iad`` console command)."""
