"""The white-dwarf merger (``&run scene = 'wd_merger'``, group ``&wd_merger``; the paper's
section 3.3, Figs. 10-14): two twin relaxed n = 3/2 polytropes on a circular orbit in rigid
rotation, braked by eq. 23 for a time P, then left to coalesce.

:data:`SCENE` is the registered scene; its implementation (placing the binary, the per-step
diagnostics, pictures, figures, the report) is :mod:`pysph_iad.scenes.wd_merger.binary`,
imported when a method runs.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

from pysph_iad.scenes.base import (
    Metric,
    ModuleScene,
    lazy_attributes,
    register_scene,
    self_gravitating_problems,
)
from pysph_iad.scenes.wd_merger.params import WdMergerParams

MSUN_CGS = 1.98847e33     # (the value of pysph_iad.reference.lane_emden, without its import)


def keplerian_period(cfg) -> float:
    """2 pi sqrt(a^3 / (G M_tot)) of the initial circular orbit (a = separation R_s)."""
    p = cfg.scene
    a = p.separation * p.radius
    return 2.0 * math.pi * math.sqrt(a**3 / (cfg.gravity.gconst * 2.0 * p.mass * MSUN_CGS))


def braking_period(cfg) -> float:
    """The P of eq. 23: the key, or with braking_period = 0 the Keplerian period."""
    p = cfg.scene.braking_period
    return p if p > 0 else keplerian_period(cfg)


def _creatable(path: Path) -> str:
    """'' if a file can be written at ``path`` (its folder exists or can be made), else why."""
    parent = path.absolute().parent
    probe = parent
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        return f"{probe} is not a folder, so {parent} cannot be created"
    if not os.access(probe, os.W_OK | os.X_OK):
        return f"{probe} is not writable, so {path.name} cannot be written in {parent}"
    return ""


#: the snapshot metadata a relaxed star must match, and the key each is checked against
STAR_META = (("PolytropeIndex", "index"), ("StarMass_Msun", "mass"), ("StarRadius_cm", "radius"))


def star_file(cfg) -> str:
    """relaxed_star with ``{scheme}`` and ``{particles}`` replaced by the run's method
    (:attr:`SphConfig.method_label`: the scheme, and its density and volumes when they are not
    the summation and standard ones) and the particles per star ('' stays '')."""
    p = cfg.scene
    return p.relaxed_star.replace("{scheme}", cfg.sph.method_label).replace(
        "{particles}", str(p.particles))


def relaxed_star_problem(cfg) -> str:
    """Why the file named by relaxed_star cannot be used ('' if it can, or will be built)."""
    p = cfg.scene
    name = star_file(cfg)
    if not name:
        return ""
    path = Path(name)
    if not path.exists():
        why = _creatable(path)
        return (f"{name} does not exist and cannot be built there: {why}") if why else ""
    if not path.is_file():
        return f"{name} is not a file"
    import h5py  # (only when a file is named: validation of other namelists stays light)
    try:
        with h5py.File(path, "r") as f:
            attrs = dict(f["Restart"].attrs)
    except (OSError, KeyError) as exc:
        return f"{p.relaxed_star} is not a snapshot with a relaxed star ({exc})"
    wants = [(k, float(getattr(p, key))) for k, key in STAR_META] + [("Gamma", float(cfg.eos.gamma))]
    for key, want in wants:
        have = attrs.get(key)
        if have is None or abs(float(have) - want) > 1e-9 * abs(want):
            return (f"{name} holds a star with {key} = "
                    f"{None if have is None else float(have)!r}, not {want!r}: name another "
                    "file (or a new one, which the run then builds)")
    return ""


class WdMergerScene(ModuleScene):
    """Two relaxed polytropes braked into coalescence."""

    name = "wd_merger"
    implementation = "pysph_iad.scenes.wd_merger.binary"
    params = WdMergerParams
    fields = ("star",)
    monitor_columns = ("separation", "separation_rs", "lz", "lz_lz0", "l_abs", "l_l0",
                       "p_abs", "braking_rate", "braking_torque", "braking_power",
                       "e_tot", "transferred", "unbound", "iad_fallbacks", "few_neighbours")
    metrics = (Metric("separation_rs", "d12/R_s", "{:.3f}", legend="d12/R_s {:.3f}"),
               Metric("mixing", "mixing", "{:.3f}"), Metric("rigid_mass", "rigid below (Msun)", "{:.2f}"))

    def particle_number(self, cfg):
        """Both stars (``particles`` is per star): the driver's memory pre-check."""
        return 2 * int(cfg.scene.particles)

    def terms(self, cfg):
        """The braking force of eq. 23 (none with braking_k0 = 0)."""
        if cfg.scene.braking_k0 <= 0:
            return []
        from pysph_iad.physics.terms.external import Braking
        return [Braking(cfg.scene.braking_k0, braking_period(cfg))]

    def cross_check(self, cfg):
        """3D, an open box holding the binary, self-gravity, an ideal gas, stars apart, and a
        relaxed-star file of this star (or a place a new one can be written)."""
        out = self_gravitating_problems(cfg, "merger", "the binary")
        p = cfg.scene
        if cfg.eos.kind != "ideal":
            out.append(("eos", "kind", f"the merger scene evolves an ideal gas, not "
                        f"kind = {cfg.eos.kind!r}: set kind = 'ideal'"))
        if p.separation < 2.0:
            out.append(("wd_merger", "separation",
                        f"{p.separation:g} R_s: the stars (radius R_s each) would overlap at the "
                        "start; it must be at least 2"))
        reach = (0.5 * p.separation + 1.0) * p.radius
        lo, hi = cfg.domain.box_lo, cfg.domain.box_hi
        if cfg.domain.ndim == 3 and any(lo[k] > -reach or hi[k] < reach for k in range(3)):
            out.append(("domain", "box_lo", f"the box must hold the binary (|x|, |y|, |z| up to "
                        f"{reach:.3g} about the origin, its centre of mass)"))
        why = relaxed_star_problem(cfg)
        if why:
            out.append(("wd_merger", "relaxed_star", why))
        return out


__getattr__ = lazy_attributes(__name__, WdMergerScene.implementation)

SCENE = register_scene(WdMergerScene())
