"""The compiled Fortran extension (``pysph_iad._core``, built by meson-python from ``fortran/``
through f2py): the one module of the package that imports it. Every other module reaches the
Fortran routines as ``from pysph_iad.core.extension import _core``."""
from __future__ import annotations

#: the f2py module (its routines are those of fortran/api*.f90)
from pysph_iad import _core

__all__ = ["_core"]
