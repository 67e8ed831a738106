! sph_render: fields interpolated with the SPH kernel onto a pixel grid (slices, projections).
!
! A picture is the sum over particles b of w_b K(q_b)/h_b^p at every pixel centre, with
! q_b = sqrt(du^2 + dv^2 + dw_b^2)/h_b (du, dv: in the picture plane; dw_b: the particle's
! distance from the plane, 0 for a projection or in 2D) and K a table on 0 <= q <= 2:
!   - a slice: K = W (the run's kernel table, p = d), w_b = m_b/rho_b A_b; the normalisation
!     image (w_b = m_b/rho_b) is summed beside it, for the normalised form;
!   - a projection: K = F, the column kernel F(q) = int W(sqrt(q^2 + z^2)) dz (3D kernel,
!     h = 1, render_column_table), p = 2: the line-of-sight integral of the field.
! Periodic in-plane axes add the particle's images that overlap the picture.
!
! Gather, no atomics: the particles' discs ("sprites", one per periodic image that touches
! the picture) are listed per pixel row in particle order, then OpenMP runs over rows and each
! row sums its own list in that order, so the picture does not depend on the thread count.
module sph_render
  use sph_kinds, only: dp
  use sph_kernels, only: kernel_shape, kernel_norm, simpson_weight
  implicit none
  private
  public :: render_column_table, render_grid

contains

  !> F(q) = int_{-inf}^{inf} W(sqrt(q^2 + z^2)) dz of the normalised 3D kernel (h = 1) on
  !> q_i = 2 (i-1)/(ntab-1): ftab(1, i) = F(q_i), ftab(2, i) its increment to i+1. Simpson
  !> over z in [0, sqrt(4 - q^2)] with nz (even) intervals.
  subroutine render_column_table(kind, nidx, ntab, nz, ftab)
    integer, intent(in) :: kind, ntab, nz
    real(dp), intent(in) :: nidx
    real(dp), intent(out) :: ftab(2, ntab)
    real(dp) :: bnorm, q, zmax, dz, s, f, df
    integer :: i, k
    bnorm = kernel_norm(kind, nidx, 3)
    !$omp parallel do default(none) shared(ftab, kind, nidx, ntab, nz, bnorm) &
    !$omp private(i, k, q, zmax, dz, s, f, df) schedule(static)
    do i = 1, ntab
      q = 2.0_dp*real(i - 1, dp)/real(ntab - 1, dp)
      zmax = sqrt(max(4.0_dp - q*q, 0.0_dp))
      dz = zmax/real(nz, dp)
      s = 0.0_dp
      do k = 0, nz
        call kernel_shape(kind, nidx, sqrt(q*q + (k*dz)**2), f, df)
        s = s + simpson_weight(k, nz)*f
      end do
      ftab(1, i) = 2.0_dp*bnorm*s*dz/3.0_dp
    end do
    !$omp end parallel do
    ftab(1, ntab) = 0.0_dp
    ftab(2, 1:ntab - 1) = ftab(1, 2:ntab) - ftab(1, 1:ntab - 1)
    ftab(2, ntab) = 0.0_dp
  end subroutine render_column_table

  !> The first and last image index k (shift k*period) of a disc [c - s, c + s] that can
  !> overlap [lo, hi]; (0, 0) on an open axis.
  pure subroutine image_range(periodic, c, s, lo, hi, period, kmin, kmax)
    logical, intent(in) :: periodic
    real(dp), intent(in) :: c, s, lo, hi, period
    integer, intent(out) :: kmin, kmax
    if (periodic .and. period > 0.0_dp) then
      kmin = ceiling((lo - (c + s))/period)
      kmax = floor((hi - (c - s))/period)
    else
      kmin = 0
      kmax = 0
    end if
  end subroutine image_range

  !> First and last pixel (1..npix) whose centre lo + (i - 1/2) d lies within [c - s, c + s];
  !> i1 < i0 when none does.
  pure subroutine pixel_range(c, s, lo, d, npix, i0, i1)
    real(dp), intent(in) :: c, s, lo, d
    integer, intent(in) :: npix
    integer, intent(out) :: i0, i1
    real(dp) :: a, b
    a = (c - s - lo)/d + 0.5_dp
    b = (c + s - lo)/d + 0.5_dp
    if (b < 1.0_dp .or. a > real(npix, dp)) then
      i0 = 1
      i1 = 0
      return
    end if
    i0 = max(1, ceiling(a))
    i1 = min(npix, floor(b))
  end subroutine pixel_range

  !> img(i, j) += sum_b wa_b K(q)/h_b^hpow, nrm(i, j) += sum_b wb_b K(q)/h_b^hpow at the pixel
  !> centres (u0 + (i - 1/2) du, v0 + (j - 1/2) dv), K the table tab(2, ntab) (value,
  !> increment) on 0 <= q <= 2. per_u, per_v /= 0: that axis is periodic with period lu, lv.
  !> nsprite: the discs summed; ierr = 1: out of memory.
  subroutine render_grid(n, pu, pv, dw, h, wa, wb, ntab, tab, hpow, nx, ny, u0, v0, du, dv, &
                         per_u, per_v, lu, lv, img, nrm, nsprite, ierr)
    integer, intent(in) :: n, ntab, hpow, nx, ny, per_u, per_v
    real(dp), intent(in) :: pu(n), pv(n), dw(n), h(n), wa(n), wb(n), tab(2, ntab)
    real(dp), intent(in) :: u0, v0, du, dv, lu, lv
    real(dp), intent(inout) :: img(nx, ny), nrm(nx, ny)
    integer, intent(out) :: nsprite, ierr
    real(dp), allocatable :: su(:), sv(:), sdw2(:), shinv(:), swa(:), swb(:)
    integer, allocatable :: si0(:), si1(:), sj0(:), sj1(:), rowstart(:), rowfill(:), list(:)
    integer :: b, ku, kv, kumin, kumax, kvmin, kvmax, i0, i1, j0, j1, ns, j, i, k, s, pass
    integer :: st
    integer(8) :: nentry
    real(dp) :: rad, uc, vc, yv, xu, q, x, frac, val, hinv, hp, ua, wsum, nsum
    real(dp) :: uhi, vhi
    ierr = 0
    nsprite = 0
    uhi = u0 + nx*du
    vhi = v0 + ny*dv
    ns = 0
    ! pass 1 counts the sprites, pass 2 stores them
    do pass = 1, 2
      if (pass == 2) then
        allocate(su(ns), sv(ns), sdw2(ns), shinv(ns), swa(ns), swb(ns), si0(ns), si1(ns), &
                 sj0(ns), sj1(ns), stat=st)
        if (st /= 0) then
          ierr = 1
          return
        end if
      end if
      ns = 0
      do b = 1, n
        if (.not. (h(b) > 0.0_dp)) cycle
        if (dw(b)**2 >= 4.0_dp*h(b)**2) cycle
        rad = sqrt(4.0_dp*h(b)**2 - dw(b)**2)
        call image_range(per_u /= 0, pu(b), rad, u0, uhi, lu, kumin, kumax)
        call image_range(per_v /= 0, pv(b), rad, v0, vhi, lv, kvmin, kvmax)
        do kv = kvmin, kvmax
          vc = pv(b) + kv*lv
          call pixel_range(vc, rad, v0, dv, ny, j0, j1)
          if (j1 < j0) cycle
          do ku = kumin, kumax
            uc = pu(b) + ku*lu
            call pixel_range(uc, rad, u0, du, nx, i0, i1)
            if (i1 < i0) cycle
            ns = ns + 1
            if (pass == 2) then
              hinv = 1.0_dp/h(b)
              hp = hinv**hpow
              su(ns) = uc
              sv(ns) = vc
              sdw2(ns) = dw(b)**2
              shinv(ns) = hinv
              swa(ns) = wa(b)*hp
              swb(ns) = wb(b)*hp
              si0(ns) = i0
              si1(ns) = i1
              sj0(ns) = j0
              sj1(ns) = j1
            end if
          end do
        end do
      end do
    end do
    nsprite = ns
    ! the rows' lists (CSR), in sprite order
    allocate(rowstart(ny + 1), rowfill(ny), stat=st)
    if (st /= 0) then
      ierr = 1
      return
    end if
    rowstart = 0
    do s = 1, ns
      rowstart(sj0(s) + 1:sj1(s) + 1) = rowstart(sj0(s) + 1:sj1(s) + 1) + 1
    end do
    rowstart(1) = 1
    nentry = 1
    do j = 1, ny
      nentry = nentry + rowstart(j + 1)
      if (nentry > huge(1)) then
        ierr = 1
        return
      end if
      rowstart(j + 1) = rowstart(j) + rowstart(j + 1)
    end do
    allocate(list(max(rowstart(ny + 1) - 1, 1)), stat=st)
    if (st /= 0) then
      ierr = 1
      return
    end if
    rowfill = rowstart(1:ny)
    do s = 1, ns
      do j = sj0(s), sj1(s)
        list(rowfill(j)) = s
        rowfill(j) = rowfill(j) + 1
      end do
    end do
    ! gather: each row sums its own sprites
    !$omp parallel do default(none) &
    !$omp shared(ny, u0, v0, du, dv, rowstart, list, su, sv, sdw2, shinv, swa, swb, si0, si1, &
    !$omp        ntab, tab, img, nrm) &
    !$omp private(j, k, s, i, yv, xu, ua, q, x, frac, val, wsum, nsum) schedule(dynamic, 4)
    do j = 1, ny
      yv = v0 + (real(j, dp) - 0.5_dp)*dv
      do k = rowstart(j), rowstart(j + 1) - 1
        s = list(k)
        ua = (yv - sv(s))**2 + sdw2(s)
        do i = si0(s), si1(s)
          xu = u0 + (real(i, dp) - 0.5_dp)*du - su(s)
          q = sqrt(xu*xu + ua)*shinv(s)
          x = q*0.5_dp*real(ntab - 1, dp)
          if (x >= real(ntab - 1, dp)) cycle
          frac = x - aint(x)
          val = tab(1, int(x) + 1) + frac*tab(2, int(x) + 1)
          wsum = swa(s)*val
          nsum = swb(s)*val
          img(i, j) = img(i, j) + wsum
          nrm(i, j) = nrm(i, j) + nsum
        end do
      end do
    end do
    !$omp end parallel do
  end subroutine render_grid

end module sph_render
