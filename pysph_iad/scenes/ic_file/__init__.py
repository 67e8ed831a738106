"""Initial conditions read from a file (``&run scene = 'ic_file'``, group ``&ic_file``).

:data:`SCENE` is the registered scene; its implementation (the GADGET/SWIFT IC reader and the
checks of what it reads) is :mod:`pysph_iad.scenes.ic_file.reader`, imported when the scene
runs. The rest of the namelist (scheme, EOS, gravity, time steps, outputs, the &domain box)
is as for any scene.
"""
from __future__ import annotations

from pysph_iad.scenes.base import ModuleScene, lazy_attributes, register_scene
from pysph_iad.scenes.ic_file.params import IcFileParams


class IcFile(ModuleScene):
    """The particles of an initial-conditions file; no exact solution of its own."""

    name = "ic_file"
    implementation = "pysph_iad.scenes.ic_file.reader"
    params = IcFileParams

    def particle_number(self, cfg):
        return self.module().particle_number(cfg)


__getattr__ = lazy_attributes(__name__, IcFile.implementation)

SCENE = register_scene(IcFile())
