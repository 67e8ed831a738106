! min_image: the minimum-image separation on periodic axes, included (not compiled alone) in
! sph_tree, which exports it, and in sph_neighbours, whose filter runs it once per pair:
! gfortran inlines only within a source file, and a call per pair made the filter pass 30%
! slower when it moved out of sph_tree. The host must use dp (sph_kinds).

  !> Minimum-image separation vector on the periodic axes.
  pure subroutine min_image(dx, boxsize, periodic)
    real(dp), intent(inout) :: dx(3)
    real(dp), intent(in) :: boxsize(3)
    integer, intent(in) :: periodic(3)
    integer :: k
    ! positions are kept inside the box, so |dx| < L and one shift suffices (no division:
    ! this runs once per candidate pair)
    do k = 1, 3
      if (periodic(k) /= 0) then
        if (dx(k) > 0.5_dp*boxsize(k)) then
          dx(k) = dx(k) - boxsize(k)
        else if (dx(k) < -0.5_dp*boxsize(k)) then
          dx(k) = dx(k) + boxsize(k)
        end if
      end if
    end do
  end subroutine min_image
