! sph_gradient: the pair-gradient operator of every scheme, and the pair geometry before it.
!
! The paper's eq. 15 turns an STD expression into IAD0 by replacing the kernel gradients of a
! pair by the integral-approximation ones:
!   STD:  G_a = grad_a W_ab(h_a) = (dW/dr)(r_ab, h_a) r_ab / r_ab,          r_ab = x_a - x_b
!   IAD0: G_a = A_ab(h_a) = c_a (x_b - x_a) W_ab(h_a) = -c_a r_ab W_ab(h_a)  (eq. 6)
! and G_b likewise with h_b and c_b (the gradient seen from a with b's smoothing length;
! G_b seen from a is minus G_a seen from b, which makes the pair sums conservative). c is the
! symmetric (xx, yy, zz, xy, xz, yz) inverse of the IAD0 matrix tau of sph_iad: the tensor
! form (eq. 6), the vector form delta_ij/tau^a (eq. 17) or either per particle (hybrid, eq.
! 18) -- all the same operator here; STD ignores c. W comes from the kernel table
! (W(r,h) = W_tab(r/h)/h^d, dW/dr = dW_tab(r/h)/h^(d+1)); the callers pass 1/h and 1/h^d
! per particle, so that the pair loop has no division or power.
! pair_gradients returns the vectors G_a, G_b (momentum and energy, eqs. 8-9; the softening
! correction of self-gravity, STD form); pair_radial_gradient the scalar
! r_ab . (G_a + G_b)/2 / r_ab^2 that Brookshaw's conduction term needs (eqs. 24-25: STD
! (dW_a/dr + dW_b/dr)/(2 r), IAD0 -(W_a r^T c_a r + W_b r^T c_b r)/(2 r^2), the quadratic
! forms summed in symmetric order). Both keep the arithmetic the physics modules had when
! each wrote the operator out, so the sums are bit for bit the same.
! pair_geometry is the shared preamble: r_ab by the minimum image on periodic axes, r^2, r.
!
! This file is not a module of its own: it is `include`d in the contains part of every module
! with a pair loop (sph_forces, sph_conduction, the gravity modules, sph_interpolate,
! sph_av_switch, sph_density), so that the
! operator is compiled into the loop that calls it and inlined there. gfortran inlines only
! within a source file, and the hot loops cannot afford a call per pair (measured: a separate
! module cost +9% in the force pass, +20% in the conduction pass on a 32^3 lattice). The
! procedures are private to each host, which must use dp (sph_kinds), kernel_lookup
! (sph_kernels) and min_image (sph_tree). meson does not compile this file by itself (fortran/meson.build).

  !> r_ab = x_a - x_b (minimum image on the periodic axes), |r_ab|^2 and |r_ab|.
  pure subroutine pair_geometry(xa, xb, boxsize, periodic, dx, r2, r)
    real(dp), intent(in) :: xa(3), xb(3), boxsize(3)
    integer, intent(in) :: periodic(3)
    real(dp), intent(out) :: dx(3), r2, r
    dx = xa - xb
    call min_image(dx, boxsize, periodic)
    r2 = dx(1)*dx(1) + dx(2)*dx(2) + dx(3)*dx(3)
    r = sqrt(r2)
  end subroutine pair_geometry

  !> G_a and G_b of the pair (a, b) with r_ab = dx, r = |dx|: std = .true. the kernel
  !> gradients grad_a W(r, h_a), grad_a W(r, h_b) (zero for coincident particles, by
  !> symmetry); otherwise the IAD0 forms -c_a dx W(r, h_a), -c_b dx W(r, h_b).
  !> hinv = 1/h, hnorm = 1/h^d of each particle; c unused when std.
  pure subroutine pair_gradients(std, dx, r, hainv, hanorm, ca, hbinv, hbnorm, cb, ntab, tab, ga, gb)
    logical, intent(in) :: std
    real(dp), intent(in) :: dx(3), r, hainv, hanorm, ca(6), hbinv, hbnorm, cb(6)
    integer, intent(in) :: ntab
    real(dp), intent(in) :: tab(4, ntab)
    real(dp), intent(out) :: ga(3), gb(3)
    real(dp) :: wa, dwa, wb, dwb, rinv
    call kernel_lookup(r*hainv, ntab, tab, wa, dwa)
    call kernel_lookup(r*hbinv, ntab, tab, wb, dwb)
    if (std) then
      if (r > 0.0_dp) then
        rinv = 1.0_dp/r
      else
        rinv = 0.0_dp
      end if
      ga = dwa*hanorm*hainv*rinv*dx
      gb = dwb*hbnorm*hbinv*rinv*dx
    else
      wa = wa*hanorm
      wb = wb*hbnorm
      ga(1) = -wa*(ca(1)*dx(1) + ca(4)*dx(2) + ca(5)*dx(3))
      ga(2) = -wa*(ca(4)*dx(1) + ca(2)*dx(2) + ca(6)*dx(3))
      ga(3) = -wa*(ca(5)*dx(1) + ca(6)*dx(2) + ca(3)*dx(3))
      gb(1) = -wb*(cb(1)*dx(1) + cb(4)*dx(2) + cb(5)*dx(3))
      gb(2) = -wb*(cb(4)*dx(1) + cb(2)*dx(2) + cb(6)*dx(3))
      gb(3) = -wb*(cb(5)*dx(1) + cb(6)*dx(2) + cb(3)*dx(3))
    end if
  end subroutine pair_gradients

  !> pair_gradients, also returning the pair's kernel values wan = W(r, h_a), wbn = W(r, h_b)
  !> (the callers that need them too, sph_forces' ell diffusion, save two table lookups
  !> per pair).
  pure subroutine pair_gradients_w(std, dx, r, hainv, hanorm, ca, hbinv, hbnorm, cb, ntab, tab, &
                                   ga, gb, wan, wbn)
    logical, intent(in) :: std
    real(dp), intent(in) :: dx(3), r, hainv, hanorm, ca(6), hbinv, hbnorm, cb(6)
    integer, intent(in) :: ntab
    real(dp), intent(in) :: tab(4, ntab)
    real(dp), intent(out) :: ga(3), gb(3), wan, wbn
    real(dp) :: wa, dwa, wb, dwb, rinv
    call kernel_lookup(r*hainv, ntab, tab, wa, dwa)
    call kernel_lookup(r*hbinv, ntab, tab, wb, dwb)
    wan = wa*hanorm
    wbn = wb*hbnorm
    if (std) then
      if (r > 0.0_dp) then
        rinv = 1.0_dp/r
      else
        rinv = 0.0_dp
      end if
      ga = dwa*hanorm*hainv*rinv*dx
      gb = dwb*hbnorm*hbinv*rinv*dx
    else
      ga(1) = -wan*(ca(1)*dx(1) + ca(4)*dx(2) + ca(5)*dx(3))
      ga(2) = -wan*(ca(4)*dx(1) + ca(2)*dx(2) + ca(6)*dx(3))
      ga(3) = -wan*(ca(5)*dx(1) + ca(6)*dx(2) + ca(3)*dx(3))
      gb(1) = -wbn*(cb(1)*dx(1) + cb(4)*dx(2) + cb(5)*dx(3))
      gb(2) = -wbn*(cb(4)*dx(1) + cb(2)*dx(2) + cb(6)*dx(3))
      gb(3) = -wbn*(cb(5)*dx(1) + cb(6)*dx(2) + cb(3)*dx(3))
    end if
  end subroutine pair_gradients_w

  !> r_ab . (G_a + G_b)/2 / r_ab^2 for r2 = |dx|^2 > 0, r = sqrt(r2), in the scheme of
  !> pair_gradients.
  pure function pair_radial_gradient(std, dx, r2, r, hainv, hanorm, ca, hbinv, hbnorm, cb, ntab, &
                                     tab) result(rdotg)
    logical, intent(in) :: std
    real(dp), intent(in) :: dx(3), r2, r, hainv, hanorm, ca(6), hbinv, hbnorm, cb(6)
    integer, intent(in) :: ntab
    real(dp), intent(in) :: tab(4, ntab)
    real(dp) :: rdotg, wa, dwa, wb, dwb, qa, qb
    call kernel_lookup(r*hainv, ntab, tab, wa, dwa)
    call kernel_lookup(r*hbinv, ntab, tab, wb, dwb)
    if (std) then
      ! r_ab . grad_a W_ab(h) / r_ab^2 = (dW/dr)/r   (eq. 24)
      rdotg = 0.5_dp*(dwa*hanorm*hainv + dwb*hbnorm*hbinv)/r
    else
      ! r_ab . A_ab(h_a) = -W_ab(h_a) r_ab^T c_a r_ab   (eq. 25)
      qa = ca(1)*dx(1)*dx(1) + ca(2)*dx(2)*dx(2) + ca(3)*dx(3)*dx(3) &
           + 2.0_dp*(ca(4)*dx(1)*dx(2) + ca(5)*dx(1)*dx(3) + ca(6)*dx(2)*dx(3))
      qb = cb(1)*dx(1)*dx(1) + cb(2)*dx(2)*dx(2) + cb(3)*dx(3)*dx(3) &
           + 2.0_dp*(cb(4)*dx(1)*dx(2) + cb(5)*dx(1)*dx(3) + cb(6)*dx(2)*dx(3))
      rdotg = -0.5_dp*(wa*hanorm*qa + wb*hbnorm*qb)/r2
    end if
  end function pair_radial_gradient
