! sph_neighbours: symmetric neighbour lists in CSR form, found leaf by leaf.
!
! Every b /= a with r_ab < 2 slack max(h_a, h_b) goes into nlist(noff(a)+1 : noff(a)+nnb(a)).
! The particles of one tree leaf are neighbours in space, so the tree is walked once per leaf
! (with the leaf's bounding box and largest h) to collect the leaves that may hold neighbours
! of any of its particles; every particle of the leaf then
! tests only those leaves, first by box distance, then particle by particle on coordinate
! arrays (structure of arrays, branch-free, so the test vectorises). The particle's periodic
! image nearest a leaf serves all of that leaf's particles when reach + half the leaf < L/2;
! for a leaf too large for that (a coarse set in a small box) the image is found per pair.
! The lists are written in place into per-particle segments whose capacities the caller sets
! from the previous step's counts (padded CSR), so threads can take leaves in any order.
! Filtering: lists built with slack > 1 (a superset valid while h grows by less than the
! slack) are shrunk in place to the exact symmetric neighbours r < 2 max(h_a, h_b) of the
! current h by list_filter, one particle's segment at a time, pair by pair with filter_pair.
! filter_all runs it over all particles as a pass of its own; when the caller asks for it,
! sph_iad's IAD0 loop calls filter_pair on each pair it visits (with the r^2 it needs anyway),
! which saves that pass; where the IAD0 matrix is summed in the h solve (the integrated
! density), sph_forces' pair loop does the same.
module sph_neighbours
  use sph_kinds, only: dp
  implicit none
  private
  public :: build_lists, filter_pair, list_filter, filter_all, list_gather_limit, list_scatter_level

  integer, parameter :: stack_size = 256, chunk = 32

contains

  include 'min_image.inc'

  !> Squared gap between boxes [lo1,hi1] and [lo2,hi2], nearest periodic images (the centres'
  !> minimum image gives the gap on a circle as long as each box is shorter than L).
  pure function box_box_gap2(lo1, hi1, lo2, hi2, boxsize, periodic) result(gap2)
    real(dp), intent(in) :: lo1(3), hi1(3), lo2(3), hi2(3), boxsize(3)
    integer, intent(in) :: periodic(3)
    real(dp) :: gap2, d, g
    integer :: k
    gap2 = 0.0_dp
    do k = 1, 3
      d = abs(0.5_dp*(lo1(k) + hi1(k)) - 0.5_dp*(lo2(k) + hi2(k)))
      if (periodic(k) /= 0) d = min(d, abs(boxsize(k) - d))
      g = d - 0.5_dp*(hi1(k) - lo1(k)) - 0.5_dp*(hi2(k) - lo2(k))
      if (g > 0.0_dp) gap2 = gap2 + g*g
    end do
  end function box_box_gap2

  !> Leaves within reach of leaf `lf` (node ids).
  subroutine leaf_candidates(lf, slack, nnode, node_lo, node_hi, node_child, node_hmax, &
                             boxsize, periodic, cap, cand, ncand)
    integer, intent(in) :: lf, nnode, cap, node_child(2, nnode), periodic(3)
    real(dp), intent(in) :: slack, node_lo(3, nnode), node_hi(3, nnode), node_hmax(nnode), boxsize(3)
    integer, intent(inout) :: cand(cap)
    integer, intent(out) :: ncand
    integer :: stack(stack_size), top, nd
    real(dp) :: gap2, reach
    ncand = 0
    top = 1
    stack(1) = 1
    do while (top > 0)
      nd = stack(top)
      top = top - 1
      gap2 = box_box_gap2(node_lo(:, lf), node_hi(:, lf), node_lo(:, nd), node_hi(:, nd), &
                          boxsize, periodic)
      reach = 2.0_dp*slack*max(node_hmax(lf), node_hmax(nd))
      if (gap2 >= reach*reach) cycle
      if (node_child(1, nd) == 0) then
        ncand = ncand + 1
        if (ncand <= cap) cand(ncand) = nd
      else
        stack(top + 1) = node_child(2, nd)
        stack(top + 2) = node_child(1, nd)
        top = top + 2
      end if
    end do
  end subroutine leaf_candidates

  !> Padded CSR: particle a owns nlist(noff(a)+1 : noff(a+1)) (its capacity, set by the
  !> caller from the previous step's counts) and fills nnb(a) of it. nnb(a) is the true count
  !> even where it exceeds the capacity; novf counts such particles, whose lists are then
  !> incomplete and must be rebuilt with larger capacities. Writing in place needs no
  !> per-thread buffers, so the lists are held once in memory.
  subroutine build_lists(n, pos, h, nnode, node_lo, node_hi, node_start, node_end, node_child, &
                         node_hmax, boxsize, periodic, slack, noff, nnb, nl, nlist, novf, mask)
    integer, intent(in) :: n, nnode, periodic(3), nl
    ! mask(a) > 0: build a's list; 0: nnb(a) = 0 (a particle not updated this step, block steps);
    ! < 0: a's list is kept as it is (built by an earlier call into the same segments)
    integer, intent(in) :: mask(n)
    real(dp), intent(in) :: pos(3, n), h(n), node_lo(3, nnode), node_hi(3, nnode)
    real(dp), intent(in) :: node_hmax(nnode), boxsize(3), slack
    integer, intent(in) :: node_start(nnode), node_end(nnode), node_child(2, nnode)
    integer(8), intent(in) :: noff(n + 1)
    integer, intent(inout) :: nlist(nl), nnb(n)
    integer, intent(out) :: novf
    integer, allocatable :: leaves(:), cand(:), hit(:)
    real(dp), allocatable :: r2s(:), px(:), py(:), pz(:), cen(:, :), half(:, :), hm2(:), exlim(:, :)
    integer :: a, b, b0, j, m, i, c, lf, nleaf, ccap, ncand, cnt, capa, k
    integer(8) :: off
    real(dp) :: x(3), xs(3), dx(3), r2, ra2, reach, d, g, gap2
    logical :: exact, any_active
    integer :: nmask

    allocate (leaves(nnode), r2s(n), px(n), py(n), pz(n), cen(3, nnode), half(3, nnode), &
              hm2(nnode), exlim(3, nnode))
    nleaf = 0
    do i = 1, nnode
      if (node_child(1, i) == 0) then
        nleaf = nleaf + 1
        leaves(nleaf) = i
      end if
      ! per node, once: its centre, half widths, (2 slack hmax)^2, and per periodic axis the
      ! reach^2 from which one image cannot serve the whole leaf (reach + half >= L/2)
      cen(:, i) = 0.5_dp*(node_lo(:, i) + node_hi(:, i))
      half(:, i) = 0.5_dp*(node_hi(:, i) - node_lo(:, i))
      hm2(i) = (2.0_dp*slack*node_hmax(i))**2
      do k = 1, 3
        if (0.5_dp*boxsize(k) - half(k, i) > 0.0_dp) then
          exlim(k, i) = (0.5_dp*boxsize(k) - half(k, i))**2
        else
          exlim(k, i) = -1.0_dp
        end if
      end do
    end do
    novf = 0
    nmask = count(mask > 0)
    !$omp parallel if (nmask >= 256) default(none) &
    !$omp private(cand, hit, a, b, b0, j, m, i, c, lf, ccap, ncand, cnt, capa, k, off, x, &
    !$omp         xs, dx, r2, ra2, reach, d, g, gap2, exact, any_active) &
    !$omp shared(n, nnode, node_lo, node_hi, node_start, node_end, node_child, node_hmax, boxsize, &
    !$omp        periodic, slack, noff, nnb, nlist, leaves, nleaf, r2s, px, py, pz, mask, cen, &
    !$omp        half, hm2, exlim, pos, h) &
    !$omp reduction(+:novf)
    ccap = 256
    allocate (cand(ccap), hit(chunk))
    ! the reach and the coordinates as arrays of their own (the particle tests vectorise), by
    ! the threads: a substep with few active particles still pays this pass over all of them
    !$omp do schedule(static)
    do a = 1, n
      r2s(a) = (2.0_dp*slack*h(a))**2
      px(a) = pos(1, a)
      py(a) = pos(2, a)
      pz(a) = pos(3, a)
    end do
    !$omp end do
    !$omp do schedule(dynamic, 16)
    do i = 1, nleaf
      lf = leaves(i)
      any_active = .false.
      do a = node_start(lf), node_end(lf)
        if (mask(a) > 0) any_active = .true.
        if (mask(a) == 0) nnb(a) = 0
      end do
      if (.not. any_active) cycle
      do
        call leaf_candidates(lf, slack, nnode, node_lo, node_hi, node_child, node_hmax, boxsize, &
                             periodic, ccap, cand, ncand)
        if (ncand <= ccap) exit
        ccap = 2*ncand
        deallocate (cand)
        allocate (cand(ccap))
      end do
      do a = node_start(lf), node_end(lf)
        if (mask(a) <= 0) cycle
        x = [px(a), py(a), pz(a)]
        ra2 = r2s(a)
        off = noff(a)
        capa = int(noff(a + 1) - off)
        cnt = 0
        do c = 1, ncand
          j = cand(c)
          ! image of this particle nearest leaf j's centre, and its distance to the leaf box
          exact = .false.
          gap2 = 0.0_dp
          reach = max(ra2, hm2(j))
          do k = 1, 3
            xs(k) = x(k)
            d = x(k) - cen(k, j)
            if (periodic(k) /= 0) then
              if (d > 0.5_dp*boxsize(k)) then
                d = d - boxsize(k)
                xs(k) = x(k) - boxsize(k)
              else if (d < -0.5_dp*boxsize(k)) then
                d = d + boxsize(k)
                xs(k) = x(k) + boxsize(k)
              end if
              ! one image serves the whole leaf only if reach + half the leaf < L/2
              if (reach >= exlim(k, j)) exact = .true.
            end if
            g = abs(d) - half(k, j)
            if (g > 0.0_dp) gap2 = gap2 + g*g
          end do
          if (gap2 >= reach) cycle
          if (exact) then
            ! a leaf comparable with the box: minimum image particle by particle
            do b = node_start(j), node_end(j)
              if (b == a) cycle
              dx = x - [px(b), py(b), pz(b)]
              call min_image(dx, boxsize, periodic)
              if (dx(1)**2 + dx(2)**2 + dx(3)**2 < max(ra2, r2s(b))) then
                cnt = cnt + 1
                if (cnt <= capa) nlist(off + cnt) = b
              end if
            end do
            cycle
          end if
          do b0 = node_start(j), node_end(j), chunk
            m = min(chunk, node_end(j) - b0 + 1)
            do k = 1, m
              b = b0 + k - 1
              r2 = (xs(1) - px(b))**2 + (xs(2) - py(b))**2 + (xs(3) - pz(b))**2
              hit(k) = merge(1, 0, r2 < max(ra2, r2s(b)))
            end do
            do k = 1, m
              if (hit(k) /= 0) then
                b = b0 + k - 1
                if (b == a) cycle
                cnt = cnt + 1
                if (cnt <= capa) nlist(off + cnt) = b
              end if
            end do
          end do
        end do
        nnb(a) = cnt
        if (cnt > capa) novf = novf + 1
      end do
    end do
    !$omp end do
    deallocate (cand, hit)
    !$omp end parallel
    deallocate (leaves, r2s, px, py, pz, cen, half, hm2, exlim)
  end subroutine build_lists

  ! filter_pair (public): one pair's step of the filter, included in sph_iad too (inlining)
  include 'filter_pair.inc'

  !> Compact a's candidate segment nlist(off+1 : off+cnt) in place to the exact symmetric
  !> neighbours r < 2 max(h_a, h_b) for the current h; cnt becomes their number.
  pure subroutine list_filter(a, n, pos, h, boxsize, periodic, off, cnt, nlist)
    integer, intent(in) :: a, n, periodic(3)
    integer(8), intent(in) :: off
    real(dp), intent(in) :: pos(3, n), h(n), boxsize(3)
    integer, intent(inout) :: cnt, nlist(*)
    integer :: k, b, kept
    real(dp) :: dx(3), r2
    logical :: keep
    kept = 0
    do k = 1, cnt
      b = nlist(off + k)
      dx = pos(:, a) - pos(:, b)
      call min_image(dx, boxsize, periodic)
      r2 = dx(1)*dx(1) + dx(2)*dx(2) + dx(3)*dx(3)
      call filter_pair(b, r2, h(a), h(b), off, kept, nlist, keep)
    end do
    cnt = kept
  end subroutine list_filter

  !> list_filter over every particle: a pass of its own (when no IAD0 pass follows to do it).
  subroutine filter_all(n, pos, h, boxsize, periodic, noff, nnb, nl, nlist)
    integer, intent(in) :: n, nl, periodic(3)
    real(dp), intent(in) :: pos(3, n), h(n), boxsize(3)
    integer(8), intent(in) :: noff(n + 1)
    integer, intent(inout) :: nnb(n), nlist(nl)
    integer :: a
    !$omp parallel do schedule(dynamic, 256) default(none) private(a) &
    !$omp shared(n, pos, h, boxsize, periodic, noff, nnb, nlist)
    do a = 1, n
      call list_filter(a, n, pos, h, boxsize, periodic, noff(a), nnb(a), nlist)
    end do
    !$omp end parallel do
  end subroutine filter_all

  !> The block steps' limiter, gathered, over the lists of the particles act(1:nact): the
  !> limit lim(b) of a neighbour is dt_part(b) if it is active (its criteria's new limit),
  !> else dt_limit(b) (its last); cap(a) = min over a's list of f_ab lim(b), with f_ab = 1
  !> where either particle of the pair is strict (abs(drho/dt) lim > dlnrho rho: its density
  !> changes fast on its step) and f_ab = factor elsewhere (huge where a has no neighbour).
  !> dlnrho <= 0: no pair is strict. Each active particle writes only its own cap: the same
  !> for any thread count, and no pass over the inactive particles.
  subroutine list_gather_limit(n, noff, nnb, nl, nlist, nact, act, active, dt_part, dt_limit, &
                               drhodt, rho, dlnrho, factor, cap)
    integer, intent(in) :: n, nl, nact, act(nact)
    integer(8), intent(in) :: noff(n + 1)
    integer, intent(in) :: nnb(n), nlist(nl)
    integer(1), intent(in) :: active(n)
    real(dp), intent(in) :: dt_part(n), dt_limit(n), drhodt(n), rho(n), dlnrho, factor
    real(dp), intent(inout) :: cap(n)
    integer :: ia, a, b
    integer(8) :: k
    real(dp) :: m, f
    real(dp), allocatable :: lim(:)
    integer(1), allocatable :: strict(:)
    ! every particle's limit and strictness first (one pass, no pair), then the pairs
    allocate (lim(n), strict(n))
    !$omp parallel do if (n >= 4096) schedule(static) default(none) &
    !$omp shared(n, active, dt_part, dt_limit, drhodt, rho, dlnrho, lim, strict) private(b)
    do b = 1, n
      if (active(b) /= 0) then
        lim(b) = dt_part(b)
      else
        lim(b) = dt_limit(b)
      end if
      strict(b) = 0_1
      if (dlnrho > 0.0_dp) then
        if (abs(drhodt(b))*lim(b) > dlnrho*rho(b)) strict(b) = 1_1
      end if
    end do
    !$omp end parallel do
    !$omp parallel do if (nact >= 256) schedule(dynamic, 64) default(none) &
    !$omp shared(nact, act, noff, nnb, nlist, lim, strict, factor, cap) private(ia, a, b, k, m, f)
    do ia = 1, nact
      a = act(ia)
      m = huge(1.0_dp)
      do k = noff(a) + 1, noff(a) + nnb(a)
        b = nlist(k)
        f = factor
        if (strict(a) /= 0 .or. strict(b) /= 0) f = 1.0_dp
        m = min(m, f*lim(b))
      end do
      cap(a) = m
    end do
    !$omp end parallel do
    deallocate (lim, strict)
  end subroutine list_gather_limit

  !> The block steps' limiter, scattered: need(b) = max over the particles a of act(1:nact)
  !> whose list holds b of level(a) - dlevel (-1 where no list holds b). An atomic max, whose
  !> result does not depend on the order: the same for any thread count. With dlevel = 0 and
  !> level = 0 it marks the members of the lists (0), the halo of a partial evaluation.
  subroutine list_scatter_level(n, noff, nnb, nl, nlist, nact, act, level, dlevel, need)
    integer, intent(in) :: n, nl, nact, act(nact), dlevel
    integer(8), intent(in) :: noff(n + 1)
    integer, intent(in) :: nnb(n), nlist(nl), level(n)
    integer, intent(out) :: need(n)
    integer :: ia, a, b, la, cur
    integer(8) :: k
    need = -1
    !$omp parallel do if (nact >= 256) schedule(dynamic, 64) default(none) &
    !$omp shared(nact, act, level, dlevel, noff, nnb, nlist, need) private(ia, a, la, k, b, cur)
    do ia = 1, nact
      a = act(ia)
      la = level(a) - dlevel
      do k = noff(a) + 1, noff(a) + nnb(a)
        b = nlist(k)
        !$omp atomic read
        cur = need(b)
        if (cur < la) then
          !$omp atomic update
          need(b) = max(need(b), la)
        end if
      end do
    end do
    !$omp end parallel do
  end subroutine list_scatter_level

end module sph_neighbours
