"""The supernova remnant (``&run scene = 'snr'``, group ``&snr``; the paper's section 3.1,
Table 1, Figs. 4-6).

:data:`SCENE` is the registered scene; its implementation (set-up, the shock radii, the
Rayleigh-Taylor measures, Table 1's conservation numbers, the figures) is
:mod:`pysph_iad.scenes.snr.remnant`, imported when a method runs; the analytic ejecta model and
the box check are :mod:`pysph_iad.scenes.snr.model` (plain Python).
"""
from __future__ import annotations

from pysph_iad.scenes.base import Metric, ModuleScene, lazy_attributes, register_scene
from pysph_iad.scenes.snr.params import SnrParams


class SnrScene(ModuleScene):
    """Exponential ejecta expanding into a uniform medium: forward and reverse shocks, and the
    Rayleigh-Taylor unstable layer between them."""

    name = "snr"
    implementation = "pysph_iad.scenes.snr.remnant"
    params = SnrParams
    fields = ("origin",)
    monitor_columns = ("r_fs", "r_cd", "r_rs", "r_st", "rt_mode_fraction", "rt_mode_density",
                       "rt_noise", "mix_width", "com_drift", "l_ratio")
    metrics = (Metric("r_fs_pc", "R_fs [pc]", "{:.3f}", legend="R_fs {:.2f} pc"),
               Metric("rt_mode_fraction", "RT mode", "{:.3g}"),
               Metric("mix_width_pc", "mixing width [pc]", "{:.3f}"))

    def particle_number(self, cfg):
        """Ejecta + ambient from the parameters (model.particle_counts; no set-up)."""
        from pysph_iad.scenes.snr.model import particle_counts
        n_ej, n_am = particle_counts(cfg)
        return n_ej + n_am

    def cross_check(self, cfg):
        """3D, no gravity, and a box that holds the remnant until t_end (model.box_problems)."""
        from pysph_iad.scenes.snr.model import box_problems
        out = []
        if cfg.domain.ndim != 3:
            out.append(("domain", "ndim", "the snr scene is 3D: set ndim = 3"))
        if cfg.gravity.enabled:
            out.append(("gravity", "enabled", "the snr scene has no gravity: set enabled = .false."))
        if cfg.eos.kind != "ideal":
            out.append(("eos", "kind", "the snr scene is an ideal gas: set kind = 'ideal'"))
        if cfg.run.evolve != "full":
            out.append(("run", "evolve", "the snr scene needs hydrodynamics: set evolve = 'full'"))
        if not out:
            out += box_problems(cfg)
        return out


__getattr__ = lazy_attributes(__name__, SnrScene.implementation)

SCENE = register_scene(SnrScene())
