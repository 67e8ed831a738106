"""pysph_iad.lib: each function against an independent computation (scipy's cKDTree, direct
O(N^2) sums in numpy with the closed-form kernel, analytic fields), open and periodic boxes,
C-, Fortran-ordered and float32 input, results in the caller's order, and the input errors."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from pysph_iad import lib
from pysph_iad.geometry.kernels import Kernel, eta_from_nb


def jittered(ndim: int, nside: int, jitter: float = 0.4, seed: int = 3) -> np.ndarray:
    """A jittered lattice in the unit box [0, 1)^d, shuffled (so no input order is the tree's)."""
    rng = np.random.default_rng(seed)
    axes = [(np.arange(nside) + 0.5) / nside] * ndim
    pos = np.stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")], axis=1)
    pos += rng.uniform(-jitter, jitter, pos.shape) / nside
    pos = np.mod(pos, 1.0)
    return pos[rng.permutation(len(pos))]


def min_image(dx: np.ndarray, periodic: bool) -> np.ndarray:
    return dx - np.round(dx) if periodic else dx


def reference_gradient(f: np.ndarray, pos: np.ndarray, mass: np.ndarray, rho: np.ndarray,
                       h: np.ndarray, scheme: str, periodic: bool, kernel: Kernel) -> np.ndarray:
    """sum_b V_b (f_b - f_a) G_ab(h_a) in numpy: neighbours from cKDTree, the closed-form kernel,
    tau_a summed and inverted here (IAD0, eqs. 5-7), grad W (std)."""
    n, d = pos.shape
    tree = cKDTree(pos, boxsize=1.0 if periodic else None)
    out = np.zeros((n, d))
    for a in range(n):
        b = np.array([j for j in tree.query_ball_point(pos[a], 2 * h[a]) if j != a])
        dx = min_image(pos[b] - pos[a], periodic)
        r = np.linalg.norm(dx, axis=1)
        w, dw = kernel.closed_form(r / h[a])
        vol = mass[b] / rho[b]
        if scheme == "std":
            g = (dw / h[a] ** (d + 1))[:, None] * (-dx) / r[:, None]
        else:
            tau = np.einsum("b,bi,bj->ij", vol * w / h[a] ** d, dx, dx)
            g = (w / h[a] ** d)[:, None] * (dx @ np.linalg.inv(tau).T)
        out[a] = ((vol * (f[b] - f[a]))[:, None] * g).sum(axis=0)
    return out


# --- neighbours --------------------------------------------------------------------------
@pytest.mark.parametrize("ndim,nside,periodic", [(3, 10, False), (3, 10, True), (2, 30, True)])
def test_neighbours_match_ckdtree(ndim: int, nside: int, periodic: bool) -> None:
    pos = jittered(ndim, nside)
    n = len(pos)
    h = np.random.default_rng(5).uniform(0.8, 1.6, n) / nside
    indptr, idx = lib.neighbours(pos, h, box=[1.0] * ndim if periodic else None)
    tree = cKDTree(pos, boxsize=1.0 if periodic else None)
    cand = tree.query_ball_point(pos, 2 * h.max())
    for a in range(n):
        b = np.array(cand[a])
        r = np.linalg.norm(min_image(pos[b] - pos[a], periodic), axis=1)
        want = np.sort(b[(r < 2 * np.maximum(h[a], h[b])) & (b != a)])
        np.testing.assert_array_equal(idx[indptr[a]:indptr[a + 1]], want)


# --- density -----------------------------------------------------------------------------
@pytest.mark.parametrize("ndim,nside,periodic,kernel", [(3, 10, False, "sinc"), (3, 10, True, "m4"),
                                                       (2, 30, True, "sinc")])
def test_density_matches_a_direct_sum(ndim: int, nside: int, periodic: bool, kernel: str) -> None:
    pos = jittered(ndim, nside)
    n = len(pos)
    mass = np.random.default_rng(2).uniform(0.5, 1.5, n) / n
    nb = 60.0 if ndim == 3 else 30.0
    rho, h, omega = lib.density(pos, mass, nb=nb, kernel=kernel, box=[1.0] * ndim if periodic else None,
                                nb_floor=0.25)
    k = Kernel.build(kernel, 5.0, ndim)
    dx = min_image(pos[:, None, :] - pos[None, :, :], periodic)          # O(N^2)
    v = np.linalg.norm(dx, axis=2) / h[:, None]
    w = k.closed_form(v.ravel())[0].reshape(v.shape)
    rho_direct = (w * mass[None, :]).sum(axis=1) / h ** ndim
    np.testing.assert_allclose(rho, rho_direct, rtol=1e-6)
    # masses vary 3x: a heavy particle among light ones solves h with a few neighbours; the
    # count floor (0.25 nb) raises those few (Omega = 1) and leaves every other h as solved
    floored = omega == 1.0
    assert floored.sum() < 0.02 * n
    np.testing.assert_array_equal((v < 2).sum(axis=1)[floored], np.ceil(0.25 * nb))
    np.testing.assert_allclose(h[~floored], (eta_from_nb(nb, ndim) * (mass / rho) ** (1.0 / ndim))[~floored],
                               rtol=1e-4)
    assert np.all(omega > 0.0) and np.all(np.isfinite(omega))
    rho0, h0, _ = lib.density(pos, mass, nb=nb, kernel=kernel, box=[1.0] * ndim if periodic else None,
                              nb_floor=0.0)
    np.testing.assert_allclose(h0, eta_from_nb(nb, ndim) * (mass / rho0) ** (1.0 / ndim), rtol=1e-4)
    np.testing.assert_array_equal(h0[~floored], h[~floored])


# --- gradients ---------------------------------------------------------------------------
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("scheme", ["iad0", "std"])
def test_gradient_matches_a_numpy_reference(scheme: str, periodic: bool) -> None:
    pos = jittered(3, 8)
    n = len(pos)
    mass = np.full(n, 1.0 / n)
    box = [1.0, 1.0, 1.0] if periodic else None
    p = lib.Particles(pos, mass, box=box, nb=60)
    f = np.sin(2 * np.pi * pos[:, 0]) * np.cos(2 * np.pi * pos[:, 1]) + pos[:, 2] ** 2
    got = p.gradient(f, scheme)
    ok = p.coefficients(scheme)[1] == 0           # the reference inverts tau everywhere
    assert ok.sum() >= n - 2
    want = reference_gradient(f, pos, mass, p.rho, p.h, scheme, periodic, Kernel.build("sinc", 5.0, 3))
    got, want = got[ok], want[ok]
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5 * np.abs(want).max())
    # the module function on the same inputs is the same computation
    np.testing.assert_array_equal(lib.gradient(f, pos, mass, p.rho, p.h, scheme, box=box)[ok], got)


@pytest.mark.parametrize("ndim,nside,periodic", [(3, 12, False), (3, 12, True), (2, 32, False)])
def test_iad0_is_exact_on_linear_fields_and_std_is_not(ndim: int, nside: int, periodic: bool) -> None:
    pos = jittered(ndim, nside, jitter=0.45)
    n = len(pos)
    rng = np.random.default_rng(11)
    mass = rng.uniform(0.5, 1.5, n) / n
    p = lib.Particles(pos, mass, box=[1.0] * ndim if periodic else None, nb=60 if ndim == 3 else 30)
    A = rng.normal(size=(ndim, ndim))
    v = pos @ A.T + 0.3                              # v_k = A_ki x_i: grad tensor A
    # a linear field does not wrap: in the periodic box use particles away from the seam
    use = np.all(np.abs(pos - 0.5) < 0.5 - 2.5 * p.h.max()[None], axis=1) if periodic else np.ones(n, bool)
    fallback = p.coefficients("iad0")[1] == 1     # tau singular: the vector form, not exact
    assert fallback.sum() <= 2
    use &= ~fallback
    g_iad, g_std = p.gradient(v, "iad0")[use], p.gradient(v, "std")[use]
    assert np.abs(g_iad - A).max() < 1e-11 * np.abs(A).max()
    assert np.abs(g_std - A).max() > 1e-2 * np.abs(A).max()
    assert np.abs(p.divergence(v)[use] - np.trace(A)).max() < 1e-11 * np.abs(A).max()
    curl = p.curl(v)[use]
    if ndim == 3:
        want = np.array([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]])
    else:
        want = A[1, 0] - A[0, 1]
    assert np.abs(curl - want).max() < 1e-11 * np.abs(A).max()
    # a constant field has zero gradient in every scheme
    for scheme in lib.SCHEMES:
        assert np.abs(p.gradient(np.full(n, 2.5), scheme)).max() == 0.0


def test_divergence_and_curl_of_a_periodic_field() -> None:
    """v = (sin 2 pi y, sin 2 pi z, sin 2 pi x): div v = 0, curl v = -2 pi (cos 2 pi z,
    cos 2 pi x, cos 2 pi y). Measured rms errors on this 16^3 jittered set (nb 60, 16
    spacings per wavelength) relative to 2 pi: IAD0 div 0.025, curl 0.032; std div 0.13, curl
    0.18 (std's zeroth-order error on an irregular set; max errors 0.13-0.16 vs 0.57-0.81)."""
    pos = jittered(3, 16, jitter=0.4)
    p = lib.Particles(pos, 1.0 / len(pos), box=[1, 1, 1], nb=60)
    tp = 2 * np.pi
    v = np.sin(tp * pos[:, [1, 2, 0]])
    curl_exact = -tp * np.cos(tp * pos[:, [2, 0, 1]])

    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(x ** 2))) / tp

    err = {s: (rms(p.divergence(v, s)), rms(p.curl(v, s) - curl_exact)) for s in ("iad0", "std")}
    assert max(err["iad0"]) < 0.05
    assert min(err["std"]) > 3 * max(err["iad0"])


# --- gravity -----------------------------------------------------------------------------
def test_gravity_matches_direct_summation() -> None:
    rng = np.random.default_rng(4)
    n = 1500
    pos = rng.normal(size=(n, 3)) * np.array([1.0, 0.6, 0.3])
    mass = rng.uniform(0.5, 1.5, n) / n
    eps = 1e-6                                     # pairs beyond 2 eps: Newtonian exactly
    dx = pos[:, None, :] - pos[None, :, :]
    r = np.linalg.norm(dx, axis=2)
    np.fill_diagonal(r, np.inf)
    acc_n = -(mass[None, :, None] * dx / r[:, :, None] ** 3).sum(axis=1)
    phi_n = -(mass[None, :] / r).sum(axis=1)
    acc, phi = lib.gravity(pos, mass, h=eps, G=1.0, method="direct")
    np.testing.assert_allclose(acc, acc_n, rtol=1e-10, atol=1e-12 * np.abs(acc_n).max())
    np.testing.assert_allclose(phi, phi_n, rtol=1e-12)
    for method in ("octree", "kdtree"):
        acc_t, phi_t = lib.gravity(pos, mass, h=eps, G=1.0, theta=0.5, method=method)
        rel = np.linalg.norm(acc_t - acc_n, axis=1) / np.linalg.norm(acc_n, axis=1)
        assert np.sqrt(np.mean(rel ** 2)) < 3e-3, method
        assert np.abs(phi_t / phi_n - 1).max() < 1e-2
    # adaptive softening (the set's h), caller's order throughout
    p = lib.Particles(pos, mass)
    a_tree, _ = p.gravity(G=1.0, method="kdtree")
    a_dir, _ = p.gravity(G=1.0, method="direct")
    a_ref, _ = lib.gravity(pos, mass, h=p.h, G=1.0, method="direct")
    np.testing.assert_allclose(a_dir, a_ref, rtol=1e-10, atol=1e-12 * np.abs(a_ref).max())
    assert np.median(np.linalg.norm(a_tree - a_dir, axis=1) / np.linalg.norm(a_dir, axis=1)) < 3e-3


# --- hydro forces ------------------------------------------------------------------------
@pytest.mark.parametrize("scheme", ["std", "iad0"])
def test_hydro_forces_conserve_momentum_and_energy(scheme: str) -> None:
    pos = jittered(3, 10)
    n = len(pos)
    rng = np.random.default_rng(8)
    mass = rng.uniform(0.5, 1.5, n) / n
    vel, u = rng.normal(size=(n, 3)) * 0.1, 1.0 + rng.random(n)
    f = lib.hydro_forces(pos, vel, mass, u, scheme=scheme, nb=60, box=[1, 1, 1])
    assert f.acc.shape == (n, 3) and f.dudt.shape == (n,)
    scale = np.abs(mass[:, None] * f.acc).sum()
    assert np.abs((mass[:, None] * f.acc).sum(axis=0)).max() < 1e-12 * scale
    de = (mass * (np.einsum("ij,ij->i", vel, f.acc) + f.dudt)).sum()
    assert abs(de) < 1e-12 * np.abs(mass * f.dudt).sum()
    rho, _, _ = lib.density(pos, mass, nb=60, box=[1, 1, 1])
    np.testing.assert_allclose(f.pressure, (5.0 / 3.0 - 1.0) * rho * u, rtol=1e-12)


# --- input layouts and the caller's order ------------------------------------------------
def test_layouts_dtypes_and_order() -> None:
    pos = jittered(3, 8)
    n = len(pos)
    mass = np.full(n, 1.0 / n)
    f = np.cos(2 * np.pi * pos[:, 0]) + pos[:, 1]
    rho, h, _ = lib.density(pos, mass, nb=60)
    base = lib.gradient(f, pos, mass, rho, h)
    np.testing.assert_array_equal(lib.gradient(f, np.asfortranarray(pos), mass, rho, h), base)
    np.testing.assert_array_equal(lib.gradient(f, pos.T.copy().T, mass[::-1][::-1], rho, h), base)
    # float32 input is converted once to float64: the same as converting it yourself
    p32 = pos.astype(np.float32)
    np.testing.assert_array_equal(lib.density(p32, mass, nb=60)[0],
                                  lib.density(p32.astype(np.float64), mass, nb=60)[0])
    assert lib.density(p32, mass.astype(np.float32), nb=60)[0].dtype == np.float64
    np.testing.assert_allclose(lib.density(p32, mass, nb=60)[0], rho, rtol=1e-5)
    # results follow the caller's order: a permuted input gives the permuted output
    perm = np.random.default_rng(0).permutation(n)
    np.testing.assert_allclose(lib.gradient(f[perm], pos[perm], mass[perm], rho[perm], h[perm]),
                               base[perm], rtol=1e-12, atol=1e-12 * np.abs(base).max())
    np.testing.assert_allclose(lib.density(pos[perm], mass, nb=60)[0], rho[perm], rtol=1e-12)


@pytest.mark.parametrize("call,match", [
    (lambda p, m: lib.density(p[:, :1], m), "pos: shape"),
    (lambda p, m: lib.density(p.astype(complex), m), "pos: dtype"),
    (lambda p, m: lib.density(np.where(np.arange(len(p))[:, None] == 3, np.nan, p), m), "pos: 3 NaN"),
    (lambda p, m: lib.density(p, m[:-1]), r"mass: shape \(511,\), expected \(512,\)"),
    (lambda p, m: lib.density(p, -m), r"mass: must be positive; mass\[0\]"),
    (lambda p, m: lib.density(p, m.astype(str)), "mass: dtype"),
    (lambda p, m: lib.neighbours(p, np.zeros(len(p))), "h: must be positive"),
    (lambda p, m: lib.neighbours(p, np.full(len(p), 0.3), box=[1, 1, 1]), "h: max 0.3 exceeds"),
    (lambda p, m: lib.neighbours(p, 0.1 + 0 * m, box=[1, 1]), "box: shape"),
    (lambda p, m: lib.gradient(m[:5], p, m, m, 0.1 + 0 * m), "field: shape"),
    (lambda p, m: lib.gradient(m, p, m, m, 0.1 + 0 * m, scheme="iad"), "scheme: 'iad'"),
    (lambda p, m: lib.curl(m, p, m, m, 0.1 + 0 * m), r"v: shape \(512,\)"),
    (lambda p, m: lib.Particles(p, m, h=0.1 + 0 * m).gradient(m), "rho: the iad0 gradient needs"),
    (lambda p, m: lib.gravity(p, m, h=0.1, method="fmm"), "method: 'fmm'"),
])
def test_errors_name_the_argument(call, match: str) -> None:
    pos = jittered(3, 8)
    with pytest.raises((ValueError, TypeError), match=match):
        call(pos, np.full(len(pos), 1.0 / len(pos)))


def test_package_exports_lib_lazily() -> None:
    import pysph_iad

    assert pysph_iad.lib is lib and pysph_iad.Particles is lib.Particles
