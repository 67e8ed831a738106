! sph_sums: whole-state passes that run every step or substep, where a numpy expression would
! make one serial pass (or several) over every particle: the conserved quantities (the
! driver's diagnostics row and energy guard; pysph_iad.io.diagnostics.conserved), and a field
! to a power (the generalised volumes' estimator X = V^p, pysph_iad.timestepping.step.VolumeElements).
!
! The conserved quantities:
! A particle inside its block step (open(a) /= 0) counts with its predicted v and u at the
! current time, the others with their own (pysph_iad.timestepping.blocksteps.synchronised), so no copy of
! the state is made. The loop is serial, in the particles' order: the sums do not depend on
! the thread count (a run's diagnostics are the same for any), and one pass over ~20 doubles
! per particle is a small part of a substep.
module sph_sums
  use, intrinsic :: iso_c_binding, only: c_double
  use sph_kinds, only: dp
  implicit none
  private
  public :: state_sums, field_power

  interface
    !> libm's pow itself, the one numpy's v ** p calls
    pure function libm_pow(x, y) result(z) bind(C, name="pow")
      import :: c_double
      real(c_double), value, intent(in) :: x, y
      real(c_double) :: z
    end function libm_pow
  end interface

contains

  !> sums(1:13) = E_kin, E_int, E_pot (1/2 sum m phi), p (3), L = sum m x x v (3),
  !> sum m x (3), sum m.
  subroutine state_sums(n, mass, pos, vel, vel_pred, u, u_pred, phi, open, sums)
    integer, intent(in) :: n
    real(dp), intent(in) :: mass(n), pos(3, n), vel(3, n), vel_pred(3, n), u(n), u_pred(n), phi(n)
    integer(1), intent(in) :: open(n)
    real(dp), intent(out) :: sums(13)
    integer :: a
    real(dp) :: v(3), m, ua, ek, ei, ep, p(3), l(3), mx(3), ms
    ek = 0.0_dp
    ei = 0.0_dp
    ep = 0.0_dp
    p = 0.0_dp
    l = 0.0_dp
    mx = 0.0_dp
    ms = 0.0_dp
    do a = 1, n
      m = mass(a)
      if (open(a) /= 0) then
        v = vel_pred(:, a)
        ua = u_pred(a)
      else
        v = vel(:, a)
        ua = u(a)
      end if
      ek = ek + m*(v(1)*v(1) + v(2)*v(2) + v(3)*v(3))
      ei = ei + m*ua
      ep = ep + m*phi(a)
      p = p + m*v
      l(1) = l(1) + m*(pos(2, a)*v(3) - pos(3, a)*v(2))
      l(2) = l(2) + m*(pos(3, a)*v(1) - pos(1, a)*v(3))
      l(3) = l(3) + m*(pos(1, a)*v(2) - pos(2, a)*v(1))
      mx = mx + m*pos(:, a)
      ms = ms + m
    end do
    sums = [0.5_dp*ek, ei, 0.5_dp*ep, p, l, mx, ms]
  end subroutine state_sums

  !> out = v**p, in parallel (each element on its own: the same for any thread count), with
  !> libm's pow, numpy's: bit for bit its v ** p (gfortran's own v**p differs by 1 ulp in a
  !> quarter of the values, which moved the runs' results).
  subroutine field_power(n, v, p, out)
    integer, intent(in) :: n
    real(dp), intent(in) :: v(n), p
    real(dp), intent(out) :: out(n)
    integer :: a
    !$omp parallel do if (n >= 4096) schedule(static) default(none) shared(n, v, p, out) private(a)
    do a = 1, n
      out(a) = libm_pow(v(a), p)
    end do
    !$omp end parallel do
  end subroutine field_power

end module sph_sums
