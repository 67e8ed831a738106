"""The run's own edges, checked before any work: an output folder that can be written, a
scene that fits in memory, and temporaries left by a killed snapshot writer."""
from __future__ import annotations

import os
import re
from pathlib import Path

from pysph_iad.core.errors import PysphError

#: peak bytes per particle of a step (benchmarks/bench_step.py, docs "Performance": "Speed and memory":
#: 1125 B at 100 neighbours, iad0, set-up arrays included): a fixed part and one per neighbour
BYTES_FIXED, BYTES_PER_NEIGHBOUR = 400.0, 7.25


def check_output_dir(directory: Path) -> None:
    """Create ``directory`` and write a probe file into it; a clear one-line error if not."""
    d = Path(directory)
    try:
        d.mkdir(parents=True, exist_ok=True)
        probe = d / f".pysph_write_probe-{os.getpid()}"
        with open(probe, "wb") as fh:
            fh.write(b"x")
        probe.unlink()
    except OSError as exc:
        raise PysphError(f"output folder {d}: cannot be created or written "
                         f"({exc.strerror or exc})") from None


def remove_stale_temporaries(directory: Path) -> list[Path]:
    """Remove ``.NAME.hdf5.tmp-PID`` files whose writer is no longer running."""
    removed = []
    pattern = re.compile(r"\..+\.hdf5\.tmp-(\d+)")
    for entry in Path(directory).iterdir():
        m = pattern.fullmatch(entry.name)
        if not m or not entry.is_file():
            continue
        pid = int(m.group(1))
        if pid != os.getpid() and _alive(pid):
            continue            # another run writing into this folder right now
        try:
            entry.unlink()
            removed.append(entry)
        except OSError:
            pass
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def particle_number(cfg) -> int | None:
    """The scene's particle number from its parameters (None where it cannot be told): the
    scene's own count (Scene.particle_number, e.g. the snr's ejecta + ambient lattice), else
    the ``particles`` or ``nside`` key."""
    from pysph_iad.scenes.base import find_scene
    scene = find_scene(getattr(cfg.run, "scene", None))
    n = scene.particle_number(cfg) if scene is not None else None
    if n is not None:
        return int(n)
    p = cfg.scene
    if hasattr(p, "particles"):
        return int(p.particles)
    if hasattr(p, "nside"):
        return int(p.nside) ** int(cfg.domain.ndim)
    return None


def estimate_bytes(n: int, nb: float) -> float:
    return n * (BYTES_FIXED + BYTES_PER_NEIGHBOUR * nb)


def available_bytes() -> float | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    return None


def check_memory(cfg, n: int | None = None) -> None:
    """Refuse a run whose estimated peak memory exceeds the available memory."""
    n = particle_number(cfg) if n is None else n
    avail = available_bytes()
    if n is None or avail is None:
        return
    need = estimate_bytes(n, cfg.sph.nb)
    if need > avail:
        raise PysphError(
            f"the run needs about {need / 2**30:.1f} GiB ({n} particles x "
            f"{need / n:.0f} B at nb = {cfg.sph.nb:g}) but {avail / 2**30:.1f} GiB are "
            f"available: use fewer particles, or --ignore-memory to run anyway")
