"""HDF5 snapshots in the GADGET/SWIFT layout, written atomically and read back bit-exactly.

Layout (gas is particle type 0, the only type we have):

* ``/Header``    GADGET/SWIFT attributes, so yt, swiftsimio, pynbody, ... can open the file,
  plus our own ``BoxOrigin`` (box_lo), ``BoxHigh`` (box_hi), ``Periodic``, ``Code``,
  ``CodeVersion``.  Coordinates are stored exactly as the code holds them, *not* shifted so that
  the box starts at 0 as GADGET readers tend to assume: shifting would round them and a restart
  would no longer be bit-exact.  Tools that want box-relative positions subtract ``BoxOrigin``.
  ``BoxHigh`` exists because ``BoxOrigin + BoxSize`` need not round back to box_hi exactly.
* ``/Units``     SWIFT's unit attributes, all 1.0: the code works in cgs / code units.
* ``/PartType0`` one dataset per particle field the state holds (:mod:`pysph_iad.core.fields`:
  every field whose role is not scratch, under its declared dataset name; exact bits, no
  compression, no float32).
* ``/Parameters`` one string attribute per namelist key ``"group:key"``.
* ``/Restart``   Step, Time, Dt, ForcesValid, NamelistText and the caller's extra ``meta``.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from pysph_iad.core.errors import SnapshotError
from pysph_iad.core.fields import BASE_FIELDS, by_dataset, field_spec
from pysph_iad.core.state import ParticleState
from pysph_iad.core.version import __version__

_RESERVED_RESTART = frozenset({"Step", "Time", "Dt", "ForcesValid", "NamelistText"})
#: /Parameters entries written for the readers, not namelist keys
_READER_PARAMETERS = frozenset({"InitialConditions:periodic"})
_UNITS = ("Unit length in cgs (U_L)", "Unit mass in cgs (U_M)", "Unit time in cgs (U_t)",
          "Unit current in cgs (U_I)", "Unit temperature in cgs (U_T)")


@dataclass(frozen=True)
class SnapshotMeta:
    """Everything in a snapshot that is not a particle array.  Box vectors always have 3 entries
    (z padded with 0 / False in 2D)."""

    ndim: int
    box_lo: tuple[float, float, float]
    box_hi: tuple[float, float, float]
    periodic: tuple[bool, bool, bool]
    time: float
    step: int
    dt: float
    namelist_text: str = ""
    meta: dict[str, object] = field(default_factory=dict)
    parameters: dict[str, str] = field(default_factory=dict)


def _pad3(values: Any, ndim: int, what: str, fill: Any) -> list[Any]:
    vals = list(np.asarray(values).reshape(-1).tolist())
    if len(vals) not in (ndim, 3):
        raise ValueError(f"{what} has {len(vals)} entries, expected {ndim} or 3")
    return vals + [fill] * (3 - len(vals))


def _scalar(key: str, value: object) -> Any:
    """Map a meta value to an HDF5-storable scalar; bool first because bool is an int."""
    if isinstance(value, (bool, np.bool_)):
        return np.bool_(value)
    if isinstance(value, (int, np.integer)):
        return np.int64(value)
    if isinstance(value, (float, np.floating)):
        return np.float64(value)
    if isinstance(value, str):
        return value
    raise TypeError(f"snapshot meta {key!r}: {type(value).__name__} is not str/int/float/bool")


def _from_attr(value: Any) -> object:
    """Back to plain Python types, so meta compares equal to what was passed in."""
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item().decode() if isinstance(value, np.bytes_) else value.item()
    return value


def write_snapshot(path: str | os.PathLike[str], state: ParticleState, *, ndim: int, box_lo: Any,
                   box_hi: Any, periodic: Any, namelist_text: str = "",
                   parameters: dict[str, str] | None = None,
                   meta: dict[str, object] | None = None, turns: Any = None) -> Path:
    """Write ``state`` to ``path`` atomically; return the final path.

    The file is built under a temporary name in the same directory (same filesystem, so
    ``os.replace`` is atomic), fsynced, then renamed over ``path``: readers and restarts only
    ever see a complete old or a complete new snapshot, whatever happens mid-write.

    ``turns`` (a run across ranks: an object with ``rank``, ``size``, ``allgather``,
    ``bcast`` and ``barrier``, :mod:`pysph_iad.parallel.comm`): every rank calls this with its
    own particles; rank 0 creates the one file with the whole header and datasets of the
    total size, then the ranks write their rows in turn (rank order), and rank 0 renames it:
    the same file a one-rank run writes, no rank holding more than its own particles.
    """
    final = Path(path)
    if ndim not in (2, 3):
        raise ValueError(f"ndim must be 2 or 3, got {ndim}")
    lo = np.array(_pad3(box_lo, ndim, "box_lo", 0.0), dtype=np.float64)
    hi = np.array(_pad3(box_hi, ndim, "box_hi", 0.0), dtype=np.float64)
    per = np.array([bool(p) for p in _pad3(periodic, ndim, "periodic", False)], dtype=np.int32)
    extra = {k: _scalar(k, v) for k, v in (meta or {}).items()}
    clash = _RESERVED_RESTART.intersection(extra)
    if clash:
        raise ValueError(f"snapshot meta keys {sorted(clash)} are reserved for /Restart")
    n = state.n
    many = turns is not None and turns.size > 1
    arrays: dict[str, np.ndarray] = {}
    for attr in state.field_names:
        spec = field_spec(attr)
        if not spec.written:
            continue
        arr = getattr(state, attr)
        if attr == "ids" and n and int(arr.min()) < 0:
            raise ValueError("ParticleState.ids must be >= 0 (stored as uint64)")
        arrays[spec.dataset] = arr.astype(spec.disk_dtype, copy=False) if spec.disk_dtype else arr

    # Coordinates for the readers: relative to the origin of a box that holds every particle
    # (yt, swiftsimio and pynbody take the domain to be [0, BoxSize)); the code's own, exact
    # values go to CodeCoordinates, which our reader takes: a restart stays bit-exact.
    if many:       # the box of every rank's particles, the rows before this rank's
        ext = turns.allgather((n, state.pos.min(axis=0) if n else None,
                               state.pos.max(axis=0) if n else None))
        offset = int(sum(e[0] for e in ext[:turns.rank]))
        n_file = int(sum(e[0] for e in ext))
        ends = [e[j] for e in ext if e[0] for j in (1, 2)]
        origin, size = _reader_box(np.array(ends) if ends else np.zeros((0, 3)), lo, hi, per, ndim)
    else:
        offset, n_file = 0, n
        origin, size = _reader_box(state.pos if n else np.zeros((0, 3)), lo, hi, per, ndim)
    code_pos = arrays["Coordinates"]
    shifted = code_pos - origin
    for k in range(ndim):
        if per[k]:           # a periodic image outside the box is wrapped in (the code's are in)
            L = hi[k] - lo[k]
            col = np.mod(shifted[:, k], L)
            shifted[:, k] = np.where(col >= L, 0.0, col)
    if ndim == 2:
        shifted[:, 2] = 0.0

    # Leading dot + pid suffix: never matches the snapshot pattern, never collides between runs.
    tmp = final.with_name(f".{final.name}.tmp-{turns.bcast(os.getpid()) if many else os.getpid()}")
    if many:
        return _write_in_turn(turns, tmp, final, arrays, shifted, code_pos, offset, n_file,
                              lambda f: _write_file(f, state, n_file, size, origin, lo, hi, per, ndim,
                                                    extra, meta, parameters, namelist_text,
                                                    {k: (v.dtype, v.shape[1:]) for k, v in arrays.items()}))
    try:
        with h5py.File(tmp, "w") as f:
            _write_file(f, state, n, size, origin, lo, hi, per, ndim, extra, meta, parameters,
                        namelist_text, None, arrays, shifted, code_pos)
        # h5py's close only hands the data to the OS; fsync so the rename cannot reach the disk
        # before the contents do (else a power cut could leave an empty file under `final`).
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_dir(final.parent)
    return final


def _write_file(f: h5py.File, state: ParticleState, n: int, size: np.ndarray, origin: np.ndarray,
                lo: np.ndarray, hi: np.ndarray, per: np.ndarray, ndim: int, extra: dict,
                meta: dict | None, parameters: dict | None, namelist_text: str,
                shapes: dict | None, arrays: dict | None = None, shifted: np.ndarray | None = None,
                code_pos: np.ndarray | None = None) -> None:
    """The whole file: header, units, parameters, restart data and the datasets of ``n``
    particles, filled from ``arrays`` (one rank), or created empty with ``shapes`` (name ->
    (dtype, per-particle shape)) for the ranks to fill in turn."""
    def dataset(gas: h5py.Group, name: str, data: np.ndarray | None) -> h5py.Dataset:
        if shapes is None:
            return gas.create_dataset(name, data=data)
        dt, shp = shapes["Coordinates" if name == "CodeCoordinates" else name]
        return gas.create_dataset(name, shape=(n, *shp), dtype=dt)

    hdr = f.create_group("Header")
    counts = np.zeros(6, dtype=np.uint64)
    counts[0] = n
    hdr.attrs["NumPart_ThisFile"] = counts
    hdr.attrs["NumPart_Total"] = (counts & 0xFFFFFFFF).astype(np.uint32)  # GADGET low word
    hdr.attrs["NumPart_Total_HighWord"] = (counts >> np.uint64(32)).astype(np.uint32)
    hdr.attrs["MassTable"] = np.zeros(6, dtype=np.float64)  # masses are per particle
    hdr.attrs["Time"] = np.array([state.time], dtype=np.float64)   # SWIFT: 1-element
    hdr.attrs["Redshift"] = np.array([0.0])
    hdr.attrs["Scale-factor"] = np.array([1.0])
    hdr.attrs["BoxSize"] = size
    hdr.attrs["NumFilesPerSnapshot"] = np.array([1], dtype=np.int32)
    hdr.attrs["ThisFile"] = np.array([0], dtype=np.int32)
    hdr.attrs["Dimension"] = np.array([ndim], dtype=np.int32)
    hdr.attrs["Flag_Entropy_ICs"] = np.array([0], dtype=np.int32)
    hdr.attrs["OutputType"] = np.bytes_("FullVolume")
    hdr.attrs["BoxOrigin"] = origin        # Coordinates = CodeCoordinates - BoxOrigin
    hdr.attrs["BoxLow"] = lo               # the code's box (&domain box_lo, box_hi)
    hdr.attrs["BoxHigh"] = hi
    hdr.attrs["Periodic"] = per
    # yt picks its SWIFT frontend (the one that reads /Units) by Code == b"SWIFT", and
    # reads it as bytes: the layout is SWIFT's; the program that wrote it is Producer.
    hdr.attrs["Code"] = np.bytes_("SWIFT")
    hdr.attrs["Producer"] = np.bytes_("pysph_iad")
    hdr.attrs["CodeVersion"] = np.bytes_(__version__)
    for grp in ("Units", "InternalCodeUnits"):
        units = f.create_group(grp)
        for key in _UNITS:
            units.attrs[key] = np.array([1.0])
    f.create_group("Policy").attrs["cosmological integration"] = np.array([0], np.int32)
    cosmo = f.create_group("Cosmology")
    cosmo.attrs["Cosmological run"] = np.array([0], dtype=np.int32)
    cosmo.attrs["Scale-factor"] = np.array([1.0])
    cosmo.attrs["Redshift"] = np.array([0.0])
    f.create_group("HydroScheme").attrs["Scheme"] = np.bytes_(
        f"pysph_iad {(meta or {}).get('Method', (meta or {}).get('Scheme', ''))}".strip())
    f.create_group("SubgridScheme")
    gas = f.create_group("PartType0")
    for name in (shapes if shapes is not None else arrays):
        arr = arrays[name] if arrays is not None else None
        spec = by_dataset(name)
        ds = dataset(gas, name, shifted if name == "Coordinates" else arr)
        _unit_attrs(ds, spec.dims, spec.doc)
        for alias in spec.aliases:
            gas[alias] = ds                 # hard link: the same data, a second name
    if n or "Coordinates" in (shapes if shapes is not None else arrays):
        ds = dataset(gas, "CodeCoordinates", code_pos)
        _unit_attrs(ds, field_spec("pos").dims,
                    "coordinates exactly as the code holds them (Coordinates + BoxOrigin, "
                    "unrounded)")
    par = f.create_group("Parameters")
    for key, val in (parameters or {}).items():
        par.attrs[key] = str(val)
    # what yt's SWIFT frontend asks for (one flag for the box)
    par.attrs[next(iter(_READER_PARAMETERS))] = str(int(bool(per[:ndim].all())))
    rst = f.create_group("Restart")
    rst.attrs["Step"] = np.int64(state.step)
    rst.attrs["Time"] = np.float64(state.time)
    rst.attrs["Dt"] = np.float64(state.dt)
    rst.attrs["ForcesValid"] = np.bool_(state.forces_valid)
    rst.attrs["NamelistText"] = namelist_text  # vlen string: no 64 KiB attribute limit
    for key, val in extra.items():
        rst.attrs[key] = val


def _write_in_turn(turns: Any, tmp: Path, final: Path, arrays: dict, shifted: np.ndarray,
                   code_pos: np.ndarray, offset: int, n_file: int, create) -> Path:
    """Rank 0 creates the file (``create``), the ranks write their rows in turn, rank 0
    fsyncs and renames it; every rank returns the final path once it is in place."""
    if turns.rank == 0:
        with h5py.File(tmp, "w") as f:
            create(f)
    turns.barrier()
    rows = slice(offset, offset + int(code_pos.shape[0]))
    for r in range(turns.size):
        if r == turns.rank and rows.stop > rows.start:
            with h5py.File(tmp, "r+") as f:
                gas = f["PartType0"]
                for name, arr in arrays.items():
                    gas[name][rows] = shifted if name == "Coordinates" else arr
                gas["CodeCoordinates"][rows] = code_pos
        turns.barrier()
    if turns.rank == 0:
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, final)
        _fsync_dir(final.parent)
    turns.barrier()
    return final

def _reader_box(pos: np.ndarray, lo: np.ndarray, hi: np.ndarray, per: np.ndarray,
                ndim: int) -> tuple[np.ndarray, np.ndarray]:
    """Origin and size of the box the readers see, [origin, origin + size): the code's box on
    a periodic axis (its particles are inside it), on an open axis the code's box widened to
    hold every particle (an expanding star); a little margin so that no shifted coordinate
    rounds onto the upper edge.  Unused axes (z in 2D): origin 0, size that of x."""
    origin, top = lo.copy(), hi.copy()
    if pos.shape[0]:
        for k in range(ndim):
            if not per[k]:
                origin[k] = min(lo[k], float(pos[:, k].min()))
                top[k] = max(hi[k], float(pos[:, k].max()))
    size = top - origin
    size[:ndim] *= 1.0 + 1e-12
    size[:ndim] += 1e-300
    size[ndim:] = size[:ndim].max()
    origin[ndim:] = 0.0
    return origin, size


def _unit_attrs(ds: h5py.Dataset, dims: tuple[float, ...], doc: str) -> None:
    """SWIFT's per-dataset unit metadata (read by swiftsimio and pynbody): the exponents of the
    base units in /Units, the factor to cgs (1: the code writes cgs / code units) and no
    cosmological scaling."""
    for base, e in zip(("U_L", "U_M", "U_t", "U_I", "U_T"), dims):
        ds.attrs[f"{base} exponent"] = np.array([float(e)])
    ds.attrs["a-scale exponent"] = np.array([0.0])
    ds.attrs["h-scale exponent"] = np.array([0.0])
    ds.attrs["Conversion factor to CGS (not including cosmological corrections)"] = np.array([1.0])
    ds.attrs["Conversion factor to physical CGS (including cosmological corrections)"] = \
        np.array([1.0])
    ds.attrs["Value stored as physical"] = np.array([1], dtype=np.int32)
    ds.attrs["Property can be converted to comoving"] = np.array([0], dtype=np.int32)
    ds.attrs["Is Compressed"] = np.bool_(False)
    ds.attrs["Description"] = np.bytes_(doc or ds.name)


def _fsync_dir(directory: Path) -> None:
    """Make the rename itself durable; not possible (nor needed) on every platform."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _attr(path: Path, grp: h5py.Group, name: str) -> Any:
    if name not in grp.attrs:
        raise SnapshotError(f"{path}: attribute {grp.name}/{name} is missing")
    return grp.attrs[name]


def _group(path: Path, f: h5py.File, name: str) -> h5py.Group:
    if name not in f or not isinstance(f[name], h5py.Group):
        raise SnapshotError(f"{path}: group /{name} is missing")
    return f[name]


def read_snapshot(path: str | os.PathLike[str],
                  fields: tuple[str, ...] = ()) -> tuple[ParticleState, SnapshotMeta]:
    """Read a snapshot written by :func:`write_snapshot`; arrays come back bit-identical.
    Every dataset of a declared field is read; ``fields`` names fields beyond the base set
    that must be there (a restart passes its step's and scene's)."""
    p = Path(path)
    if not p.is_file():
        raise SnapshotError(f"{p}: snapshot file does not exist")
    if not h5py.is_hdf5(p):
        raise SnapshotError(f"{p}: not an HDF5 file")
    try:
        with h5py.File(p, "r") as f:
            return _read_open(p, f, fields)
    except (OSError, KeyError, ValueError, TypeError, RuntimeError) as exc:
        # HDF5 reports a truncated/corrupt file as OSError at open or at the first read.
        raise SnapshotError(f"{p}: truncated or corrupt snapshot ({exc})") from exc


def _read_open(p: Path, f: h5py.File, fields: tuple[str, ...]) -> tuple[ParticleState, SnapshotMeta]:
    hdr, gas, rst = (_group(p, f, g) for g in ("Header", "PartType0", "Restart"))
    n = int(np.asarray(_attr(p, hdr, "NumPart_ThisFile"))[0])
    ndim = int(np.asarray(_attr(p, hdr, "Dimension")).reshape(-1)[0])
    origin = np.asarray(_attr(p, hdr, "BoxOrigin"), dtype=np.float64).reshape(3)
    # files before the SWIFT layout: BoxOrigin was box_lo and Coordinates the code's own
    lo = np.asarray(hdr.attrs["BoxLow"], dtype=np.float64).reshape(3) \
        if "BoxLow" in hdr.attrs else origin
    if "BoxHigh" in hdr.attrs:
        hi = np.asarray(hdr.attrs["BoxHigh"], dtype=np.float64).reshape(3)
    else:  # a file from another tool: best we can do
        hi = lo + np.asarray(_attr(p, hdr, "BoxSize"), dtype=np.float64).reshape(3)
    per = np.asarray(_attr(p, hdr, "Periodic")).reshape(3)

    data: dict[str, np.ndarray] = {}
    for attr in dict.fromkeys([*BASE_FIELDS, *fields]):
        spec = field_spec(attr)
        if spec.written and spec.required and not any(
                d in gas for d in (spec.dataset, *spec.aliases)):
            raise SnapshotError(f"{p}: dataset /PartType0/{spec.dataset} is missing")
    for name in gas:
        spec = by_dataset(name)
        if spec is None or spec.name in data:   # another tool's dataset, or an alias: skip
            continue
        if name != spec.dataset and spec.dataset in gas:
            name = spec.dataset
        if name == "Coordinates" and "CodeCoordinates" in gas:
            name = "CodeCoordinates"          # the exact values (Coordinates are shifted)
        arr = np.ascontiguousarray(gas[name][()])
        if arr.shape != (n, *spec.shape):
            raise SnapshotError(f"{p}: /PartType0/{name} has shape {arr.shape}, "
                                f"expected {(n, *spec.shape)} (NumPart_ThisFile[0] = {n})")
        if spec.disk_dtype is not None and n and arr.dtype.kind == "u" \
                and int(arr.max()) > np.iinfo(spec.dtype).max:
            raise SnapshotError(f"{p}: /PartType0/{name} do not fit in {np.dtype(spec.dtype).name}")
        data[spec.name] = arr.astype(spec.dtype, copy=False)

    extra = {k: _from_attr(v) for k, v in rst.attrs.items() if k not in _RESERVED_RESTART}
    params = {k: str(_from_attr(v)) for k, v in f["Parameters"].attrs.items()
              if k not in _READER_PARAMETERS} if "Parameters" in f else {}
    if "pos" in data and "CodeCoordinates" not in gas and "BoxLow" in hdr.attrs:
        data["pos"] = data["pos"] + origin     # shifted coordinates only (another writer)
    state = ParticleState(
        **data, time=float(_attr(p, rst, "Time")), step=int(_attr(p, rst, "Step")),
        dt=float(_attr(p, rst, "Dt")), forces_valid=bool(_attr(p, rst, "ForcesValid")))
    meta = SnapshotMeta(
        ndim=ndim, box_lo=tuple(float(x) for x in lo),  # type: ignore[arg-type]
        box_hi=tuple(float(x) for x in hi),  # type: ignore[arg-type]
        periodic=tuple(bool(x) for x in per),  # type: ignore[arg-type]
        time=state.time, step=state.step, dt=state.dt,
        namelist_text=str(_from_attr(_attr(p, rst, "NamelistText"))), meta=extra,
        parameters=params)
    return state, meta


def snapshot_name(directory: str | os.PathLike[str], prefix: str, index: int) -> Path:
    """``<directory>/<prefix>_0000.hdf5`` (more digits once index exceeds 9999)."""
    if index < 0:
        raise ValueError(f"snapshot index must be >= 0, got {index}")
    return Path(directory) / f"{prefix}_{index:04d}.hdf5"


def latest_snapshot(directory: str | os.PathLike[str], prefix: str = "snapshot") -> Path | None:
    """The snapshot with the highest index in ``directory``, or None.  Temporaries (leading dot,
    ``.tmp-<pid>`` suffix, e.g. left by a killed run) never match the pattern."""
    d = Path(directory)
    if not d.is_dir():
        return None
    pattern = re.compile(re.escape(prefix) + r"_(\d+)\.hdf5")
    best: tuple[int, Path] | None = None
    for entry in d.iterdir():
        m = pattern.fullmatch(entry.name)
        if m and entry.is_file() and (best is None or int(m.group(1)) > best[0]):
            best = (int(m.group(1)), entry)
    return None if best is None else best[1]


#: groups whose 1-element attributes yt's SWIFT frontend converts with float()/int(), which
#: NumPy >= 2.4 refuses for arrays (swiftsimio, on the contrary, indexes them [0])
_YT_SCALAR_GROUPS = ("Header", "Units", "InternalCodeUnits", "Policy", "Cosmology")


def export_for_yt(path: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> Path:
    """A copy of snapshot ``path`` that yt's SWIFT frontend opens: the same datasets, the
    1-element header and unit attributes as scalars.  Written atomically; returns its path
    (default ``<name>_yt.hdf5`` beside the snapshot)."""
    import shutil
    src = Path(path)
    read_snapshot(src)            # a clear error for anything that is not one of ours
    dst = Path(out) if out is not None else src.with_name(f"{src.stem}_yt.hdf5")
    tmp = dst.with_name(f".{dst.name}.tmp-{os.getpid()}")
    try:
        shutil.copyfile(src, tmp)
        with h5py.File(tmp, "r+") as f:
            for g in _YT_SCALAR_GROUPS:
                for key, val in list(f[g].attrs.items()):
                    if isinstance(val, np.ndarray) and val.shape == (1,):
                        f[g].attrs[key] = val[0]
        os.replace(tmp, dst)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return dst
