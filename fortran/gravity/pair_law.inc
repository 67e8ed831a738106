! pair_law: the softened pair law of self-gravity, once per pair in the walks and the direct
! sum: grav_lookup reads the softening table of grav_build_table (sph_grav_softening) at
! v = r/h, pair_law symmetrises the kernel-softened laws of h_a and h_b (Price & Monaghan 2007).
! Not compiled alone: `include`d in sph_grav_softening (which exports both) and, so that they
! inline in the loops that run them per pair, in sph_grav_walk and sph_gravity (gfortran inlines
! only within a source file). The host must use dp (sph_kinds).

  !> Softened-gravity functions of one kernel at v = r/h (h = 1): force over r (fa), potential
  !> (pot) and d phi/dh (dpdh); Newtonian beyond v = 2.
  pure subroutine grav_lookup(v, ngtab, gtab, fa, pot, dpdh)
    real(dp), intent(in) :: v
    integer, intent(in) :: ngtab
    real(dp), intent(in) :: gtab(6, ngtab)
    real(dp), intent(out) :: fa, pot, dpdh
    real(dp) :: x, frac
    integer :: i
    x = v*0.5_dp*real(ngtab - 1, dp)
    i = int(x)
    if (i >= ngtab - 1) then
      fa = 1.0_dp/v**3
      pot = -1.0_dp/v
      dpdh = 0.0_dp
      return
    end if
    frac = x - real(i, dp)
    fa = gtab(1, i + 1) + frac*gtab(4, i + 1)
    pot = gtab(2, i + 1) + frac*gtab(5, i + 1)
    dpdh = gtab(3, i + 1) + frac*gtab(6, i + 1)
  end subroutine grav_lookup

  !> One softened pair: g and pot such that a_a += -G m_b g (x_a - x_b), phi_a += G m_b pot,
  !> symmetrised as the mean of the kernel-softened laws with h_a and h_b (Price & Monaghan
  !> 2007), so g and pot are the same for (a,b) and (b,a). Newton where r >= 2 max(h_a, h_b).
  pure subroutine pair_law(r2, ha, hb, ngtab, gtab, g, pot)
    real(dp), intent(in) :: r2, ha, hb
    integer, intent(in) :: ngtab
    real(dp), intent(in) :: gtab(6, ngtab)
    real(dp), intent(out) :: g, pot
    real(dp) :: r, rinv, ga, gb, pa, pb, dum
    if (r2 >= 4.0_dp*ha*ha .and. r2 >= 4.0_dp*hb*hb) then
      rinv = 1.0_dp/sqrt(r2)
      g = rinv*rinv*rinv
      pot = -rinv
      return
    end if
    r = sqrt(r2)
    if (r < 2.0_dp*ha) then
      call grav_lookup(r/ha, ngtab, gtab, ga, pa, dum)
      ga = ga/(ha*ha*ha)
      pa = pa/ha
    else
      ga = 1.0_dp/(r2*r)
      pa = -1.0_dp/r
    end if
    if (r < 2.0_dp*hb) then
      call grav_lookup(r/hb, ngtab, gtab, gb, pb, dum)
      gb = gb/(hb*hb*hb)
      pb = pb/hb
    else
      gb = 1.0_dp/(r2*r)
      pb = -1.0_dp/r
    end if
    g = 0.5_dp*(ga + gb)
    pot = 0.5_dp*(pa + pb)
  end subroutine pair_law
