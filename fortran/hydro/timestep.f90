! sph_timestep: the hydrodynamic time-step criteria of each particle and the step they set.
!
! Two Courant forms (&timestep signal): the global one, dt_a = C h_a / v_sig,a with the
! particle signal speed of Monaghan (1992), c_a + 1.2 (alpha_a c_a + beta_a mu_max,a)
! (sph_signal's courant_signal; mu_max from sph_forces), and the per-pair one, dt_a =
! C h_a / (max(alpha, 1) v_sig,a) with v_sig,a the largest pair signal velocity of a
! (sph_signal's signal_velocity, maximised over the pairs by sph_forces). Both are combined
! with the force criterion c_force sqrt(h/|a|) and the energy criterion c_energy u/|du/dt|
! (cooling particles only). which = 1, 2, 3 names the criterion that set the step (Courant,
! force, energy), imin the particle (1-based).
module sph_timestep
  !$ use omp_lib
  use sph_kinds, only: dp
  use sph_signal, only: courant_signal
  implicit none
  private
  public :: timestep_criteria, timestep_signal

contains

  !> Global step: the minimum over particles of the Courant (Monaghan 1992 signal speed),
  !> force and energy criteria. which = 1, 2, 3 names the criterion that set it, imin the
  !> particle (1-based).
  subroutine timestep_criteria(n, h, cs, mumax, acc, u, dudt, alpha, beta, c_cour, c_force, &
                               c_energy, dt_part, dt_min, which, imin, alphas, beta_scaled)
    integer, intent(in) :: n, beta_scaled
    real(dp), intent(in) :: h(n), cs(n), mumax(n), acc(3, n), u(n), dudt(n)
    real(dp), intent(in) :: alpha, beta, c_cour, c_force, c_energy
    ! per-particle factor of alpha (and of beta when beta_scaled /= 0), as in hydro_forces
    real(dp), intent(in) :: alphas(n)
    real(dp), intent(out) :: dt_part(n), dt_min
    integer, intent(out) :: which, imin
    integer :: a
    real(dp) :: dtc, bs
    !$omp parallel do schedule(static) default(none) &
    !$omp shared(n, h, cs, mumax, acc, u, dudt, alpha, beta, c_cour, c_force, c_energy, dt_part, &
    !$omp        alphas, beta_scaled) &
    !$omp private(a, dtc, bs)
    do a = 1, n
      bs = beta
      if (beta_scaled /= 0) bs = beta*alphas(a)
      dtc = c_cour*h(a)/(courant_signal(cs(a), alpha*alphas(a), bs, mumax(a)) + tiny(1.0_dp))
      dt_part(a) = min(dtc, force_energy_dt(h(a), acc(:, a), u(a), dudt(a), c_force, c_energy))
    end do
    !$omp end parallel do
    imin = minloc(dt_part, dim=1)
    dt_min = dt_part(imin)
    bs = beta
    if (beta_scaled /= 0) bs = beta*alphas(imin)
    dtc = c_cour*h(imin)/(courant_signal(cs(imin), alpha*alphas(imin), bs, mumax(imin)) + tiny(1.0_dp))
    which = criterion_of(dt_min, dtc, h(imin), acc(:, imin), c_force)
  end subroutine timestep_criteria

  !> The per-pair signal-velocity criterion: dt_a = C h_a / (max(alpha, 1) vsig_a), vsig_a the
  !> largest pair signal velocity of a (sph_forces' hydro_forces), with the force and energy criteria as in
  !> timestep_criteria; over the particles act(1:nact) only (the others' dt_part untouched).
  !> which = 1, 2, 3 names the criterion that set dt_min, imin the particle (1-based).
  subroutine timestep_signal(n, h, vsig, acc, u, dudt, alpha, c_cour, c_force, c_energy, &
                             dt_part, dt_min, which, imin, nact, act)
    integer, intent(in) :: n, nact, act(nact)
    real(dp), intent(in) :: h(n), vsig(n), acc(3, n), u(n), dudt(n)
    real(dp), intent(in) :: alpha, c_cour, c_force, c_energy
    real(dp), intent(inout) :: dt_part(n)
    real(dp), intent(out) :: dt_min
    integer, intent(out) :: which, imin
    integer :: a, ia
    real(dp) :: dtc, fa
    fa = max(alpha, 1.0_dp)
    !$omp parallel do if (nact >= 256) schedule(static) default(none) &
    !$omp shared(n, h, vsig, acc, u, dudt, fa, c_cour, c_force, c_energy, dt_part, nact, act) &
    !$omp private(a, ia, dtc)
    do ia = 1, nact
      a = act(ia)
      dtc = c_cour*h(a)/(fa*vsig(a) + tiny(1.0_dp))
      dt_part(a) = min(dtc, force_energy_dt(h(a), acc(:, a), u(a), dudt(a), c_force, c_energy))
    end do
    !$omp end parallel do
    dt_min = huge(1.0_dp)
    imin = 1
    which = 1
    do ia = 1, nact           ! serial: the first smallest, whatever the thread count
      a = act(ia)
      if (dt_part(a) < dt_min) then
        dt_min = dt_part(a)
        imin = a
      end if
    end do
    if (nact == 0) return
    dtc = c_cour*h(imin)/(fa*vsig(imin) + tiny(1.0_dp))
    which = criterion_of(dt_min, dtc, h(imin), acc(:, imin), c_force)
  end subroutine timestep_signal

  !> The force and energy criteria of one particle (both time-step forms share them):
  !> c_force sqrt(h/|a|), and c_energy u/|du/dt| where the particle cools (only cooling
  !> threatens u >= 0; shock heating of a cold medium must not stall the run).
  pure real(dp) function force_energy_dt(h, acc, u, dudt, c_force, c_energy) result(dt)
    real(dp), intent(in) :: h, acc(3), u, dudt, c_force, c_energy
    real(dp) :: amag, dtf, dte
    amag = sqrt(acc(1)**2 + acc(2)**2 + acc(3)**2)
    dtf = huge(1.0_dp)
    if (amag > 0.0_dp) dtf = c_force*sqrt(h/amag)
    dte = huge(1.0_dp)
    if (dudt < 0.0_dp) dte = c_energy*u/(-dudt)
    dt = min(dtf, dte)
  end function force_energy_dt

  !> Which criterion set the step dt_min of a particle whose Courant step is dtc:
  !> 1 Courant, 2 force, 3 energy.
  pure integer function criterion_of(dt_min, dtc, h, acc, c_force) result(which)
    real(dp), intent(in) :: dt_min, dtc, h, acc(3), c_force
    real(dp) :: amag
    which = 1
    if (dt_min < dtc) then
      which = 3
      amag = sqrt(acc(1)**2 + acc(2)**2 + acc(3)**2)
      if (amag > 0.0_dp) then
        if (dt_min >= c_force*sqrt(h/amag)) which = 2
      end if
    end if
  end function criterion_of

end module sph_timestep
