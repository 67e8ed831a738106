! sph_kernels: smoothing kernels, tabulated for speed.
!
! Harmonic (sinc) kernels W_n(v,h) = B_n/h^d sinc(pi v/2)^n on 0 <= v = r/h <= 2 (Cabezon,
! Garcia-Senz & Relano 2008; the paper's section 2), and the cubic spline M4 (Monaghan &
! Lattanzio 1985) as the baseline other codes use. B_n is found by quadrature in d = 2 or 3.
! W and dW/dv are tabulated once per run on a uniform grid in v and interpolated linearly
! (the paper's recommendation). Tables carry B_n, so W(r,h) = W_tab(v)/h^d and
! dW/dr = dW_tab(v)/h^(d+1). The Python side owns the table and passes it in.
module sph_kernels
  use sph_kinds, only: dp, pi, KERNEL_SINC, KERNEL_M4
  implicit none
  private
  public :: kernel_shape, kernel_norm, kernel_build_table, kernel_lookup, kernel_tau_coef, &
            simpson_weight

contains

  !> Unnormalised shape f(v) and df/dv; zero outside the support v >= 2.
  pure subroutine kernel_shape(kind, nidx, v, f, df)
    integer, intent(in) :: kind
    real(dp), intent(in) :: nidx, v
    real(dp), intent(out) :: f, df
    real(dp) :: x, s, ds
    f = 0.0_dp
    df = 0.0_dp
    if (v >= 2.0_dp) return
    select case (kind)
    case (KERNEL_SINC)
      x = 0.5_dp*pi*v
      if (x < 1.0e-4_dp) then
        ! Taylor series: avoids 0/0 at the centre
        s = 1.0_dp - x*x/6.0_dp
        ds = -0.5_dp*pi*x/3.0_dp
      else
        s = sin(x)/x
        ds = 0.5_dp*pi*(cos(x) - s)/x
      end if
      ! sin(pi) is not exactly zero: keep S >= 0 so a real power never sees a negative base
      s = max(s, 0.0_dp)
      if (s <= 0.0_dp) return
      f = s**nidx
      df = nidx*s**(nidx - 1.0_dp)*ds
    case (KERNEL_M4)
      if (v < 1.0_dp) then
        f = 1.0_dp - 1.5_dp*v*v + 0.75_dp*v**3
        df = -3.0_dp*v + 2.25_dp*v*v
      else
        f = 0.25_dp*(2.0_dp - v)**3
        df = -0.75_dp*(2.0_dp - v)**2
      end if
    end select
  end subroutine kernel_shape

  !> Moment int_0^2 f(v) v^p dv by composite Simpson on a fine grid (f is smooth; M4's kink
  !> at v = 1 falls on a grid node).
  pure function shape_moment(kind, nidx, p) result(s)
    integer, intent(in) :: kind, p
    real(dp), intent(in) :: nidx
    real(dp) :: s, dv, v, f, df
    integer, parameter :: nint = 40000
    integer :: i
    dv = 2.0_dp/nint
    s = 0.0_dp
    do i = 0, nint
      v = i*dv
      call kernel_shape(kind, nidx, v, f, df)
      s = s + simpson_weight(i, nint)*f*v**p
    end do
    s = s*dv/3.0_dp
  end function shape_moment

  !> Composite Simpson weight (1, 4, 2, ..., 4, 1) of node k of 0..m (m even).
  pure function simpson_weight(k, m) result(wgt)
    integer, intent(in) :: k, m
    real(dp) :: wgt
    if (k == 0 .or. k == m) then
      wgt = 1.0_dp
    else if (mod(k, 2) == 1) then
      wgt = 4.0_dp
    else
      wgt = 2.0_dp
    end if
  end function simpson_weight

  !> Normalisation B so that int W d^d r = 1 with W = B/h^d f(r/h).
  pure function kernel_norm(kind, nidx, ndim) result(b)
    integer, intent(in) :: kind, ndim
    real(dp), intent(in) :: nidx
    real(dp) :: b
    if (ndim == 3) then
      b = 1.0_dp/(4.0_dp*pi*shape_moment(kind, nidx, 2))
    else
      b = 1.0_dp/(2.0_dp*pi*shape_moment(kind, nidx, 1))
    end if
  end function kernel_norm

  !> Analytic diagonal of the IAD matrix for a uniform medium, tau^a_ii = tau_coef h^2
  !> with tau_coef = (1/d) int v^2 W d^d v (the paper's eq. 17; 0.2916 for n = 3 in 3D).
  pure function kernel_tau_coef(kind, nidx, ndim) result(c)
    integer, intent(in) :: kind, ndim
    real(dp), intent(in) :: nidx
    real(dp) :: c
    if (ndim == 3) then
      c = kernel_norm(kind, nidx, 3)*4.0_dp*pi*shape_moment(kind, nidx, 4)/3.0_dp
    else
      c = kernel_norm(kind, nidx, 2)*2.0_dp*pi*shape_moment(kind, nidx, 3)/2.0_dp
    end if
  end function kernel_tau_coef

  !> Fill the table on v_i = 2 (i-1)/(ntab-1), i = 1..ntab: tab(1:2, i) = W, dW/dv
  !> (normalised), tab(3:4, i) their increments to i+1, side by side so that one look-up
  !> touches one cache line.
  subroutine kernel_build_table(kind, nidx, ndim, ntab, tab, bnorm)
    integer, intent(in) :: kind, ndim, ntab
    real(dp), intent(in) :: nidx
    real(dp), intent(out) :: tab(4, ntab), bnorm
    integer :: i
    real(dp) :: v, f, df
    bnorm = kernel_norm(kind, nidx, ndim)
    do i = 1, ntab
      v = 2.0_dp*real(i - 1, dp)/real(ntab - 1, dp)
      call kernel_shape(kind, nidx, v, f, df)
      tab(1, i) = bnorm*f
      tab(2, i) = bnorm*df
    end do
    tab(1:2, ntab) = 0.0_dp
    tab(3:4, 1:ntab - 1) = tab(1:2, 2:ntab) - tab(1:2, 1:ntab - 1)
    tab(3:4, ntab) = 0.0_dp
  end subroutine kernel_build_table

  include 'kernel_lookup.inc'

end module sph_kernels
