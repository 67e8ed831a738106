! sph_signal: the signal velocities, defined once.
! signal_velocity (signal.inc): the pair signal velocity c_ab - beta_sig min(0, w_ab) of the
! forces, the per-pair time step and the viscosity switch (the header of signal.inc says which
! c_ab and beta_sig each uses, and why).
! courant_signal: the particle signal speed of the global Courant criterion (Monaghan 1992),
! c_a + 1.2 (alpha_a c_a + beta_a mu_max,a), mu_max,a the largest approach rate mu_ab of a's
! pairs (sph_forces): what dt = C h/v_sig bounds when the time step is not per pair.
module sph_signal
  use sph_kinds, only: dp
  implicit none
  private
  public :: signal_velocity, courant_signal

contains

  include 'signal.inc'

  !> c_a + 1.2 (alpha_a c_a + beta_a mu_max,a) (Monaghan 1992), alpha_a and beta_a the
  !> particle's viscosity coefficients.
  pure elemental real(dp) function courant_signal(cs, alpha_a, beta_a, mumax) result(vsig)
    real(dp), intent(in) :: cs, alpha_a, beta_a, mumax
    vsig = cs + 1.2_dp*(alpha_a*cs + beta_a*mumax)
  end function courant_signal

end module sph_signal
