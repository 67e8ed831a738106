"""Our snapshots in the readers people use: swiftsimio and pynbody open a snapshot itself, yt
(its SWIFT frontend) the copy ``python -m pysph_iad export-yt`` makes; each must give the
density, positions, masses and time in cgs that our own reader gives (positions relative to
the box origin, [0, L) in a periodic box)."""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from pysph_iad.core.state import ParticleState
from pysph_iad.io.snapshot import export_for_yt, read_snapshot, write_snapshot


def _need(name: str):
    # the test extra installs all three (pip install -e '.[test]'); skip only where it could not
    return pytest.importorskip(name, reason=f"{name} is not installed (pip install '.[test]')")


@pytest.fixture(scope="module")
def snap(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, ParticleState, np.ndarray]:
    """A periodic 3D box [-0.5, 0.5)^3 with cgs-sized values, the layout of a Sedov run."""
    rng = np.random.default_rng(3)
    n = 300
    pos = rng.uniform(-0.5, 0.5, (n, 3))
    pos[0] = [-0.5, -0.5, -0.5]                 # the lower corner: 0 after the shift
    state = ParticleState(pos=pos, vel=rng.standard_normal((n, 3)), mass=rng.uniform(1, 2, n) * 1e30,
                          u=rng.uniform(1, 2, n) * 1e12, h=np.full(n, 0.1),
                          ids=np.arange(n), time=123.25, step=4, dt=0.5,
                          rho=rng.uniform(1, 3, n) * 1e-3, forces_valid=True)
    path = write_snapshot(tmp_path_factory.mktemp("readers") / "snapshot_0004.hdf5", state, ndim=3,
                          box_lo=[-0.5] * 3, box_hi=[0.5] * 3, periodic=[True] * 3)
    back, meta = read_snapshot(path)
    assert back.pos.tobytes() == state.pos.tobytes()     # shifted on write, exact on read
    return path, back, back.pos - np.array(meta.box_lo)


def _by_id(ids, *arrays):
    order = np.argsort(np.asarray(ids))
    return [np.asarray(a)[order] for a in arrays]


def test_swiftsimio(snap) -> None:
    sw = _need("swiftsimio")
    path, state, rel = snap
    data = sw.load(str(path))
    assert float(data.metadata.time.to("s").value) == state.time
    g = data.gas
    rho, pos, mass = _by_id(g.particle_ids.value, g.densities.to_physical().to("g/cm**3").value,
                            g.coordinates.to_physical().to("cm").value,
                            g.masses.to_physical().to("g").value)
    np.testing.assert_array_equal(rho, state.rho)
    np.testing.assert_allclose(pos, rel, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(mass, state.mass)
    assert pos.min() >= 0 and pos.max() < float(data.metadata.boxsize[0].to("cm").value)


def test_pynbody(snap) -> None:
    pn = _need("pynbody")
    path, state, rel = snap
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)   # no 'No unit information found'
        s = pn.load(str(path))
        gas = s.gas
        rho, pos, mass = _by_id(gas["iord"], gas["rho"].in_units("g cm**-3"),
                                gas["pos"].in_units("cm"), gas["mass"].in_units("g"))
    assert float(s.properties["time"].in_units("s")) == pytest.approx(state.time, rel=1e-12)
    np.testing.assert_allclose(rho, state.rho, rtol=1e-12)
    np.testing.assert_allclose(pos, rel, rtol=0, atol=1e-15)
    np.testing.assert_allclose(mass, state.mass, rtol=1e-12)


def test_yt(snap, tmp_path: Path) -> None:
    yt = _need("yt")
    path, state, rel = snap
    copy = export_for_yt(path, tmp_path / "for_yt.hdf5")
    ds = yt.load(str(copy))
    assert type(ds).__name__ == "SwiftDataset"
    assert float(ds.current_time.to("s")) == state.time
    ad = ds.all_data()
    rho, pos, mass = _by_id(ad["PartType0", "ParticleIDs"].d, ad["PartType0", "density"].to("g/cm**3").d,
                            ad["PartType0", "particle_position"].to("cm").d,
                            ad["PartType0", "mass"].to("g").d)
    assert rho.size == state.n                          # every particle inside yt's domain
    np.testing.assert_allclose(rho, state.rho, rtol=1e-12)
    np.testing.assert_allclose(pos, rel, rtol=0, atol=1e-15)
    np.testing.assert_allclose(mass, state.mass, rtol=1e-12)
    assert (ds.domain_left_edge.to("cm").d <= pos.min(axis=0)).all()
    assert (pos.max(axis=0) < ds.domain_right_edge.to("cm").d).all()


def test_export_yt_command(snap, tmp_path: Path) -> None:
    from pysph_iad.cli.main import main
    path, _, _ = snap
    assert main(["export-yt", str(path), "--output", str(tmp_path / "y.hdf5")]) == 0
    assert read_snapshot(tmp_path / "y.hdf5")[0].n == 300   # still one of ours
