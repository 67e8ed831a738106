"""Snapshots: bit-exact round trip, GADGET/SWIFT layout, atomic writes, clear read errors."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest

import pysph_iad
from pysph_iad.core.errors import SnapshotError
from pysph_iad.core.state import RESTART_FIELDS, ParticleState
from pysph_iad.io.snapshot import latest_snapshot, read_snapshot, snapshot_name, write_snapshot

ALL_FIELDS = (*RESTART_FIELDS, "pressure", "cs", "nneigh", "iad_fallback")
# Values a careless float conversion (float32, text, shifting by the box origin) would alter.
SPECIAL = np.array([np.nan, -0.0, np.inf, -np.inf, 5e-324, np.nextafter(1.0, 2.0)])


def make_state(n: int, ndim: int, seed: int) -> ParticleState:
    rng = np.random.default_rng(seed)

    def vec() -> np.ndarray:
        v = rng.standard_normal((n, 3))
        if ndim == 2:
            v[:, 2] = 0.0
        return v

    def scal() -> np.ndarray:
        return rng.random(n) * 10.0 ** rng.integers(-30, 30, n)

    dudt = rng.standard_normal(n)
    dudt[: len(SPECIAL)] = SPECIAL[:n]
    return ParticleState(
        pos=vec() + 0.1, vel=vec(), mass=scal(), u=scal(), h=scal(),
        ids=rng.integers(0, 2**62, n),
        time=float(rng.random()), step=int(rng.integers(0, 10**6)), dt=float(rng.random() * 1e-3),
        acc=vec(), dudt=dudt, rho=scal(), omega=1.0 + 0.1 * rng.standard_normal(n),
        pressure=scal(), cs=scal(), nneigh=rng.integers(0, 100, n).astype(np.int32),
        iad_fallback=rng.integers(0, 2, n).astype(np.int32), forces_valid=True)


def write(path: Path, state: ParticleState, ndim: int = 3) -> Path:
    return write_snapshot(path, state, ndim=ndim, box_lo=[-0.5, -0.1, 0.0][:ndim],
                          box_hi=[0.5, 0.3, 1.0][:ndim], periodic=[True, False, True][:ndim],
                          namelist_text="&run\n tend = 1.0\n/\n",
                          parameters={"run:tend": "1.0"}, meta={"seed": 7, "note": "x"})


def assert_same_bits(a: np.ndarray, b: np.ndarray, name: str) -> None:
    assert a.dtype == b.dtype and a.shape == b.shape, name
    assert a.flags.c_contiguous, name
    assert a.tobytes() == b.tobytes(), f"{name} differs in its bits"


@pytest.mark.parametrize("ndim", [2, 3])
def test_round_trip_is_bit_exact(tmp_path: Path, ndim: int) -> None:
    state = make_state(257, ndim, seed=ndim)
    path = write(snapshot_name(tmp_path, "snapshot", 3), state, ndim)
    back, meta = read_snapshot(path)
    for name in ALL_FIELDS:
        assert_same_bits(getattr(back, name), getattr(state, name), name)
    assert back.ids.dtype == np.int64
    assert (back.time, back.step, back.dt, back.forces_valid) == \
        (state.time, state.step, state.dt, True)
    assert meta.ndim == ndim and meta.step == state.step and meta.dt == state.dt
    assert meta.box_lo == (-0.5, -0.1, 0.0)          # 2D: z padded with 0
    # -0.1 + (0.3 - -0.1) == 0.30000000000000004: box_hi must be stored, not rebuilt from BoxSize
    assert meta.box_hi == ((0.5, 0.3, 0.0) if ndim == 2 else (0.5, 0.3, 1.0))
    assert meta.periodic == ((True, False, False) if ndim == 2 else (True, False, True))
    assert meta.namelist_text == "&run\n tend = 1.0\n/\n"
    assert meta.meta == {"seed": 7, "note": "x"} and isinstance(meta.meta["seed"], int)
    assert meta.parameters == {"run:tend": "1.0"}


def test_meta_types_and_long_namelist(tmp_path: Path) -> None:
    state = make_state(5, 3, seed=1)
    text = "! comment\n" * 20000          # > 64 KiB: beyond HDF5's compact attribute limit
    meta = {"flag": True, "count": 3, "cfl": 0.3, "name": "sod"}
    path = write_snapshot(tmp_path / "s_0000.hdf5", state, ndim=3, box_lo=[0, 0, 0],
                          box_hi=[1, 1, 1], periodic=[0, 0, 0], namelist_text=text, meta=meta)
    _, back = read_snapshot(path)
    assert back.namelist_text == text
    assert back.meta == meta
    assert [type(back.meta[k]) for k in meta] == [bool, int, float, str]
    with pytest.raises(ValueError, match="reserved"):
        write_snapshot(tmp_path / "t.hdf5", state, ndim=3, box_lo=[0] * 3, box_hi=[1] * 3,
                       periodic=[0] * 3, meta={"Step": 1})
    with pytest.raises(TypeError):
        write_snapshot(tmp_path / "t.hdf5", state, ndim=3, box_lo=[0] * 3, box_hi=[1] * 3,
                       periodic=[0] * 3, meta={"bad": [1, 2]})
    assert not (tmp_path / "t.hdf5").exists()


def test_file_has_gadget_swift_layout(tmp_path: Path) -> None:
    n = 40
    state = make_state(n, 2, seed=5)
    path = write(tmp_path / "snapshot_0001.hdf5", state, ndim=2)
    with h5py.File(path, "r") as f:
        hdr = f["Header"].attrs
        assert list(hdr["NumPart_ThisFile"]) == [n, 0, 0, 0, 0, 0]
        assert list(hdr["NumPart_Total"]) == [n, 0, 0, 0, 0, 0]
        assert list(hdr["NumPart_Total_HighWord"]) == [0] * 6
        assert list(hdr["MassTable"]) == [0.0] * 6
        # SWIFT's layout: 1-element arrays, as swiftsimio reads them
        assert list(hdr["Time"]) == [state.time] and list(hdr["Redshift"]) == [0.0]
        # 2D: x periodic, y open (widened to hold every particle), z of x's size
        lo, hi = np.array([-0.5, -0.1, 0.0]), np.array([0.5, 0.3, 0.0])
        origin = np.array([-0.5, min(-0.1, state.pos[:, 1].min()), 0.0])
        np.testing.assert_array_equal(hdr["BoxOrigin"], origin)
        np.testing.assert_array_equal(hdr["BoxLow"], lo)
        np.testing.assert_array_equal(hdr["BoxHigh"], hi)
        size = hdr["BoxSize"]
        assert size.shape == (3,) and size[2] == size[:2].max()
        assert list(hdr["Periodic"]) == [1, 0, 0]
        assert list(hdr["NumFilesPerSnapshot"]) == [1] and list(hdr["Dimension"]) == [2]
        assert list(hdr["Flag_Entropy_ICs"]) == [0]
        assert hdr["Code"] == b"SWIFT" and hdr["Producer"] == b"pysph_iad"
        assert hdr["CodeVersion"] == pysph_iad.__version__.encode()
        for grp in ("Units", "InternalCodeUnits"):
            for key in ("length", "mass", "time", "current", "temperature"):
                (name,) = [k for k in f[grp].attrs if k.startswith(f"Unit {key} in cgs")]
                assert list(f[grp].attrs[name]) == [1.0]
        assert list(f["Policy"].attrs["cosmological integration"]) == [0]
        assert list(f["Cosmology"].attrs["Cosmological run"]) == [0]
        gas = f["PartType0"]
        for name, shape in (("Coordinates", (n, 3)), ("Velocities", (n, 3)),
                            ("Accelerations", (n, 3)), ("Masses", (n,)), ("Densities", (n,)),
                            ("InternalEnergies", (n,)), ("SmoothingLengths", (n,)),
                            ("Pressures", (n,)), ("InternalEnergyRate", (n,)), ("Omega", (n,)),
                            ("CodeCoordinates", (n, 3))):
            assert gas[name].shape == shape and gas[name].dtype == np.float64, name
        # the GADGET names: hard links to the same datasets
        for swift, gadget in (("Densities", "Density"), ("InternalEnergies", "InternalEnergy"),
                              ("SmoothingLengths", "SmoothingLength"), ("Pressures", "Pressure")):
            assert gas[swift].id == gas[gadget].id
        # SWIFT's per-dataset units: density is U_M U_L^-3
        d = gas["Densities"].attrs
        assert [d[f"{u} exponent"][0] for u in ("U_L", "U_M", "U_t")] == [-3.0, 1.0, 0.0]
        assert gas["ParticleIDs"].dtype == np.uint64
        np.testing.assert_array_equal(gas["ParticleIDs"][()], state.ids)
        assert gas["NeighbourNumber"].shape == (n,) and gas["IADFallback"].shape == (n,)
        # Coordinates are relative to BoxOrigin, inside [0, BoxSize); CodeCoordinates exact
        assert gas["CodeCoordinates"][()].tobytes() == state.pos.tobytes()
        rel = gas["Coordinates"][()]
        np.testing.assert_allclose(rel[:, 1], state.pos[:, 1] - origin[1], rtol=0, atol=1e-15)
        np.testing.assert_allclose(rel[:, 0], np.mod(state.pos[:, 0] + 0.5, 1.0), atol=1e-15)
        assert (rel >= 0).all() and (rel[:, :2] < size[:2]).all()
        assert f["Parameters"].attrs["run:tend"] == "1.0"
        rst = f["Restart"].attrs
        assert rst["Step"] == state.step and rst["Time"] == state.time and rst["Dt"] == state.dt
        assert bool(rst["ForcesValid"]) is True and "tend" in rst["NamelistText"]


def test_failed_write_keeps_previous_snapshot(tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    old, new = make_state(30, 3, seed=10), make_state(30, 3, seed=11)
    path = write(tmp_path / "snapshot_0002.hdf5", old)
    real = h5py.Group.create_dataset
    calls = []

    def failing(self: h5py.Group, *args: object, **kwargs: object) -> object:
        calls.append(args)
        if len(calls) == 3:
            raise OSError("disk full (simulated)")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(h5py.Group, "create_dataset", failing)
    with pytest.raises(OSError, match="simulated"):
        write(path, new)
    assert len(calls) == 3
    monkeypatch.undo()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["snapshot_0002.hdf5"]
    back, _ = read_snapshot(path)
    for name in ALL_FIELDS:
        assert_same_bits(getattr(back, name), getattr(old, name), name)
    # A first write that fails leaves nothing at all.
    monkeypatch.setattr(h5py.Group, "create_dataset", failing)
    calls.clear()
    with pytest.raises(OSError):
        write(tmp_path / "snapshot_0003.hdf5", new)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["snapshot_0002.hdf5"]


def test_killed_writer_keeps_previous_snapshot(tmp_path: Path) -> None:
    """A hard crash (no exception handling runs) mid-write: the old file stays intact and the
    leftover temporary is ignored by latest_snapshot."""
    old = make_state(20, 3, seed=20)
    path = write(tmp_path / "snapshot_0004.hdf5", old)
    script = textwrap.dedent(f"""
        import os, h5py, numpy as np
        from pysph_iad.core.state import ParticleState
        from pysph_iad.io.snapshot import write_snapshot
        real, calls = h5py.Group.create_dataset, []
        def dying(self, *a, **k):
            calls.append(1)
            if len(calls) == 3:
                os._exit(3)
            return real(self, *a, **k)
        h5py.Group.create_dataset = dying
        n = 20
        s = ParticleState(pos=np.ones((n, 3)), vel=np.ones((n, 3)), mass=np.ones(n),
                          u=np.ones(n), h=np.ones(n), ids=np.arange(n))
        write_snapshot({str(path)!r}, s, ndim=3, box_lo=[0] * 3, box_hi=[1] * 3, periodic=[1] * 3)
    """)
    root = str(Path(pysph_iad.__file__).resolve().parent.parent)
    env = {**os.environ, "PYTHONPATH": root}
    proc = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True)
    assert proc.returncode == 3, proc.stderr.decode()
    leftovers = [p.name for p in tmp_path.iterdir() if p.name != path.name]
    assert len(leftovers) == 1 and leftovers[0].startswith(".snapshot_0004.hdf5.tmp-")
    assert latest_snapshot(tmp_path) == path
    back, _ = read_snapshot(path)
    assert_same_bits(back.pos, old.pos, "pos")


def test_snapshot_name_and_latest(tmp_path: Path) -> None:
    assert snapshot_name(tmp_path, "snapshot", 7) == tmp_path / "snapshot_0007.hdf5"
    assert snapshot_name("out", "run", 12345) == Path("out/run_12345.hdf5")
    assert latest_snapshot(tmp_path) is None
    assert latest_snapshot(tmp_path / "nonexistent") is None
    for name in ("snapshot_0002.hdf5", "snapshot_0010.hdf5", "snapshot_0009.hdf5",
                 ".snapshot_0099.hdf5.tmp-1234", "snapshot_0050.hdf5.tmp-1", "other_0500.hdf5",
                 "snapshot_0077.txt", "snapshot_x.hdf5"):
        (tmp_path / name).write_bytes(b"")
    (tmp_path / "snapshot_0999.hdf5").mkdir()      # a directory is not a snapshot
    assert latest_snapshot(tmp_path) == tmp_path / "snapshot_0010.hdf5"
    assert latest_snapshot(tmp_path, "other") == tmp_path / "other_0500.hdf5"
    assert latest_snapshot(tmp_path, "snap") is None  # prefix is matched whole


def test_read_missing_file(tmp_path: Path) -> None:
    with pytest.raises(SnapshotError, match="nope_0001.hdf5.*does not exist"):
        read_snapshot(tmp_path / "nope_0001.hdf5")


@pytest.mark.parametrize("content", [b"", b"this is not HDF5\n" * 100])
def test_read_garbage_file(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "garbage_0000.hdf5"
    path.write_bytes(content)
    with pytest.raises(SnapshotError, match="garbage_0000.hdf5.*not an HDF5 file"):
        read_snapshot(path)


@pytest.mark.parametrize("keep", [0.1, 0.5, 0.9, 0.999])
def test_read_truncated_file(tmp_path: Path, keep: float) -> None:
    path = write(tmp_path / "cut_0000.hdf5", make_state(500, 3, seed=3))
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(SnapshotError, match="cut_0000.hdf5"):
        read_snapshot(path)


@pytest.mark.parametrize("dataset", ["Densities", "Omega", "ParticleIDs", "InternalEnergyRate"])
def test_read_missing_dataset(tmp_path: Path, dataset: str) -> None:
    path = write(tmp_path / "hole_0000.hdf5", make_state(10, 3, seed=4))
    with h5py.File(path, "r+") as f:
        del f["PartType0"][dataset]
        if dataset == "Densities":
            del f["PartType0"]["Density"]     # its GADGET alias, which the reader accepts
    with pytest.raises(SnapshotError, match=f"hole_0000.hdf5.*PartType0/{dataset}.*missing"):
        read_snapshot(path)


def test_read_missing_restart_attribute(tmp_path: Path) -> None:
    path = write(tmp_path / "attr_0000.hdf5", make_state(10, 3, seed=4))
    with h5py.File(path, "r+") as f:
        del f["Restart"].attrs["Dt"]
    with pytest.raises(SnapshotError, match="attr_0000.hdf5.*Restart/Dt.*missing"):
        read_snapshot(path)


def test_optional_fields_may_be_absent(tmp_path: Path) -> None:
    path = write(tmp_path / "opt_0000.hdf5", make_state(10, 3, seed=6))
    with h5py.File(path, "r+") as f:
        for name in ("NeighbourNumber", "IADFallback", "SoundSpeeds", "SoundSpeed"):
            del f["PartType0"][name]
    back, _ = read_snapshot(path)
    assert back.nneigh.shape == (10,) and not back.nneigh.any()
