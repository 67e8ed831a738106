"""Kernels, their normalisations and the h solve's bounds, the periodic or open domain, and the
neighbour search (tree and lists). Imports only :mod:`pysph_iad.core`."""
