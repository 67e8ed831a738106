"""Names kept once: the scheme, EOS and kernel kinds the namelist offers are the ones the
Fortran numbers (fortran/core/kinds.f90, read through _core.named_constants), id for id."""
from __future__ import annotations

import dataclasses

from pysph_iad.config.schema import EosConfig, SphConfig
from pysph_iad.core import kinds
from pysph_iad.core.extension import _core


def choices(cls: type, name: str) -> tuple:
    return next(f.metadata["choices"] for f in dataclasses.fields(cls) if f.name == name)


def test_namelist_choices_are_the_fortran_kinds() -> None:
    assert set(choices(SphConfig, "scheme")) == set(kinds.SCHEME_IDS)
    assert set(choices(EosConfig, "kind")) == set(kinds.EOS_IDS)
    assert set(choices(SphConfig, "kernel")) == set(kinds.KERNEL_IDS)


def test_ids_come_from_the_fortran() -> None:
    std, iad0, vector, hybrid, ideal, polytrope, sinc, m4, table = (int(x) for x in _core.named_constants())
    assert dict(kinds.SCHEME_IDS) == {"std": std, "iad0": iad0, "iad0_vector": vector, "hybrid": hybrid}
    assert dict(kinds.EOS_IDS) == {"ideal": ideal, "polytrope": polytrope, "table": table}
    assert dict(kinds.KERNEL_IDS) == {"sinc": sinc, "m4": m4}
    assert len({std, iad0, vector, hybrid}) == 4 and len({ideal, polytrope, table}) == 3 and sinc != m4
