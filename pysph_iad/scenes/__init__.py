"""The scenes: one package per scene (its params, its :class:`~pysph_iad.scenes.base.Scene`,
its implementation), registered by name.

Importing this package registers the built-in scenes (their packages import no numpy and
nothing compiled; a scene's implementation is imported when one of its methods runs). The
protocol and the registry are :mod:`pysph_iad.scenes.base`.
"""
from __future__ import annotations

from pysph_iad.groups import (register_scene_params, registered_scenes, scene_params_class,  # noqa: F401
                              scene_registry, unregister_scene_params)
from pysph_iad.scenes.base import (ExactSolution, Metric, Scene, find_scene, get_scene,  # noqa: F401
                                   register_scene, scenes, unregister_scene)
from pysph_iad.scenes import polytrope, sedov, thermal_wave  # noqa: E402,F401
from pysph_iad.scenes import snr  # noqa: E402,F401
from pysph_iad.scenes import kelvin_helmholtz, noh, rayleigh_taylor  # noqa: E402,F401
from pysph_iad.scenes import wd_merger  # noqa: E402,F401
from pysph_iad.scenes import ic_file, sod  # noqa: E402,F401
