! sph_eos: equations of state behind one interface.
!
! eos_update(kind, params, rho, u) -> P, c_s for every particle. kind EOS_IDEAL (sph_kinds)
! is the ideal gas P = (gamma - 1) rho u (params(1) = gamma); EOS_POLYTROPE P = K rho^gamma
! (params(1) = gamma, params(2) = K), whose u follows P/((gamma-1) rho). Later issues add a
! tabulated nuclear EOS (Lattimer-Swesty style) as another kind with its table passed in.
! Returns the number of particles whose state is unphysical (rho <= 0, u < 0 or NaN), so the
! driver can stop with a clear message instead of carrying NaN forward.
module sph_eos
  use sph_kinds, only: dp, EOS_POLYTROPE
  implicit none
  private
  public :: eos_update

contains

  subroutine eos_update(kind, params, n, rho, u, pres, cs, nbad)
    integer, intent(in) :: kind, n
    real(dp), intent(in) :: params(4), rho(n)
    real(dp), intent(inout) :: u(n)
    real(dp), intent(out) :: pres(n), cs(n)
    integer, intent(out) :: nbad
    integer :: a
    real(dp) :: gam
    gam = params(1)
    nbad = 0
    !$omp parallel do schedule(static) default(none) shared(kind, params, n, rho, u, pres, cs, gam) &
    !$omp private(a) reduction(+:nbad)
    do a = 1, n
      if (.not. (rho(a) > 0.0_dp .and. u(a) >= 0.0_dp)) then   ! NaN fails both tests
        nbad = nbad + 1
        pres(a) = 0.0_dp
        cs(a) = 0.0_dp
        cycle
      end if
      select case (kind)
      case (EOS_POLYTROPE)
        pres(a) = params(2)*rho(a)**gam
        u(a) = pres(a)/((gam - 1.0_dp)*rho(a))
      case default
        pres(a) = (gam - 1.0_dp)*rho(a)*u(a)
      end select
      cs(a) = sqrt(gam*pres(a)/rho(a))
    end do
    !$omp end parallel do
  end subroutine eos_update

end module sph_eos
