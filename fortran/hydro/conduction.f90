! sph_conduction: conductive heat transport (the paper's section 4) and its time-step limit.
!
!   du_a/dt += sum_b m_b/(rho_a rho_b) (kappa_a + kappa_b) (T_a - T_b) r_ab . G~_ab / r_ab^2
! with r_ab = x_a - x_b, T = u/c_v and G~_ab = (G_a + G_b)/2 built from the same gradients as
! sph_forces: STD (eq. 24) G_a = grad_a W_ab(h_a), G_b = grad_a W_ab(h_b); IAD0 (eq. 25, by the
! substitution of eq. 15) G_a = A_ab(h_a) = c_a (x_b - x_a) W_ab(h_a), G_b = A'_ab(h_b) =
! c_b (x_b - x_a) W_ab(h_b). This is Brookshaw's (1985) Laplacian in the symmetric form of
! Cleary & Monaghan (1999) and Jubelgas, Springel & Dolag (2004); for uniform kappa it tends to
! (1/rho) div(kappa grad T).
! Sign: r_ab . G~_ab < 0 in both schemes (dW/dr < 0; c is positive definite, sph_iad falls back
! to the vector form where it is not), so with (T_a - T_b) a hotter particle loses heat. The
! paper prints (T_b - T_a), which with r_ab = x_a - x_b would pump heat from cold to hot;
! tests/test_conduction.py settles it: the hot side cools.
! The pair term needs only the scalar r_ab . G~_ab / r_ab^2 (sph_gradient's pair_radial_gradient): STD (dW_a/dr + dW_b/dr)/(2 r),
! IAD0 -(W_a r^T c_a r + W_b r^T c_b r)/(2 r^2), both even in r_ab and symmetric in a <-> b, so
! the term seen from b is exactly minus the one seen from a: sum m u is conserved to round-off.
! Time step (explicit diffusion): dt_a = C_cond rho_a c_v,a h_a^2 / kappa_a, i.e. C_cond h^2 /
! alpha with the diffusivity alpha = kappa/(rho c_v). The integrator's predictor-corrector for u
! is stable for dt lambda_max <= 2 (lambda_max: the largest decay rate of the discrete operator,
! real since the operator is symmetric in the mass inner product). Measured (power iteration,
! sinc n = 5, nb = 25-100, lattices and perturbed lattices, open and periodic boxes), min_a
! (rho c_v h^2/kappa) lambda_max is at most 12.3 (IAD0, nb = 100: open-box corners), 7.5 for
! STD: the limit is C_cond ~ 0.16, and the default C_cond = 0.08 (&conduction courant) keeps a
! factor 2 below it; the time error is then ~1% of the spatial one (thermal wave, halving C).
! kappa and c_v are per particle so that a temperature-dependent conductivity can follow.
module sph_conduction
  !$ use omp_lib
  use sph_kinds, only: dp, SCHEME_STD
  implicit none
  private
  public :: conduction_rates, conduction_dt_limit

contains

  ! the table look-up and the minimum image, compiled into this module so that they inline
  include 'kernel_lookup.inc'
  include 'min_image.inc'

  ! the pair geometry and gradient operator (sph_gradient), compiled into this module
  include 'gradient.inc'

  subroutine conduction_rates(n, ndim, pos, mass, rho, h, u, c_v, kappa, cij, noff, nnb, nlist, nl, &
                              boxsize, periodic, ntab, tab, scheme, dudt)
    integer, intent(in) :: n, ndim, nl, ntab, scheme, periodic(3)
    integer(8), intent(in) :: noff(n + 1)
    integer, intent(in) :: nnb(n)
    integer, intent(in) :: nlist(nl)
    real(dp), intent(in) :: pos(3, n), mass(n), rho(n), h(n), u(n), c_v(n), kappa(n)
    real(dp), intent(in) :: cij(6, n), boxsize(3), tab(4, ntab)
    real(dp), intent(inout) :: dudt(n)
    real(dp), allocatable :: temp(:), hinv(:), hnorm(:)
    integer :: a, b
    integer(8) :: k
    real(dp) :: xa(3), dx(3), r2, r, ca(6), rdotg, dua, ta, ka
    logical :: std

    std = (scheme == SCHEME_STD)
    allocate (temp(n), hinv(n), hnorm(n))
    !$omp parallel default(none) &
    !$omp shared(n, ndim, pos, mass, rho, h, u, c_v, kappa, cij, noff, nnb, nlist, boxsize, periodic, &
    !$omp        ntab, tab, dudt, std, temp, hinv, hnorm) &
    !$omp private(a, b, k, xa, dx, r2, r, ca, rdotg, dua, ta, ka)
    !$omp do schedule(static)
    do a = 1, n
      temp(a) = u(a)/c_v(a)
      hinv(a) = 1.0_dp/h(a)
      hnorm(a) = hinv(a)**ndim
    end do
    !$omp end do
    !$omp do schedule(dynamic, 64)
    do a = 1, n
      xa = pos(:, a)
      ca = cij(:, a)
      ta = temp(a)
      ka = kappa(a)
      dua = 0.0_dp
      do k = noff(a) + 1, noff(a) + nnb(a)
        b = nlist(k)
        call pair_geometry(xa, pos(:, b), boxsize, periodic, dx, r2, r)
        if (r2 <= 0.0_dp) cycle      ! coincident particles exchange no heat (no direction)
        rdotg = pair_radial_gradient(std, dx, r2, r, hinv(a), hnorm(a), ca, hinv(b), hnorm(b), &
                                     cij(:, b), ntab, tab)
        dua = dua + mass(b)/rho(b)*(ka + kappa(b))*(ta - temp(b))*rdotg
      end do
      dudt(a) = dudt(a) + dua/rho(a)
    end do
    !$omp end do
    !$omp end parallel
    deallocate (temp, hinv, hnorm)
  end subroutine conduction_rates

  !> Lowers each particle's step dt_part(a) (from the other criteria, or huge) to the diffusion
  !> limit c_cond rho c_v h^2 / kappa where kappa > 0; dt_min, imin (1-based): the global
  !> minimum after it, limited = 1 when the diffusion limit is what set it.
  subroutine conduction_dt_limit(n, rho, h, c_v, kappa, c_cond, dt_part, dt_min, imin, limited)
    integer, intent(in) :: n
    real(dp), intent(in) :: rho(n), h(n), c_v(n), kappa(n), c_cond
    real(dp), intent(inout) :: dt_part(n)
    real(dp), intent(out) :: dt_min
    integer, intent(out) :: imin, limited
    integer :: a
    real(dp) :: dtd
    !$omp parallel do schedule(static) default(none) shared(n, rho, h, c_v, kappa, c_cond, dt_part) &
    !$omp private(a, dtd)
    do a = 1, n
      if (kappa(a) > 0.0_dp) then
        dtd = c_cond*rho(a)*c_v(a)*h(a)*h(a)/kappa(a)
        dt_part(a) = min(dt_part(a), dtd)
      end if
    end do
    !$omp end parallel do
    imin = minloc(dt_part, dim=1)
    dt_min = dt_part(imin)
    limited = 0
    if (kappa(imin) > 0.0_dp) then
      if (dt_min >= c_cond*rho(imin)*c_v(imin)*h(imin)*h(imin)/kappa(imin)) limited = 1
    end if
  end subroutine conduction_dt_limit

end module sph_conduction
