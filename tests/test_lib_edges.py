"""The library's edges (issue: no crash, no silent garbage): the neighbour numbers the h solve
can solve for (derived in pysph_iad/geometry/kernel_norms.py), the sets it cannot (a lone particle in an
open box, coincident particles), its collapse detected by name where a set gets past the
checks, the other arguments validated, and a seeded fuzz of every ``lib`` function in a child
process that fails on any crash or on non-finite output returned without an error."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from pysph_iad import lib
from pysph_iad.timestepping import arrays  # lib's implementation (its input checks patched out)
from pysph_iad.core.errors import ConfigError, RuntimeFailure
from pysph_iad.geometry.kernel_norms import central_value, nb_min
from pysph_iad.geometry.kernels import Kernel
from pysph_iad.scenes.loader import config_from_text


@pytest.mark.parametrize("ndim", [2, 3])
@pytest.mark.parametrize("kernel, index", [("m4", 5.0), ("sinc", 2.0), ("sinc", 5.0), ("sinc", 10.0),
                                           ("sinc", 12.0)])
def test_the_central_value_is_the_tables(kernel: str, index: float, ndim: int) -> None:
    """W_tab(0) by the pure-Python quadrature (what the namelist check uses) against the
    compiled kernel's closed form: 1e-10 (measured 1e-13)."""
    w0 = Kernel.build(kernel, index, ndim).closed_form(np.zeros(1))[0][0]
    assert central_value(kernel, index, ndim) == pytest.approx(w0, rel=1e-10)


def test_nb_min_is_where_the_solve_collapses(monkeypatch) -> None:
    """sinc index 10, 3D: nb_min = (32 pi/3) W(0) = 54.1. On 2,000 random points in the unit
    box the solve at 1.2 nb_min finds a proper root everywhere (median h 0.06; the smallest
    0.007, a particle with a close neighbour: so near nb_min a close pair holds the relation
    with little else, and the count floor raises such an h where it can); below nb_min the library refuses before the solve, the namelist too, and with the
    check bypassed the solve's own collapse detection names it (it found h ~ 1e-21, rho ~ 1e58
    before: the issue's silent garbage)."""
    low = nb_min("sinc", 10.0, 3)
    assert low == pytest.approx(54.14, abs=0.01)
    pos = np.random.default_rng(3).random((2000, 3))
    rho, h, omega = lib.density(pos, np.full(2000, 1 / 2000), nb=1.2 * low, index=10.0, box=[1, 1, 1])
    assert np.all(np.isfinite(rho)) and h.min() > 1e-3 and 0.03 < np.median(h) < 0.1
    with pytest.raises(ValueError, match="nb: 40 is at or below 54.14"):
        lib.density(pos, np.ones(2000), nb=40, index=10.0, box=[1, 1, 1])
    with pytest.raises(ConfigError, match="&sph nb: 40 is at or below"):
        config_from_text("&run scene='sedov', t_end=0.1 /\n&sph kernel_index = 10, nb = 40 /")
    monkeypatch.setattr(arrays, "_solvable", lambda *a, **k: None)
    with pytest.raises(RuntimeFailure, match="collapsed to h -> 0 for 2000 particle"):
        lib.density(pos, np.ones(2000), nb=40, index=10.0, box=[1, 1, 1])


def test_coincident_particles_are_refused_or_named(monkeypatch) -> None:
    """Eight particles at one point of a normal set (sinc 5, nb 100: nb/nb_min = 4.8, so five
    coincident ones hold the relation alone): refused before the solve, naming the position;
    past the check, the solve names the collapse. Two coincident ones have a proper root."""
    rng = np.random.default_rng(4)
    pos = rng.random((3000, 3))
    pos[:8] = 0.5
    with pytest.raises(ValueError, match=r"pos: 8 particles coincide at \[0.5, 0.5, 0.5\]"):
        lib.density(pos, np.ones(3000), box=[1, 1, 1])
    two = pos.copy()
    two[2:8] = rng.random((6, 3))
    rho, h, _ = lib.density(two, np.ones(3000), box=[1, 1, 1])
    assert np.all(np.isfinite(rho)) and h.min() > 1e-3
    monkeypatch.setattr(arrays, "_solvable", lambda *a, **k: None)
    with pytest.raises(RuntimeFailure, match="collapsed to h -> 0 for 8 particle"):
        lib.density(pos, np.ones(3000), box=[1, 1, 1])


@pytest.mark.parametrize("call, match", [
    (lambda: lib.density(np.array([[0.5, 0.5, 0.5]]), np.ones(1)), "pos: 1 particle"),
    (lambda: lib.Particles(np.array([[0.5, 0.5, 0.5]]), np.ones(1)), "pos: 1 particle"),
    (lambda: lib.gravity(np.array([[0.5, 0.5, 0.5]]), np.ones(1)), "pos: 1 particle"),
    (lambda: lib.hydro_forces(np.array([[0.5, 0.5, 0.5]]), np.zeros((1, 3)), np.ones(1), np.ones(1)),
     "pos: 1 particle"),
    (lambda: lib.density(np.full((50, 3), 0.5), np.ones(50)), "pos: 50 particles coincide"),
    (lambda: lib.gravity(np.full((2, 3), 0.5), np.ones(2)), "pos: 2 particle"),
    (lambda: lib.density(np.random.default_rng(1).random((200, 3)), np.ones(200), index=0), "index: 0"),
    (lambda: lib.density(np.random.default_rng(1).random((200, 3)), np.ones(200), index=-3), "index: -3"),
    (lambda: lib.density(np.random.default_rng(1).random((200, 3)), np.ones(200), index=100), "index: 100"),
    (lambda: lib.gravity(np.random.default_rng(1).random((20, 3)), np.ones(20), h=0.1, G=np.nan), "G: "),
    (lambda: lib.gravity(np.random.default_rng(1).random((20, 3)), np.ones(20), h=0.1, theta=np.inf),
     "theta: "),
    (lambda: lib.density(np.random.default_rng(1).random((200, 3)), np.ones(200), nb=np.nan), "nb: "),
])
def test_the_issues_inputs_are_refused_by_name(call, match: str) -> None:
    """The calls the issue found crashing or returning garbage (N = 1 and coincident points in
    an open box, kernel index 0 / -3 / 100, G = NaN): a ValueError naming the argument."""
    with pytest.raises(ValueError, match=match):
        call()


FUZZ = textwrap.dedent("""
    import sys
    import numpy as np
    from pysph_iad import lib
    from pysph_iad.core.errors import PysphError
    rng = np.random.default_rng(int(sys.argv[1]))
    DTYPES = (np.float64, np.float32, np.int64, np.int32, np.complex128, np.bool_, object)

    def array(shape):
        kind = rng.integers(0, 40)
        a = rng.random(shape)
        if kind == 0:
            a = np.full(shape, 0.5)                      # every point at one place
        elif kind == 1 and a.size:
            a.flat[rng.integers(0, a.size)] = rng.choice([np.nan, np.inf, -np.inf])
        elif kind == 2:
            a = -a
        elif kind == 3:
            a = np.zeros(shape)
        d = DTYPES[rng.integers(0, len(DTYPES))] if rng.random() < 0.1 else np.float64
        try:
            return a.astype(d)
        except (TypeError, ValueError):
            return a

    def case():
        n = int(rng.choice([0, 1, 2, 3, 5, 8, 30, 120, 300, 300, 300]))
        d = int(rng.choice([2, 3, 3, 3, 2, 4, 1]))
        pos = array((n, d)) if rng.random() < 0.95 else array((n,))
        mass = (array((n,)) if rng.random() < 0.3 else np.abs(array((n,))) + 0.1) \
            if rng.random() < 0.8 else rng.random()
        box = [None, None, [1.0] * max(d, 1), [0.0] * max(d, 1), [[0.0] * d, [1.0] * d]][rng.integers(0, 5)]
        kw = dict(nb=float(rng.choice([30, 60, 100, 30, 60, 100, 5, 0, -1, np.nan])),
                  index=float(rng.choice([2, 5, 5, 5, 10, 12, 0, -3, 100])),
                  kernel=str(rng.choice(["sinc", "sinc", "m4", "m4", "bad"])))
        h = np.abs(array((n,))) + 0.01
        which = rng.integers(0, 7)
        if which == 0:
            return "density", lambda: lib.density(pos, mass, box=box, **kw)
        if which == 1:
            return "neighbours", lambda: lib.neighbours(pos, h, box=box)
        if which == 2:
            return "gradient", lambda: lib.gradient(array((n,)), pos, mass, np.abs(array((n,))) + 0.1,
                                                    h, box=box, kernel=kw["kernel"], index=kw["index"])
        if which == 3:
            return "hydro_forces", lambda: lib.hydro_forces(pos, array((n, d)), mass, np.abs(array((n,))),
                                                            box=box, **kw)
        if which == 4:
            return "gravity", lambda: lib.gravity(pos, mass, h=None if rng.random() < 0.5 else h,
                                                  G=float(rng.choice([1.0, np.nan, -1.0])),
                                                  theta=float(rng.choice([0.5, 0.0, np.nan])), **kw)
        if which == 5:
            return "divergence", lambda: lib.divergence(array((n, d)), pos, mass,
                                                        np.abs(array((n,))) + 0.1, h, box=box)
        return "Particles", lambda: lib.Particles(pos, mass, box=box, **kw).curl(array((n, d)))

    def finite(out):
        if isinstance(out, tuple):
            return all(finite(o) for o in out)
        if isinstance(out, lib.HydroForces):
            return all(finite(getattr(out, f)) for f in ("acc", "dudt", "pressure", "cs"))
        a = np.asarray(out)
        return a.dtype.kind in "iu" or bool(np.all(np.isfinite(a)))

    counts = {"refused": 0, "answered": 0}
    for i in range(int(sys.argv[2])):
        name, call = case()
        print(i, name, flush=True)       # a crash leaves the case's number last
        try:
            out = call()
        except (ValueError, TypeError, PysphError):
            counts["refused"] += 1
            continue
        if not finite(out):
            print(f"NONFINITE case {i}: {name}", flush=True)
            sys.exit(3)
        counts["answered"] += 1
    print("counts", counts["refused"], counts["answered"])
""")


def test_fuzz_every_lib_function() -> None:
    """400 seeded random calls of the ``lib`` functions (shapes, dtypes, NaN and inf, N from 0
    to 300, all points at one place, negative or zero masses, open, periodic and degenerate
    boxes, kernel index and nb in and out of range) in a child process: each either raises
    ValueError, TypeError or one of ours, or returns finite arrays; no signal, no non-finite
    answer. The seed is fixed, so a failure names its case and can be replayed."""
    p = subprocess.run([sys.executable, "-c", FUZZ, "12345", "400"], capture_output=True,
                       text=True, timeout=600)
    last = p.stdout.strip().splitlines()[-1] if p.stdout.strip() else ""
    assert p.returncode == 0, f"exit {p.returncode} after case {last!r}: {p.stderr[-2000:]}"
    refused, answered = map(int, last.split()[1:])
    assert refused + answered == 400 and answered >= 40, last
