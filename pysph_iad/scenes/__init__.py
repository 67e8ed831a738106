"""The scenes: one module (or folder) per scene, each with its parameter group.

Importing this package registers the built-in scenes' parameter groups (their params modules
import no numpy and nothing compiled); a scene's set-up module is imported only when it runs.
"""
from __future__ import annotations

from pysph_iad.groups import (register_scene_params, registered_scenes, scene_params_class,  # noqa: F401
                              scene_registry, unregister_scene_params)
from pysph_iad.scenes import polytrope_params, sedov_params, thermal_wave_params  # noqa: E402,F401
