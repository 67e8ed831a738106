"""The scene protocol and the scene registry.

A scene is one object, an instance of a :class:`Scene` subclass registered under its name
(``&run scene = '<name>'``); its namelist group is ``&<name>``, the frozen dataclass
``params``. What it may define, and who calls it:

============================================  ==================================================
``name``, ``params``                          the registry; the loader builds ``&<name>`` from
                                              ``params`` (:func:`pysph_iad.scenes.loader.load_config`)
``cross_check(cfg) -> [(group, key, msg)]``   the loader, once the namelist is valid, before
                                              any work: each problem becomes a line of the one
                                              ConfigError naming file, group and key
``fields``                                    the driver: ``state.ensure_fields(fields)`` after
                                              set-up; restarts require them in the snapshot
``setup(cfg, outdir) -> ParticleState``       the driver, for a new run (not on ``--restart``)
``particle_number(cfg) -> int | None``        the driver's memory pre-check, before set-up
                                              (None: the ``particles`` / ``nside`` keys)
``terms(cfg) -> [Term]``                      :func:`step_for`: force terms the scene adds
                                              to the step, after the configuration's (an
                                              external force: the merger's braking, the
                                              Rayleigh-Taylor box's gravity and walls); their
                                              ``energy_rate`` enters diagnostics' ``e_work``
``monitor_columns``, ``monitor(cfg, state)``  the driver, every step: a row of
                                              ``scene_diagnostics.csv`` (only with columns)
``monitor_reset(cfg, first)``                 the driver, when that file opens: ``first``
                                              None for a new run, else (a restart) its first
                                              row (reference values such as Lz0)
``measure(cfg, state) -> dict``               ``compare`` (its table's ``metrics``), studies
``report(cfg, state, outdir) -> dict``        the driver, at t_end: write the scene's results
                                              (``RunResult.report``)
``exact(cfg, t) -> ExactSolution | None``     ``plot`` and ``compare``: the curves to overlay
``figures(cfg, state, outdir) -> [Path]``     the driver, at the end, with ``&output plots``
``pictures(cfg, state, meta) -> [Picture]``   ``plot`` and ``frames``: the kernel-rendered
                                              slices / projections to draw (default: the
                                              density slice, and in 3D the column density)
``metrics``, ``profile``                      ``compare``: table columns, the quantity drawn
============================================  ==================================================

Validation stays cheap: importing a scene's package must import neither numpy-heavy set-up
code nor the compiled extension (a scene's methods import their implementation when called),
and ``cross_check`` is called on every load of a namelist of that scene.

Adding a scene (the whole of it)::

    # pysph_iad/scenes/blob/params.py
    @dataclass(frozen=True, kw_only=True)
    class BlobParams:
        \"\"\"A uniform blob.\"\"\"
        nside: int = param(16, doc="Particles per side.", min=4)

    # pysph_iad/scenes/blob/__init__.py
    class Blob(Scene):
        name, params = "blob", BlobParams
        def setup(self, cfg, outdir=None):
            from pysph_iad.scenes.blob.model import setup   # numpy only when it runs
            return setup(cfg)
    SCENE = register_scene(Blob())

and one line in :mod:`pysph_iad.scenes` importing the package (built-in scenes), or
``register_scene(Blob())`` from your own code before loading the namelist.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Callable, ClassVar, Mapping

from pysph_iad.config.groups import register_scene_params, unregister_scene_params
from pysph_iad.core.errors import ConfigError

if TYPE_CHECKING:  # (annotations only: this module imports no numpy)
    import numpy as np

    from pysph_iad.config.schema import Config
    from pysph_iad.core.state import ParticleState

#: The radial quantities of the profile figures, and the names an exact solution's profiles use.
QUANTITIES = ("density", "radial velocity", "pressure", "specific internal energy")

#: (group, key, message): a problem a scene's cross_check found; key may be None.
Problem = tuple[str, "str | None", str]


@dataclass(frozen=True)
class ExactSolution:
    """What ``plot`` and ``compare`` overlay: radial profiles of the exact (or model) solution
    at one time, about the box centre.

    ``profiles(r)`` returns {quantity: values at r} for any of :data:`QUANTITIES` the solution
    gives (the others get no curve); ``radius`` is its characteristic radius (Sedov: the
    shock), to which the figures sample it (None: the particles' extent); ``marks`` are
    vertical lines, (label, radius), drawn as ``label = radius``."""

    label: str
    profiles: Callable[["np.ndarray"], Mapping[str, "np.ndarray"]]
    radius: float | None = None
    marks: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class Picture:
    """One kernel-rendered picture ``plot`` and ``frames`` draw (:mod:`pysph_iad.analysis.render`),
    written as ``<snapshot stem>_<name>.png``.

    ``field``: a particle field's attribute name ("rho" renders the density itself, weights
    m_b), or a callable ``state -> values per particle`` (e.g. a star-of-origin indicator with
    ``normalise``: the mass fraction from one star). ``kind``: "slice" (through ``plane`` at
    ``centre``) or "projection" (the line-of-sight integral, 3D). ``centre`` None: the box
    centre; ``width`` None: the box (an open box: the particles' extent). ``scale`` converts
    the rendered value (code units) to ``units``; ``log`` None: log scaling when the picture
    spans more than two decades. ``time_unit`` = (name, code time per that unit), e.g.
    ("yr", 3.15576e7) for cgs runs; ``circles`` = ((label, radius), ...) about the centre
    (an exact shock radius, a model radius). ``vmin``/``vmax``: fixed colour limits (in
    ``units``)."""

    name: str
    label: str = "density"
    field: "str | Callable[[ParticleState], np.ndarray]" = "rho"
    kind: str = "slice"
    plane: str = "xy"
    centre: tuple[float, float, float] | None = None
    width: float | None = None
    npix: int = 512
    units: str = "code units"
    scale: float = 1.0
    log: bool | None = None
    normalise: bool = False
    cmap: str = "viridis"
    vmin: float | None = None
    vmax: float | None = None
    length_unit: tuple[str, float] = ("", 1.0)
    time_unit: tuple[str, float] = ("", 1.0)
    circles: tuple[tuple[str, float], ...] = ()


def default_pictures(ndim: int) -> list[Picture]:
    """What a scene without ``pictures`` gets: the density slice through the box centre and,
    in 3D, the column density."""
    out = [Picture("slice", "density")]
    if ndim == 3:
        out.append(Picture("projection", "column density", kind="projection"))
    return out


@dataclass(frozen=True)
class Metric:
    """A column of ``compare``'s table: ``measure(...)[key]`` formatted by ``fmt``; with
    ``legend`` (a format string too), also in the run's legend."""

    key: str
    header: str
    fmt: str = "{:.4g}"
    legend: str | None = None


class Scene:
    """Base class of a scene: override what the scene has (see the module's table). Every
    method receives the validated :class:`~pysph_iad.config.schema.Config`; ``cfg.scene`` is the
    scene's ``params`` instance."""

    name: ClassVar[str] = ""
    params: ClassVar[type | None] = None
    #: extra per-particle fields the scene's particles carry (declared in pysph_iad.core.fields)
    fields: ClassVar[tuple[str, ...]] = ()
    #: the columns of monitor()'s rows (after step, time); none: no scene_diagnostics.csv
    monitor_columns: ClassVar[tuple[str, ...]] = ()
    #: compare's table columns, from measure()
    metrics: ClassVar[tuple[Metric, ...]] = ()
    #: the quantity (one of QUANTITIES) compare draws against radius
    profile: ClassVar[str] = "density"

    def setup(self, cfg: "Config", outdir: Path | None = None) -> "ParticleState":
        """The initial particles. ``outdir``: the run's output folder (for set-up products)."""
        raise NotImplementedError(f"scene {self.name!r} defines no setup")

    def terms(self, cfg: "Config") -> list:
        """Force terms (:class:`pysph_iad.physics.terms.base.Term`) the scene adds to every step of
        its runs, after those the configuration switches on (default: none). An external
        force's ``energy_rate`` is integrated by the driver into diagnostics' ``e_work``."""
        return []

    def cross_check(self, cfg: "Config") -> list[Problem]:
        """Combinations of groups the scene cannot run with, as (group, key, message); called
        by the loader before any work. Keep it cheap (no set-up, no compiled code)."""
        return []

    def monitor(self, cfg: "Config", state: "ParticleState") -> dict[str, float]:
        """One row of ``scene_diagnostics.csv`` (the keys of ``monitor_columns``)."""
        return {}

    def monitor_reset(self, cfg: "Config", first: "dict[str, str] | None") -> None:
        """scene_diagnostics.csv opens: a new run (``first`` None) or a restart (``first``:
        the row of the run's first step, as read back), for monitors that normalise by
        values of the start."""

    def measure(self, cfg: "Config", state: "ParticleState") -> dict[str, Any]:
        """The scene's measurements of a state (errors against its exact solution, ...)."""
        return {}

    def report(self, cfg: "Config", state: "ParticleState", outdir: Path) -> dict | None:
        """At the end of a run that reached t_end: write and return the scene's results."""
        return None

    def exact(self, cfg: "Config", t: float) -> ExactSolution | None:
        """The exact solution at time t, or None; raise ValueError saying why when it cannot
        be had for this configuration or time."""
        return None

    def figures(self, cfg: "Config", state: "ParticleState", outdir: Path) -> list[Path]:
        """Scene-specific figures of a finished run (beside plot's generic ones)."""
        return []

    def particle_number(self, cfg: "Config") -> int | None:
        """The number of particles the set-up will make, told from the parameters without
        building them (the driver's memory pre-check, pysph_iad.run.edges); None: the generic
        ``particles`` / ``nside`` keys, or unknown. Keep it cheap (no set-up)."""
        return None

    def pictures(self, cfg: "Config", state: "ParticleState", meta: Any) -> list[Picture]:
        """The kernel-rendered pictures of a snapshot (``meta``: its SnapshotMeta) that
        ``plot`` and ``frames`` draw, the scene's paper figures."""
        return default_pictures(cfg.domain.ndim)

    # ---------------------------------------------------------------- helpers
    def check(self, cfg: "Config") -> None:
        """Raise the ConfigError of cross_check's first problem (for set-ups handed a
        config that did not come through the loader)."""
        problems = self.cross_check(cfg)
        if problems:
            group, key, msg = problems[0]
            raise ConfigError(str(cfg.path or "<namelist>"), group, key, msg)

    def __repr__(self) -> str:
        return f"<scene {self.name!r} ({type(self).__module__}.{type(self).__qualname__})>"


class ModuleScene(Scene):
    """A scene whose behaviour is the functions of one module, ``implementation`` (a dotted
    name), imported on the first call: ``setup(cfg, outdir)``, ``monitor``, ``measure``,
    ``report`` and, where the module defines them, ``exact(cfg, t)`` and ``figures``. The
    scene object stays cheap to import (validation needs only ``name``, ``params`` and
    ``cross_check``)."""

    implementation: ClassVar[str] = ""

    def module(self) -> Any:
        return importlib.import_module(self.implementation)

    def setup(self, cfg, outdir=None):
        return self.module().setup(cfg, outdir)

    def monitor(self, cfg, state):
        return self.module().monitor(cfg, state)

    def monitor_reset(self, cfg, first):
        fn = getattr(self.module(), "monitor_reset", None)
        if fn is not None:
            fn(cfg, first)

    def measure(self, cfg, state):
        return self.module().measure(cfg, state)

    def report(self, cfg, state, outdir):
        return self.module().report(cfg, state, outdir)

    def exact(self, cfg, t):
        fn = getattr(self.module(), "exact", None)
        return fn(cfg, t) if fn is not None else None

    def figures(self, cfg, state, outdir):
        fn = getattr(self.module(), "figures", None)
        return fn(cfg, state, outdir) if fn is not None else []

    def pictures(self, cfg, state, meta):
        fn = getattr(self.module(), "pictures", None)
        return fn(cfg, state, meta) if fn is not None else super().pictures(cfg, state, meta)

    def terms(self, cfg):
        fn = getattr(self.module(), "terms", None)
        return fn(cfg) if fn is not None else []


def self_gravitating_problems(cfg: "Config", scene: str, body: str) -> list[Problem]:
    """The checks of a scene of self-gravitating bodies (a star, a binary): 3D, an open box
    and self-gravity on; ``body`` names what needs them in the messages ("a star")."""
    out: list[Problem] = []
    if cfg.domain.ndim != 3:
        out.append(("domain", "ndim", f"the {scene} scene is 3D: set ndim = 3"))
    if any(cfg.domain.periodic):
        out.append(("domain", "periodic", f"{body} needs an open box: set "
                    "periodic = .false., .false., .false."))
    if not cfg.gravity.enabled:
        out.append(("gravity", "enabled", f"{body} is held together by self-gravity: "
                    "set enabled = .true."))
    return out


def lazy_attributes(package: str, implementation: str) -> Callable[[str], Any]:
    """A module ``__getattr__`` for a scene package: its implementation's names (``setup``,
    ``measure``, ...) reachable from the package, the module imported on first use."""
    def __getattr__(name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        try:
            return getattr(importlib.import_module(implementation), name)
        except AttributeError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
    return __getattr__


_SCENES: dict[str, Scene] = {}


def register_scene(scene: Scene) -> Scene:
    """Register ``scene`` under ``scene.name``, its ``params`` as the group ``&<name>``;
    returns it. The same class again (a reload) replaces it; another class under a taken
    name is an error."""
    if not isinstance(scene, Scene):
        raise TypeError(f"{scene!r} is not a pysph_iad.scenes.base.Scene")
    if scene.params is None:
        raise TypeError(f"scene {scene.name!r} has no params class")
    old = _SCENES.get(scene.name)
    if old is not None and (type(old).__module__, type(old).__qualname__) != \
            (type(scene).__module__, type(scene).__qualname__):
        raise ValueError(f"scene {scene.name!r} is already registered as {old!r}")
    register_scene_params(scene.name, scene.params)
    _SCENES[scene.name] = scene
    return scene


def unregister_scene(name: str) -> None:
    """Forget a scene and its group (for tests that register throw-away scenes)."""
    _SCENES.pop(name, None)
    unregister_scene_params(name)


def get_scene(name: str) -> Scene:
    """The registered scene ``name`` (KeyError naming the registered ones if none)."""
    try:
        return _SCENES[name]
    except KeyError:
        raise KeyError(f"no scene {name!r} is registered (registered: "
                       f"{', '.join(sorted(_SCENES)) or 'none'})") from None


def find_scene(name: str | None) -> Scene | None:
    """The registered scene ``name``, or None (a params-only group, or no name)."""
    return _SCENES.get(name) if name else None


def step_for(cfg: "Config") -> Any:
    """The step of a configuration with its scene's own force terms (``Scene.terms(cfg)``: the
    merger's braking, the Rayleigh-Taylor box's gravity and walls):
    :meth:`pysph_iad.timestepping.step.Step.from_config` with them. The step is imported here,
    when called, so that validation stays free of numpy."""
    from pysph_iad.timestepping.step import Step
    scene = find_scene(cfg.run.scene)
    return Step.from_config(cfg, scene.terms(cfg) if scene is not None else ())


def scenes() -> Mapping[str, Scene]:
    """Read-only view: name -> scene."""
    return MappingProxyType(_SCENES)


__all__ = ["QUANTITIES", "ExactSolution", "Metric", "ModuleScene", "Picture", "default_pictures", "Problem", "Scene", "find_scene", "lazy_attributes", "step_for",
           "get_scene", "register_scene", "scenes", "unregister_scene"]
