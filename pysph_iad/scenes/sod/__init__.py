"""Sod's shock tube (``&run scene = 'sod'``, group ``&sod``), against the exact Riemann solution.

:data:`SCENE` is the registered scene; its implementation (the BCC set-up, the L1 of the
density against :mod:`pysph_iad.reference.riemann_exact`) is :mod:`pysph_iad.scenes.sod.tube`.
"""
from __future__ import annotations

from pysph_iad.scenes.base import Metric, ModuleScene, lazy_attributes, register_scene
from pysph_iad.scenes.sod.params import SodParams


class Sod(ModuleScene):
    """Two states meeting at x = 0 (and, the box being periodic, at x = +-0.5): the
    rarefaction, contact and shock of the Riemann problem, measured in |x| < 0.25."""

    name = "sod"
    implementation = "pysph_iad.scenes.sod.tube"
    params = SodParams
    metrics = (Metric("l1_density", "L1", "{:.4f}", legend="L1 {:.3f}"),
               Metric("shock_position_error", "shock position error", "{:.2%}"))

    def cross_check(self, cfg):
        out = []
        d = cfg.domain
        if d.ndim != 3:
            out.append(("domain", "ndim", "the Sod scene is 3D (BCC lattices): set ndim = 3"))
        if not all(d.periodic[:3]):
            out.append(("domain", "periodic", "the Sod tube is periodic on every axis (a second "
                        "interface at x = +-0.5): set periodic = .true., .true., .true."))
        if tuple(d.box_lo[:1]) != (-0.5,) or tuple(d.box_hi[:1]) != (0.5,):
            out.append(("domain", "box_lo", "the tube runs over x in [-0.5, 0.5]: set box_lo(1) "
                        "= -0.5, box_hi(1) = 0.5"))
        p = cfg.scene
        if p.nx % 4:
            out.append(("sod", "nx", f"{p.nx} is not a multiple of 4 (the thin side has nx/2 "
                        "cells per unit length, over half the box)"))
        for k in (1, 2):
            w = d.box_hi[k] - d.box_lo[k]
            if abs(w * p.nx / 2 - round(w * p.nx / 2)) > 1e-9:
                out.append(("domain", "box_hi", f"the width {w:g} on axis {k} holds no whole "
                            f"number of the thin side's cells (nx/2 = {p.nx // 2} per unit)"))
        return out

    def particle_number(self, cfg):
        p, d = cfg.scene, cfg.domain
        wy, wz = d.box_hi[1] - d.box_lo[1], d.box_hi[2] - d.box_lo[2]
        dense = 2 * round(0.5 * p.nx) * round(wy * p.nx) * round(wz * p.nx)
        return dense + dense // 8


__getattr__ = lazy_attributes(__name__, Sod.implementation)

SCENE = register_scene(Sod())
