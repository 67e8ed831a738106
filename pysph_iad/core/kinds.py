"""The named kinds the namelist offers and the Fortran side numbers: gradient schemes, equations
of state, kernels. Declared once, in ``fortran/core/kinds.f90``; the name -> id tables here are read
from the compiled module (``_core.named_constants``), and a test proves they agree with the
namelist's choices."""
from __future__ import annotations

from types import MappingProxyType
from typing import Mapping

from pysph_iad.core.extension import _core


def _tables() -> tuple[Mapping[str, int], Mapping[str, int], Mapping[str, int]]:
    c = _core.named_constants()
    std, iad0, vector, hybrid, ideal, polytrope, sinc, m4, table = (int(x) for x in c)
    return (MappingProxyType({"std": std, "iad0": iad0, "iad0_vector": vector, "hybrid": hybrid}),
            MappingProxyType({"ideal": ideal, "polytrope": polytrope, "table": table}),
            MappingProxyType({"sinc": sinc, "m4": m4}))


#: scheme name -> the id the Fortran pair loops test; EOS kind -> id; kernel name -> id
SCHEME_IDS, EOS_IDS, KERNEL_IDS = _tables()
