"""The tabulated EOS (stellarcollapse.org format) against the analytic EOS its test table is
built from (ideal ions and electrons plus radiation, known energy shift): interpolation, the
u -> T inversion, c_s (thermodynamic consistency), the edges; and the reader's errors."""
from __future__ import annotations

import h5py
import numpy as np
import pytest

from pysph_iad.core.extension import _core
from pysph_iad.core.kinds import EOS_IDS
from pysph_iad.physics.eos_table import (
    MEV_K,
    EosTableError,
    ideal_radiation,
    ideal_radiation_table,
    read_table,
)

# cgs, a stellar-collapse-like range: radiation dominates at low rho, high T
LOGRHO = np.linspace(2.0, 10.0, 33)       # 0.25 dex
LOGTEMP = np.linspace(-3.0, 1.0, 41)      # 0.1 dex, MeV
YE = np.linspace(0.05, 0.55, 11)
SHIFT = 1.0e15     # erg/g: of the order of the smallest e (a shift >> e makes u -> T ill-conditioned)


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    path = tmp_path_factory.mktemp("eos") / "ideal_rad.h5"
    ideal_radiation_table(path, LOGRHO, LOGTEMP, YE, SHIFT)
    return read_table(path)


def call(table, rho, u, ye, guess=None):
    n = rho.size
    temp = np.zeros(n) if guess is None else guess.copy()
    pres, cs, clamp = np.zeros(n), np.zeros(n), np.zeros(3, dtype=np.int32)
    nbad = int(_core.eos(EOS_IDS["table"], np.zeros(4), rho, u, ye, temp, pres, cs, *table.args(), clamp))
    return pres, temp, cs, nbad, tuple(int(c) for c in clamp)


def interior_states(n=4000, seed=1):
    rng = np.random.default_rng(seed)
    lr = rng.uniform(LOGRHO[0], LOGRHO[-1], n)
    lt = rng.uniform(LOGTEMP[0], LOGTEMP[-1], n)
    ye = rng.uniform(YE[0], YE[-1], n)
    return 10.0**lr, MEV_K * 10.0**lt, ye


def test_layout_is_fortran_nrho_ntemp_nye(table, tmp_path):
    assert table.shape == (33, 41, 11)
    assert table.logpress.flags.f_contiguous and table.logpress.dtype == np.float64
    with h5py.File(table.path) as fh:
        assert fh["logpress"].shape == (11, 41, 33)           # (nye, ntemp, nrho) in C order
        np.testing.assert_array_equal(fh["logpress"][3, 5, 7], table.logpress[7, 5, 3])


def test_nodes_are_exact(table):
    lr, lt, y = np.meshgrid(LOGRHO[::4], LOGTEMP[1:-1:3], YE[::3], indexing="ij")
    rho, t, ye = 10.0**lr.ravel(), MEV_K * 10.0**lt.ravel(), y.ravel()
    p, e, cs2 = ideal_radiation(rho, t, ye)
    pres, temp, cs, nbad, clamp = call(table, rho, e, ye)
    assert nbad == 0 and clamp == (0, 0, 0)
    np.testing.assert_allclose(temp, t, rtol=1e-10)
    np.testing.assert_allclose(pres, p, rtol=1e-10)
    np.testing.assert_allclose(cs, np.sqrt(cs2), rtol=1e-10)


def test_interpolation_and_inversion_error(table):
    """Between the nodes: the errors of trilinear interpolation on 0.25 dex in rho, 0.1 dex
    in T, worst where gas and radiation pressure cross (measured: T 1.1 %, P 0.77 %, c_s
    0.47 % at most over 4000 random states)."""
    rho, t, ye = interior_states()
    p, e, cs2 = ideal_radiation(rho, t, ye)
    pres, temp, cs, nbad, clamp = call(table, rho, e, ye)
    assert nbad == 0 and clamp == (0, 0, 0)
    errs = {k: float(np.max(np.abs(a / b - 1))) for k, a, b in
            (("T", temp, t), ("P", pres, p), ("cs", cs, np.sqrt(cs2)))}
    print("max relative errors", errs)
    assert errs["T"] < 1.5e-2 and errs["P"] < 1.2e-2 and errs["cs"] < 7e-3


def test_guess_does_not_change_the_answer(table):
    """The previous T is only the first guess: good, bad or none, the same root."""
    rho, t, ye = interior_states(500, seed=2)
    _, e, _ = ideal_radiation(rho, t, ye)
    ref = call(table, rho, e, ye)[1]
    for guess in (t, t * 30.0, np.full_like(t, 1e-30), np.full_like(t, 1e30)):
        np.testing.assert_allclose(call(table, rho, e, ye, guess)[1], ref, rtol=1e-11)


def test_sound_speed_is_thermodynamically_consistent(table):
    """cs2 from the table's own P(rho, T) and e(rho, T): (dP/drho)_T + T/rho^2 (dP/dT)^2 /
    (de/dT), by central differences of the analytic nodes, equals the tabulated cs2."""
    lr, lt, y = np.meshgrid(LOGRHO[1:-1:3], LOGTEMP[1:-1:3], YE[::5], indexing="ij")
    rho, t, ye = 10.0**lr, MEV_K * 10.0**lt, y
    h = 1e-4
    p, e, cs2 = ideal_radiation(rho, t, ye)
    dpdr = (ideal_radiation(rho * (1 + h), t, ye)[0] - ideal_radiation(rho * (1 - h), t, ye)[0]) / (2 * h * rho)
    pt = ideal_radiation(rho, t * (1 + h), ye)
    mt = ideal_radiation(rho, t * (1 - h), ye)
    dpdt, dedt = (pt[0] - mt[0]) / (2 * h * t), (pt[1] - mt[1]) / (2 * h * t)
    np.testing.assert_allclose(dpdr + t / rho**2 * dpdt**2 / dedt, cs2, rtol=1e-6)
    # and the table returns it (at the nodes) through the inversion
    cs = call(table, rho.ravel(), e.ravel(), ye.ravel())[2]
    np.testing.assert_allclose(cs**2, cs2.ravel(), rtol=1e-9)


def test_edges_are_clamped_and_counted(table):
    rho_lo, rho_hi = 10.0**(LOGRHO[0] - 1), 10.0**(LOGRHO[-1] + 1)
    t_mid = MEV_K * 0.1
    rho = np.array([rho_lo, rho_hi, 1e6, 1e6, 1e6, 1e6, 1e6])
    ye = np.array([0.3, 0.3, 0.3, 0.3, 0.0, 0.9, 0.3])
    _, e_mid, _ = ideal_radiation(1e6, t_mid, 0.3)
    _, e_max, _ = ideal_radiation(1e6, MEV_K * 10.0**LOGTEMP[-1], 0.3)
    u = np.array([e_mid, e_mid, 0.0, 100 * e_max, e_mid, e_mid, e_max])
    pres, temp, cs, nbad, clamp = call(table, rho, u, ye)
    assert nbad == 0
    assert clamp == (2, 2, 2)      # rho below and above; u = 0 and 100 e_max; Ye 0 and 0.9
    assert np.all(np.isfinite(pres)) and np.all(pres > 0) and np.all(np.isfinite(cs)) and np.all(cs > 0)
    tmin, tmax = MEV_K * 10.0**LOGTEMP[0], MEV_K * 10.0**LOGTEMP[-1]
    np.testing.assert_allclose(temp[[2, 3, 6]], [tmin, tmax, tmax], rtol=1e-12)
    # held at the edge: the edge's values
    p_edge = ideal_radiation(10.0**LOGRHO[-1], temp[1], 0.3)[0]
    np.testing.assert_allclose(pres[1], p_edge, rtol=1e-2)
    np.testing.assert_allclose(pres[4], call(table, rho[4:5], u[4:5], np.array([YE[0]]))[0], rtol=1e-14)


def test_unphysical_states_are_counted_not_nan(table):
    rho = np.array([1e6, -1.0, np.nan, 1e6, 1e6])
    u = np.array([1e17, 1e17, 1e17, -1.0, 1e17])
    ye = np.array([0.3, 0.3, 0.3, 0.3, np.nan])
    pres, temp, cs, nbad, clamp = call(table, rho, u, ye)
    assert nbad == 4 and np.all(np.isfinite(pres)) and pres[0] > 0


# --- the reader -------------------------------------------------------------------------
def broken(tmp_path, edit):
    path = tmp_path / "t.h5"
    ideal_radiation_table(path, LOGRHO[:5], LOGTEMP[:6], YE[:3], SHIFT)
    with h5py.File(path, "a") as fh:
        edit(fh)
    return path


def _replace(name, value):
    def edit(fh):
        del fh[name]
        fh[name] = value
    return edit


@pytest.mark.parametrize("edit, dataset, words", [
    (lambda fh: fh.__delitem__("logenergy"), "logenergy", "is missing"),
    (lambda fh: fh.__delitem__("energy_shift"), "energy_shift", "is missing"),
    (_replace("logpress", np.zeros((3, 5, 6))), "logpress", "has shape (3, 5, 6); expected"),
    (_replace("logrho", np.array([2.0, 2.25, 2.5, 3.5, 4.0])), "logrho", "not uniformly spaced"),
    (_replace("logtemp", np.linspace(0.0, -1.0, 6)), "logtemp", "not strictly increasing"),
    (_replace("pointsye", np.array([4])), "ye", "has 3 values but pointsye = 4"),
    (_replace("cs2", np.full((3, 6, 5), np.nan)), "cs2", "non-finite"),
])
def test_reader_names_file_and_dataset(tmp_path, edit, dataset, words):
    path = broken(tmp_path, edit)
    with pytest.raises(EosTableError) as err:
        read_table(path)
    msg = str(err.value)
    assert str(path) in msg and f"'{dataset}'" in msg and words in msg, msg


def test_reader_missing_or_not_hdf5(tmp_path):
    with pytest.raises(EosTableError, match="no such file"):
        read_table(tmp_path / "none.h5")
    (tmp_path / "x.h5").write_text("not hdf5")
    with pytest.raises(EosTableError, match="not a readable HDF5 file"):
        read_table(tmp_path / "x.h5")
