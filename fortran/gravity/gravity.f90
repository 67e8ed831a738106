! sph_gravity: self-gravity's entry points: the accelerations and potentials by a Barnes-Hut
! tree with monopole and quadrupole moments, on an octree built for the call (grav_tree) or on
! the neighbour search's k-d tree (grav_kdtree), and by direct summation for reference
! (grav_direct). The pieces: sph_grav_softening (the softened pair law, its table and the
! correction term of adaptive softening), sph_grav_moments (the nodes and their moments),
! sph_grav_walk (the walk). Not periodic: no Ewald sums (a self-gravitating scene must use an
! open box). The measurements behind the choices (adaptive softening, the k-d tree's opening
! radius and sub-leaves against the octree): NOTES.md.
module sph_gravity
  use sph_kinds, only: dp
  use sph_grav_moments, only: gather_ordered, build_octree, node_moments, R_COM, R_RC2, R_LO, R_HI, &
                              NRD, I_START, I_END, I_FIRST, I_NEXT, NID
  use sph_grav_walk, only: walk_all
  implicit none
  private
  public :: grav_tree, grav_kdtree, grav_direct

  !> k-d tree walk: r_crit = f_kd rmax/theta (grav_kdtree; 1.4 keeps the force error below the
  !> octree's at theta = 0.3, 0.5, 0.7, 1.3 did not at 0.5)
  real(dp), parameter :: f_kd = 1.4_dp

contains

  ! the softening table's look-up and the pair law (sph_grav_softening), compiled into this
  ! module so that they inline in the direct sum
  include 'pair_law.inc'

  !> Reference: direct O(N^2) summation with the same softened pair law.
  subroutine grav_direct(n, pos, mass, h, gconst, ngtab, gtab, acc, phi)
    integer, intent(in) :: n, ngtab
    real(dp), intent(in) :: pos(3, n), mass(n), h(n), gconst, gtab(6, ngtab)
    real(dp), intent(out) :: acc(3, n), phi(n)
    integer :: a, b
    real(dp) :: ax(3), ph, dx(3), r2, g, pot
    !$omp parallel do schedule(dynamic, 16) default(none) private(a, b, ax, ph, dx, r2, g, pot) &
    !$omp shared(n, pos, mass, h, gconst, ngtab, gtab, acc, phi)
    do a = 1, n
      ax = 0.0_dp
      ph = 0.0_dp
      do b = 1, n
        if (b == a) cycle
        dx = pos(:, a) - pos(:, b)
        r2 = dx(1)*dx(1) + dx(2)*dx(2) + dx(3)*dx(3)
        call pair_law(r2, h(a), h(b), ngtab, gtab, g, pot)
        ax = ax - mass(b)*g*dx
        ph = ph + mass(b)*pot
      end do
      acc(:, a) = gconst*ax
      phi(a) = gconst*ph
    end do
    !$omp end parallel do
  end subroutine grav_direct

  !> Octree over pos (any order) and the force walk. acc, phi in the caller's order.
  !> nnode: nodes built; ninter_node / ninter_part: multipole and particle-particle
  !> interactions summed over all targets; ierr = 1: out of memory.
  subroutine grav_tree(n, pos, mass, h, gconst, theta, use_quad, leafsize, ngroup, ngtab, gtab, tmask, &
                       acc, phi, nnode, ninter_node, ninter_part, ierr)
    integer, intent(in) :: n, use_quad, leafsize, ngroup, ngtab, tmask(n)
    real(dp), intent(in) :: pos(3, n), mass(n), h(n), gconst, theta, gtab(6, ngtab)
    real(dp), intent(inout) :: acc(3, n), phi(n)
    integer, intent(out) :: nnode, ierr
    integer(8), intent(out) :: ninter_node, ninter_part
    integer, allocatable :: order(:), ni(:, :)
    real(dp), allocatable :: xs(:, :), ms(:), hs(:), nr(:, :), cen(:, :), half(:)

    ierr = 0
    ninter_node = 0
    ninter_part = 0
    nnode = 0
    if (n <= 0) return
    call build_octree(n, pos, leafsize, order, ni, cen, half, nnode, ierr)
    if (ierr /= 0) return
    allocate (xs(3, n), ms(n), hs(n), nr(NRD, nnode), stat=ierr)
    if (ierr /= 0) then
      ierr = 1
      return
    end if
    call gather_ordered(n, order, pos, mass, h, xs, ms, hs)
    call node_moments(n, xs, ms, hs, theta, nnode, ni(:, 1:nnode), cen(:, 1:nnode), half(1:nnode), nr)
    deallocate (cen, half)
    call walk_all(n, xs, ms, hs, order, nnode, ni, nr, use_quad /= 0, ngroup, .false., ngtab, gtab, &
                  gconst, tmask, acc, phi, ninter_node, ninter_part)
  end subroutine grav_tree

  !> The same moments and walk on the neighbour search's k-d tree (sph_tree), so that a step
  !> builds one tree: pos, mass, h are in the tree order the Python side has permuted them
  !> into after tree_build (node nd covers particles node_start(nd)..node_end(nd)), and acc,
  !> phi come back in that order. The k-d nodes become the walk's nodes: first child
  !> node_child(1, nd), its sibling node_child(2, nd), and the skip pointers follow from the
  !> ids (children after parents). Three things differ from the octree, each measured on the
  !> Plummer set of NOTES.md (rms |da|/|a| against cost at theta = 0.3, 0.5, 0.7):
  !> (1) the walk's leaves are the k-d leaves (up to 16 particles, ~10 on average) split
  !>     further at their median along the widest axis into sub-leaves of <= leafsize, under
  !>     a local permutation (a leaf that has to be opened then costs a few direct pairs, not
  !>     ten); the groups stay the step's k-d nodes of <= ngroup particles;
  !> (2) the opening radius is r_crit = f_kd rmax/theta with rmax the largest distance from
  !>     the com to a corner of the node's tight box (it contains the com offset of Barnes
  !>     1994; a tight box has no cell side, and s/theta + |com - c| with s its longest side
  !>     was less accurate than the octree at each theta);
  !> (3) the targets split the group's near list pair by pair (apply_lists, split_near):
  !>     entries beyond both softening ranges of the target take the vectorised Newton loop
  !>     and only the others the softened law (the k-d groups are twice the octree's, so most
  !>     of their near list is out of any one target's softening range).
  !> ierr = 1: out of memory.
  subroutine grav_kdtree(n, pos, mass, h, gconst, theta, use_quad, leafsize, ngroup, ngtab, gtab, nnode, &
                         node_start, node_end, node_child, tmask, acc, phi, ninter_node, ninter_part, ierr)
    integer, intent(in) :: n, use_quad, leafsize, ngroup, ngtab, nnode, tmask(n)
    real(dp), intent(in) :: pos(3, n), mass(n), h(n), gconst, theta, gtab(6, ngtab)
    integer, intent(in) :: node_start(nnode), node_end(nnode), node_child(2, nnode)
    real(dp), intent(inout) :: acc(3, n), phi(n)
    integer, intent(out) :: ierr
    integer(8), intent(out) :: ninter_node, ninter_part
    integer, allocatable :: order(:), ni(:, :), stack(:)
    real(dp), allocatable :: nr(:, :), cen(:, :), half(:), xs(:, :), ms(:), hs(:)
    integer :: i, j, t, nd, c, cap, mnode, s, e, mid, axis, top
    real(dp) :: lo(3), hi(3), key, ext(3)

    ierr = 0
    ninter_node = 0
    ninter_part = 0
    if (n <= 0) return
    ! each split of a sub-leaf adds two nodes and needs >= 2 particles: <= 2 n extra nodes
    cap = nnode + 2*n
    allocate (order(n), ni(NID, cap), stack(cap), stat=ierr)
    if (ierr /= 0) then
      ierr = 1
      return
    end if
    do i = 1, n
      order(i) = i
    end do
    ni(I_NEXT, 1) = 0
    do nd = 1, nnode
      ni(I_START, nd) = node_start(nd)
      ni(I_END, nd) = node_end(nd)
      c = node_child(1, nd)
      ni(I_FIRST, nd) = c
      if (c /= 0) then
        ! the parent's pointer is set (its id is lower): the second child skips to it
        ni(I_NEXT, c) = node_child(2, nd)
        ni(I_NEXT, node_child(2, nd)) = ni(I_NEXT, nd)
      end if
    end do
    ! sub-leaves: split each leaf of more than leafsize particles at its median along its
    ! widest axis (an insertion sort of its short range of `order`), the children appended
    ! after all existing ids so that parents still precede their children
    mnode = nnode
    top = 0
    do nd = 1, nnode
      if (ni(I_FIRST, nd) == 0) then
        top = top + 1
        stack(top) = nd
      end if
    end do
    do while (top > 0)
      nd = stack(top)
      top = top - 1
      s = ni(I_START, nd)
      e = ni(I_END, nd)
      if (e - s + 1 <= max(leafsize, 1)) cycle
      lo = pos(:, order(s))
      hi = lo
      do i = s + 1, e
        lo = min(lo, pos(:, order(i)))
        hi = max(hi, pos(:, order(i)))
      end do
      axis = maxloc(hi - lo, dim=1)
      if (hi(axis) <= lo(axis)) cycle        ! coincident particles: cannot split
      do i = s + 1, e
        t = order(i)
        key = pos(axis, t)
        j = i - 1
        do while (j >= s)
          if (pos(axis, order(j)) <= key) exit
          order(j + 1) = order(j)
          j = j - 1
        end do
        order(j + 1) = t
      end do
      mid = (s + e)/2
      ni(:, mnode + 1) = [s, mid, 0, mnode + 2]
      ni(:, mnode + 2) = [mid + 1, e, 0, ni(I_NEXT, nd)]
      ni(I_FIRST, nd) = mnode + 1
      stack(top + 1) = mnode + 1
      stack(top + 2) = mnode + 2
      top = top + 2
      mnode = mnode + 2
    end do
    deallocate (stack)
    allocate (xs(3, n), ms(n), hs(n), nr(NRD, mnode), cen(3, mnode), half(mnode), stat=ierr)
    if (ierr /= 0) then
      ierr = 1
      return
    end if
    call gather_ordered(n, order, pos, mass, h, xs, ms, hs)
    do nd = 1, mnode
      lo = xs(:, ni(I_START, nd))
      hi = lo
      do i = ni(I_START, nd) + 1, ni(I_END, nd)
        lo = min(lo, xs(:, i))
        hi = max(hi, xs(:, i))
      end do
      cen(:, nd) = 0.5_dp*(lo + hi)          ! only the com of a massless node
      half(nd) = 0.0_dp
    end do
    call node_moments(n, xs, ms, hs, theta, mnode, ni(:, 1:mnode), cen, half, nr)
    deallocate (cen, half)
    if (theta > 0.0_dp) then
      do nd = 1, mnode
        ext = max(nr(R_COM:R_COM + 2, nd) - nr(R_LO:R_LO + 2, nd), nr(R_HI:R_HI + 2, nd) - nr(R_COM:R_COM + 2, nd))
        nr(R_RC2, nd) = (f_kd/theta)**2*(ext(1)*ext(1) + ext(2)*ext(2) + ext(3)*ext(3))
      end do
    end if
    call walk_all(n, xs, ms, hs, order, mnode, ni(:, 1:mnode), nr, use_quad /= 0, ngroup, .true., ngtab, &
                  gtab, gconst, tmask, acc, phi, ninter_node, ninter_part)
  end subroutine grav_kdtree

end module sph_gravity
