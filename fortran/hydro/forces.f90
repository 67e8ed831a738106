! sph_forces: the momentum and energy equations with artificial viscosity, in one pair loop
! for every gradient scheme and both volume elements.
!
! Gradient schemes (the paper's eq. 15: an STD expression becomes IAD0 by replacing
! grad_a W_ab(h_a) by A_ab(h_a) and grad_a W_ab(h_b) by A'_ab(h_b)): G_a = grad_a W(h_a) (STD)
! or c_a (x_b - x_a) W(h_a) (IAD0), G_b likewise with h_b and c_b, Gbar = (G_a + G_b)/2, from
! sph_gradient's pair operator (gradient.inc, the same for every scheme). Since G_b seen from
! a is minus G_a seen from b, the pair forces cancel and momentum is conserved to round-off.
!
! Volume elements, chosen per run by vmode (the pressure terms' pair weights; everything
! else in the loop is common):
! * standard (vmode = 0), the paper's eqs. 8-9:
!   dv_a/dt = - sum_b m_b [P_a/(Omega_a rho_a^2) G_a + P_b/(Omega_b rho_b^2) G_b + Pi_ab Gbar]
!   du_a/dt =   sum_b m_b v_ab . [P_a/(Omega_a rho_a^2) G_a + Pi_ab/2 Gbar]
! * generalised (vmode = 1; Cabezon, Garcia-Senz & Figueira 2017, Hopkins 2013): with the
!   estimator X per particle, V_a = X_a/k_a, k_a = sum_b X_b W_ab(h_a), rho_a = m_a k_a/X_a
!   (the rho passed in), Omega from k, the Lagrangian of sum m u(rho) gives
!   m_a dv_a/dt = - sum_b w_ab [P_a/(Omega_a k_a^2) G_a] + w'_ab [P_b/(Omega_b k_b^2) G_b]
!   du_a/dt     = (1/m_a) sum_b w_ab P_a/(Omega_a k_a^2) v_ab . G_a
!   with w_ab = w'_ab = X_a X_b ("crossed"); SPHYNX uses w_ab = X_a^2, w'_ab = X_b^2
!   ("uncrossed") where the pair's density contrast is small and blends them by the Atwood
!   number At = |rho_a - rho_b|/(rho_a + rho_b): w_ab = X_a^(2-s) X_b^s, w'_ab = X_b^(2-s) X_a^s,
!   s = 0 below amin, 1 above amax, linear between (amax < 0: s = 1 for every pair). Since
!   P/(Omega k^2) = prho2 m^2/X^2 this is acc_a -= m_a prho2_a r G_a + (m_b^2/m_a) prho2_b / r G_b,
!   r = (X_b/X_a)^s; the pair force is antisymmetric and du uses the a-term's weight, so
!   momentum and energy are conserved as in the standard form. With X = m and s = 1 it is the
!   standard form in exact arithmetic; the standard weights keep their own expressions
!   (m_b prho2_a, m_b prho2_b) so that their sums stay what they were, bit for bit
!   (scripts/compare_builds.py), rather than rounding through X_b/X_a = m_b/m_a.
! The viscosity term is the same for both: Pi_ab (eqs. 12-13) = (-alpha c_ab mu_ab + beta
! mu_ab^2)/rho_ab for approaching pairs, mu_ab = h_ab (r_ab . v_ab)/(r_ab^2 + 0.01 h_ab^2),
! alpha = alpha (alpha_a + alpha_b)/2 with a per-particle factor alphas (the &viscosity
! switch; ones without it), beta optionally scaled the same way; radial /= 0 replaces Gbar in
! the viscous terms by its radial part (r_ab . Gbar / r_ab^2) r_ab: a central pair force, and
! a heating >= 0 for every pair. The pair's signal velocity is sph_signal's (signal.inc).
! Each particle sums over its whole symmetric list, so threads never write to one another's
! particles (no atomics) and the sums do not depend on the thread count.
module sph_forces
  !$ use omp_lib
  use sph_kinds, only: dp, SCHEME_STD
  implicit none
  private
  public :: hydro_forces
  !> vmode: the volume elements of the pressure terms
  integer, parameter, public :: VOLUME_STANDARD = 0, VOLUME_GENERALISED = 1

contains

  ! the table look-up and the minimum image, compiled into this module so that they inline
  include 'kernel_lookup.inc'
  include 'min_image.inc'

  ! the pair geometry and gradient operator (sph_gradient), compiled into this module
  include 'gradient.inc'
  ! the continuity density's ell diffusion pair term (sph_ell_pair), shared with sph_density
  include 'ell_pair.inc'
  ! the pair signal velocity (sph_signal), compiled into this module
  include 'signal.inc'

  !> acc, du/dt, the largest approach rate mumax, the largest pair signal velocity vsig and
  !> drho/dt of the active particles act(1:nact) (the others keep what they hold: an inactive
  !> particle of the block steps keeps its last rates). vmode: VOLUME_STANDARD (xv, amin,
  !> amax unused) or VOLUME_GENERALISED (X = xv per particle, the Atwood bounds amin, amax of
  !> the pair weights). alphas: per-particle factor of alpha (the switch's alpha with alpha =
  !> 1; ones without the switch); beta_scaled /= 0: beta times the pair's mean factor too.
  !> drho/dt = (m_a/X_a)(1/Omega_a) sum_b X_b v_ab . G_a (X = m: the standard form): the block
  !> steps predict an inactive particle's rho and h with it.
  !> kappa > 0 (the continuity density's ell diffusion, sph_density's continuity_diffusion,
  !> fused into this pass over the pairs): rate of the active particles gets that routine's
  !> d ln rho/dt, from ell = ln(rho/rho_sum) and qd = P/rho, summed over the same pairs in the
  !> same order (kappa = 0: rate untouched).
  !> filter_lists /= 0: the active particles' lists are the step's supersets and this pass
  !> shrinks them in place to the exact symmetric ones, r < 2 max(h_a, h_b) (sph_neighbours'
  !> filter_pair, here with the r^2 the pair needs anyway), skipping the others: the same
  !> pairs in the same order as on the exact lists, so the same sums bit for bit.
  subroutine hydro_forces(n, ndim, pos, vel, mass, rho, h, omega, pres, cs, cij, noff, nnb, nlist, nl, &
                          boxsize, periodic, ntab, tab, scheme, alpha, beta, acc, dudt, mumax, &
                          alphas, beta_scaled, radial, vmode, xv, amin, amax, vsig, nact, act, drhodt, &
                          kappa, rho_sum, qd, rate, filter_lists)
    integer, intent(in) :: n, ndim, nl, ntab, scheme, periodic(3), beta_scaled, radial, vmode, nact
    integer, intent(in) :: act(nact), filter_lists
    integer(8), intent(in) :: noff(n + 1)
    integer, intent(inout) :: nnb(n)
    integer, intent(inout) :: nlist(nl)
    real(dp), intent(in) :: pos(3, n), vel(3, n), mass(n), rho(n), h(n), omega(n), pres(n), cs(n)
    real(dp), intent(in) :: cij(6, n), boxsize(3), tab(4, ntab), alpha, beta
    real(dp), intent(inout) :: acc(3, n), dudt(n), mumax(n), vsig(n), drhodt(n)
    real(dp), intent(in) :: alphas(n), xv(n), amin, amax, kappa, rho_sum(n), qd(n)
    real(dp), intent(inout) :: rate(n)
    real(dp), allocatable :: prho2(:), hinv(:), hnorm(:), ell(:), qx(:)
    integer(1), allocatable :: need(:)
    integer :: a, b, ia, kept, chunk
    integer(8) :: k
    real(dp) :: xa(3), vxa(3), ha, hainv, pa, dx(3), dv(3), r2, r
    real(dp) :: ga(3), gb(3), gbar(3), vdotr, hab, mu, piab, acca(3), dua, mum, ca(6)
    real(dp) :: hda, fpa, fpb, aab, bab, vsa, wab, dra, xb, hm
    real(dp) :: ma, mainv, xainv, rhoa, at, sig, rw, ramp
    real(dp) :: sd, ella, qa, wan, wbn, pax, xam
    logical :: std, general, diffuse, crossed, filt, few

    std = (scheme == SCHEME_STD)
    general = (vmode == VOLUME_GENERALISED)
    diffuse = (kappa > 0.0_dp)
    ramp = 0.0_dp
    if (amax > amin) ramp = 1.0_dp/(amax - amin)
    ! crossed weights everywhere (amax < 0: the pair's s is 1 whatever its Atwood number):
    ! fpa = m_a P~_a X_b/X_a and fpb = (m_b^2 P~_b/X_b) X_a/m_a from per-particle factors
    crossed = general .and. (amax < 0.0_dp)
    filt = (filter_lists /= 0)
    ! (measured chunks: 16 for the generalised loop, 64 for the standard one)
    chunk = merge(16, 64, general)
    allocate (prho2(n), hinv(n), hnorm(n), ell(merge(n, 1, diffuse)), qx(merge(n, 1, crossed)))
    if (.not. diffuse) ell = 0.0_dp
    ! a substep with few active particles (block steps): the per-particle factors of only the
    ! particles their pairs read (marked in a pass over their lists), not of every particle
    few = (16_8*nact < int(n, 8))
    allocate (need(merge(n, 1, few)))
    if (few) then
      need = 0_1
      !$omp parallel do if (nact >= 256) schedule(dynamic, 64) default(none) &
      !$omp shared(nact, act, noff, nnb, nlist, need) private(ia, a, k, b)
      do ia = 1, nact
        a = act(ia)
        !$omp atomic write
        need(a) = 1_1
        do k = noff(a) + 1, noff(a) + nnb(a)
          b = nlist(k)
          !$omp atomic write
          need(b) = 1_1
        end do
      end do
      !$omp end parallel do
    end if
    ! (a handful of active particles, block steps: one thread saves the fork and barriers)
    !$omp parallel if (nact >= 256) default(none) &
    !$omp shared(n, ndim, pos, vel, mass, rho, h, omega, pres, cs, cij, noff, nnb, nlist, boxsize, &
    !$omp        periodic, ntab, tab, alpha, beta, acc, dudt, mumax, prho2, std, hinv, hnorm, &
    !$omp        xv, amin, amax, ramp, alphas, beta_scaled, radial, vsig, nact, act, drhodt, &
    !$omp        diffuse, kappa, rho_sum, ell, qd, rate, general, crossed, qx, few, need, filt, chunk) &
    !$omp private(a, b, k, xa, vxa, ha, hainv, pa, dx, dv, r2, r, &
    !$omp         ga, gb, gbar, vdotr, hab, mu, piab, acca, dua, mum, ca, hda, fpa, fpb, xb, &
    !$omp         ma, mainv, xainv, rhoa, at, sig, rw, aab, bab, ia, vsa, wab, dra, &
    !$omp         sd, ella, qa, wan, wbn, pax, xam, kept, hm)
    !$omp do schedule(static)
    do a = 1, n
      if (few) then
        if (need(a) == 0) cycle
      end if
      prho2(a) = pres(a)/(omega(a)*rho(a)*rho(a))
      ! per-particle factors, so the pair loop has no division or power
      hinv(a) = 1.0_dp/h(a)
      hnorm(a) = hinv(a)**ndim
      if (diffuse) ell(a) = log(rho(a)/rho_sum(a))
      if (crossed) qx(a) = mass(a)*mass(a)*prho2(a)/xv(a)
    end do
    !$omp end do
    !$omp do schedule(dynamic, chunk)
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
      ma = mass(a)
      mainv = 1.0_dp
      xainv = 1.0_dp
      pax = 0.0_dp
      xam = 0.0_dp
      if (general) then
        mainv = 1.0_dp/ma
        xainv = 1.0_dp/xv(a)
        pax = ma*pa*xainv
        xam = xv(a)*mainv
      end if
      rhoa = rho(a)
      sd = 0.0_dp
      ella = 0.0_dp
      qa = 0.0_dp
      if (diffuse) then
        ella = ell(a)
        qa = qd(a)
      end if
      kept = 0
      do k = noff(a) + 1, noff(a) + nnb(a)
        b = nlist(k)
        call pair_geometry(xa, pos(:, b), boxsize, periodic, dx, r2, r)
        if (filt) then
          ! filter_pair's test; b is written back at or before the entry it was read from
          hm = 2.0_dp*max(ha, h(b))
          if (.not. (r2 < hm*hm)) cycle
          kept = kept + 1
          nlist(noff(a) + kept) = b
        end if
        call pair_gradients_w(std, dx, r, hainv, hda, ca, hinv(b), hnorm(b), cij(:, b), ntab, tab, &
                              ga, gb, wan, wbn)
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
          wab = vdotr/max(r, tiny(1.0_dp))
        else
          wab = 0.0_dp
        end if
        ! the pair's signal velocity (sph_signal: the larger sound speed, beta |w_ab| approaching)
        vsa = max(vsa, signal_velocity(max(cs(a), cs(b)), wab, beta))
        gbar = 0.5_dp*(ga + gb)
        ! radial viscosity: Gbar's component along r_ab, so v_ab . Gbar has v_ab . r_ab's sign
        if (radial /= 0 .and. piab > 0.0_dp) gbar = ((dx(1)*gbar(1) + dx(2)*gbar(2) + dx(3)*gbar(3))/r2)*dx
        ! the pressure terms' pair weights: the volume elements
        if (.not. general) then
          fpa = mass(b)*pa
          fpb = mass(b)*prho2(b)
          xb = mass(b)
        else if (crossed) then
          ! s = 1 for every pair: r = X_b/X_a with the per-particle factors, no division
          fpa = pax*xv(b)
          fpb = qx(b)*xam
          xb = xv(b)
        else
          ! r = (X_b/X_a)^s, s from the pair's Atwood number
          at = abs(rhoa - rho(b))/(rhoa + rho(b))
          if (at < amin) then
            fpa = ma*pa
            fpb = mass(b)*mass(b)*mainv*prho2(b)
          else
            if (at > amax) then
              rw = xv(b)*xainv
            else
              sig = ramp*(at - amin)
              rw = (xv(b)*xainv)**sig
            end if
            fpa = ma*pa*rw
            fpb = mass(b)*mass(b)*mainv*prho2(b)/rw
          end if
          xb = xv(b)
        end if
        acca = acca - (fpa*ga + fpb*gb + mass(b)*piab*gbar)
        dra = dra + xb*(dv(1)*ga(1) + dv(2)*ga(2) + dv(3)*ga(3))
        dua = dua + fpa*(dv(1)*ga(1) + dv(2)*ga(2) + dv(3)*ga(3)) &
              + 0.5_dp*mass(b)*piab*(dv(1)*gbar(1) + dv(2)*gbar(2) + dv(3)*gbar(3))
        if (diffuse) sd = sd + pair_ell_term(wan, wbn, mass(b), qa, qd(b), cs(a), cs(b), &
                                             ell(b) - ella, rhoa, rho(b), ha, h(b))
      end do
      if (filt) nnb(a) = kept
      if (diffuse) rate(a) = ell_diffusion_rate(kappa, sd, qa)
      acc(:, a) = acca
      dudt(a) = dua
      mumax(a) = mum
      vsig(a) = vsa
      if (general) then
        ! rho = m k/X: drho/dt = (m_a/X_a)(1/Omega_a) sum_b X_b v_ab . G_a
        drhodt(a) = ma*xainv*dra/omega(a)
      else
        drhodt(a) = dra/omega(a)
      end if
    end do
    !$omp end do
    !$omp end parallel
    deallocate (prho2, hinv, hnorm, ell, qx, need)
  end subroutine hydro_forces

end module sph_forces
