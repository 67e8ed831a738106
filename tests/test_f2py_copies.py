"""No array is copied on the f2py boundary. The extension is built with
-DF2PY_REPORT_ON_ARRAY_COPY=1, so f2py's C code reports every copy of an input array (and every
array it has to create from a non-array object) on stderr; capfd captures that file descriptor.
Positive controls show the detector fires, and intent(inout) outputs of the wrong dtype, order or
type are refused with an exception rather than copied (the result would be silently lost)."""
from __future__ import annotations

import numpy as np
import pytest
from helpers import clustered_state, lattice_state, solver

import pysph_iad.run.driver as driver
from pysph_iad.core.extension import _core
from pysph_iad.geometry.kernels import Kernel
from pysph_iad.scenes.loader import config_from_text
from pysph_iad.timestepping.integrator import kdk_step

SCHEMES = ["std", "iad0", "iad0_vector", "hybrid"]
REPORTS = ("copied an array", "created an array from object")


def copies(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.startswith(REPORTS)]


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("case", ["lattice3d", "lattice2d", "open3d"])
def test_force_evaluation_copies_nothing(capfd, scheme, case) -> None:
    if case == "lattice3d":
        state, s = lattice_state(3, 10, jitter=0.3, seed=3, nb=50, vel_scale=0.3), solver(3, scheme, nb=50)
    elif case == "lattice2d":
        state, s = lattice_state(2, 24, jitter=0.3, seed=4, nb=30, vel_scale=0.3), solver(2, scheme, nb=30)
    else:
        # the count ceiling off: on this core of 1e4 contrast with unit random velocities
        # the particles around the core it lowers (their kernels' edge in the core) heat, then
        # cool, at 1e6 per unit time, and the iad0 step (twice the uncapped one) drives two of
        # them below u = 0 (README "Time to solution against Phantom and SWIFT", the ceiling's
        # limits); this test is about the copies f2py would make, which the ceiling's path shares
        state, s = clustered_state(1000, seed=5), solver(3, scheme, periodic=False, nb=50,
                                                         sph={"nb_ceiling": 0.0})
    capfd.readouterr()
    report = s.compute(state)
    state.dt = report.dt
    new, _ = kdk_step(state, s, 0.5 * report.dt)  # a step: the carried arrays, a second tree
    kdk_step(new, s, 0.5 * report.dt)
    _, err = capfd.readouterr()
    assert not copies(err), f"{scheme}/{case}: f2py copied arrays:\n" + "\n".join(copies(err)[:5])


@pytest.mark.parametrize("scheme", ["std", "iad0"])
def test_viscosity_switch_copies_nothing(capfd, scheme) -> None:
    """The switch's pass and its per-particle alpha in the force and time-step calls."""
    state = lattice_state(3, 10, jitter=0.3, seed=3, nb=50, vel_scale=0.3)
    s = solver(3, scheme, nb=50, viscosity={"switch": "cullen_dehnen", "direction": "radial",
                                            "beta_scaling": True})
    capfd.readouterr()
    report = s.compute(state)
    new, _ = kdk_step(state, s, 0.5 * report.dt)
    kdk_step(new, s, 0.5 * report.dt)
    _, err = capfd.readouterr()
    assert not copies(err), "\n".join(copies(err)[:5])


@pytest.mark.parametrize("individual", [".false.", ".true."])
def test_driver_run_and_restart_copy_nothing(capfd, tmp_path, individual) -> None:
    """The whole path of a run: kernel tables, the Sedov set-up (kernel interpolation), steps,
    snapshots, and a restart from a snapshot (arrays read back from HDF5); with global and
    with block time steps (their partial evaluations and the limiter)."""
    cfg = config_from_text("&run scene='sedov' t_end=0.1 /\n&sph nb=40 /\n"
                           f"&timestep individual={individual} /\n"
                           "&output dt_snap=0.001 plots=.false. /\n&sedov nside=10 /\n")
    capfd.readouterr()
    res = driver.run(cfg, output_dir=tmp_path, quiet=True, max_steps=3)
    driver.run(cfg, output_dir=tmp_path, restart=res.snapshots[1], quiet=True, max_steps=2)
    Kernel.build("m4", 0.0, 2).interpolate(np.linspace(0, 2, 50))
    Kernel.build("sinc", 7.0, 3).closed_form(np.linspace(0, 2, 50))
    _, err = capfd.readouterr()
    assert not copies(err), "\n".join(copies(err)[:5])


# --- the detector works --------------------------------------------------------------------

def test_detector_float32_input(capfd) -> None:
    k = Kernel.build("sinc", 5.0, 3, ntab=2000)
    v = np.linspace(0.0, 2.0, 64, dtype=np.float32)
    w, dw = np.zeros(64), np.zeros(64)
    capfd.readouterr()
    _core.kernel_interp(v, k.table, w, dw)
    _, err = capfd.readouterr()
    assert "copied an array: size=64, elsize=4" in err, err
    assert np.any(w > 0)  # and the call still worked


def test_detector_c_ordered_positions(capfd) -> None:
    """pos is (3, N) Fortran-ordered on the Fortran side; a state whose (N, 3) positions are
    Fortran-ordered hands f2py a C-ordered (3, N) transpose, which it must copy."""
    state, s = lattice_state(3, 8, jitter=0.2), solver(3, "iad0", nb=50)
    # assigning state.pos would normalise it to C order: bypass that on purpose
    state._arrays["pos"] = np.asfortranarray(state.pos)
    capfd.readouterr()
    s.search.sort(state)
    _, err = capfd.readouterr()
    assert f"copied an array: size={3 * state.n}, elsize=8" in err, err


def test_detector_list_input(capfd) -> None:
    rho, u = np.ones(10), np.ones(10)
    pres, cs = np.zeros(10), np.zeros(10)
    ye, temp = np.zeros(10), np.zeros(10)
    capfd.readouterr()
    nbad = _core.eos(1, [5 / 3, 0.0, 0.0, 0.0], rho, u, ye, temp, pres, cs, *NO_TABLE)
    _, err = capfd.readouterr()
    assert "created an array from object" in err, err
    assert nbad == 0 and np.allclose(pres, 2 / 3)


# --- outputs are refused, not copied --------------------------------------------------------

#: an analytic kind's table arguments (1-point dummies it never reads) and clamp counts
NO_TABLE = (np.zeros(1), np.zeros(1), np.zeros(1), np.zeros((1, 1, 1), order="F"),
            np.zeros((1, 1, 1), order="F"), np.zeros((1, 1, 1), order="F"), 0.0,
            np.zeros(3, dtype=np.int32))


def _eos_args():
    return dict(kind=1, params=np.array([5 / 3, 0, 0, 0.0]), rho=np.ones(10), u=np.ones(10),
                ye=np.zeros(10), temp=np.zeros(10), pres=np.zeros(10), cs=np.zeros(10))


@pytest.mark.parametrize("bad", [
    ("pres", np.zeros(10, dtype=np.float32)),        # wrong dtype
    ("cs", np.zeros(10, dtype=np.int64)),            # wrong kind, same size
    ("u", np.ones(20)[::2]),                         # not contiguous
    ("pres", [0.0] * 10),                            # not an array at all
])
def test_inout_wrong_array_is_refused(capfd, bad) -> None:
    name, value = bad
    args = _eos_args()
    args[name] = value
    capfd.readouterr()
    with pytest.raises((ValueError, TypeError), match="intent\\(inout"):
        _core.eos(args["kind"], args["params"], args["rho"], args["u"], args["ye"], args["temp"],
                  args["pres"], args["cs"], *NO_TABLE)
    _, err = capfd.readouterr()
    assert not copies(err), err


@pytest.mark.parametrize("which", ["order_int64", "node_lo_c_order"])
def test_inout_tree_arrays_are_refused(which) -> None:
    state, s = lattice_state(3, 6), solver(3, "std", nb=50)
    s.search._alloc(state.n)
    if which == "order_int64":
        s.search.order = np.zeros(state.n, dtype=np.int64)
    else:
        s.search.node_lo = np.ascontiguousarray(s.search.node_lo)  # (3, maxnode) C-ordered
    with pytest.raises(ValueError, match="intent\\(inout"):
        s.search.sort(state)
