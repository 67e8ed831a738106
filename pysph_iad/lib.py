"""The compiled kernels as a library: neighbours, density, gradients, forces and gravity on
plain numpy arrays.

Every function takes the caller's arrays and returns new ones, in the caller's particle order:

======================================================  ========================================
``neighbours(pos, h, box=None)``                        CSR lists ``(indptr, indices)``
``density(pos, mass, nb=100, ...)``                     ``(rho, h, omega)``
``gradient(field, pos, mass, rho, h, scheme='iad0')``   ``(N, d)`` or the ``(N, k, d)`` tensor
``divergence(v, ...)``, ``curl(v, ...)``                ``(N,)``; ``(N, 3)`` (3D) or ``(N,)`` (2D)
``hydro_forces(pos, vel, mass, u, ...)``                :class:`HydroForces` (acc, du/dt, P, c_s)
``gravity(pos, mass, h=None, theta=0.5, ...)``          ``(acc, phi)``
======================================================  ========================================

Each is one call on a :class:`Particles` object, which holds what the particles share: the
arrays converted once, the :class:`~pysph_iad.geometry.neighbours.Domain`, the kernel, the tree and
exact neighbour lists (:class:`~pysph_iad.geometry.neighbours.NeighbourSearch`), h, rho and Omega, and,
computed when first asked for, the IAD coefficients of each gradient scheme. Build one
when the same particles are queried many times (several fields, both schemes); the module
functions build a throw-away one per call. Nothing else is kept: no hidden state.

It is the solver's own layer, not a second path to the Fortran: the tree, lists and h/rho
solve are ``NeighbourSearch``'s, the IAD coefficients ``Step.iad``'s, the hydro forces the
``Hydro`` term's pair loop and the EOS's, gravity ``Gravity``'s; only the gradient of an
arbitrary field has a routine of its own (``fortran/hydro/interpolate.f90``), built on the same
pair-gradient operator (``fortran/hydro/gradient.inc``) as the forces.

Conventions:

* ``pos`` is ``(N, 3)`` (3D) or ``(N, 2)`` (2D: the dimension follows from it). Per-particle
  vectors out have the same number of columns ``d``.
* Input arrays of any real dtype and memory order (C, Fortran, float32, int) are converted
  once, to float64 C-ordered copies; results are float64. Wrong shapes, non-real dtypes,
  NaN or inf, non-positive masses or h and mismatched lengths raise ``ValueError`` or
  ``TypeError`` naming the argument.
* Units: any consistent set (the code itself runs in cgs). ``h`` is the smoothing length
  (the kernel support is 2h), ``rho`` mass / length^d, a gradient field units / length;
  gravity takes ``G`` in the same units (default cgs, ``G=1`` for N-body units).
* ``box``: ``None`` (open) or a periodic box on every axis: its side lengths ``(d,)`` (from
  the origin) or its corners ``(lo, hi)`` as a ``(2, d)`` array. Positions are wrapped into
  it; h must stay below a quarter of the side (the minimum image).
* Kernel: ``kernel='sinc'`` with ``index`` (default 5) or ``'m4'`` (the cubic spline);
  ``nb`` the target neighbour number that sets h = eta (m/rho)^(1/d).

Example::

    import numpy as np
    from pysph_iad import lib
    pos = np.random.default_rng(1).random((4000, 3))
    p = lib.Particles(pos, mass=1.0 / 4000, box=[1, 1, 1])   # solves h, rho, Omega
    v = np.sin(2 * np.pi * pos[:, [1, 2, 0]])
    div, curl = p.divergence(v), p.curl(v)                    # IAD0 by default
    acc, phi = lib.gravity(pos, np.full(4000, 1.0 / 4000), G=1.0)
"""
from __future__ import annotations

from pysph_iad.timestepping.arrays import (
                                           SCHEMES,
                                           HydroForces,
                                           Particles,
                                           curl,
                                           density,
                                           divergence,
                                           gradient,
                                           gravity,
                                           hydro_forces,
                                           neighbours,
)

__all__ = ["Particles", "HydroForces", "neighbours", "density", "gradient", "divergence", "curl",
           "hydro_forces", "gravity", "SCHEMES"]
