! filter_pair: sph_neighbours' per-pair step of the list filter, included (not compiled alone)
! in sph_neighbours, which exports it with list_filter, and in sph_iad, whose IAD0 loop
! filters the superset lists pair by pair: as a call per pair across files (gfortran inlines
! only within a file) it made that pass 12% slower. The host must use dp (sph_kinds).

  !> One step of the filter: b, at squared distance r2 from a, stays in a's segment if
  !> r < 2 max(h_a, h_b); kept ones are compacted in place to nlist(off + kept), kept counting
  !> them. (The IAD0 loop of sph_iad calls it per pair, with the r2 it computes anyway.)
  pure subroutine filter_pair(b, r2, ha, hb, off, kept, nlist, keep)
    integer, intent(in) :: b
    real(dp), intent(in) :: r2, ha, hb
    integer(8), intent(in) :: off
    integer, intent(inout) :: kept, nlist(*)
    logical, intent(out) :: keep
    real(dp) :: hm
    hm = 2.0_dp*max(ha, hb)
    keep = r2 < hm*hm
    if (keep) then
      kept = kept + 1
      nlist(off + kept) = b
    end if
  end subroutine filter_pair
