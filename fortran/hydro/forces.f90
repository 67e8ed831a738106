! sph_forces: momentum and energy equations with artificial viscosity, and the time step.
!
! One pair loop serves every gradient scheme (the paper's eq. 15: an STD expression becomes
! IAD0 by replacing grad_a W_ab(h_a) by A_ab(h_a) and grad_a W_ab(h_b) by A'_ab(h_b)):
!   dv_a/dt = - sum_b m_b [P_a/(Omega_a rho_a^2) G_a + P_b/(Omega_b rho_b^2) G_b + Pi_ab Gbar]  (eq. 8)
!   du_a/dt =   sum_b m_b v_ab . [P_a/(Omega_a rho_a^2) G_a + Pi_ab/2 Gbar]                     (eq. 9)
! with G_a = grad_a W(h_a) (STD) or c_a (x_b - x_a) W(h_a) (IAD0), G_b likewise with h_b and
! c_b, Gbar = (G_a + G_b)/2. Since G_b seen from a is minus G_a seen from b, the pair forces
! cancel and momentum is conserved to round-off for every scheme.
! Pi_ab (eqs. 12-13): (-alpha c_ab mu_ab + beta mu_ab^2)/rho_ab for approaching pairs,
! mu_ab = h_ab (r_ab . v_ab)/(r_ab^2 + 0.01 h_ab^2). alpha is alpha (alpha_a + alpha_b)/2 with a
! per-particle factor alphas (the &viscosity switch; ones without it), beta optionally scaled
! the same way; radial /= 0 replaces Gbar in the viscous terms by its radial part
! (r_ab . Gbar / r_ab^2) r_ab: a central pair force, and a heating >= 0 for every pair.
! G_a, G_b come from sph_gradient's pair operator (the same for every scheme).
! Each particle sums over its whole symmetric list, so threads never write to one another's
! particles (no atomics) and the sums do not depend on the thread count.
module sph_forces
  !$ use omp_lib
  use sph_kinds, only: dp, SCHEME_STD
  implicit none
  private
  public :: hydro_forces, timestep_criteria, timestep_signal

contains

  ! the table look-up and the minimum image, compiled into this module so that they inline
  include 'kernel_lookup.inc'
  include 'min_image.inc'

  ! the pair geometry and gradient operator (sph_gradient), compiled into this module
  include 'gradient.inc'

  subroutine hydro_forces(n, ndim, pos, vel, mass, rho, h, omega, pres, cs, cij, noff, nnb, nlist, nl, &
                          boxsize, periodic, ntab, tab, scheme, alpha, beta, acc, dudt, mumax, &
                          alphas, beta_scaled, radial, vsig, nact, act, drhodt)
    integer, intent(in) :: n, ndim, nl, ntab, scheme, periodic(3), beta_scaled, radial, nact
    integer, intent(in) :: act(nact)
    integer(8), intent(in) :: noff(n + 1)
    integer, intent(in) :: nnb(n)
    integer, intent(in) :: nlist(nl)
    real(dp), intent(in) :: pos(3, n), vel(3, n), mass(n), rho(n), h(n), omega(n), pres(n), cs(n)
    real(dp), intent(in) :: cij(6, n), boxsize(3), tab(4, ntab), alpha, beta
    ! acc, dudt, mumax, vsig: written for the active particles act(1:nact) only (the others
    ! keep what they hold: an inactive particle of the block steps keeps its last rates)
    real(dp), intent(inout) :: acc(3, n), dudt(n), mumax(n), vsig(n)
    ! per-particle factor of alpha (the switch's alpha, with alpha = 1; ones without the switch)
    real(dp), intent(in) :: alphas(n)
    ! drho/dt = (1/Omega_a) sum_b m_b v_ab . G_a: the block steps predict an inactive
    ! particle's rho and h with it
    real(dp), intent(inout) :: drhodt(n)
    real(dp), allocatable :: prho2(:), hinv(:), hnorm(:)
    integer :: a, b, ia
    integer(8) :: k
    real(dp) :: xa(3), vxa(3), ha, hainv, pa, dx(3), dv(3), r2, r
    real(dp) :: ga(3), gb(3), gbar(3), vdotr, hab, mu, piab, acca(3), dua, mum, ca(6)
    real(dp) :: hda, fpa, fpb, aab, bab, vsa, wab, dra
    logical :: std

    std = (scheme == SCHEME_STD)
    allocate (prho2(n), hinv(n), hnorm(n))
    ! (a handful of active particles, block steps: one thread saves the fork and barriers)
    !$omp parallel if (nact >= 256) default(none) &
    !$omp shared(n, ndim, pos, vel, mass, rho, h, omega, pres, cs, cij, noff, nnb, nlist, boxsize, &
    !$omp        periodic, ntab, tab, alpha, beta, acc, dudt, mumax, prho2, std, hinv, hnorm, &
    !$omp        alphas, beta_scaled, radial, vsig, nact, act, drhodt) &
    !$omp private(a, b, k, xa, vxa, ha, hainv, pa, dx, dv, r2, r, &
    !$omp         ga, gb, gbar, vdotr, hab, mu, piab, acca, dua, mum, ca, hda, fpa, fpb, aab, bab, &
    !$omp         ia, vsa, wab, dra)
    !$omp do schedule(static)
    do a = 1, n
      prho2(a) = pres(a)/(omega(a)*rho(a)*rho(a))
      ! per-particle factors, so the pair loop has no division or power
      hinv(a) = 1.0_dp/h(a)
      hnorm(a) = hinv(a)**ndim
    end do
    !$omp end do
    !$omp do schedule(dynamic, 64)
    do ia = 1, nact
      a = act(ia)
      xa = pos(:, a)
      vxa = vel(:, a)
      ha = h(a)
      hainv = hinv(a)
      hda = hnorm(a)
      pa = prho2(a)
      ca = cij(:, a)
      acca = 0.0_dp
      dua = 0.0_dp
      mum = 0.0_dp
      vsa = cs(a)
      dra = 0.0_dp
      do k = noff(a) + 1, noff(a) + nnb(a)
        b = nlist(k)
        call pair_geometry(xa, pos(:, b), boxsize, periodic, dx, r2, r)
        call pair_gradients(std, dx, r, hainv, hda, ca, hinv(b), hnorm(b), cij(:, b), ntab, tab, ga, gb)
        dv = vxa - vel(:, b)
        vdotr = dv(1)*dx(1) + dv(2)*dx(2) + dv(3)*dx(3)
        piab = 0.0_dp
        if (vdotr < 0.0_dp) then
          hab = 0.5_dp*(ha + h(b))
          mu = hab*vdotr/(r2 + 0.01_dp*hab*hab)
          ! the pair's alpha: the mean of the two (alpha itself without the switch: alphas = 1)
          aab = alpha*(0.5_dp*(alphas(a) + alphas(b)))
          bab = beta
          if (beta_scaled /= 0) bab = beta*(0.5_dp*(alphas(a) + alphas(b)))
          piab = (-aab*0.5_dp*(cs(a) + cs(b))*mu + bab*mu*mu)/(0.5_dp*(rho(a) + rho(b)))
          mum = max(mum, -mu)
          ! the pair's signal velocity (Monaghan 1997; Phantom's vsig): the larger sound
          ! speed of the two (a cold particle sees a hot neighbour's wave) plus beta |w_ab|
          wab = vdotr/max(r, tiny(1.0_dp))
          vsa = max(vsa, max(cs(a), cs(b)) - beta*wab)
        else
          vsa = max(vsa, cs(b))
        end if
        gbar = 0.5_dp*(ga + gb)
        ! radial viscosity: Gbar's component along r_ab, so v_ab . Gbar has v_ab . r_ab's sign
        if (radial /= 0 .and. piab > 0.0_dp) gbar = ((dx(1)*gbar(1) + dx(2)*gbar(2) + dx(3)*gbar(3))/r2)*dx
        fpa = mass(b)*pa
        fpb = mass(b)*prho2(b)
        acca = acca - (fpa*ga + fpb*gb + mass(b)*piab*gbar)
        dra = dra + mass(b)*(dv(1)*ga(1) + dv(2)*ga(2) + dv(3)*ga(3))
        dua = dua + fpa*(dv(1)*ga(1) + dv(2)*ga(2) + dv(3)*ga(3)) &
              + 0.5_dp*mass(b)*piab*(dv(1)*gbar(1) + dv(2)*gbar(2) + dv(3)*gbar(3))
      end do
      acc(:, a) = acca
      dudt(a) = dua
      mumax(a) = mum
      vsig(a) = vsa
      drhodt(a) = dra/omega(a)
    end do
    !$omp end do
    !$omp end parallel
    deallocate (prho2, hinv, hnorm)
  end subroutine hydro_forces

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
      dtc = c_cour*h(a)/(cs(a) + 1.2_dp*(alpha*alphas(a)*cs(a) + bs*mumax(a)) + tiny(1.0_dp))
      dt_part(a) = min(dtc, force_energy_dt(h(a), acc(:, a), u(a), dudt(a), c_force, c_energy))
    end do
    !$omp end parallel do
    imin = minloc(dt_part, dim=1)
    dt_min = dt_part(imin)
    bs = beta
    if (beta_scaled /= 0) bs = beta*alphas(imin)
    dtc = c_cour*h(imin)/(cs(imin) + 1.2_dp*(alpha*alphas(imin)*cs(imin) + bs*mumax(imin)) + tiny(1.0_dp))
    which = criterion_of(dt_min, dtc, h(imin), acc(:, imin), c_force)
  end subroutine timestep_criteria

  !> The per-pair signal-velocity criterion: dt_a = C h_a / (max(alpha, 1) vsig_a), vsig_a the
  !> largest pair signal velocity of a (hydro_forces), with the force and energy criteria as in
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

end module sph_forces
