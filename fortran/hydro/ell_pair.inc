! sph_ell_pair: one pair's term of the continuity density's diffusion of ell = ln(rho/rho_sum)
! (pysph_iad/physics/terms/hydro.py; README "Continuity density"):
!   d ln rho_a/dt += (8 kappa/q_a) sum_b pair_ell_diffusion(...)
!   pair term = m_b q_a q_b c_a c_b (W_a + W_b) (ell_b - ell_a)
!               / ((q_a + q_b)(rho_a + rho_b)(c_a + c_b)(h_a + h_b))
! with q = P/rho and W_a = W(r_ab, h_a), W_b = W(r_ab, h_b): the harmonic means of q and c, so
! that a pair of very different gases (a blast's hot bubble and the cold gas at its edge)
! exchanges at the smaller one's rate; the factors 1/2 of the means of W, rho and h cancel to
! the 8 of the sum's prefactor.
!
! Not a module of its own: `include`d in the contains part of sph_density (the separate pass,
! continuity_diffusion) and sph_forces (the same sum inside the force pass), so that both
! sum the one expression, inlined in their loops, and agree bit for bit (tested). The host
! must use dp (sph_kinds) and kernel_lookup (sph_kernels). meson does not compile this file
! by itself (fortran/meson.build).

  !> The pair term above for a pair at distance r (hainv, hbinv: 1/h; hanorm, hbnorm: 1/h^d).
  pure function pair_ell_diffusion(r, hainv, hanorm, hbinv, hbnorm, mb, qa, qb, ca, cb, dell, &
                                   rhoa, rhob, ha, hb, ntab, tab) result(term)
    integer, intent(in) :: ntab
    real(dp), intent(in) :: r, hainv, hanorm, hbinv, hbnorm, mb, qa, qb, ca, cb, dell
    real(dp), intent(in) :: rhoa, rhob, ha, hb, tab(4, ntab)
    real(dp) :: term, wa, wb, dw
    call kernel_lookup(min(r*hainv, 2.0_dp), ntab, tab, wa, dw)
    call kernel_lookup(min(r*hbinv, 2.0_dp), ntab, tab, wb, dw)
    term = pair_ell_term(wa*hanorm, wb*hbnorm, mb, qa, qb, ca, cb, dell, rhoa, rhob, ha, hb)
  end function pair_ell_diffusion

  !> The pair term from the pair's kernel values wan = W(r_ab, h_a), wbn = W(r_ab, h_b) (a
  !> force loop has them already).
  pure function pair_ell_term(wan, wbn, mb, qa, qb, ca, cb, dell, rhoa, rhob, ha, hb) result(term)
    real(dp), intent(in) :: wan, wbn, mb, qa, qb, ca, cb, dell, rhoa, rhob, ha, hb
    real(dp) :: term
    term = (mb*qa*qb*ca*cb*(wan + wbn)*dell)/((qa + qb)*(rhoa + rhob)*(ca + cb)*(ha + hb))
  end function pair_ell_term

  !> The rate d ln rho_a/dt from the pair terms' sum s.
  pure function ell_diffusion_rate(kappa, s, qa) result(rate)
    real(dp), intent(in) :: kappa, s, qa
    real(dp) :: rate
    rate = 8.0_dp*kappa*s/qa
  end function ell_diffusion_rate
