"""The field registry: every per-particle field declared once, and a new one carried through
the state, the tree-order permutation, snapshots and restarts by its one-line declaration."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import lattice_state, solver

from pysph_iad.core.errors import SnapshotError
from pysph_iad.core.fields import BASE_FIELDS, Field, catalogue, declare, field_spec
from pysph_iad.core.state import ParticleState
from pysph_iad.io.snapshot import read_snapshot, write_snapshot
from pysph_iad.timestepping.integrator import kdk_step

# the one line a scene or a term writes to get a particle field (here: which star a particle
# belongs to, as the white-dwarf merger needs)
STAR = declare(Field("star_test", np.int8, (), "evolved", "StarIDTest", doc="star tag (test)"))
COLOUR = declare(Field("colour_test", np.float64, (3,), "derived", "ColourTest", doc="(test)"))


def test_catalogue_is_consistent() -> None:
    fields = catalogue()
    datasets = [f.dataset for f in fields.values() if f.dataset]
    assert len(datasets) == len(set(datasets))
    for name in BASE_FIELDS:
        f = fields[name]
        assert (f.dataset is None) == (f.role == "scratch")
    # the GADGET/SWIFT names the readers know
    assert {field_spec(n).dataset for n in ("pos", "vel", "mass", "ids", "rho", "h", "u")} == {
        "Coordinates", "Velocities", "Masses", "ParticleIDs", "Densities", "SmoothingLengths",
        "InternalEnergies"}
    assert field_spec("rho").aliases == ("Density",)      # the GADGET name, as a hard link
    with pytest.raises(ValueError, match="dataset 'Density'|already"):
        declare(Field("rho_again", np.float64, (), "derived", "Density"))
    with pytest.raises(ValueError, match="already declared"):
        declare(Field("star_test", np.int32, (), "evolved", "StarIDTest"))
    with pytest.raises(ValueError, match="dataset 'Coordinates'"):
        declare(Field("pos_again", np.float64, (3,), "derived", "Coordinates"))
    with pytest.raises(ValueError, match="scratch"):
        Field("bad", np.float64, (), "scratch", "Bad")


def tagged_state() -> ParticleState:
    st = lattice_state(3, 6, jitter=0.3, seed=2, nb=50, vel_scale=0.1)
    return st.replace(star_test=(st.ids % 2).astype(np.int8), colour_test=st.pos * 2.0)


def test_a_declared_field_follows_the_particles() -> None:
    st = tagged_state()
    assert st.has("star_test") and st.star_test.dtype == np.int8
    tag_by_id = dict(zip(st.ids.tolist(), st.star_test.tolist()))
    s = solver(3, nb=50)
    s.compute(st)                        # puts the state in tree order
    assert not np.array_equal(st.ids, np.sort(st.ids))
    assert all(tag_by_id[i] == t for i, t in zip(st.ids.tolist(), st.star_test.tolist()))
    np.testing.assert_array_equal(st.colour_test, st.pos * 2.0)   # permuted with pos, exactly
    new, _ = kdk_step(st, s, 1e-4)        # the step copies every field of the state
    assert new.has("star_test")
    assert all(tag_by_id[i] == t for i, t in zip(new.ids.tolist(), new.star_test.tolist()))
    with pytest.raises(ValueError, match="shape"):
        st.star_test = np.zeros(3)
    with pytest.raises(AttributeError, match="declare it"):
        st.not_a_field = np.zeros(st.n)


def test_a_declared_field_is_in_snapshots_and_restarts(tmp_path: Path) -> None:
    st = tagged_state()
    path = write_snapshot(tmp_path / "s.hdf5", st, ndim=3, box_lo=[-0.5] * 3, box_hi=[0.5] * 3,
                          periodic=[True] * 3)
    back, _ = read_snapshot(path, fields=("star_test",))
    for name in st.field_names:
        if field_spec(name).written:
            np.testing.assert_array_equal(getattr(back, name), getattr(st, name))
            assert getattr(back, name).dtype == getattr(st, name).dtype
    assert not back.has("vel_pred") or np.all(back.vel_pred == 0)   # scratch is never written
    import h5py
    with h5py.File(path, "a") as f:
        del f["PartType0/StarIDTest"]
    # an evolved field is what a restart cannot do without
    with pytest.raises(SnapshotError, match="StarIDTest is missing"):
        read_snapshot(path, fields=("star_test",))
    back, _ = read_snapshot(path)          # a reader that does not ask for it gets the rest
    assert not back.has("star_test")
