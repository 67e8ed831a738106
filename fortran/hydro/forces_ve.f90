! sph_forces_ve: the momentum and energy equations with generalised volume elements.
!
! Generalised volume elements (vmode = 1; Cabezon, Garcia-Senz & Figueira 2017, Hopkins 2013):
! V_a = X_a/k_a, k_a = sum_b X_b W_ab(h_a), rho_a = m_a k_a/X_a (the rho passed in), Omega
! from k. The Lagrangian of sum m u(rho) with these rho gives
!   m_a dv_a/dt = - sum_b w_ab [P_a/(Omega_a k_a^2) G_a] + w'_ab [P_b/(Omega_b k_b^2) G_b]
!   du_a/dt     = (1/m_a) sum_b w_ab P_a/(Omega_a k_a^2) v_ab . G_a
! with w_ab = w'_ab = X_a X_b ("crossed"); SPHYNX uses w_ab = X_a^2, w'_ab = X_b^2
! ("uncrossed") where the pair's density contrast is small and blends them by the Atwood
! number At = |rho_a - rho_b|/(rho_a + rho_b): w_ab = X_a^(2-s) X_b^s, w'_ab = X_b^(2-s) X_a^s,
! s = 0 below amin, 1 above amax, linear between. Since P/(Omega k^2) = prho2 m^2/X^2 this is
! acc_a -= m_a prho2_a r G_a + (m_b^2/m_a) prho2_b / r G_b, r = (X_b/X_a)^s; the pair force
! is antisymmetric and du uses the a-term's weight, so momentum and energy are conserved as
! in the standard form (with X = m and s = 1 it is the standard form). The viscosity term
! is unchanged (with the generalised rho in rho_ab).
!
! The loop is sph_forces' hydro_forces with the pair weights of the pressure terms; the
! viscosity term and the time step are the standard ones (when the viscosity term of
! sph_forces changes, change it here too). It is a module of its own so that sph_forces
! compiles as before, bit for bit (a second caller of the included pair operator in the same
! module changed gfortran's inlining of it, and the IAD0 forces by round-off).
! Each particle sums over its whole symmetric list (no atomics, thread-count independent).
module sph_forces_ve
  !$ use omp_lib
  use sph_kinds, only: dp, SCHEME_STD
  implicit none
  private
  public :: hydro_forces_ve

contains

  ! the table look-up and the minimum image, compiled into this module so that they inline
  include 'kernel_lookup.inc'
  include 'min_image.inc'

  ! the pair geometry and gradient operator (sph_gradient), compiled into this module
  include 'gradient.inc'
  ! the continuity density's ell diffusion pair term (sph_ell_pair), shared with sph_density
  include 'ell_pair.inc'

  !> sph_forces' hydro_forces with generalised volumes: the same arguments but for the last
  !> three (X per particle, the Atwood bounds of the pair weights); the viscosity term with
  !> the switch's per-particle alpha and the radial option, the pair signal velocity, drho/dt
  !> and the active list exactly as sph_forces'. kappa > 0 (the continuity density's ell
  !> diffusion, sph_density's continuity_diffusion, fused into this pass over the pairs): rate
  !> of the active particles gets that routine's d ln rho/dt, from ell = ln(rho/rho_sum) and
  !> qd = P/rho, summed over the same pairs in the same order (kappa = 0: rate untouched).
  !> filter_lists /= 0: the active particles' lists are the step's supersets (no IAD0 pass
  !> shrank them: the integrated density's tau is summed in the h solve) and this pass shrinks
  !> them in place to the exact symmetric ones, r < 2 max(h_a, h_b) (sph_neighbours'
  !> filter_pair, here with the r^2 the pair needs anyway), skipping the others: the same
  !> pairs in the same order as on the exact lists, so the same sums bit for bit.
  subroutine hydro_forces_ve(n, ndim, pos, vel, mass, rho, h, omega, pres, cs, cij, noff, nnb, nlist, nl, &
                             boxsize, periodic, ntab, tab, scheme, alpha, beta, acc, dudt, mumax, &
                             alphas, beta_scaled, radial, xv, amin, amax, vsig, nact, act, drhodt, &
                             kappa, rho_sum, qd, rate, filter_lists)
    integer, intent(in) :: n, ndim, nl, ntab, scheme, periodic(3), beta_scaled, radial, nact
    integer, intent(in) :: act(nact), filter_lists
    integer(8), intent(in) :: noff(n + 1)
    integer, intent(inout) :: nnb(n)
    integer, intent(inout) :: nlist(nl)
    real(dp), intent(in) :: pos(3, n), vel(3, n), mass(n), rho(n), h(n), omega(n), pres(n), cs(n)
    real(dp), intent(in) :: cij(6, n), boxsize(3), tab(4, ntab), alpha, beta
    ! written for the active particles act(1:nact) only, as in sph_forces
    real(dp), intent(inout) :: acc(3, n), dudt(n), mumax(n), vsig(n), drhodt(n)
    real(dp), intent(in) :: alphas(n), xv(n), amin, amax, kappa, rho_sum(n), qd(n)
    real(dp), intent(inout) :: rate(n)
    real(dp), allocatable :: prho2(:), hinv(:), hnorm(:), ell(:), qx(:)
    integer(1), allocatable :: need(:)
    logical :: few
    integer :: a, b
    integer(8) :: k
    real(dp) :: xa(3), vxa(3), ha, hainv, pa, dx(3), dv(3), r2, r
    real(dp) :: ga(3), gb(3), gbar(3), vdotr, hab, mu, piab, acca(3), dua, mum, ca(6)
    real(dp) :: hda, fpa, fpb, aab, bab, vsa, wab, dra
    integer :: ia
    real(dp) :: ma, mainv, xainv, rhoa, at, sig, rw, ramp
    real(dp) :: sd, ella, qa, wan, wbn, pax, xam, d1, d2, d3, dinv
    logical :: std, diffuse, crossed, filt
    integer :: kept
    real(dp) :: hm

    std = (scheme == SCHEME_STD)
    diffuse = (kappa > 0.0_dp)
    ramp = 0.0_dp
    if (amax > amin) ramp = 1.0_dp/(amax - amin)
    ! crossed weights everywhere (amax < 0: the pair's s is 1 whatever its Atwood number):
    ! fpa = m_a P~_a X_b/X_a and fpb = (m_b^2 P~_b/X_b) X_a/m_a from per-particle factors
    crossed = (amax < 0.0_dp)
    filt = (filter_lists /= 0)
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
    !$omp parallel if (nact >= 256) default(none) &
    !$omp shared(n, ndim, pos, vel, mass, rho, h, omega, pres, cs, cij, noff, nnb, nlist, boxsize, &
    !$omp        periodic, ntab, tab, alpha, beta, acc, dudt, mumax, prho2, std, hinv, hnorm, &
    !$omp        xv, amin, amax, ramp, alphas, beta_scaled, radial, vsig, nact, act, drhodt, &
    !$omp        diffuse, kappa, rho_sum, ell, qd, rate, crossed, qx, few, need, filt) &
    !$omp private(a, b, k, xa, vxa, ha, hainv, pa, dx, dv, r2, r, &
    !$omp         ga, gb, gbar, vdotr, hab, mu, piab, acca, dua, mum, ca, hda, fpa, fpb, &
    !$omp         ma, mainv, xainv, rhoa, at, sig, rw, aab, bab, ia, vsa, wab, dra, &
    !$omp         sd, ella, qa, wan, wbn, pax, xam, d1, d2, d3, dinv, kept, hm)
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
    !$omp do schedule(dynamic, 16)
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
      mainv = 1.0_dp/ma
      xainv = 1.0_dp/xv(a)
      pax = ma*pa*xainv
      xam = xv(a)*mainv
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
          aab = alpha*(0.5_dp*(alphas(a) + alphas(b)))
          bab = beta
          if (beta_scaled /= 0) bab = beta*(0.5_dp*(alphas(a) + alphas(b)))
          piab = (-aab*0.5_dp*(cs(a) + cs(b))*mu + bab*mu*mu)/(0.5_dp*(rho(a) + rho(b)))
          mum = max(mum, -mu)
          wab = vdotr/max(r, tiny(1.0_dp))
          vsa = max(vsa, max(cs(a), cs(b)) - beta*wab)
        else
          vsa = max(vsa, cs(b))
        end if
        gbar = 0.5_dp*(ga + gb)
        if (radial /= 0 .and. piab > 0.0_dp) gbar = ((dx(1)*gbar(1) + dx(2)*gbar(2) + dx(3)*gbar(3))/r2)*dx
        ! pair weight r = (X_b/X_a)^s, s from the pair's Atwood number
        if (crossed) then
          ! s = 1 for every pair: r = X_b/X_a with the per-particle factors, no division
          fpa = pax*xv(b)
          fpb = qx(b)*xam
        else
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
        end if
        acca = acca - (fpa*ga + fpb*gb + mass(b)*piab*gbar)
        dra = dra + xv(b)*(dv(1)*ga(1) + dv(2)*ga(2) + dv(3)*ga(3))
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
      ! rho = m k/X: drho/dt = (m_a/X_a)(1/Omega_a) sum_b X_b v_ab . G_a
      drhodt(a) = ma*xainv*dra/omega(a)
    end do
    !$omp end do
    !$omp end parallel
    deallocate (prho2, hinv, hnorm, ell, qx, need)
  end subroutine hydro_forces_ve

end module sph_forces_ve
