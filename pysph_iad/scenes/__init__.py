"""The scenes: one package per scene (its params, its :class:`~pysph_iad.scenes.base.Scene`,
its implementation), registered by name.

Importing this package registers the built-in scenes (their packages import no numpy and
nothing compiled; a scene's implementation is imported when one of its methods runs). The
protocol and the registry are :mod:`pysph_iad.scenes.base`.
"""
from __future__ import annotations

from pysph_iad.config.groups import (  # noqa: F401
                              register_scene_params,
                              registered_scenes,
                              scene_params_class,
                              scene_registry,
                              unregister_scene_params,
)
from pysph_iad.scenes import (  # noqa: E402,F401  # noqa: E402,F401  # noqa: E402,F401
                              ic_file,
                              kelvin_helmholtz,
                              noh,
                              polytrope,
                              rayleigh_taylor,
                              sedov,
                              snr,  # noqa: E402,F401
                              sod,
                              thermal_wave,
                              wd_merger,  # noqa: E402,F401
)
from pysph_iad.scenes.base import (  # noqa: F401
                              ExactSolution,
                              Metric,
                              Scene,
                              find_scene,
                              get_scene,
                              register_scene,
                              scenes,
                              unregister_scene,
)
