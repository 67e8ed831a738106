"""The IC-file scene's implementation: a GADGET/SWIFT-layout HDF5 initial-conditions file (or a
snapshot of ours) read into a ParticleState, every dataset checked.

The layout (GADGET-2/3/4 HDF5 and SWIFT's initial conditions):

* ``/Header`` attributes ``BoxSize`` (a scalar or per axis), ``NumPart_ThisFile`` and
  ``NumPart_Total`` (six counts), ``MassTable`` (six masses; 0: per-particle ``Masses``),
  ``Flag_Entropy_ICs`` (1: the energy dataset holds the entropy A = P / rho^gamma), and
  ``Dimension`` (SWIFT; 3 when absent);
* ``/PartTypeN/Coordinates`` (N, 3) (or (N, 2) in 2D), ``Velocities`` (N, 3), ``Masses`` (N,),
  ``SmoothingLength`` (N,), ``InternalEnergy`` (N,), ``ParticleIDs`` (N,) (or (N, 1), as SWIFT's 2D makeIC scripts write them); SWIFT's snapshot
  names (``SmoothingLengths``, ``InternalEnergies``) are read too.

On a periodic axis the coordinates run from 0 to BoxSize in these files; they are placed at
``&domain box_lo`` (an open axis keeps them as they are). What is
missing: velocities are 0; h is guessed from the mean spacing (the first evaluation solves it);
IDs are numbered 1..N; masses come from the mass table; an entropy is turned into u with the
density of a solve at the set-up (u = A rho^(gamma-1)/(gamma-1)); with no energy at all,
``&ic_file u_missing`` (refused when < 0). A file with ``/Restart`` is a snapshot of ours: read
by :func:`pysph_iad.io.snapshot.read_snapshot`, its exact coordinates kept. Either way the run
starts at t = 0.

Refused with one message naming the dataset: a missing file or group, a wrong shape, NaN or inf,
non-positive masses or h, negative u, counts that disagree with the header, duplicate IDs,
particles outside a periodic &domain, a BoxSize that is not the &domain's, a 2D file in a 3D
run (or the reverse).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import h5py
import numpy as np

from pysph_iad.config.schema import Config
from pysph_iad.core.errors import SnapshotError
from pysph_iad.core.state import ParticleState
from pysph_iad.geometry.kernels import eta_from_nb

#: the datasets read, with the other names they go by
NAMES = {"Coordinates": ("Coordinates",), "Velocities": ("Velocities",),
         "Masses": ("Masses",), "SmoothingLength": ("SmoothingLength", "SmoothingLengths"),
         "InternalEnergy": ("InternalEnergy", "InternalEnergies"), "ParticleIDs": ("ParticleIDs",)}


class _File:
    """The open file and the messages that name it."""

    def __init__(self, path: Path, f: h5py.File, part_type: int) -> None:
        self.path, self.f, self.group_name = path, f, f"PartType{part_type}"
        self.part_type = part_type

    def fail(self, what: str) -> SnapshotError:
        return SnapshotError(f"{self.path}: {what}")

    def header(self, name: str, default: Any = None) -> Any:
        hdr = self.f.get("Header")
        if hdr is None or name not in hdr.attrs:
            return default
        return hdr.attrs[name]

    def dataset(self, key: str) -> tuple[str, np.ndarray] | None:
        grp = self.f[self.group_name]
        for name in NAMES[key]:
            if name in grp:
                ds = grp[name]
                if not isinstance(ds, h5py.Dataset):
                    raise self.fail(f"/{self.group_name}/{name} is not a dataset")
                arr = np.asarray(ds[()])
                if arr.ndim == 2 and arr.shape[1] == 1:
                    arr = arr[:, 0]   # a per-particle scalar as a column (SWIFT's KH and Sod 2D makeIC)
                return f"/{self.group_name}/{name}", arr
        return None


def _real(fh: _File, where: str, arr: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    if arr.dtype.kind not in "fiu":
        raise fh.fail(f"{where} has dtype {arr.dtype}, not a real number type")
    if arr.shape != shape:
        raise fh.fail(f"{where} has shape {arr.shape}, expected {shape}")
    out = np.asarray(arr, dtype=np.float64)
    bad = ~np.isfinite(out)
    if bad.any():
        i = int(np.flatnonzero(bad.reshape(bad.shape[0], -1).any(axis=1))[0])
        raise fh.fail(f"{where} holds {int(bad.sum())} NaN or infinite value(s), first in row {i}")
    return out


def _count(fh: _File) -> int:
    for key in ("NumPart_ThisFile", "NumPart_Total"):
        counts = fh.header(key)
        if counts is not None:
            counts = np.atleast_1d(np.asarray(counts)).astype(np.int64)
            if counts.size <= fh.part_type:
                raise fh.fail(f"/Header {key} has {counts.size} entries, no particle type "
                              f"{fh.part_type}")
            return int(counts[fh.part_type])
    return -1


def particle_number(cfg: Config) -> int | None:
    """The particle count of the header (or of the coordinates), for the memory pre-check."""
    path = Path(cfg.scene.file)
    try:
        with h5py.File(path, "r") as f:
            fh = _File(path, f, cfg.scene.part_type)
            n = _count(fh)
            if n < 0 and fh.group_name in f and "Coordinates" in f[fh.group_name]:
                n = int(f[fh.group_name]["Coordinates"].shape[0])
            return n if n >= 0 else None
    except (OSError, KeyError):
        return None          # the set-up names what is wrong


def _units(fh: _File) -> tuple[float, float, float]:
    """(U_L, U_M, U_t) in cgs from the file: SWIFT's /Units or GADGET's /Header attributes."""
    if "Units" in fh.f:
        a = fh.f["Units"].attrs
        try:
            return tuple(float(np.ravel(a[k])[0]) for k in (
                "Unit length in cgs (U_L)", "Unit mass in cgs (U_M)", "Unit time in cgs (U_t)"))
        except KeyError as exc:
            raise fh.fail(f"/Units lacks {exc.args[0]!r} (&ic_file units = 'file')") from None
    length, mass, vel = (fh.header(k) for k in ("UnitLength_in_cm", "UnitMass_in_g",
                                                 "UnitVelocity_in_cm_per_s"))
    if length is None or mass is None or vel is None:
        raise fh.fail("&ic_file units = 'file', but the file has neither /Units nor /Header "
                      "UnitLength_in_cm, UnitMass_in_g, UnitVelocity_in_cm_per_s")
    length, mass, vel = (float(np.ravel(x)[0]) for x in (length, mass, vel))
    return length, mass, length / vel


def setup(cfg: Config, outdir: Path | None = None) -> ParticleState:
    p = cfg.scene
    path = Path(p.file)
    if not path.is_file():
        raise SnapshotError(f"{path}: &ic_file file does not exist")
    if not h5py.is_hdf5(path):
        raise SnapshotError(f"{path}: not an HDF5 file")
    with h5py.File(path, "r") as f:
        if "Restart" in f and p.part_type == 0:
            return _our_snapshot(cfg, path)
        fh = _File(path, f, p.part_type)
        if fh.group_name not in f:
            raise fh.fail(f"group /{fh.group_name} is missing (&ic_file part_type = {p.part_type})")
        state = _read(cfg, fh)
    return state


def _our_snapshot(cfg: Config, path: Path) -> ParticleState:
    from pysph_iad.io.snapshot import read_snapshot
    state, meta = read_snapshot(path)
    ndim = cfg.domain.ndim
    if meta.ndim != ndim:
        raise SnapshotError(f"{path}: a {meta.ndim}D snapshot, but &domain ndim = {ndim}")
    lo, hi = np.asarray(cfg.domain.box_lo[:ndim]), np.asarray(cfg.domain.box_hi[:ndim])
    for k in range(ndim):
        if cfg.domain.periodic[k] and not (np.isclose(meta.box_lo[k], lo[k]) and np.isclose(meta.box_hi[k], hi[k])):
            raise SnapshotError(f"{path}: the snapshot's box on axis {k} is [{meta.box_lo[k]:g}, "
                                f"{meta.box_hi[k]:g}], the &domain's [{lo[k]:g}, {hi[k]:g}]")
    return ParticleState(pos=state.pos, vel=state.vel, mass=state.mass, u=state.u, h=state.h,
                         ids=state.ids)


def _read(cfg: Config, fh: _File) -> ParticleState:
    ndim = cfg.domain.ndim
    file_ndim = int(np.ravel(fh.header("Dimension", 3))[0])
    if file_ndim != ndim:
        raise fh.fail(f"/Header Dimension is {file_ndim}, but &domain ndim = {ndim}")
    got = fh.dataset("Coordinates")
    if got is None:
        raise fh.fail(f"/{fh.group_name}/Coordinates is missing")
    where, raw = got
    n = raw.shape[0] if raw.ndim >= 1 else -1
    if raw.ndim != 2 or raw.shape[1] not in (ndim, 3) or n < 1:
        raise fh.fail(f"{where} has shape {raw.shape}, expected (N, 3) or (N, {ndim}) with N >= 1")
    pos = np.zeros((n, 3))
    pos[:, : raw.shape[1]] = _real(fh, where, raw, raw.shape)
    if ndim == 2 and raw.shape[1] == 3 and np.any(pos[:, 2] != 0.0):
        raise fh.fail(f"{where}: a 2D file with non-zero z coordinates")
    pos[:, ndim:] = 0.0
    count = _count(fh)
    if count >= 0 and count != n:
        raise fh.fail(f"{where} holds {n} particles, /Header NumPart of type {fh.part_type} "
                      f"says {count}")

    def per_particle(key: str, cols: int = 0) -> tuple[str, np.ndarray] | None:
        got = fh.dataset(key)
        if got is None:
            return None
        where, arr = got
        shape = (n, cols) if cols else (n,)
        if cols and arr.ndim == 2 and arr.shape == (n, ndim) and ndim < cols:
            full = np.zeros((n, cols))
            full[:, :ndim] = _real(fh, where, arr, arr.shape)
            return where, full
        return where, _real(fh, where, arr, shape)

    vel = per_particle("Velocities", 3)
    vel = np.zeros((n, 3)) if vel is None else vel[1]
    vel[:, ndim:] = 0.0
    masses = per_particle("Masses")
    if masses is None:
        table = np.atleast_1d(np.asarray(fh.header("MassTable", np.zeros(6)), dtype=float))
        m0 = float(table[fh.part_type]) if table.size > fh.part_type else 0.0
        if not m0 > 0.0:
            raise fh.fail(f"/{fh.group_name}/Masses is missing and /Header MassTable[{fh.part_type}] "
                          f"is {m0:g}: no masses")
        mass = np.full(n, m0)
    else:
        where, mass = masses
        if np.any(mass <= 0.0):
            raise fh.fail(f"{where}: masses must be positive (row {int(np.flatnonzero(mass <= 0)[0])})")
    got = per_particle("SmoothingLength")
    h = None
    if got is not None:
        where, h = got
        if np.any(h <= 0.0):
            raise fh.fail(f"{where}: smoothing lengths must be positive (row {int(np.flatnonzero(h <= 0)[0])})")
    got = fh.dataset("ParticleIDs")
    if got is None:
        ids = np.arange(1, n + 1, dtype=np.int64)
    else:
        where, raw_ids = got
        if raw_ids.dtype.kind not in "iu" or raw_ids.shape != (n,):
            raise fh.fail(f"{where} has dtype {raw_ids.dtype} and shape {raw_ids.shape}, expected "
                          f"integers of shape ({n},)")
        ids = raw_ids.astype(np.int64)
        if np.any(ids < 0):
            raise fh.fail(f"{where}: IDs must be >= 0")
        uniq, counts = np.unique(ids, return_counts=True)
        if uniq.size != n:
            dup = int(uniq[np.flatnonzero(counts > 1)[0]])
            raise fh.fail(f"{where}: {n - uniq.size} duplicate ID(s) (e.g. {dup})")
    energy = per_particle("InternalEnergy")
    if cfg.scene.units == "file":
        ul, um, ut = _units(fh)
        pos *= ul
        vel *= ul / ut
        mass *= um
        if h is not None:
            h = h * ul
    box = _box(cfg, fh, pos)
    lo = np.zeros(3)
    lo[:ndim] = np.asarray(cfg.domain.box_lo[:ndim], dtype=float)
    shift = np.array([lo[k] if k < ndim and cfg.domain.periodic[k] else 0.0 for k in range(3)])
    pos = pos + shift                       # a periodic box's coordinates start at 0
    for k in range(ndim):
        if cfg.domain.periodic[k]:
            outside = (pos[:, k] < lo[k]) | (pos[:, k] >= lo[k] + box[k])
            if outside.any():
                i = int(np.flatnonzero(outside)[0])
                raise fh.fail(f"/{fh.group_name}/Coordinates: {int(outside.sum())} particle(s) outside "
                              f"the periodic box on axis {k} (row {i}: {pos[i, k] - lo[k]:.6g} not in "
                              f"[0, {box[k]:.6g}))")
    if h is None:
        ext = np.where(box[:ndim] > 0, box[:ndim], np.ptp(pos[:, :ndim], axis=0))
        ext = np.where(ext > 0, ext, 1.0)
        spacing = (float(np.prod(ext)) / n) ** (1.0 / ndim)
        h = np.full(n, eta_from_nb(cfg.sph.nb, ndim) * spacing)
    entropy = int(np.ravel(fh.header("Flag_Entropy_ICs", 0))[0]) == 1
    if energy is None:
        if cfg.scene.u_missing < 0:
            raise fh.fail(f"/{fh.group_name}/InternalEnergy is missing (and &ic_file u_missing < 0)")
        u = np.full(n, float(cfg.scene.u_missing))
    else:
        where, values = energy
        if np.any(values < 0.0):
            raise fh.fail(f"{where}: negative values (row {int(np.flatnonzero(values < 0)[0])})")
        if cfg.scene.units == "file":
            ul, um, ut = _units(fh)
            if entropy:        # A = P / rho^gamma
                values = values * (um / ul / ut**2) / (um / ul**3) ** cfg.eos.gamma
            else:
                values = values * (ul / ut) ** 2
        u = _from_entropy(cfg, pos, mass, values, box) if entropy else values
    return ParticleState(pos=pos, vel=vel, mass=mass, u=u, h=h, ids=ids)


def _box(cfg: Config, fh: _File, pos: np.ndarray) -> np.ndarray:
    """The box sides (3,): the &domain's, checked against /Header BoxSize on the periodic axes."""
    ndim = cfg.domain.ndim
    side = np.zeros(3)
    side[:ndim] = np.asarray(cfg.domain.box_hi[:ndim], dtype=float) - np.asarray(cfg.domain.box_lo[:ndim], dtype=float)
    size = fh.header("BoxSize")
    if size is not None:
        size = np.atleast_1d(np.asarray(size, dtype=float))
        if cfg.scene.units == "file":
            size = size * _units(fh)[0]
        size = np.full(ndim, size[0]) if size.size == 1 else size[:ndim]
        for k in range(ndim):
            if cfg.domain.periodic[k] and not np.isclose(size[k], side[k], rtol=1e-9):
                raise fh.fail(f"/Header BoxSize is {size[k]:.6g} on axis {k}, the periodic &domain "
                              f"box_hi - box_lo {side[k]:.6g}")
    return side


def _from_entropy(cfg: Config, pos: np.ndarray, mass: np.ndarray, entropy: np.ndarray,
                  box: np.ndarray) -> np.ndarray:
    """u = A rho^(gamma-1)/(gamma-1) with rho from a density solve at the set-up (the run's
    kernel and nb; the periodic &domain)."""
    from pysph_iad.timestepping import arrays as lib
    ndim, gamma = cfg.domain.ndim, cfg.eos.gamma
    lo = np.asarray(cfg.domain.box_lo[:ndim], dtype=float)
    periodic = all(cfg.domain.periodic[:ndim])
    rho, _, _ = lib.density(pos[:, :ndim], mass, nb=cfg.sph.nb, kernel=cfg.sph.kernel,
                            index=cfg.sph.kernel_index,
                            box=np.array([lo, lo + box[:ndim]]) if periodic else None)
    return entropy * rho ** (gamma - 1.0) / (gamma - 1.0)


def monitor(cfg: Config, state: ParticleState) -> dict[str, float]:
    return {}


def measure(cfg: Config, state: ParticleState) -> dict[str, float]:
    return {}


def report(cfg: Config, state: ParticleState, outdir: Path) -> None:
    return None
