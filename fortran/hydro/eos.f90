! sph_eos: equations of state behind one interface.
!
! eos_evaluate(kind, params, rho, u, Ye, T guess, table) -> P, T, c_s for every particle, the
! one entry the hydro step calls; it hands the analytic kinds to eos_update and the table to
! eos_table_update (an analytic run passes a 1-point dummy table and ignores Ye and T).
! eos_update(kind, params, rho, u) -> P, c_s for every particle. kind EOS_IDEAL (sph_kinds)
! is the ideal gas P = (gamma - 1) rho u (params(1) = gamma); EOS_POLYTROPE P = K rho^gamma
! (params(1) = gamma, params(2) = K), whose u follows P/((gamma-1) rho). Later issues add a
! tabulated nuclear EOS (Lattimer-Swesty style) as another kind with its table passed in.
! eos_table_update is that kind (EOS_TABLE): a stellarcollapse.org-format table, owned by
! Python (pysph_iad.physics.eos_table) and passed in on every call, interpolated trilinearly in
! (log10 rho, log10 T, Ye); u -> T is inverted by a bracketed Newton iteration in log10 T
! (at most MAXIT iterations: it always terminates), and states outside the table are clamped
! to its edge and counted (never a NaN).
! Returns the number of particles whose state is unphysical (rho <= 0, u < 0 or NaN), so the
! driver can stop with a clear message instead of carrying NaN forward.
module sph_eos
  use sph_kinds, only: dp, EOS_POLYTROPE, EOS_TABLE
  implicit none
  private
  public :: eos_evaluate, eos_update, eos_table_update

  !> 1 MeV / k_B in K: the table's temperatures are in MeV, the particles' in K
  real(dp), parameter :: MEV_K = 1.160451812e10_dp
  integer, parameter :: MAXIT = 100

contains

  !> The one interface: P, c_s (and, for the table, T and the clamp counts) of every particle.
  subroutine eos_evaluate(kind, params, n, rho, u, ye, temp, pres, cs, nr, nt, ny, logrho, logtemp, &
                          yeax, logpress, logenergy, logcs2, energy_shift, nbad, nclamp)
    integer, intent(in) :: kind, n, nr, nt, ny
    real(dp), intent(in) :: params(4), rho(n), ye(n), logrho(nr), logtemp(nt), yeax(ny)
    real(dp), intent(in) :: logpress(nr, nt, ny), logenergy(nr, nt, ny), logcs2(nr, nt, ny), energy_shift
    real(dp), intent(inout) :: u(n), temp(n), pres(n), cs(n)
    integer, intent(out) :: nbad
    integer, intent(inout) :: nclamp(3)
    if (kind == EOS_TABLE) then
      call eos_table_update(n, rho, u, ye, temp, pres, cs, nr, nt, ny, logrho, logtemp, yeax, &
                            logpress, logenergy, logcs2, energy_shift, nbad, nclamp)
    else
      call eos_update(kind, params, n, rho, u, pres, cs, nbad)
    end if
  end subroutine eos_evaluate

  subroutine eos_update(kind, params, n, rho, u, pres, cs, nbad)
    integer, intent(in) :: kind, n
    real(dp), intent(in) :: params(4), rho(n)
    real(dp), intent(inout) :: u(n)
    real(dp), intent(out) :: pres(n), cs(n)
    integer, intent(out) :: nbad
    integer :: a
    real(dp) :: gam
    gam = params(1)
    nbad = 0
    !$omp parallel do schedule(static) default(none) shared(kind, params, n, rho, u, pres, cs, gam) &
    !$omp private(a) reduction(+:nbad)
    do a = 1, n
      if (.not. (rho(a) > 0.0_dp .and. u(a) >= 0.0_dp)) then   ! NaN fails both tests
        nbad = nbad + 1
        pres(a) = 0.0_dp
        cs(a) = 0.0_dp
        cycle
      end if
      select case (kind)
      case (EOS_POLYTROPE)
        pres(a) = params(2)*rho(a)**gam
        u(a) = pres(a)/((gam - 1.0_dp)*rho(a))
      case default
        pres(a) = (gam - 1.0_dp)*rho(a)*u(a)
      end select
      cs(a) = sqrt(gam*pres(a)/rho(a))
    end do
    !$omp end parallel do
  end subroutine eos_update

  !> P (dyn/cm^2), T (K) and c_s (cm/s) from rho (g/cm^3), u (erg/g) and Ye; temp holds the
  !> previous T on entry (the inversion's first guess; <= 0 or outside the table: the middle
  !> of the T axis). The axes must be uniform (the reader checks): cells are found by
  !> arithmetic. logenergy is log10(u + energy_shift). nclamp(1:3) = particles whose rho, T
  !> (u below or above the table at that rho, Ye) or Ye lay outside the table and were held
  !> at its edge; nbad = particles with rho <= 0, u < 0 or a NaN (P = c_s = 0 there).
  subroutine eos_table_update(n, rho, u, ye, temp, pres, cs, nr, nt, ny, logrho, logtemp, yeax, &
                              logpress, logenergy, logcs2, energy_shift, nbad, nclamp)
    integer, intent(in) :: n, nr, nt, ny
    real(dp), intent(in) :: rho(n), u(n), ye(n), logrho(nr), logtemp(nt), yeax(ny)
    real(dp), intent(in) :: logpress(nr, nt, ny), logenergy(nr, nt, ny), logcs2(nr, nt, ny)
    real(dp), intent(in) :: energy_shift
    real(dp), intent(inout) :: temp(n), pres(n), cs(n)
    integer, intent(out) :: nbad
    integer, intent(inout) :: nclamp(3)
    integer :: a, ir, it, iy, iter, c1, c2, c3
    real(dp) :: dr, dt, dy, lr, y, fr, fy, ft, target, lo, hi, lt, ltn, g, dg, elo, ehi, v, dv
    dr = (logrho(nr) - logrho(1))/real(nr - 1, dp)
    dt = (logtemp(nt) - logtemp(1))/real(nt - 1, dp)
    dy = (yeax(ny) - yeax(1))/real(ny - 1, dp)
    nbad = 0
    c1 = 0
    c2 = 0
    c3 = 0
    !$omp parallel do schedule(static) default(none) &
    !$omp shared(n, rho, u, ye, temp, pres, cs, nr, nt, ny, logrho, logtemp, yeax, logpress, &
    !$omp        logenergy, logcs2, energy_shift, dr, dt, dy) &
    !$omp private(a, ir, it, iy, iter, lr, y, fr, fy, ft, target, lo, hi, lt, ltn, g, dg, elo, &
    !$omp         ehi, v, dv) reduction(+:nbad, c1, c2, c3)
    do a = 1, n
      if (.not. (rho(a) > 0.0_dp .and. u(a) >= 0.0_dp .and. abs(ye(a)) <= huge(1.0_dp))) then
        nbad = nbad + 1           ! NaN fails every test
        pres(a) = 0.0_dp
        cs(a) = 0.0_dp
        cycle
      end if
      lr = log10(rho(a))
      if (lr < logrho(1) .or. lr > logrho(nr)) c1 = c1 + 1
      lr = min(max(lr, logrho(1)), logrho(nr))
      y = ye(a)
      if (y < yeax(1) .or. y > yeax(ny)) c3 = c3 + 1
      y = min(max(y, yeax(1)), yeax(ny))
      call cell(lr, logrho(1), dr, nr, ir, fr)
      call cell(y, yeax(1), dy, ny, iy, fy)
      ! u -> log10 T at this (rho, Ye): logenergy is piecewise linear in log T along the
      ! column, so Newton is exact within a cell; bisection whenever it would leave the bracket
      lo = logtemp(1)
      hi = logtemp(nt)
      elo = bilin(ir, fr, 1, iy, fy, nr, nt, ny, logenergy)
      ehi = bilin(ir, fr, nt, iy, fy, nr, nt, ny, logenergy)
      if (u(a) + energy_shift > 0.0_dp) then
        target = log10(u(a) + energy_shift)
      else
        target = -huge(1.0_dp)
      end if
      if (target <= elo) then
        lt = lo
        if (target < elo) c2 = c2 + 1
      else if (target >= ehi) then
        lt = hi
        if (target > ehi) c2 = c2 + 1
      else
        lt = 0.5_dp*(lo + hi)
        if (temp(a) > 0.0_dp) then
          ltn = log10(temp(a)/MEV_K)
          if (ltn > lo .and. ltn < hi) lt = ltn
        end if
        do iter = 1, MAXIT
          call cell(lt, logtemp(1), dt, nt, it, ft)
          call interp3(ir, fr, it, ft, iy, fy, nr, nt, ny, logenergy, v, dv)
          g = v - target
          if (g == 0.0_dp) exit
          if (g < 0.0_dp) then
            lo = lt
          else
            hi = lt
          end if
          dg = dv/dt
          ltn = 0.5_dp*(lo + hi)
          if (dg > 0.0_dp) then
            if (lt - g/dg > lo .and. lt - g/dg < hi) ltn = lt - g/dg
          end if
          if (abs(ltn - lt) <= 1.0e-13_dp*(1.0_dp + abs(lt)) .or. hi - lo <= 1.0e-14_dp*(1.0_dp + abs(lt))) then
            lt = ltn
            exit
          end if
          lt = ltn
        end do
      end if
      call cell(lt, logtemp(1), dt, nt, it, ft)
      call interp3(ir, fr, it, ft, iy, fy, nr, nt, ny, logpress, v, dv)
      pres(a) = 10.0_dp**v
      call interp3(ir, fr, it, ft, iy, fy, nr, nt, ny, logcs2, v, dv)
      cs(a) = sqrt(10.0_dp**v)
      temp(a) = MEV_K*10.0_dp**lt
    end do
    !$omp end parallel do
    nclamp(1) = c1
    nclamp(2) = c2
    nclamp(3) = c3
  end subroutine eos_table_update

  !> the cell i (1 <= i <= n - 1) of a uniform axis x0 + (i - 1) dx holding x, and the
  !> fraction f of the way across it (x within the axis: f in [0, 1])
  pure subroutine cell(x, x0, dx, n, i, f)
    real(dp), intent(in) :: x, x0, dx
    integer, intent(in) :: n
    integer, intent(out) :: i
    real(dp), intent(out) :: f
    i = max(1, min(n - 1, int((x - x0)/dx) + 1))
    f = min(max((x - x0)/dx - real(i - 1, dp), 0.0_dp), 1.0_dp)
  end subroutine cell

  !> bilinear in (rho, Ye) at the T node k
  pure real(dp) function bilin(ir, fr, k, iy, fy, nr, nt, ny, tab)
    integer, intent(in) :: ir, k, iy, nr, nt, ny
    real(dp), intent(in) :: fr, fy, tab(nr, nt, ny)
    bilin = (1.0_dp - fy)*((1.0_dp - fr)*tab(ir, k, iy) + fr*tab(ir + 1, k, iy)) &
            + fy*((1.0_dp - fr)*tab(ir, k, iy + 1) + fr*tab(ir + 1, k, iy + 1))
  end function bilin

  !> trilinear value v and dv/dft (per cell fraction in log T)
  pure subroutine interp3(ir, fr, it, ft, iy, fy, nr, nt, ny, tab, v, dv)
    integer, intent(in) :: ir, it, iy, nr, nt, ny
    real(dp), intent(in) :: fr, ft, fy, tab(nr, nt, ny)
    real(dp), intent(out) :: v, dv
    real(dp) :: b0, b1
    b0 = bilin(ir, fr, it, iy, fy, nr, nt, ny, tab)
    b1 = bilin(ir, fr, it + 1, iy, fy, nr, nt, ny, tab)
    v = b0 + ft*(b1 - b0)
    dv = b1 - b0
  end subroutine interp3

end module sph_eos
