! sph_av_switch: the sources of the Cullen & Dehnen (2010) artificial-viscosity switch.
!
! Per particle a, with the run's gradient operator seen from a (sph_gradient: STD grad_a W(h_a)
! or IAD0 c_a (x_b - x_a) W(h_a), linear-exact where tau_a was inverted, as Cullen & Dehnen's
! own estimator), the velocity gradient and the divergence of the acceleration,
!   (dv_k/dx_i)_a = sum_b m_b/rho_b (v_k,b - v_k,a) G_i(a, b),   (div a)_a likewise,
! the rate of compression (Cullen & Dehnen's eq. 10; Phantom's ddivvdt)
!   d(div v)/dt = div a - sum_ij (dv_i/dx_j)(dv_j/dx_i),
! the limiter against shear (the Balsara-like form Phantom uses: 0 in expansion, 1 in pure
! compression, small where the vorticity dominates; a radial blast has no vorticity)
!   xi = max(-div v, 0)^2 / (max(-div v, 0)^2 + |curl v|^2),
! A = xi max(-d(div v)/dt, 0) and the local alpha (their eq. 14 with their h = 2 h)
!   alpha_loc = alpha_max (2h)^2 A / (v_sig^2 + (2h)^2 A),
! v_sig,a = max over a and its list of (c_a + c_b)/2 - min(0, v_ab . r_ab / r_ab) (sph_signal's
! pair signal velocity with Cullen & Dehnen's c_ab and coefficient: signal.inc), and the
! decay rate 1/tau = decay v_sig / h. The caller evolves alpha with them (pysph_iad/physics/terms/hydro.py).
! The acceleration is the total one of the evaluation, so the pass runs after every term.
! Gather-only over each particle's own list (pairs with r >= 2 h_a carry no gradient weight
! but count for v_sig), so the result does not depend on the thread count.
module sph_av_switch
  !$ use omp_lib
  use sph_kinds, only: dp, SCHEME_STD
  implicit none
  private
  public :: av_switch_sources

contains

  ! the table look-up and the minimum image, compiled into this module so that they inline
  include 'kernel_lookup.inc'
  include 'min_image.inc'

  ! the pair geometry and gradient operator (sph_gradient), compiled into this module
  include 'gradient.inc'
  ! the pair signal velocity (sph_signal), compiled into this module
  include 'signal.inc'

  subroutine av_switch_sources(n, ndim, pos, vel, acc, mass, rho, h, cs, cij, noff, nnb, nlist, nl, &
                               boxsize, periodic, ntab, tab, scheme, alpha_max, decay, divv, &
                               ddivvdt, alpha_loc, rate)
    integer, intent(in) :: n, ndim, nl, ntab, scheme, periodic(3)
    integer(8), intent(in) :: noff(n + 1)
    integer, intent(in) :: nnb(n), nlist(nl)
    real(dp), intent(in) :: pos(3, n), vel(3, n), acc(3, n), mass(n), rho(n), h(n), cs(n), cij(6, n)
    real(dp), intent(in) :: boxsize(3), tab(4, ntab), alpha_max, decay
    real(dp), intent(out) :: divv(n), ddivvdt(n), alpha_loc(n), rate(n)
    integer :: a, b, i, j
    integer(8) :: k
    real(dp) :: dx(3), r2, r, hainv, hanorm, ga(3), gb(3), vol, ca(6), twoh2, dv(3), da(3)
    real(dp) :: gv(3, 3), diva, vsig, vr, dvv, comp, curl2, xi, src, h2
    logical :: std

    std = (scheme == SCHEME_STD)
    !$omp parallel do schedule(dynamic, 64) default(none) &
    !$omp shared(n, ndim, pos, vel, acc, mass, rho, h, cs, cij, noff, nnb, nlist, boxsize, periodic, &
    !$omp        ntab, tab, std, alpha_max, decay, divv, ddivvdt, alpha_loc, rate) &
    !$omp private(a, b, i, j, k, dx, r2, r, hainv, hanorm, ga, gb, vol, ca, twoh2, dv, da, gv, diva, &
    !$omp         vsig, vr, dvv, comp, curl2, xi, src, h2)
    do a = 1, n
      hainv = 1.0_dp/h(a)
      hanorm = hainv**ndim
      twoh2 = 4.0_dp*h(a)*h(a)
      ca = cij(:, a)
      gv = 0.0_dp
      diva = 0.0_dp
      vsig = cs(a)
      do k = noff(a) + 1, noff(a) + nnb(a)
        b = nlist(k)
        call pair_geometry(pos(:, a), pos(:, b), boxsize, periodic, dx, r2, r)
        dv = vel(:, b) - vel(:, a)
        ! the signal speed of the pair (r_ab = dx = x_a - x_b, v_ab = -dv): sph_signal's with
        ! Cullen & Dehnen's mean sound speed and coefficient 1
        vr = 0.0_dp
        if (r > 0.0_dp) vr = -(dv(1)*dx(1) + dv(2)*dx(2) + dv(3)*dx(3))/r
        vsig = max(vsig, signal_velocity(0.5_dp*(cs(a) + cs(b)), vr, 1.0_dp))
        if (r2 >= twoh2) cycle
        call pair_gradients(std, dx, r, hainv, hanorm, ca, hainv, hanorm, ca, ntab, tab, ga, gb)
        vol = mass(b)/rho(b)
        da = acc(:, b) - acc(:, a)
        do j = 1, 3
          do i = 1, 3
            gv(i, j) = gv(i, j) + vol*dv(j)*ga(i)      ! gv(i, j) = d v_j / d x_i
          end do
        end do
        diva = diva + vol*(da(1)*ga(1) + da(2)*ga(2) + da(3)*ga(3))
      end do
      divv(a) = gv(1, 1) + gv(2, 2) + gv(3, 3)
      dvv = 0.0_dp
      do j = 1, 3
        do i = 1, 3
          dvv = dvv + gv(i, j)*gv(j, i)
        end do
      end do
      ddivvdt(a) = diva - dvv
      comp = max(-divv(a), 0.0_dp)**2
      curl2 = (gv(2, 3) - gv(3, 2))**2 + (gv(3, 1) - gv(1, 3))**2 + (gv(1, 2) - gv(2, 1))**2
      xi = 0.0_dp
      if (comp > 0.0_dp) xi = comp/(comp + curl2)
      src = xi*max(-ddivvdt(a), 0.0_dp)
      h2 = twoh2*src
      alpha_loc(a) = 0.0_dp
      if (h2 > 0.0_dp) alpha_loc(a) = alpha_max*h2/(vsig*vsig + h2)
      rate(a) = decay*vsig*hainv
    end do
    !$omp end parallel do
  end subroutine av_switch_sources

end module sph_av_switch
