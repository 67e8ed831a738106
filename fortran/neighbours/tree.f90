! sph_tree: a k-d tree whose leaves are the linked cells of the neighbour search.
!
! The tree is built by median splits along the widest axis until a node holds at most
! `leafsize` particles, so its depth follows the particle distribution: a density contrast of
! 1e4 costs no more than a uniform set (a fixed cell grid would hold thousands of particles per
! cell in the dense part). Building is O(N log N); a query is O(log N + neighbours).
! The build returns the permutation `order`: the Python side reorders the particles by it,
! after which node i covers the contiguous particles node_start(i)..node_end(i), so the pair
! loops stream memory. Each node keeps the bounding box of its particles and the largest h in
! it (refreshed by tree_update_hmax), which the symmetric search r < 2 max(h_a, h_b) of
! sph_neighbours needs; tree_gather serves single particles.
! Periodic axes use the minimum image; the caller guarantees 2 h < L/2 on them.
module sph_tree
  use sph_kinds, only: dp
  implicit none
  private
  public :: tree_refit, tree_ranges, tree_build, tree_capacity, tree_update_hmax, tree_gather, min_image

  integer, parameter :: stack_size = 256

contains

  ! min_image (public), compiled here and, for inlining, into sph_neighbours as well
  include 'min_image.inc'

  !> Squared distance from point x to the box [lo, hi] (minimum image on periodic axes).
  pure function box_dist2(x, lo, hi, boxsize, periodic) result(d2)
    real(dp), intent(in) :: x(3), lo(3), hi(3), boxsize(3)
    integer, intent(in) :: periodic(3)
    real(dp) :: d2, d, c, half
    integer :: k
    d2 = 0.0_dp
    do k = 1, 3
      c = 0.5_dp*(lo(k) + hi(k))
      half = 0.5_dp*(hi(k) - lo(k))
      d = abs(x(k) - c)
      if (periodic(k) /= 0) d = min(d, abs(boxsize(k) - d))
      d = d - half
      if (d > 0.0_dp) d2 = d2 + d*d
    end do
  end function box_dist2

  !> The number of nodes tree_build makes for n distinct points: a node of m > leafsize
  !> particles splits into ceil(m/2) and floor(m/2), so the sizes on each level take at most
  !> two values, s and s + 1, and the count follows level by level (O(log n)). Coincident
  !> particles, which cannot be split, only make fewer nodes: this is the capacity maxnode.
  pure function tree_capacity(n, leafsize) result(maxnode)
    integer, intent(in) :: n, leafsize
    integer :: maxnode
    integer(8) :: clo, chi, nlo, nhi, total
    integer :: s, k, m, c
    s = max(n, 0)
    clo = 1
    chi = 0
    total = 0
    do while (clo + chi > 0)
      total = total + clo + chi
      nlo = 0
      nhi = 0
      ! children of the sizes s (clo nodes) and s + 1 (chi nodes) that split
      do k = 0, 1
        m = s + k
        if (m <= max(leafsize, 1)) cycle
        do c = 0, 1
          ! child sizes (m+1)/2 and m/2, each either s/2 or s/2 + 1
          if ((m + 1 - c)/2 == s/2) then
            nlo = nlo + merge(clo, chi, k == 0)
          else
            nhi = nhi + merge(clo, chi, k == 0)
          end if
        end do
      end do
      s = s/2
      clo = nlo
      chi = nhi
    end do
    maxnode = int(min(total, int(huge(1), 8)))
  end function tree_capacity

  !> Build the tree over pos(:, 1:n). On return order(1:n) is the tree order (1-based), and
  !> nodes 1..nnode describe ranges of that order. The partition is tree_ranges' (it depends
  !> on n and leafsize alone); each node, parents first, is split at its middle along its
  !> box's longest axis by a partial sort of its range. ierr = 1 if maxnode is too small.
  subroutine tree_build(n, ndim, pos, leafsize, maxnode, order, node_lo, node_hi, node_start, &
                        node_end, node_child, nnode, ierr)
    integer, intent(in) :: n, ndim, leafsize, maxnode
    real(dp), intent(in) :: pos(3, n)
    integer, intent(out) :: order(n), node_start(maxnode), node_end(maxnode)
    integer, intent(out) :: node_child(2, maxnode), nnode, ierr
    real(dp), intent(out) :: node_lo(3, maxnode), node_hi(3, maxnode)
    integer :: nd, i, axis, s, e
    real(dp) :: lo(3), hi(3)

    call tree_ranges(n, leafsize, maxnode, node_start, node_end, node_child, nnode, ierr)
    if (ierr /= 0) return
    do i = 1, n
      order(i) = i
    end do
    ! a node's range is final once its parent (a smaller id) has been split
    do nd = 1, nnode
      s = node_start(nd)
      e = node_end(nd)
      lo = pos(:, order(s))
      hi = lo
      do i = s + 1, e
        lo = min(lo, pos(:, order(i)))
        hi = max(hi, pos(:, order(i)))
      end do
      node_lo(:, nd) = lo
      node_hi(:, nd) = hi
      if (node_child(1, nd) == 0) cycle
      axis = maxloc(hi(1:ndim) - lo(1:ndim), dim=1)
      call select_kth(n, pos, axis, order, s, e, node_end(node_child(1, nd)))
    end do
  end subroutine tree_build

  !> Partial sort of order(s:e) by pos(axis, .) placing the k-th smallest at k (Wirth).
  subroutine select_kth(n, pos, axis, order, s, e, k)
    integer, intent(in) :: n, axis, s, e, k
    real(dp), intent(in) :: pos(3, n)
    integer, intent(inout) :: order(n)
    integer :: l, r, i, j, tmp
    real(dp) :: pivot
    l = s
    r = e
    do while (l < r)
      pivot = pos(axis, order(k))
      i = l
      j = r
      do
        do while (pos(axis, order(i)) < pivot)
          i = i + 1
        end do
        do while (pivot < pos(axis, order(j)))
          j = j - 1
        end do
        if (i <= j) then
          tmp = order(i)
          order(i) = order(j)
          order(j) = tmp
          i = i + 1
          j = j - 1
        end if
        if (i > j) exit
      end do
      if (j < k) l = i
      if (k < i) r = j
    end do
  end subroutine select_kth

  !> The partition of tree_build: node ranges and children only, which depend on n and
  !> leafsize alone (ranges of more than leafsize split at the middle, ids in depth-first
  !> order, children after their parent). With the particles in the order of a build it is
  !> that build's tree, so a restarted run refits the tree of the run it continues.
  !> ierr = 1 if maxnode or the stack is too small.
  subroutine tree_ranges(n, leafsize, maxnode, node_start, node_end, node_child, nnode, ierr)
    integer, intent(in) :: n, leafsize, maxnode
    integer, intent(out) :: node_start(maxnode), node_end(maxnode), node_child(2, maxnode)
    integer, intent(out) :: nnode, ierr
    integer :: stack(stack_size), top, nd, mid, s, e
    ierr = 0
    nnode = 1
    node_start(1) = 1
    node_end(1) = n
    top = 1
    stack(1) = 1
    do while (top > 0)
      nd = stack(top)
      top = top - 1
      s = node_start(nd)
      e = node_end(nd)
      node_child(:, nd) = 0
      if (e - s + 1 <= max(leafsize, 1)) cycle
      if (nnode + 2 > maxnode .or. top + 2 > stack_size) then
        ierr = 1
        return
      end if
      mid = (s + e)/2
      node_child(1, nd) = nnode + 1
      node_child(2, nd) = nnode + 2
      node_start(nnode + 1) = s
      node_end(nnode + 1) = mid
      node_start(nnode + 2) = mid + 1
      node_end(nnode + 2) = e
      stack(top + 1) = nnode + 2
      stack(top + 2) = nnode + 1
      top = top + 2
      nnode = nnode + 2
    end do
  end subroutine tree_ranges

  !> Refit: the node boxes recomputed for the particles' current positions, the tree's
  !> partition (node_start, node_end, node_child) kept (children always have larger ids
  !> than their parent: one backward sweep). cost: the sum over leaves of the particle count
  !> times the volume of the leaf box padded by pad on every side, over the first ndim axes
  !> (what a neighbour walk from the leaf scans, up to a constant): the caller compares it
  !> with its value right after the last build to decide when to build again.
  subroutine tree_refit(n, ndim, pos, nnode, node_start, node_end, node_child, pad, node_lo, &
                        node_hi, cost)
    integer, intent(in) :: n, ndim, nnode
    real(dp), intent(in) :: pos(3, n), pad
    integer, intent(in) :: node_start(nnode), node_end(nnode), node_child(2, nnode)
    real(dp), intent(inout) :: node_lo(3, nnode), node_hi(3, nnode)
    real(dp), intent(out) :: cost
    integer :: nd, i, c1, c2
    real(dp) :: lo(3), hi(3)
    cost = 0.0_dp
    do nd = nnode, 1, -1
      c1 = node_child(1, nd)
      if (c1 == 0) then
        lo = pos(:, node_start(nd))
        hi = lo
        do i = node_start(nd) + 1, node_end(nd)
          lo = min(lo, pos(:, i))
          hi = max(hi, pos(:, i))
        end do
        cost = cost + (node_end(nd) - node_start(nd) + 1)*product(hi(1:ndim) - lo(1:ndim) + 2.0_dp*pad)
      else
        c2 = node_child(2, nd)
        lo = min(node_lo(:, c1), node_lo(:, c2))
        hi = max(node_hi(:, c1), node_hi(:, c2))
      end if
      node_lo(:, nd) = lo
      node_hi(:, nd) = hi
    end do
  end subroutine tree_refit

  !> Largest smoothing length below each node (particles already in tree order).
  subroutine tree_update_hmax(n, h, nnode, node_start, node_end, node_child, node_hmax)
    integer, intent(in) :: n, nnode
    real(dp), intent(in) :: h(n)
    integer, intent(in) :: node_start(nnode), node_end(nnode), node_child(2, nnode)
    real(dp), intent(out) :: node_hmax(nnode)
    integer :: nd
    ! children always have larger ids than their parent: sweep backwards
    do nd = nnode, 1, -1
      if (node_child(1, nd) == 0) then
        node_hmax(nd) = maxval(h(node_start(nd):node_end(nd)))
      else
        node_hmax(nd) = max(node_hmax(node_child(1, nd)), node_hmax(node_child(2, nd)))
      end if
    end do
  end subroutine tree_update_hmax

  !> Particles within `radius` of x (gather). Writes up to `cap` indices and squared
  !> distances; nfound is the true count (nfound > cap: the caller must grow its buffers).
  subroutine tree_gather(x, radius, n, pos, nnode, node_lo, node_hi, node_start, node_end, &
                         node_child, boxsize, periodic, cap, idx, dist2, nfound)
    real(dp), intent(in) :: x(3), radius
    integer, intent(in) :: n, nnode, cap
    real(dp), intent(in) :: pos(3, n), node_lo(3, nnode), node_hi(3, nnode), boxsize(3)
    integer, intent(in) :: node_start(nnode), node_end(nnode), node_child(2, nnode), periodic(3)
    integer, intent(out) :: idx(cap), nfound
    real(dp), intent(out) :: dist2(cap)
    integer :: stack(stack_size), top, nd, b
    real(dp) :: r2max, dx(3), r2
    r2max = radius*radius
    nfound = 0
    top = 1
    stack(1) = 1
    do while (top > 0)
      nd = stack(top)
      top = top - 1
      if (box_dist2(x, node_lo(:, nd), node_hi(:, nd), boxsize, periodic) >= r2max) cycle
      if (node_child(1, nd) == 0) then
        do b = node_start(nd), node_end(nd)
          dx = x - pos(:, b)
          call min_image(dx, boxsize, periodic)
          r2 = dx(1)*dx(1) + dx(2)*dx(2) + dx(3)*dx(3)
          if (r2 < r2max) then
            nfound = nfound + 1
            if (nfound <= cap) then
              idx(nfound) = b
              dist2(nfound) = r2
            end if
          end if
        end do
      else
        stack(top + 1) = node_child(2, nd)
        stack(top + 2) = node_child(1, nd)
        top = top + 2
      end if
    end do
  end subroutine tree_gather

end module sph_tree
