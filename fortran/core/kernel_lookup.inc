! kernel_lookup: the kernel table's look-up, once per pair in every pair loop. Not compiled
! alone: `include`d in the contains part of sph_kernels (which exports it) and of every module
! with a pair loop (sph_forces, sph_density, sph_iad, sph_conduction,
! sph_gravity, sph_interpolate, sph_av_switch), so that it inlines there: gfortran inlines only
! within a source file, and as a call from another module it took 34% of a 32^3 force pass
! (perf). The host must use dp (sph_kinds).

  !> Linear interpolation in the table at v (0 beyond the support).
  pure subroutine kernel_lookup(v, ntab, tab, w, dw)
    real(dp), intent(in) :: v
    integer, intent(in) :: ntab
    real(dp), intent(in) :: tab(4, ntab)
    real(dp), intent(out) :: w, dw
    real(dp) :: x, frac
    integer :: i
    x = v*0.5_dp*real(ntab - 1, dp)
    i = int(x)
    if (i >= ntab - 1) then
      w = 0.0_dp
      dw = 0.0_dp
      return
    end if
    frac = x - real(i, dp)
    w = tab(1, i + 1) + frac*tab(3, i + 1)
    dw = tab(2, i + 1) + frac*tab(4, i + 1)
  end subroutine kernel_lookup
