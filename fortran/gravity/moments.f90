! sph_grav_moments: the gravity tree's nodes and their multipole moments.
!
! The octree is built for each call over an index permutation of the particles (any input
! order; O(N log N)): cells are split into their non-empty octants until they hold at most
! `leafsize` particles (build_octree). Each node keeps its mass, centre of mass (com), traceless
! quadrupole about the com, the bounding box of its particles and their largest h, and the
! squared opening radius r_crit = s/theta + |com - c| (s the cell side, c its geometric centre:
! Barnes 1994) (node_moments). The same moments also run on the neighbour search's k-d tree
! (sph_gravity's grav_kdtree). The node layout below is shared with sph_grav_walk.
module sph_grav_moments
  use sph_kinds, only: dp
  implicit none
  private
  public :: gather_ordered, build_octree, node_moments

  !> Cells are split no further than this (coincident particles end in one larger leaf).
  integer, parameter :: max_depth = 60
  ! layout of the packed per-node reals (one node's data share a few cache lines in the walk)
  integer, parameter, public :: R_COM = 1, R_M = 4, R_RC2 = 5, R_HMAX = 6, R_LO = 7, R_HI = 10, R_Q = 13, &
                                NRD = 18
  ! and of the per-node integers: first and last particle (tree order), first child (0: a
  ! leaf; the children are contiguous), next node of the depth-first walk past this subtree
  integer, parameter, public :: I_START = 1, I_END = 2, I_FIRST = 3, I_NEXT = 4, NID = 4

contains

  !> Positions, masses and h in the walk's particle order (node ranges then index them directly).
  pure subroutine gather_ordered(n, order, pos, mass, h, xs, ms, hs)
    integer, intent(in) :: n, order(n)
    real(dp), intent(in) :: pos(3, n), mass(n), h(n)
    real(dp), intent(out) :: xs(3, n), ms(n), hs(n)
    integer :: i
    do i = 1, n
      xs(:, i) = pos(:, order(i))
      ms(i) = mass(order(i))
      hs(i) = h(order(i))
    end do
  end subroutine gather_ordered

  !> Top-down octree: each cell with more than leafsize particles is split into its non-empty
  !> octants (a counting sort of its range of `order`), breadth first, so a parent's id is
  !> below its children's and siblings are contiguous. O(N log N) for any ordering of pos.
  !> Returns the tree order, the node integers (ni) and each cell's geometric centre and
  !> half-side (for the opening criterion).
  subroutine build_octree(n, pos, leafsize, order, ni, cen, half, nnode, ierr)
    integer, intent(in) :: n, leafsize
    real(dp), intent(in) :: pos(3, n)
    integer, allocatable, intent(out) :: order(:), ni(:, :)
    real(dp), allocatable, intent(out) :: cen(:, :), half(:)
    integer, intent(out) :: nnode, ierr
    integer, allocatable :: tmp(:), oct(:), lev(:), itmp(:, :)
    real(dp), allocatable :: rtmp(:, :)
    integer :: cap, k, s, e, i, o, c, cnt(8), off(8), fill(8), j, prev
    real(dp) :: lo(3), hi(3), hc

    cap = max(64, 2*(n/max(leafsize, 1)) + 64)
    allocate (order(n), tmp(n), oct(n), ni(NID, cap), lev(cap), cen(3, cap), half(cap), stat=ierr)
    if (ierr /= 0) then
      ierr = 1
      return
    end if
    do i = 1, n
      order(i) = i
    end do
    lo = pos(:, 1)
    hi = pos(:, 1)
    do i = 2, n
      lo = min(lo, pos(:, i))
      hi = max(hi, pos(:, i))
    end do
    nnode = 1
    cen(:, 1) = 0.5_dp*(lo + hi)
    half(1) = 0.5_dp*maxval(hi - lo)*(1.0_dp + 1.0e-12_dp)
    if (half(1) <= 0.0_dp) half(1) = 1.0_dp   ! all particles coincide
    lev(1) = 0
    ni(:, 1) = [1, n, 0, 0]
    k = 0
    do while (k < nnode)
      k = k + 1
      s = ni(I_START, k)
      e = ni(I_END, k)
      if (e - s + 1 <= leafsize .or. lev(k) >= max_depth) cycle
      cnt = 0
      do i = s, e
        j = order(i)
        o = 1
        if (pos(1, j) > cen(1, k)) o = o + 1
        if (pos(2, j) > cen(2, k)) o = o + 2
        if (pos(3, j) > cen(3, k)) o = o + 4
        oct(i) = o
        cnt(o) = cnt(o) + 1
      end do
      off(1) = s
      do o = 2, 8
        off(o) = off(o - 1) + cnt(o - 1)
      end do
      fill = off
      do i = s, e
        tmp(fill(oct(i))) = order(i)
        fill(oct(i)) = fill(oct(i)) + 1
      end do
      order(s:e) = tmp(s:e)
      if (nnode + 8 > cap) then
        ! grow the node arrays by doubling (amortised O(1) per node)
        allocate (itmp(NID + 1, 2*cap), rtmp(4, 2*cap), stat=ierr)
        if (ierr /= 0) then
          ierr = 1
          return
        end if
        itmp(1:NID, 1:nnode) = ni(:, 1:nnode)
        itmp(NID + 1, 1:nnode) = lev(1:nnode)
        rtmp(1:3, 1:nnode) = cen(:, 1:nnode)
        rtmp(4, 1:nnode) = half(1:nnode)
        deallocate (ni, lev, cen, half)
        cap = 2*cap
        allocate (ni(NID, cap), lev(cap), cen(3, cap), half(cap), stat=ierr)
        if (ierr /= 0) then
          ierr = 1
          return
        end if
        ni(:, 1:nnode) = itmp(1:NID, 1:nnode)
        lev(1:nnode) = itmp(NID + 1, 1:nnode)
        cen(:, 1:nnode) = rtmp(1:3, 1:nnode)
        half(1:nnode) = rtmp(4, 1:nnode)
        deallocate (itmp, rtmp)
      end if
      ! children: contiguous ids; the walk's skip pointer of each is its next sibling, and
      ! that of the last one is the parent's (set already: parents come first)
      ni(I_FIRST, k) = nnode + 1
      hc = 0.5_dp*half(k)
      prev = 0
      do o = 1, 8
        if (cnt(o) == 0) cycle
        nnode = nnode + 1
        c = nnode
        ni(:, c) = [off(o), off(o) + cnt(o) - 1, 0, ni(I_NEXT, k)]
        if (prev /= 0) ni(I_NEXT, prev) = c
        prev = c
        half(c) = hc
        cen(1, c) = cen(1, k) + merge(hc, -hc, btest(o - 1, 0))
        cen(2, c) = cen(2, k) + merge(hc, -hc, btest(o - 1, 1))
        cen(3, c) = cen(3, k) + merge(hc, -hc, btest(o - 1, 2))
        lev(c) = lev(k) + 1
      end do
    end do
  end subroutine build_octree

  !> Mass, centre of mass, traceless quadrupole about it, bounding box of the particles and
  !> largest h of every node (leaves from their particles, the others from their children by
  !> the parallel-axis theorem, children after parents so a backward sweep suffices), and the
  !> squared critical distance of the opening test, r_crit = s/theta + |com - centre| with s
  !> the cell side (Barnes 1994: the offset of the centre of mass guards against a heavy
  !> clump in a corner of a large cell).
  subroutine node_moments(n, xs, ms, hs, theta, nnode, ni, cen, half, nr)
    integer, intent(in) :: n, nnode
    real(dp), intent(in) :: xs(3, n), ms(n), hs(n), theta, cen(3, nnode), half(nnode)
    integer, intent(in) :: ni(NID, nnode)
    real(dp), intent(out) :: nr(NRD, nnode)
    integer :: k, i, c, stop_at
    real(dp) :: m, com(3), q(6), d(3), d2, lo(3), hi(3), hm, rc
    do k = nnode, 1, -1
      if (ni(I_FIRST, k) == 0) then
        m = 0.0_dp
        com = 0.0_dp
        do i = ni(I_START, k), ni(I_END, k)
          m = m + ms(i)
          com = com + ms(i)*xs(:, i)
        end do
        if (m > 0.0_dp) then
          com = com/m
        else
          com = sum(xs(:, ni(I_START, k):ni(I_END, k)), dim=2)/real(ni(I_END, k) - ni(I_START, k) + 1, dp)
        end if
        q = 0.0_dp
        lo = xs(:, ni(I_START, k))
        hi = lo
        hm = 0.0_dp
        do i = ni(I_START, k), ni(I_END, k)
          d = xs(:, i) - com
          call add_quad(q, ms(i), d)
          lo = min(lo, xs(:, i))
          hi = max(hi, xs(:, i))
          hm = max(hm, hs(i))
        end do
      else
        stop_at = ni(I_NEXT, k)
        m = 0.0_dp
        com = 0.0_dp
        c = ni(I_FIRST, k)
        do while (c /= stop_at)
          m = m + nr(R_M, c)
          com = com + nr(R_M, c)*nr(R_COM:R_COM + 2, c)
          c = ni(I_NEXT, c)
        end do
        if (m > 0.0_dp) then
          com = com/m
        else
          com = cen(:, k)
        end if
        q = 0.0_dp
        lo = huge(1.0_dp)
        hi = -huge(1.0_dp)
        hm = 0.0_dp
        c = ni(I_FIRST, k)
        do while (c /= stop_at)
          q = q + nr(R_Q:R_Q + 5, c)
          call add_quad(q, nr(R_M, c), nr(R_COM:R_COM + 2, c) - com)
          lo = min(lo, nr(R_LO:R_LO + 2, c))
          hi = max(hi, nr(R_HI:R_HI + 2, c))
          hm = max(hm, nr(R_HMAX, c))
          c = ni(I_NEXT, c)
        end do
      end if
      nr(R_COM:R_COM + 2, k) = com
      nr(R_M, k) = m
      nr(R_Q:R_Q + 5, k) = q
      nr(R_LO:R_LO + 2, k) = lo
      nr(R_HI:R_HI + 2, k) = hi
      nr(R_HMAX, k) = hm
      d = com - cen(:, k)
      d2 = d(1)*d(1) + d(2)*d(2) + d(3)*d(3)
      if (theta > 0.0_dp) then
        rc = 2.0_dp*half(k)/theta + sqrt(d2)
        nr(R_RC2, k) = rc*rc
      else
        nr(R_RC2, k) = huge(1.0_dp)     ! theta = 0: open everything (direct summation)
      end if
    end do
  end subroutine node_moments

  !> q += m (3 d d - |d|^2 I), stored as xx, yy, zz, xy, xz, yz.
  pure subroutine add_quad(q, m, d)
    real(dp), intent(inout) :: q(6)
    real(dp), intent(in) :: m, d(3)
    real(dp) :: d2
    d2 = d(1)*d(1) + d(2)*d(2) + d(3)*d(3)
    q(1) = q(1) + m*(3.0_dp*d(1)*d(1) - d2)
    q(2) = q(2) + m*(3.0_dp*d(2)*d(2) - d2)
    q(3) = q(3) + m*(3.0_dp*d(3)*d(3) - d2)
    q(4) = q(4) + 3.0_dp*m*d(1)*d(2)
    q(5) = q(5) + 3.0_dp*m*d(1)*d(3)
    q(6) = q(6) + 3.0_dp*m*d(2)*d(3)
  end subroutine add_quad

end module sph_grav_moments
