"""The peers of ``benchmarks/time_to_solution.py``: Phantom's and SWIFT's Sedov runs, each in
a fresh run folder, and readers for what they write.

Nothing of either code is in this repository: the user builds the binaries from their public
sources in a scratch folder outside it (Phantom's ``phantom`` and ``phantomsetup`` built with
``SETUP=sedov``; SWIFT built with ``--with-hydro=sphenix --disable-mpi
--with-kernel=cubic-spline``) and passes their paths. This module never builds them.
Everything here is our own code, written from the public file formats:

* Phantom's binary dumps (tagged format, ``iversion`` 1): Fortran unformatted sequential
  records with 4-byte markers. Record 1 holds int1 (60769), r1 (a real, whose size gives the
  precision of the default real), int2, iversion, int1o; record 2 the file id (100 characters,
  'F...' a full dump, 'S...' a small one). Then, for each of the 8 data types (int, int1,
  int2, int4, int8, real, real4, real8), a record with the count and, if positive, a record of
  16-character tags and one of values. Then nblockarrays (narraylengths x nblocks); per block,
  narraylengths records of (n: int8, nums(8): int4) followed, per array length and type, by
  nums[type] pairs of records (16-character tag, n values).
* Phantom's ``.ev`` file: whitespace columns with a '#' header (time, ekin, etherm, emag,
  epot, etot, ...).
* SWIFT's initial conditions and snapshots: the GADGET/SWIFT HDF5 layout (/Header,
  /Units, /PartType0), and its ``statistics.txt`` and ``timesteps.txt`` text tables.
"""
from __future__ import annotations

import os
import re
import resource
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

# --- shared -----------------------------------------------------------------------------------


@dataclass
class PeerSnapshot:
    """One peer output in our frame: positions centred on the blast (box [-0.5, 0.5]^3), the
    peer's own density, pressure and identifiers (Phantom: ``iorig``; SWIFT: ParticleIDs)."""
    time: float
    pos: np.ndarray
    vel: np.ndarray
    mass: np.ndarray
    u: np.ndarray
    h: np.ndarray
    rho: np.ndarray
    pressure: np.ndarray
    ids: np.ndarray


@dataclass
class PeerRun:
    """A timed peer run: wall and CPU seconds of the solver alone (not its set-up), its step
    count and particle updates (None where the peer does not report them), its stdout, and
    the run folder (valid while the caller's temporary directory lives)."""
    wall: float
    cpu: float
    steps: int | None
    updates: int | None
    stdout: str
    folder: Path


def _timed(cmd: list[str], cwd: Path, env: dict[str, str]) -> tuple[subprocess.CompletedProcess, float, float]:
    """Run ``cmd`` to completion: the process, its wall and its CPU seconds (user + system
    from RUSAGE_CHILDREN differences)."""
    c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, stdin=subprocess.DEVNULL,
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0
    c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
    return proc, wall, cpu


def _env(threads: int) -> dict[str, str]:
    env = dict(os.environ)
    env["OMP_NUM_THREADS"] = str(threads)
    return env


def _tail(proc: subprocess.CompletedProcess, chars: int = 2000) -> str:
    return f"--- stdout (end) ---\n{proc.stdout[-chars:]}\n--- stderr (end) ---\n{proc.stderr[-chars:]}"


def energy_errors(time_: np.ndarray, etot: np.ndarray, dt_snap: float) -> tuple[float, float]:
    """max |E - E0| / |E0| at the outputs (rows whose time is a multiple of dt_snap within
    1e-9) and over every row."""
    rel = np.abs(etot - etot[0]) / abs(etot[0])
    k = time_ / dt_snap
    at_out = np.abs(k - np.round(k)) < 1e-9
    return float(rel[at_out].max()), float(rel.max())


# --- Phantom: dumps ------------------------------------------------------------------------

PHANTOM_MAGIC = 60769
#: numpy type of each of the dump's 8 data types (type 6, the default real, from record 1)
_PHANTOM_TYPES = {1: "<i4", 2: "<i1", 3: "<i2", 4: "<i4", 5: "<i8", 7: "<f4", 8: "<f8"}


@dataclass
class PhantomDump:
    fileid: str
    header: dict[str, float | int | list]
    arrays: dict[str, np.ndarray]   # the arrays of length npart (first array length)
    full: bool                      # a full dump (velocities, u, ...), not a small one (x, y, z, h)

    @property
    def time(self) -> float:
        return float(self.header["time"])

    @property
    def hfact(self) -> float:
        return float(self.header.get("hfact", 1.2))

    @property
    def gamma(self) -> float:
        return float(self.header["gamma"])

    @property
    def particle_mass(self) -> float:
        m = self.header["massoftype"]
        return float(m[0] if isinstance(m, list) else m)   # type 1: gas

    @property
    def pos(self) -> np.ndarray:
        return np.column_stack([self.arrays[c] for c in ("x", "y", "z")]).astype(np.float64)

    @property
    def h(self) -> np.ndarray:
        return self.arrays["h"].astype(np.float64)

    @property
    def rho(self) -> np.ndarray:
        """Phantom's density, m (hfact / h)^3 (its h-rho relation)."""
        return self.particle_mass * (self.hfact / self.h) ** 3


class _Records:
    """The Fortran sequential records of a buffer, read one after the other."""

    def __init__(self, buf: bytes, path: Path) -> None:
        self.buf, self.pos, self.path = buf, 0, path

    def next(self) -> bytes:
        if self.pos + 4 > len(self.buf):
            raise ValueError(f"{self.path}: unexpected end of file at byte {self.pos}")
        n = int(np.frombuffer(self.buf, "<i4", 1, self.pos)[0])
        start, end = self.pos + 4, self.pos + 4 + n
        if end + 4 > len(self.buf) or int(np.frombuffer(self.buf, "<i4", 1, end)[0]) != n:
            raise ValueError(f"{self.path}: corrupt record marker at byte {self.pos}")
        self.pos = end + 4
        return self.buf[start:end]

    def int4(self) -> int:
        return int(np.frombuffer(self.next(), "<i4", 1)[0])


def _tags(rec: bytes) -> list[str]:
    return [rec[i:i + 16].decode("ascii", "replace").strip() for i in range(0, len(rec), 16)]


def read_phantom_dump(path: str | os.PathLike[str]) -> PhantomDump:
    """A Phantom dump (little-endian, one or more MPI blocks concatenated)."""
    p = Path(path)
    recs = _Records(p.read_bytes(), p)
    first = recs.next()
    if int(np.frombuffer(first, "<i4", 1)[0]) != PHANTOM_MAGIC:
        raise ValueError(f"{p}: not a Phantom dump (or not little-endian)")
    realsize = len(first) - 16
    types = dict(_PHANTOM_TYPES)
    types[6] = "<f8" if realsize == 8 else "<f4"
    fileid = recs.next().decode("ascii", "replace").strip()

    header: dict[str, float | int | list] = {}
    for k in range(1, 9):
        count = recs.int4()
        if count <= 0:
            continue
        tags = _tags(recs.next())
        values = np.frombuffer(recs.next(), types[k], count)
        for tag, v in zip(tags, values):
            if tag in header:      # repeated tags (massoftype, npartoftype...) become lists
                old = header[tag]
                header[tag] = (old if isinstance(old, list) else [old]) + [v.item()]
            else:
                header[tag] = v.item()

    nblockarrays = recs.int4()
    nb = header.get("nblocks", 1)
    nblocks = int(nb[0] if isinstance(nb, list) else nb)
    nlengths = nblockarrays // nblocks
    parts: list[dict[str, list[np.ndarray]]] = [{} for _ in range(nlengths)]
    for _ in range(nblocks):
        sizes: list[tuple[int, np.ndarray]] = []
        for _ in range(nlengths):
            rec = recs.next()
            sizes.append((int(np.frombuffer(rec, "<i8", 1, 0)[0]), np.frombuffer(rec, "<i4", 8, 8)))
        for j, (n, nums) in enumerate(sizes):
            for k in range(1, 9):
                for _ in range(int(nums[k - 1])):
                    tag = recs.next().decode("ascii", "replace").strip()
                    parts[j].setdefault(tag, []).append(np.frombuffer(recs.next(), types[k], n))
    arrays = {tag: np.concatenate(chunks) for tag, chunks in parts[0].items()}
    return PhantomDump(fileid=fileid, header=header, arrays=arrays, full=fileid[:1] == "F")


def phantom_snapshot(dump: PhantomDump) -> PeerSnapshot:
    """A full dump in our frame (Phantom's box is already [-0.5, 0.5]^3), P = (gamma-1) rho u,
    identifiers from ``iorig`` (Phantom reorders its particles)."""
    if not dump.full or "iorig" not in dump.arrays:
        raise ValueError(f"Phantom dump '{dump.fileid}' is not a full dump with iorig")
    a = dump.arrays
    rho = dump.rho
    u = a["u"].astype(np.float64)
    return PeerSnapshot(time=dump.time, pos=dump.pos,
                        vel=np.column_stack([a[c] for c in ("vx", "vy", "vz")]).astype(np.float64),
                        mass=np.full(rho.size, dump.particle_mass), u=u, h=dump.h, rho=rho,
                        pressure=(dump.gamma - 1.0) * rho * u, ids=a["iorig"].astype(np.int64))


def _fortran_float(word: str) -> float:
    """A Fortran E-format number, also where a three-digit exponent lost its 'E'
    ('3.9432520768+109', as Phantom's .ev files write a large value)."""
    try:
        return float(word)
    except ValueError:
        return float(re.sub(r"(\d)([+-]\d+)$", r"\1E\2", word))


def read_phantom_ev(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """time and etot (columns 1 and 6) of a Phantom ``.ev`` file."""
    rows = []
    for line in Path(path).read_text().splitlines():
        words = line.split()
        if not words or line.lstrip().startswith("#"):
            continue
        rows.append((_fortran_float(words[0]), _fortran_float(words[5])))
    d = np.array(rows, dtype=np.float64).reshape(-1, 2)
    return d[:, 0], d[:, 1]


# --- Phantom: the run ------------------------------------------------------------------------

PHANTOM_BINARIES = ("phantom", "phantomsetup")

#: sedov.setup for phantomsetup (our own text, in its key = value format)
PHANTOM_SETUP = """\
# input file for Sedov Blast Wave setup routine
              npartx =  {nside:10d}    ! number of particles in x-direction
             lattice =           1    ! particle lattice (1=cubic,2=closepacked,3=hcp,4=random)
       shuffle_parts =           F    ! relax particles by shuffling
"""


def check_phantom(folder: Path) -> None:
    """One clear error naming what is missing, before any run."""
    for name in PHANTOM_BINARIES:
        b = folder / name
        if not (b.is_file() and os.access(b, os.X_OK)):
            raise SystemExit(f"--phantom: no executable {b} (--phantom names a folder holding "
                             f"Phantom's phantom and phantomsetup, built with SETUP=sedov)")


def _set_tmax(infile: Path, t_end: float) -> None:
    text = infile.read_text()
    m = re.search(r"^(\s*tmax\s*=\s*)(\S+)", text, flags=re.M)
    if m is None:
        raise RuntimeError(f"{infile}: no 'tmax = ...' line")
    if abs(float(m.group(2).replace("d", "e").replace("D", "e")) - t_end) > 1e-12:
        infile.write_text(text[:m.start(2)] + f"{t_end:.3f}" + text[m.end(2):])


def run_phantom(binaries: Path, folder: Path, nside: int, t_end: float, threads: int) -> PeerRun:
    """Phantom's sedov at nside^3 (cubic lattice) to t_end in the fresh ``folder``: its own
    set-up (phantomsetup), then the timed ``./phantom sedov.in``."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in PHANTOM_BINARIES:
        (folder / name).symlink_to((binaries / name).resolve())
    (folder / "sedov.setup").write_text(PHANTOM_SETUP.format(nside=nside))
    env = _env(threads)
    infile = folder / "sedov.in"
    for _ in range(2):                # the first call may only write the .setup / .in files
        setup = subprocess.run(["./phantomsetup", "sedov"], cwd=folder, env=env, stdin=subprocess.DEVNULL,
                               capture_output=True, text=True)
        if infile.is_file():
            break
    if not infile.is_file():
        raise RuntimeError(f"phantomsetup wrote no sedov.in in {folder}\n{_tail(setup)}")
    _set_tmax(infile, t_end)
    proc, wall, cpu = _timed(["./phantom", "sedov.in"], folder, env)
    (folder / "phantom.out").write_text(proc.stdout)
    if proc.returncode != 0 or "Total wall time" not in proc.stdout:
        raise RuntimeError(f"phantom failed in {folder} (exit {proc.returncode})\n{_tail(proc)}")
    moved = [int(x) for x in re.findall(r"^> step .*? moved\s+(\d+)", proc.stdout, flags=re.M)]
    return PeerRun(wall=wall, cpu=cpu, steps=len(moved) or None, updates=sum(moved) or None,
                   stdout=proc.stdout, folder=folder)


def _phantom_dumps(folder: Path) -> list[Path]:
    return sorted(p for p in folder.glob("sedov_[0-9][0-9][0-9][0-9][0-9]"))


def phantom_outputs(folder: Path) -> tuple[PeerSnapshot, PeerSnapshot, tuple[np.ndarray, np.ndarray]]:
    """The start (first dump), the last full dump and (time, etot) from the .ev file."""
    dumps = _phantom_dumps(folder)
    if not dumps:
        raise RuntimeError(f"no Phantom dumps in {folder}")
    start = read_phantom_dump(dumps[0])
    last = next((d for d in map(read_phantom_dump, reversed(dumps)) if d.full), None)
    if last is None:
        raise RuntimeError(f"no full Phantom dump in {folder}")
    evs = sorted(folder.glob("sedov*.ev"))
    if not evs:
        raise RuntimeError(f"no Phantom .ev file in {folder}")
    return phantom_snapshot(start), phantom_snapshot(last), read_phantom_ev(evs[-1])


# --- SWIFT -------------------------------------------------------------------------------------

#: SWIFT's parameter file: its examples/HydroTests/SedovBlast_3D/sedov.yml with time_end from
#: the comparison, dt_max at Phantom's dtmax and our initial conditions
SWIFT_YAML = """\
# SWIFT Sedov 3D, based on examples/HydroTests/SedovBlast_3D/sedov.yml,
# with the initial conditions of pysph_iad's &sedov deposit = 'phantom'
InternalUnitSystem:
  UnitMass_in_cgs:     1
  UnitLength_in_cgs:   1
  UnitVelocity_in_cgs: 1
  UnitCurrent_in_cgs:  1
  UnitTemp_in_cgs:     1

TimeIntegration:
  time_begin: 0.
  time_end:   {t_end}
  dt_min:     1e-9
  dt_max:     5e-3    # = Phantom's dtmax for sedov (SWIFT example: 1e-2)

Snapshots:
  basename:            sedov
  time_first:          0.
  delta_time:          {dt_snap}
  compression:         1

Statistics:
  delta_time:          1e-3

SPH:
  resolution_eta:        {eta}   # 48 ngb with cubic spline
  CFL_condition:         0.1      # as in SWIFT's Sedov example

InitialConditions:
  file_name:                    ./sedov.hdf5
  periodic:                     1
  smoothing_length_scaling:     1.0
"""
#: SWIFT's resolution_eta for 48 neighbours with the cubic spline: h = eta x spacing
SWIFT_ETA = 1.2348


def check_swift(binary: Path) -> None:
    if not (binary.is_file() and os.access(binary, os.X_OK)):
        raise SystemExit(f"--swift: no executable {binary} (--swift names a SWIFT binary built "
                         "with --with-hydro=sphenix --disable-mpi --with-kernel=cubic-spline)")


def write_swift_ic(path: Path, pos: np.ndarray, vel: np.ndarray, mass: np.ndarray, u: np.ndarray,
                   ids: np.ndarray, spacing: float) -> None:
    """An initial-conditions file in the GADGET/SWIFT HDF5 layout from a state in the box
    [-0.5, 0.5]^3 (shifted to SWIFT's [0, 1]^3), h = SWIFT_ETA x spacing."""
    import h5py

    n = pos.shape[0]
    with h5py.File(path, "w") as f:
        hdr = f.create_group("Header")
        hdr.attrs["BoxSize"] = [1.0, 1.0, 1.0]
        hdr.attrs["NumPart_Total"] = [n, 0, 0, 0, 0, 0]
        hdr.attrs["NumPart_Total_HighWord"] = [0] * 6
        hdr.attrs["NumPart_ThisFile"] = [n, 0, 0, 0, 0, 0]
        hdr.attrs["Time"] = 0.0
        hdr.attrs["NumFilesPerSnapshot"] = 1
        hdr.attrs["MassTable"] = [0.0] * 6
        hdr.attrs["Flag_Entropy_ICs"] = 0
        hdr.attrs["Dimension"] = 3
        units = f.create_group("Units")
        for key in ("Unit length in cgs (U_L)", "Unit mass in cgs (U_M)", "Unit time in cgs (U_t)",
                    "Unit current in cgs (U_I)", "Unit temperature in cgs (U_T)"):
            units.attrs[key] = 1.0
        gas = f.create_group("PartType0")
        gas.create_dataset("Coordinates", data=np.asarray(pos, dtype=np.float64) + 0.5)
        gas.create_dataset("Velocities", data=np.asarray(vel, dtype=np.float64))
        gas.create_dataset("Masses", data=np.asarray(mass, dtype=np.float64))
        gas.create_dataset("SmoothingLength", data=np.full(n, SWIFT_ETA * spacing))
        gas.create_dataset("InternalEnergy", data=np.asarray(u, dtype=np.float64))
        gas.create_dataset("ParticleIDs", data=np.asarray(ids, dtype=np.uint64))


def run_swift(binary: Path, folder: Path, t_end: float, dt_snap: float, threads: int) -> PeerRun:
    """The timed ``swift --hydro --limiter --threads=N sedov.yml`` in ``folder``, which holds
    sedov.hdf5 (:func:`write_swift_ic`)."""
    (folder / "sedov.yml").write_text(SWIFT_YAML.format(t_end=t_end, dt_snap=dt_snap, eta=SWIFT_ETA))
    proc, wall, cpu = _timed([str(binary.resolve()), "--hydro", "--limiter", f"--threads={threads}",
                              "sedov.yml"], folder, _env(threads))
    (folder / "swift.out").write_text(proc.stdout)
    if proc.returncode != 0 or "main: done" not in proc.stdout:
        raise RuntimeError(f"swift failed in {folder} (exit {proc.returncode})\n{_tail(proc)}")
    steps, updates = swift_steps(folder / "timesteps.txt")
    return PeerRun(wall=wall, cpu=cpu, steps=steps, updates=updates, stdout=proc.stdout, folder=folder)


def _table(path: Path) -> Iterator[list[str]]:
    for line in path.read_text().splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            yield line.split()


def swift_steps(path: Path) -> tuple[int | None, int | None]:
    """Steps after the initial one, and the sum of their gas updates (timesteps.txt: step,
    time, scale factor, redshift, time-step, time-bins min and max, updates, ...)."""
    if not path.is_file():
        return None, None
    rows = [(int(r[0]), int(r[7])) for r in _table(path)]   # Time-bins is two columns
    steps = [u for s, u in rows if s > 0]
    return len(steps), sum(steps)


def read_swift_energy(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """time and the total energy (kinetic + internal + potential, columns 13-15) of SWIFT's
    statistics.txt."""
    d = np.array([[float(r[1]), float(r[13]) + float(r[14]) + float(r[15])] for r in _table(path)])
    return d[:, 0], d[:, 1]


def read_swift_snapshot(path: Path) -> PeerSnapshot:
    """A SWIFT snapshot's gas, shifted back to the box [-0.5, 0.5]^3."""
    import h5py

    with h5py.File(path, "r") as f:
        gas = f["PartType0"]

        def get(key: str) -> np.ndarray:
            return gas[key][:].astype(np.float64)

        box = np.broadcast_to(np.asarray(f["Header"].attrs["BoxSize"], dtype=np.float64), (3,))
        return PeerSnapshot(time=float(np.ravel(f["Header"].attrs["Time"])[0]),
                            pos=get("Coordinates") - 0.5 * box, vel=get("Velocities"),
                            mass=get("Masses"), u=get("InternalEnergies"), h=get("SmoothingLengths"),
                            rho=get("Densities"), pressure=get("Pressures"),
                            ids=gas["ParticleIDs"][:].astype(np.int64))


def swift_outputs(folder: Path, t_end: float, dt_snap: float
                  ) -> tuple[PeerSnapshot, PeerSnapshot, tuple[np.ndarray, np.ndarray]]:
    """The first and last snapshots (sedov_0000, sedov_{t_end/dt_snap}) and the energies."""
    last = folder / f"sedov_{int(round(t_end / dt_snap)):04d}.hdf5"
    if not last.is_file():
        raise RuntimeError(f"SWIFT wrote no {last}")
    return (read_swift_snapshot(folder / "sedov_0000.hdf5"), read_swift_snapshot(last),
            read_swift_energy(folder / "statistics.txt"))
