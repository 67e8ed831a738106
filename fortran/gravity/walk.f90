! sph_grav_walk: the Barnes-Hut walk of the gravity tree (sph_grav_moments' nodes).
!
! A target particle opens a node when (i) it is closer to the com than r_crit, (ii) it lies
! inside the node's bounding box, or (iii) it is within 2 max(h_target, hmax_node) of that box.
! Accepted nodes act by their monopole (+ quadrupole); opened leaves are summed directly, so
! every pair closer than a softening range gets the softened law exactly (pair_law.inc). By
! default the targets walk in groups (the highest nodes of <= ngroup particles): the tests use
! the distance from the group's bounding box instead of a point, so they hold for every
! member, and the members share one interaction list (gathered as structures of arrays whose
! multipole and Newtonian loops vectorise: 1.5-2x faster than one walk per particle, and more
! accurate at a theta); ngroup <= 0 walks once per particle. The walk is stackless (skip
! pointers), OpenMP-parallel over groups (or particles); each target writes only its own acc
! and phi.
module sph_grav_walk
  use sph_kinds, only: dp
  use sph_grav_moments, only: R_COM, R_M, R_RC2, R_HMAX, R_LO, R_HI, R_Q, NRD, &
                              I_START, I_END, I_FIRST, I_NEXT, NID
  implicit none
  private
  public :: walk_all

  !> One thread's interaction lists of the current group (structures of arrays): multipoles
  !> (com, mass, quadrupole), far particles (Newton only) and near particles (softened).
  type :: group_work
    real(dp), allocatable :: mx(:), my(:), mz(:), mm(:), mq(:, :)
    real(dp), allocatable :: fx(:), fy(:), fz(:), fm(:)
    real(dp), allocatable :: nx(:, :), nm(:), nh(:)
    integer, allocatable :: nidx(:)
    logical, allocatable :: soft(:)      ! apply_lists with split_near: near entry softened
  contains
    procedure :: init => work_init
    procedure :: grow_mult => work_grow_mult
    procedure :: grow_far => work_grow_far
    procedure :: grow_near => work_grow_near
  end type group_work

contains

  ! the softening table's look-up and the pair law (sph_grav_softening), compiled into this
  ! module so that they inline in the walk
  include 'pair_law.inc'

  subroutine work_init(w)
    class(group_work), intent(inout) :: w
    integer, parameter :: c0 = 1024
    allocate (w%mx(c0), w%my(c0), w%mz(c0), w%mm(c0), w%mq(c0, 6))
    allocate (w%fx(c0), w%fy(c0), w%fz(c0), w%fm(c0))
    allocate (w%nx(3, c0), w%nm(c0), w%nh(c0), w%nidx(c0), w%soft(c0))
  end subroutine work_init

  !> Grow a list to hold at least `need` entries (doubling), keeping its contents.
  subroutine work_grow_mult(w, need)
    class(group_work), intent(inout) :: w
    integer, intent(in) :: need
    integer :: c
    c = max(need, 2*size(w%mm))
    call grow1(w%mx, c)
    call grow1(w%my, c)
    call grow1(w%mz, c)
    call grow1(w%mm, c)
    call grow2t(w%mq, c)
  end subroutine work_grow_mult

  subroutine work_grow_far(w, need)
    class(group_work), intent(inout) :: w
    integer, intent(in) :: need
    integer :: c
    c = max(need, 2*size(w%fm))
    call grow1(w%fx, c)
    call grow1(w%fy, c)
    call grow1(w%fz, c)
    call grow1(w%fm, c)
  end subroutine work_grow_far

  subroutine work_grow_near(w, need)
    class(group_work), intent(inout) :: w
    integer, intent(in) :: need
    integer :: c
    integer, allocatable :: itmp(:)
    real(dp), allocatable :: tmp(:, :)
    c = max(need, 2*size(w%nidx))
    allocate (tmp(3, c), itmp(c))
    tmp(:, 1:size(w%nidx)) = w%nx
    itmp(1:size(w%nidx)) = w%nidx
    call move_alloc(tmp, w%nx)
    call move_alloc(itmp, w%nidx)
    call grow1(w%nm, c)
    call grow1(w%nh, c)
    deallocate (w%soft)
    allocate (w%soft(c))
  end subroutine work_grow_near

  subroutine grow1(a, c)
    real(dp), allocatable, intent(inout) :: a(:)
    integer, intent(in) :: c
    real(dp), allocatable :: tmp(:)
    allocate (tmp(c))
    tmp(1:size(a)) = a
    call move_alloc(tmp, a)
  end subroutine grow1

  subroutine grow2t(a, c)
    real(dp), allocatable, intent(inout) :: a(:, :)
    integer, intent(in) :: c
    real(dp), allocatable :: tmp(:, :)
    allocate (tmp(c, size(a, 2)))
    tmp(1:size(a, 1), :) = a
    call move_alloc(tmp, a)
  end subroutine grow2t

  !> Accelerations and potentials of the targets (tree-order arrays xs, ms, hs; order maps
  !> them back to the caller's order; tmask(a) /= 0 in the caller's order marks a target,
  !> every particle being a source) from the nodes ni, nr: grouped walk (ngroup > 0) or one
  !> walk per particle. A group with no target is skipped; a group's lists come from its
  !> whole box (targets or not), so a target's acc and phi are bit-identical to those of a
  !> walk for every particle; the others' acc and phi are left as they were (block time
  !> steps: only the active particles are targets). split_near: see apply_lists (the octree
  !> passes .false.).
  subroutine walk_all(n, xs, ms, hs, order, nnode, ni, nr, quad, ngroup, split_near, ngtab, gtab, gconst, &
                      tmask, acc, phi, ninter_node, ninter_part)
    integer, intent(in) :: n, nnode, ngroup, ngtab, order(n), ni(NID, nnode), tmask(n)
    real(dp), intent(in) :: xs(3, n), ms(n), hs(n), nr(NRD, nnode), gtab(6, ngtab), gconst
    logical, intent(in) :: quad, split_near
    real(dp), intent(inout) :: acc(3, n), phi(n)
    integer(8), intent(inout) :: ninter_node, ninter_part
    integer, allocatable :: groups(:)
    type(group_work) :: lists
    integer :: i, nn, np, ng, k, g, nm, nfar, nnear, nd
    real(dp) :: ax(3), ph
    logical :: any_target
    if (ngroup <= 0) then
      ! one walk per target, in tree order (consecutive targets walk nearly the same nodes)
      !$omp parallel do schedule(dynamic, 64) default(none) private(i, ax, ph, nn, np) &
      !$omp shared(n, xs, ms, hs, nnode, ni, nr, quad, ngtab, gtab, gconst, acc, phi, order, tmask) &
      !$omp reduction(+: ninter_node, ninter_part)
      do i = 1, n
        if (tmask(order(i)) == 0) cycle
        call walk(i, n, xs, ms, hs, nnode, ni, nr, quad, ngtab, gtab, ax, ph, nn, np)
        acc(:, order(i)) = gconst*ax      ! order is a permutation: no two threads write alike
        phi(order(i)) = gconst*ph
        ninter_node = ninter_node + nn
        ninter_part = ninter_part + np
      end do
      !$omp end parallel do
      return
    end if
    ! groups: the highest nodes holding at most ngroup particles (or leaves), in walk order,
    ! those with at least one target
    allocate (groups(nnode))
    ng = 0
    nd = 1
    do while (nd /= 0)
      if (ni(I_END, nd) - ni(I_START, nd) + 1 <= ngroup .or. ni(I_FIRST, nd) == 0) then
        any_target = .false.
        do i = ni(I_START, nd), ni(I_END, nd)
          if (tmask(order(i)) /= 0) then
            any_target = .true.
            exit
          end if
        end do
        if (any_target) then
          ng = ng + 1
          groups(ng) = nd
        end if
        nd = ni(I_NEXT, nd)
      else
        nd = ni(I_FIRST, nd)
      end if
    end do
    !$omp parallel default(none) private(k, g, i, ax, ph, np, lists, nm, nfar, nnear) &
    !$omp shared(ng, groups, n, xs, ms, hs, nnode, ni, nr, quad, split_near, ngtab, gtab, gconst, acc, phi, &
    !$omp        order, tmask) reduction(+: ninter_node, ninter_part)
    call lists%init()
    !$omp do schedule(dynamic, 1)
    do k = 1, ng
      g = groups(k)
      call group_lists(g, n, xs, ms, hs, nnode, ni, nr, lists, nm, nfar, nnear)
      do i = ni(I_START, g), ni(I_END, g)
        if (tmask(order(i)) == 0) cycle
        call apply_lists(i, n, xs, hs, quad, split_near, ngtab, gtab, lists, nm, nfar, nnear, ax, ph, np)
        acc(:, order(i)) = gconst*ax      ! order is a permutation: no two threads write alike
        phi(order(i)) = gconst*ph
        ninter_node = ninter_node + nm
        ninter_part = ninter_part + np
      end do
    end do
    !$omp end do
    !$omp end parallel
  end subroutine walk_all

  !> Acceleration (per G) and potential (per G) at tree-order particle i. A node is opened
  !> when i is closer than r_crit to its centre of mass, or lies inside its bounding box, or
  !> is within 2 max(h_i, hmax) of that box (so every pair inside a softening range is
  !> summed directly with the softened law); an accepted node acts by its monopole (and
  !> quadrupole); an opened leaf, or an accepted one-particle leaf, is summed directly.
  pure subroutine walk(i, n, xs, ms, hs, nnode, ni, nr, quad, ngtab, gtab, ax, ph, nn, np)
    integer, intent(in) :: i, n, nnode, ngtab
    real(dp), intent(in) :: xs(3, n), ms(n), hs(n), nr(NRD, nnode), gtab(6, ngtab)
    integer, intent(in) :: ni(NID, nnode)
    logical, intent(in) :: quad
    real(dp), intent(out) :: ax(3), ph
    integer, intent(out) :: nn, np
    integer :: nd, b, s, e
    real(dp) :: x(3), ha, dx(3), r2, hh, db2, t, g, pot, rinv, rinv2, rinv5, m, qd(3), rqr
    logical :: openit
    x = xs(:, i)
    ha = hs(i)
    ax = 0.0_dp
    ph = 0.0_dp
    nn = 0
    np = 0
    nd = 1
    do while (nd /= 0)
      dx = x - nr(R_COM:R_COM + 2, nd)
      r2 = dx(1)*dx(1) + dx(2)*dx(2) + dx(3)*dx(3)
      openit = r2 < nr(R_RC2, nd)
      if (.not. openit) then
        db2 = 0.0_dp
        do b = 1, 3
          t = max(nr(R_LO + b - 1, nd) - x(b), x(b) - nr(R_HI + b - 1, nd), 0.0_dp)
          db2 = db2 + t*t
        end do
        hh = 2.0_dp*max(ha, nr(R_HMAX, nd))
        ! db2 = 0: i inside the box; otherwise a particle may be within a softening range
        openit = db2 <= 0.0_dp .or. db2 < hh*hh
      end if
      if (openit .and. ni(I_FIRST, nd) /= 0) then
        nd = ni(I_FIRST, nd)
        cycle
      end if
      s = ni(I_START, nd)
      e = ni(I_END, nd)
      if (openit .or. s == e) then
        do b = s, e
          if (b == i) cycle
          dx = x - xs(:, b)
          r2 = dx(1)*dx(1) + dx(2)*dx(2) + dx(3)*dx(3)
          call pair_law(r2, ha, hs(b), ngtab, gtab, g, pot)
          ax = ax - ms(b)*g*dx
          ph = ph + ms(b)*pot
          np = np + 1
        end do
      else
        m = nr(R_M, nd)
        rinv2 = 1.0_dp/r2
        rinv = sqrt(rinv2)
        ax = ax - m*rinv*rinv2*dx
        ph = ph - m*rinv
        if (quad) then
          ! phi = -(1/2) Q_jk x_j x_k / r^5, a = Q.x/r^5 - (5/2) (x.Q.x) x / r^7
          qd(1) = nr(R_Q, nd)*dx(1) + nr(R_Q + 3, nd)*dx(2) + nr(R_Q + 4, nd)*dx(3)
          qd(2) = nr(R_Q + 3, nd)*dx(1) + nr(R_Q + 1, nd)*dx(2) + nr(R_Q + 5, nd)*dx(3)
          qd(3) = nr(R_Q + 4, nd)*dx(1) + nr(R_Q + 5, nd)*dx(2) + nr(R_Q + 2, nd)*dx(3)
          rqr = qd(1)*dx(1) + qd(2)*dx(2) + qd(3)*dx(3)
          rinv5 = rinv2*rinv2*rinv
          ax = ax + rinv5*qd - 2.5_dp*rqr*rinv5*rinv2*dx
          ph = ph - 0.5_dp*rqr*rinv5
        end if
        nn = nn + 1
      end if
      nd = ni(I_NEXT, nd)
    end do
  end subroutine walk

  !> Gather the interaction lists shared by the targets of group node g, walking the tree
  !> with the group's bounding box in place of a point: a node is accepted only if the box is
  !> farther than r_crit from its com and farther than 2 max(hmax_g, hmax_node) from its
  !> box, so the test holds for every target of the group. Accepted nodes go to the multipole
  !> list; the particles of opened leaves (and of accepted one-particle leaves) to the far list
  !> when their leaf is beyond every softening range of the group (Newton for all pairs), to
  !> the near list otherwise. The lists are structures of arrays, so that the loops of
  !> apply_lists over them vectorise.
  subroutine group_lists(g, n, xs, ms, hs, nnode, ni, nr, w, nm, nfar, nnear)
    integer, intent(in) :: g, n, nnode
    real(dp), intent(in) :: xs(3, n), ms(n), hs(n), nr(NRD, nnode)
    integer, intent(in) :: ni(NID, nnode)
    type(group_work), intent(inout) :: w
    integer, intent(out) :: nm, nfar, nnear
    integer :: nd, k, b, cnt
    real(dp) :: glo(3), ghi(3), ghm, d2, bb2, t, hh
    logical :: openit, near
    glo = nr(R_LO:R_LO + 2, g)
    ghi = nr(R_HI:R_HI + 2, g)
    ghm = nr(R_HMAX, g)
    nm = 0
    nfar = 0
    nnear = 0
    nd = 1
    do while (nd /= 0)
      d2 = 0.0_dp
      bb2 = 0.0_dp
      do k = 1, 3
        t = max(glo(k) - nr(R_COM + k - 1, nd), nr(R_COM + k - 1, nd) - ghi(k), 0.0_dp)
        d2 = d2 + t*t
        t = max(glo(k) - nr(R_HI + k - 1, nd), nr(R_LO + k - 1, nd) - ghi(k), 0.0_dp)
        bb2 = bb2 + t*t
      end do
      hh = 2.0_dp*max(ghm, nr(R_HMAX, nd))
      near = bb2 <= 0.0_dp .or. bb2 < hh*hh
      openit = near .or. d2 < nr(R_RC2, nd)
      if (openit .and. ni(I_FIRST, nd) /= 0) then
        nd = ni(I_FIRST, nd)
        cycle
      end if
      if (openit .or. ni(I_START, nd) == ni(I_END, nd)) then
        cnt = ni(I_END, nd) - ni(I_START, nd) + 1
        if (near) then
          if (nnear + cnt > size(w%nidx)) call w%grow_near(nnear + cnt)
          do b = ni(I_START, nd), ni(I_END, nd)
            nnear = nnear + 1
            w%nx(:, nnear) = xs(:, b)
            w%nm(nnear) = ms(b)
            w%nh(nnear) = hs(b)
            w%nidx(nnear) = b
          end do
        else
          if (nfar + cnt > size(w%fm)) call w%grow_far(nfar + cnt)
          do b = ni(I_START, nd), ni(I_END, nd)
            nfar = nfar + 1
            w%fx(nfar) = xs(1, b)
            w%fy(nfar) = xs(2, b)
            w%fz(nfar) = xs(3, b)
            w%fm(nfar) = ms(b)
          end do
        end if
      else
        if (nm == size(w%mm)) call w%grow_mult(nm + 1)
        nm = nm + 1
        w%mx(nm) = nr(R_COM, nd)
        w%my(nm) = nr(R_COM + 1, nd)
        w%mz(nm) = nr(R_COM + 2, nd)
        w%mm(nm) = nr(R_M, nd)
        w%mq(nm, :) = nr(R_Q:R_Q + 5, nd)
      end if
      nd = ni(I_NEXT, nd)
    end do
  end subroutine group_lists

  !> Acceleration and potential (per G) of tree-order target i from its group's lists:
  !> multipoles, then far particles (Newton), then near ones (softened law, b /= i). With
  !> split_near the near entries beyond both softening ranges of target i (r >= 2 h_i and
  !> r >= 2 h_b) join the vectorised Newton loop and only the others take the softened law
  !> (the same pair law as pair_law's Newton branch, summed in another order).
  subroutine apply_lists(i, n, xs, hs, quad, split_near, ngtab, gtab, w, nm, nfar, nnear, ax, ph, np)
    integer, intent(in) :: i, n, ngtab, nm, nfar, nnear
    real(dp), intent(in) :: xs(3, n), hs(n), gtab(6, ngtab)
    logical, intent(in) :: quad, split_near
    type(group_work), intent(inout) :: w
    real(dp), intent(out) :: ax(3), ph
    integer, intent(out) :: np
    integer :: k
    real(dp) :: x, y, z, ha, dx, dy, dz, r2, rinv2, rinv, rinv3, rinv5, qx, qy, qz, rqr, ax1, ax2, ax3, p
    real(dp) :: d(3), g, pot, ha2
    x = xs(1, i)
    y = xs(2, i)
    z = xs(3, i)
    ha = hs(i)
    ax1 = 0.0_dp
    ax2 = 0.0_dp
    ax3 = 0.0_dp
    p = 0.0_dp
    if (quad) then
      ! phi = -M/r - (1/2) Q_jk x_j x_k / r^5, a = -M x/r^3 + Q.x/r^5 - (5/2) (x.Q.x) x / r^7
      !$omp simd reduction(+: ax1, ax2, ax3, p) private(dx, dy, dz, r2, rinv2, rinv, rinv3, rinv5, qx, qy, qz, rqr)
      do k = 1, nm
        dx = x - w%mx(k)
        dy = y - w%my(k)
        dz = z - w%mz(k)
        r2 = dx*dx + dy*dy + dz*dz
        rinv2 = 1.0_dp/r2
        rinv = sqrt(rinv2)
        rinv3 = rinv*rinv2
        rinv5 = rinv3*rinv2
        qx = w%mq(k, 1)*dx + w%mq(k, 4)*dy + w%mq(k, 5)*dz
        qy = w%mq(k, 4)*dx + w%mq(k, 2)*dy + w%mq(k, 6)*dz
        qz = w%mq(k, 5)*dx + w%mq(k, 6)*dy + w%mq(k, 3)*dz
        rqr = qx*dx + qy*dy + qz*dz
        ax1 = ax1 - w%mm(k)*rinv3*dx + rinv5*qx - 2.5_dp*rqr*rinv5*rinv2*dx
        ax2 = ax2 - w%mm(k)*rinv3*dy + rinv5*qy - 2.5_dp*rqr*rinv5*rinv2*dy
        ax3 = ax3 - w%mm(k)*rinv3*dz + rinv5*qz - 2.5_dp*rqr*rinv5*rinv2*dz
        p = p - w%mm(k)*rinv - 0.5_dp*rqr*rinv5
      end do
    else
      !$omp simd reduction(+: ax1, ax2, ax3, p) private(dx, dy, dz, r2, rinv2, rinv, rinv3)
      do k = 1, nm
        dx = x - w%mx(k)
        dy = y - w%my(k)
        dz = z - w%mz(k)
        r2 = dx*dx + dy*dy + dz*dz
        rinv2 = 1.0_dp/r2
        rinv = sqrt(rinv2)
        rinv3 = rinv*rinv2
        ax1 = ax1 - w%mm(k)*rinv3*dx
        ax2 = ax2 - w%mm(k)*rinv3*dy
        ax3 = ax3 - w%mm(k)*rinv3*dz
        p = p - w%mm(k)*rinv
      end do
    end if
    !$omp simd reduction(+: ax1, ax2, ax3, p) private(dx, dy, dz, r2, rinv, rinv3)
    do k = 1, nfar
      dx = x - w%fx(k)
      dy = y - w%fy(k)
      dz = z - w%fz(k)
      r2 = dx*dx + dy*dy + dz*dz
      rinv = 1.0_dp/sqrt(r2)
      rinv3 = rinv*rinv*rinv
      ax1 = ax1 - w%fm(k)*rinv3*dx
      ax2 = ax2 - w%fm(k)*rinv3*dy
      ax3 = ax3 - w%fm(k)*rinv3*dz
      p = p - w%fm(k)*rinv
    end do
    if (split_near) then
      ! the near entries beyond both softening ranges of this target (Newton), vectorised;
      ! the others below with the softened law
      ha2 = 4.0_dp*ha*ha
      !$omp simd reduction(+: ax1, ax2, ax3, p) private(dx, dy, dz, r2, rinv, rinv3)
      do k = 1, nnear
        dx = x - w%nx(1, k)
        dy = y - w%nx(2, k)
        dz = z - w%nx(3, k)
        r2 = dx*dx + dy*dy + dz*dz
        w%soft(k) = r2 < max(ha2, 4.0_dp*w%nh(k)*w%nh(k))
        if (.not. w%soft(k)) then
          rinv = 1.0_dp/sqrt(r2)
          rinv3 = rinv*rinv*rinv
          ax1 = ax1 - w%nm(k)*rinv3*dx
          ax2 = ax2 - w%nm(k)*rinv3*dy
          ax3 = ax3 - w%nm(k)*rinv3*dz
          p = p - w%nm(k)*rinv
        end if
      end do
      ax = [ax1, ax2, ax3]
      ph = p
      np = nfar + nnear
      do k = 1, nnear
        if (.not. w%soft(k)) cycle
        d = [x, y, z] - w%nx(:, k)
        r2 = d(1)*d(1) + d(2)*d(2) + d(3)*d(3)
        if (w%nidx(k) == i) then
          np = np - 1
          cycle
        end if
        call pair_law(r2, ha, w%nh(k), ngtab, gtab, g, pot)
        ax = ax - w%nm(k)*g*d
        ph = ph + w%nm(k)*pot
      end do
      return
    end if
    ax = [ax1, ax2, ax3]
    ph = p
    np = nfar
    do k = 1, nnear
      if (w%nidx(k) == i) cycle
      d = [x, y, z] - w%nx(:, k)
      r2 = d(1)*d(1) + d(2)*d(2) + d(3)*d(3)
      call pair_law(r2, ha, w%nh(k), ngtab, gtab, g, pot)
      ax = ax - w%nm(k)*g*d
      ph = ph + w%nm(k)*pot
      np = np + 1
    end do
  end subroutine apply_lists

end module sph_grav_walk
