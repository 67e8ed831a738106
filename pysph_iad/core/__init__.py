"""The ground floor: the compiled extension (:mod:`pysph_iad.core.extension`, the one module that
imports it), the Fortran kind and scheme codes, the per-particle fields, the particle state and
the exceptions. Imports nothing else of the package."""
