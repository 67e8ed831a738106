! sph_interpolate: SPH gradients of an arbitrary field on the particles (the library's
! pysph_iad.lib.gradient; no force term calls it).
!
! For nf field components f_k (a scalar: nf = 1; a vector: nf = 3) the gradient at particle a
! is the difference form of the paper's eqs. 5-7 / 15,
!   (d f_k / d x_i)_a = sum_b (m_b / rho_b) (f_k,b - f_k,a) G_i(a, b),
! with G from sph_gradient's pair operator seen from a with a's own smoothing length:
!   STD:  G = grad_a W_ab(h_a)                   (standard SPH: not exact even for linear f)
!   IAD0: G = c_a (x_b - x_a) W_ab(h_a)          (eq. 6; c_a = tau_a^-1 of sph_iad)
! Since tau_a = sum_b (m_b/rho_b) (x_b - x_a)(x_b - x_a)^T W_ab(h_a) uses the same volumes
! and weights, the IAD0 sum reproduces the gradient of any linear field exactly (to
! round-off) wherever tau_a was inverted (no fall-back); the vector and hybrid forms of c
! (eqs. 17-18) go through the same operator. The f_b - f_a difference makes the gradient of
! a constant field exactly zero for every scheme.
! grad(i, k, a) = d f_k / d x_i: from Python, an (N, nf, 3) C-ordered array, so that the
! 3 x 3 tensor of a vector field gives the divergence (its trace) and the curl.
! Gather-only: each particle sums over its own list (exact symmetric lists, or any superset:
! pairs with r >= 2 h_a carry no weight), so the result does not depend on the thread count.
module sph_interpolate
  !$ use omp_lib
  use sph_kinds, only: dp, SCHEME_STD
  implicit none
  private
  public :: field_gradient

contains

  ! the table look-up and the minimum image, compiled into this module so that they inline
  include 'kernel_lookup.inc'
  include 'min_image.inc'

  ! the pair geometry and gradient operator (sph_gradient), compiled into this module
  include 'gradient.inc'

  subroutine field_gradient(n, ndim, nf, pos, mass, rho, h, f, cij, noff, nnb, nlist, nl, &
                            boxsize, periodic, ntab, tab, scheme, grad)
    integer, intent(in) :: n, ndim, nf, nl, ntab, scheme, periodic(3)
    integer(8), intent(in) :: noff(n + 1)
    integer, intent(in) :: nnb(n), nlist(nl)
    real(dp), intent(in) :: pos(3, n), mass(n), rho(n), h(n), f(nf, n), cij(6, n)
    real(dp), intent(in) :: boxsize(3), tab(4, ntab)
    real(dp), intent(out) :: grad(3, nf, n)
    integer :: a, b, kf
    integer(8) :: k
    real(dp) :: dx(3), r2, r, hainv, hanorm, ga(3), gb(3), vol, dfk, acc(3, nf), ca(6), twoh2
    logical :: std

    std = (scheme == SCHEME_STD)
    !$omp parallel do schedule(dynamic, 64) default(none) &
    !$omp shared(n, ndim, nf, pos, mass, rho, h, f, cij, noff, nnb, nlist, boxsize, periodic, &
    !$omp        ntab, tab, std, grad) &
    !$omp private(a, b, kf, k, dx, r2, r, hainv, hanorm, ga, gb, vol, dfk, acc, ca, twoh2)
    do a = 1, n
      hainv = 1.0_dp/h(a)
      hanorm = hainv**ndim
      twoh2 = 4.0_dp*h(a)*h(a)
      ca = cij(:, a)
      acc = 0.0_dp
      do k = noff(a) + 1, noff(a) + nnb(a)
        b = nlist(k)
        call pair_geometry(pos(:, a), pos(:, b), boxsize, periodic, dx, r2, r)
        if (r2 >= twoh2) cycle
        ! G seen from a with h_a and c_a (gb, the same with h_b, is not needed here)
        call pair_gradients(std, dx, r, hainv, hanorm, ca, hainv, hanorm, ca, ntab, tab, ga, gb)
        vol = mass(b)/rho(b)
        do kf = 1, nf
          dfk = vol*(f(kf, b) - f(kf, a))
          acc(:, kf) = acc(:, kf) + dfk*ga
        end do
      end do
      grad(:, :, a) = acc
    end do
    !$omp end parallel do
  end subroutine field_gradient

end module sph_interpolate
