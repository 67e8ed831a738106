! sph_blocks: the per-particle bookkeeping of one block-step substep in one pass over the
! particles (pysph_iad.timestepping.blocksteps.block_substep): the opening kicks of the steps that start
! now, the drift of everyone to the next end of a step (periodic axes folded back as numpy's
! mod does: fmod, then the divisor added to a remainder of the other sign), the drift of
! rho, h and the IAD coefficients, and the prediction of v and u to the new time from the
! middle of each particle's step. Times are ticks of a block: t = t_start + length (tick /
! ticks).
! The density drift: with the summation density, rho *= f = exp(x), x = drho/dt / rho dt
! clipped to [-0.5, 0.5], h *= f^(-1/ndim), c_ij *= f^(2/ndim) (one exp per particle: e =
! exp(x/ndim)); with the integrated density (continuity /= 0) ln rho follows each particle's
! own kick-drift-kick: a step that opens now takes the rate r = drho/dt / rho of its last
! evaluation (rho its closed value) and kicks rho_half = rho exp(r (t1 - t0)/2), and every
! particle's rho is its prediction rho_half exp((t - t_mid) r), reached as the last one times
! exp(r dt) (the ratio of the two predictions); its h and c_ij follow the same factor.
module sph_blocks
  use sph_kinds, only: dp
  implicit none
  private
  public :: block_drift

contains

  pure real(dp) function tick_time(tick, t_start, length, ticks) result(t)
    integer(8), intent(in) :: tick
    real(dp), intent(in) :: t_start, length, ticks
    t = t_start + length*(real(tick, dp)/ticks)
  end function tick_time

  pure real(dp) function fold(x, lo, size) result(y)
    real(dp), intent(in) :: x, lo, size
    real(dp) :: r
    r = mod(x - lo, size)
    if (r /= 0.0_dp) then
      if ((r < 0.0_dp) .neqv. (size < 0.0_dp)) r = r + size
    else
      r = sign(0.0_dp, size)
    end if
    y = lo + r
  end function fold

  subroutine block_drift(n, ndim, tick, tick_next, t_start, length, ticks, box_lo, box_size, &
                         periodic, tick0, tick1, pos, vel, acc, u, dudt, rho, drhodt, h, cij, &
                         vel_pred, u_pred, active, continuity, rho_half, rho_rate)
    integer, intent(in) :: n, ndim, periodic(3), continuity
    integer(8), intent(in) :: tick, tick_next, tick0(n), tick1(n)
    real(dp), intent(in) :: t_start, length, ticks, box_lo(3), box_size(3)
    real(dp), intent(in) :: acc(3, n), dudt(n), drhodt(n)
    real(dp), intent(inout) :: pos(3, n), vel(3, n), u(n), rho(n), h(n), cij(6, n)
    real(dp), intent(out) :: vel_pred(3, n), u_pred(n)
    integer(1), intent(out) :: active(n)
    ! continuity /= 0 only: the half-step rho and the rate of ln rho of each particle's step
    real(dp), intent(inout) :: rho_half(n), rho_rate(n)
    integer :: a, k
    real(dp) :: dt, now, half, x, e, lag, t0, t1, rate
    dt = tick_time(tick_next, t_start, length, ticks) - tick_time(tick, t_start, length, ticks)
    now = tick_time(tick_next, t_start, length, ticks)
    !$omp parallel do if (n >= 4096) schedule(static) default(none) &
    !$omp shared(n, ndim, tick, tick_next, t_start, length, ticks, box_lo, box_size, periodic, &
    !$omp        tick0, tick1, pos, vel, acc, u, dudt, rho, drhodt, h, cij, vel_pred, u_pred, &
    !$omp        active, dt, now, continuity, rho_half, rho_rate) &
    !$omp private(a, k, half, x, e, lag, t0, t1, rate)
    do a = 1, n
      t0 = tick_time(tick0(a), t_start, length, ticks)
      t1 = tick_time(tick1(a), t_start, length, ticks)
      lag = now - 0.5_dp*(t0 + t1)
      if (tick0(a) == tick) then          ! the opening half kick of a step starting now
        half = 0.5_dp*(t1 - t0)
        vel(:, a) = vel(:, a) + half*acc(:, a)
        u(a) = u(a) + half*dudt(a)
        if (continuity /= 0) then
          rate = drhodt(a)/rho(a)
          rho_rate(a) = rate
          rho_half(a) = rho(a)*exp(half*rate)
        end if
      end if
      do k = 1, 3
        pos(k, a) = pos(k, a) + dt*vel(k, a)
        if (periodic(k) /= 0) pos(k, a) = fold(pos(k, a), box_lo(k), box_size(k))
      end do
      ! the density's factor over the substep, exp(x), from one exp: e = exp(x/ndim); with
      ! the integrated rho, x = r dt takes its prediction rho_half exp((t - t_mid) r) from the
      ! last one (or, for a step that opens now, from its closed value) exactly, to rounding
      if (continuity /= 0) then
        x = rho_rate(a)*dt
      else
        x = max(-0.5_dp, min(0.5_dp, drhodt(a)/rho(a)*dt))
      end if
      e = exp(x/ndim)
      if (ndim == 3) then
        rho(a) = rho(a)*(e*e*e)
      else
        rho(a) = rho(a)*(e*e)
      end if
      h(a) = h(a)/e
      cij(:, a) = cij(:, a)*(e*e)
      vel_pred(:, a) = vel(:, a) + lag*acc(:, a)
      u_pred(a) = u(a) + lag*dudt(a)
      active(a) = merge(1_1, 0_1, tick1(a) == tick_next)
    end do
    !$omp end parallel do
  end subroutine block_drift

end module sph_blocks
