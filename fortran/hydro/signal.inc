! signal_velocity: the pair signal velocity, the one definition the force loop (and through its
! vsig the time step) and the viscosity switch use:
!   v_sig,ab = c_ab - beta_sig min(0, w_ab),   w_ab = v_ab . r_ab / |r_ab|   (< 0 approaching)
! the speed at which information travels between a and b: a sound speed of the pair plus, for
! an approaching pair, beta_sig times the approach speed (Monaghan 1997). The pair sound speed
! c_ab and beta_sig are the caller's, because the two uses in the literature differ:
! * the forces and the per-pair time step (Monaghan 1997; Phantom's vsig in force.F90 has
!   c_a - beta projv): c_ab the larger of c_a, c_b (a cold particle sees its hot neighbour's
!   wave), beta_sig the viscosity's beta;
! * the Cullen & Dehnen (2010) switch (sph_av_switch): their pair signal speed, c_ab the mean
!   (c_a + c_b)/2 and beta_sig = 1.
! Unifying the two would change the switch's alpha (a switched run's results), so each caller
! keeps its literature form and names it in the arguments.
! v_sig,a is the maximum over a's pairs (and c_a itself).
! Not compiled alone: `include`d in sph_signal (which exports it) and, so that it inlines in
! their pair loops, in sph_forces and sph_av_switch. The host must use dp (sph_kinds).

  !> c_ab - beta_sig min(0, w_ab).
  pure elemental real(dp) function signal_velocity(c_ab, w_ab, beta_sig) result(vsig)
    real(dp), intent(in) :: c_ab, w_ab, beta_sig
    vsig = c_ab - beta_sig*min(0.0_dp, w_ab)
  end function signal_velocity
