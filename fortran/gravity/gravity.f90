! sph_gravity: self-gravity by a Barnes-Hut octree with monopole and quadrupole moments.
!
! The octree is built in Fortran for each call over an index permutation of the particles
! (any input order; O(N log N)): cells are split into their non-empty octants until they hold
! at most `leafsize` particles. Each node keeps its mass, centre of mass (com), traceless
! quadrupole about the com, the bounding box of its particles and their largest h. A target
! particle opens a node when (i) it is closer to the com than r_crit = s/theta + |com - c|
! (s the cell side, c its geometric centre: Barnes 1994), (ii) it lies inside the node's
! bounding box, or (iii) it is within 2 max(h_target, hmax_node) of that box. Accepted nodes
! act by their monopole (+ quadrupole); opened leaves are summed directly, so every pair
! closer than a softening range gets the softened law exactly. By default the targets walk
! in groups (the highest nodes of <= ngroup particles): the tests use the distance from the
! group's bounding box instead of a point, so they hold for every member, and the members
! share one interaction list (gathered as structures of arrays whose multipole and Newtonian
! loops vectorise: 1.5-2x faster than one walk per particle, and more accurate at a theta);
! ngroup <= 0 walks once per particle. The walk is stackless (skip pointers), OpenMP-parallel
! over groups (or particles); each target writes only its own acc and phi.
!
! Softening: adaptive, consistent with the SPH kernel (Price & Monaghan 2007). For a pair,
! phi_ab = (phi(r,h_a) + phi(r,h_b))/2 with phi(r,h) the potential of the kernel's own mass
! profile (M(<r) = int W d^3r), tabulated per kernel (sinc of any index or M4: the table is
! integrated from the kernel shape and checked against M4's closed forms), Newtonian beyond
! 2 max(h_a, h_b). phi_a = G sum_{b/=a} m_b phi_ab, E_pot = (1/2) sum m_a phi_a.
! The conservative correction term (grav_correction) comes from the SPH neighbour lists (its
! kernel gradients from the STD form of the pair operator of gradient.inc),
! rho and Omega: with it, dE/dt = 0 for E = kinetic + thermal + E_pot while h follows rho.
! A fixed softening is the same code with h = eps for all particles (and no correction).
! Why adaptive: an energy check, a pressureless cold collapse of a uniform sphere (jittered
! cubic lattice, N = 912, G = M = R = 1, sinc n = 5, nb = 100, kick-drift-kick, direct
! summation, to 0.7 t_ff while the median h falls to 2/3; tests/test_gravity.py) gave
! max |dE/E0| = 9.4e-5 (60 steps) and 2.3e-5 (120) with a fixed eps, 9.6e-3 (both) with
! adaptive h and no correction, 1.2e-4 and 3.0e-5 with adaptive h plus the correction
! (4.8e-4 with 30 steps: the error is the integrator's, second order in dt). So the
! correction is necessary and sufficient, and adaptive softening keeps the gravitational
! resolution equal to the hydrodynamic one, which a single eps cannot do in a star (too
! large in the core or too small in the envelope). From a random (Poisson) start the collapse
! forms close pairs: with nb = 100 the energy error is then set by dt (9.8e-3 -> 9.8e-4 when
! dt halves); with nb = 50 single particles' h jump by up to 12x in one step to a second root
! of rho(h) = m (eta/h)^3 (3 neighbours), and E jumps with them: a property of the h solve.
! Not periodic: no Ewald sums (a self-gravitating scene must use an open box).
! The same moments and walk also run on the neighbour search's k-d tree (grav_kdtree), so
! that a hydro step need not build a second tree. Walked as the octree is (k-d leaves of up to
! 16, ~10 on average, as groups and leaves; r_crit = s/theta + |com - c| with s the tight box's
! longest side), it cost 1.7x the octree on a Plummer sphere (N = 2e4, sinc n = 5, nb = 100,
! theta = 0.5, quadrupoles, 2 threads): 5077 direct + 562 multipole interactions per particle
! against 1104 + 1063, at equal rms |da|/|a| (2.65e-4 against 2.69e-4). Instrumented, the
! cause is granularity, not a wrong test: the group walk sends whole leaves to the direct
! lists, and the k-d leaves hold ~10 particles against the octree's ~2.7 (its groups: 9.8
! against 5.1), so a group's near region (its box grown by 2 h_max, plus the leaves touching
! it) held 3936 particles per target against 808; the opening and softening tests themselves
! are the same code for both trees, and h_max per node is the SPH h (no search slack). The
! walk of a binary tree also tests ~3x the nodes per group (5222 against 1640). The fix (see
! grav_kdtree): sub-leaves of <= leafsize (8) under the k-d leaves, r_crit = 1.4 rmax/theta
! (rmax: com to the farthest corner of the tight box), and near lists split per target so
! that pairs outside both softening ranges take the vectorised Newton loop. Measured after
! (same set, interleaved medians of 5-15 evaluations on a shared 2-core host, +-10%):
!   theta  octree rms / ms        k-d rms / ms        (k-d interactions per particle)
!   0.3    4.76e-5 / 264          4.51e-5 / 253       (4958 direct + 1374 multipole)
!   0.5    2.69e-4 / 188-191      2.38e-4 / 190-200   (3025 + 1009)
!   0.7    7.65e-4 / 151-158      5.73e-4 / 167-174   (2818 + 812)
! and on the 2e4-particle n = 3/2 polytrope (the step's own state, unrelaxed), where the k-d
! path wins at every theta: 0.3: 5.94e-5 / 246 ms (octree) against 5.74e-5 / 185 (k-d), 0.5:
! 3.90e-4 / 167 against 2.73e-4 / 140, 0.7: 1.14e-3 / 136 against 7.08e-4 / 110. On the
! Plummer set the k-d path is still ~10% slower at theta = 0.7 (its envelope of large h makes
! the near lists of the k-d groups long), so the octree stays the default (&gravity tree).
module sph_gravity
  use sph_kinds, only: dp, pi
  use sph_kernels, only: kernel_shape, simpson_weight
  implicit none
  private
  public :: grav_build_table, grav_lookup, grav_tree, grav_kdtree, grav_direct, grav_correction

  !> Cells are split no further than this (coincident particles end in one larger leaf).
  integer, parameter :: max_depth = 60
  ! layout of the packed per-node reals (one node's data share a few cache lines in the walk)
  integer, parameter :: R_COM = 1, R_M = 4, R_RC2 = 5, R_HMAX = 6, R_LO = 7, R_HI = 10, R_Q = 13, NRD = 18
  ! and of the per-node integers: first and last particle (tree order), first child (0: a
  ! leaf; the children are contiguous), next node of the depth-first walk past this subtree
  integer, parameter :: I_START = 1, I_END = 2, I_FIRST = 3, I_NEXT = 4, NID = 4
  !> k-d tree walk: r_crit = f_kd rmax/theta (grav_kdtree; 1.4 keeps the force error below the
  !> octree's at theta = 0.3, 0.5, 0.7, 1.3 did not at 0.5)
  real(dp), parameter :: f_kd = 1.4_dp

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

  ! the table look-up and the minimum image, compiled into this module so that they inline
  include 'kernel_lookup.inc'
  include 'min_image.inc'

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

  ! the pair geometry and gradient operator (sph_gradient), compiled into this module
  include 'gradient.inc'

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

  !> Softened-gravity table of a kernel on v_i = 2 (i-1)/(ngtab-1), i = 1..ngtab (3D):
  !> gtab(1) = M(v)/v^3, gtab(2) = psi(v), gtab(3) = P(v), gtab(4:6) their increments to i+1,
  !> where M(v) = 4 pi B int_0^v f u^2 du (kernel mass inside v, M(2) = 1), P(v) = 4 pi B
  !> int_v^2 f u du and psi(v) = -M(v)/v - P(v) (potential of the kernel's mass profile).
  !> For one pair with smoothing length h, r = v h < 2 h: phi'(r,h)/r = gtab(1)/h^3,
  !> phi(r,h) = gtab(2)/h, d phi/dh = gtab(3)/h^2 (= -(psi + v psi')/h^2); beyond 2 h they are
  !> 1/r^3, -1/r and 0. The integrals are Simpson sums on 16 sub-intervals of each table
  !> interval and B is re-normalised so that M(2) = 1 exactly (the force is continuous at 2 h).
  subroutine grav_build_table(kind, nidx, ngtab, gtab)
    integer, intent(in) :: kind, ngtab
    real(dp), intent(in) :: nidx
    real(dp), intent(out) :: gtab(6, ngtab)
    integer, parameter :: nsub = 16
    real(dp), allocatable :: cm(:), cp(:)
    real(dp) :: dv, du, u, f, df, f0, wgt, sm, sp, bn, v, mv, pv
    integer :: i, k
    allocate (cm(ngtab), cp(ngtab))
    dv = 2.0_dp/real(ngtab - 1, dp)
    du = dv/real(nsub, dp)
    cm(1) = 0.0_dp
    cp(1) = 0.0_dp
    do i = 1, ngtab - 1
      sm = 0.0_dp
      sp = 0.0_dp
      do k = 0, nsub
        u = real(i - 1, dp)*dv + real(k, dp)*du
        call kernel_shape(kind, nidx, u, f, df)
        wgt = simpson_weight(k, nsub)
        sm = sm + wgt*f*u*u
        sp = sp + wgt*f*u
      end do
      cm(i + 1) = cm(i) + sm*du/3.0_dp
      cp(i + 1) = cp(i) + sp*du/3.0_dp
    end do
    bn = 1.0_dp/(4.0_dp*pi*cm(ngtab))
    call kernel_shape(kind, nidx, 0.0_dp, f0, df)
    do i = 1, ngtab
      v = real(i - 1, dp)*dv
      mv = cm(i)/cm(ngtab)
      pv = 4.0_dp*pi*bn*(cp(ngtab) - cp(i))
      if (i == 1) then
        gtab(1, i) = 4.0_dp*pi*bn*f0/3.0_dp
        gtab(2, i) = -pv
      else
        gtab(1, i) = mv/v**3
        gtab(2, i) = -mv/v - pv
      end if
      gtab(3, i) = pv
    end do
    gtab(1:3, ngtab) = [0.125_dp, -0.5_dp, 0.0_dp]
    gtab(4:6, 1:ngtab - 1) = gtab(1:3, 2:ngtab) - gtab(1:3, 1:ngtab - 1)
    gtab(4:6, ngtab) = 0.0_dp
  end subroutine grav_build_table

  !> Softened-gravity functions of one kernel at v = r/h (h = 1): force over r (fa), potential
  !> (pot) and d phi/dh (dpdh); Newtonian beyond v = 2.
  pure subroutine grav_lookup(v, ngtab, gtab, fa, pot, dpdh)
    real(dp), intent(in) :: v
    integer, intent(in) :: ngtab
    real(dp), intent(in) :: gtab(6, ngtab)
    real(dp), intent(out) :: fa, pot, dpdh
    real(dp) :: x, frac
    integer :: i
    x = v*0.5_dp*real(ngtab - 1, dp)
    i = int(x)
    if (i >= ngtab - 1) then
      fa = 1.0_dp/v**3
      pot = -1.0_dp/v
      dpdh = 0.0_dp
      return
    end if
    frac = x - real(i, dp)
    fa = gtab(1, i + 1) + frac*gtab(4, i + 1)
    pot = gtab(2, i + 1) + frac*gtab(5, i + 1)
    dpdh = gtab(3, i + 1) + frac*gtab(6, i + 1)
  end subroutine grav_lookup

  !> One softened pair: g and pot such that a_a += -G m_b g (x_a - x_b), phi_a += G m_b pot,
  !> symmetrised as the mean of the kernel-softened laws with h_a and h_b (Price & Monaghan
  !> 2007), so g and pot are the same for (a,b) and (b,a). Newton where r >= 2 max(h_a, h_b).
  pure subroutine pair_law(r2, ha, hb, ngtab, gtab, g, pot)
    real(dp), intent(in) :: r2, ha, hb
    integer, intent(in) :: ngtab
    real(dp), intent(in) :: gtab(6, ngtab)
    real(dp), intent(out) :: g, pot
    real(dp) :: r, rinv, ga, gb, pa, pb, dum
    if (r2 >= 4.0_dp*ha*ha .and. r2 >= 4.0_dp*hb*hb) then
      rinv = 1.0_dp/sqrt(r2)
      g = rinv*rinv*rinv
      pot = -rinv
      return
    end if
    r = sqrt(r2)
    if (r < 2.0_dp*ha) then
      call grav_lookup(r/ha, ngtab, gtab, ga, pa, dum)
      ga = ga/(ha*ha*ha)
      pa = pa/ha
    else
      ga = 1.0_dp/(r2*r)
      pa = -1.0_dp/r
    end if
    if (r < 2.0_dp*hb) then
      call grav_lookup(r/hb, ngtab, gtab, gb, pb, dum)
      gb = gb/(hb*hb*hb)
      pb = pb/hb
    else
      gb = 1.0_dp/(r2*r)
      pb = -1.0_dp/r
    end if
    g = 0.5_dp*(ga + gb)
    pot = 0.5_dp*(pa + pb)
  end subroutine pair_law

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
    integer :: i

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
  !> Plummer set of the header (rms |da|/|a| against cost at theta = 0.3, 0.5, 0.7):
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

  !> The conservative correction of adaptive softening (Price & Monaghan 2007): with
  !> zeta_a = (dh_a/drho_a) sum_b m_b dphi(r_ab, h_a)/dh_a,
  !>   a_a += -(G/2) sum_b m_b [zeta_a/Omega_a dW(r_ab,h_a)/dr + zeta_b/Omega_b dW(r_ab,h_b)/dr] r_ab/|r_ab|,
  !> which makes E = kinetic + thermal + (1/2) sum_a m_a phi_a exactly conserved in the time
  !> continuum when h_a = eta (m_a/rho_a)^(1/3) (so dh/drho = -h/(3 rho)) and rho, Omega are
  !> the SPH ones. The sums run over the SPH neighbour lists (symmetric, r < 2 max(h_a, h_b),
  !> b /= a, 1-based, in the order of pos), consistently with phi_a excluding b = a.
  !> acc_corr is overwritten (add it to the tree acceleration); zeta is returned as well.
  !> zmask(a) /= 0: zeta_a is computed (its list must be fresh), amask(a) /= 0: acc_corr(:, a)
  !> (every neighbour of such an a must have zmask set); the other entries are left as they
  !> were (block time steps: amask the active particles, zmask those and their halo).
  subroutine grav_correction(n, pos, mass, h, rho, omega, noff, nnb, nl, nlist, ntab, tab, ngtab, &
                             gtab, gconst, zmask, amask, acc_corr, zeta)
    integer, intent(in) :: n, nl, ntab, ngtab, zmask(n), amask(n)
    real(dp), intent(in) :: pos(3, n), mass(n), h(n), rho(n), omega(n), tab(4, ntab)
    real(dp), intent(in) :: gtab(6, ngtab), gconst
    integer(8), intent(in) :: noff(n + 1)
    integer, intent(in) :: nnb(n), nlist(nl)
    real(dp), intent(inout) :: acc_corr(3, n), zeta(n)
    integer, parameter :: open_box(3) = 0
    real(dp), parameter :: no_box(3) = 0.0_dp, no_c(6) = 0.0_dp
    real(dp), allocatable :: hinv(:), hnorm(:)
    integer :: a, b, k
    real(dp) :: s, dx(3), r2, r, v, fa, pot, dpdh, ga(3), gb(3), ax(3), za, zb
    allocate (hinv(n), hnorm(n))
    !$omp parallel default(none) private(a, b, k, s, dx, r2, r, v, fa, pot, dpdh, ga, gb, ax, za, zb) &
    !$omp shared(n, pos, mass, h, rho, omega, noff, nnb, nlist, ntab, tab, ngtab, gtab, gconst, acc_corr, &
    !$omp        zeta, hinv, hnorm, zmask, amask)
    !$omp do schedule(static)
    do a = 1, n
      hinv(a) = 1.0_dp/h(a)
      hnorm(a) = hinv(a)**3
    end do
    !$omp end do nowait
    !$omp do schedule(dynamic, 64)
    do a = 1, n
      if (zmask(a) == 0) cycle
      s = 0.0_dp
      do k = 1, nnb(a)
        b = nlist(noff(a) + k)
        call pair_geometry(pos(:, a), pos(:, b), no_box, open_box, dx, r2, r)
        v = r/h(a)
        if (v >= 2.0_dp) cycle
        call grav_lookup(v, ngtab, gtab, fa, pot, dpdh)
        s = s + mass(b)*dpdh
      end do
      zeta(a) = -h(a)/(3.0_dp*rho(a))*s/(h(a)*h(a))
    end do
    !$omp end do
    ! (implicit barrier: every zeta, hinv and hnorm is known before the second pass reads its
    ! neighbours')
    !$omp do schedule(dynamic, 64)
    do a = 1, n
      if (amask(a) == 0) cycle
      ax = 0.0_dp
      za = zeta(a)/omega(a)
      do k = 1, nnb(a)
        b = nlist(noff(a) + k)
        call pair_geometry(pos(:, a), pos(:, b), no_box, open_box, dx, r2, r)
        if (r <= 0.0_dp) cycle
        ! grad_a W(r_ab, h_a), grad_a W(r_ab, h_b): sph_gradient's STD operator
        call pair_gradients(.true., dx, r, hinv(a), hnorm(a), no_c, hinv(b), hnorm(b), no_c, ntab, &
                            tab, ga, gb)
        zb = zeta(b)/omega(b)
        ax = ax - mass(b)*(za*ga + zb*gb)
      end do
      acc_corr(:, a) = 0.5_dp*gconst*ax
    end do
    !$omp end do
    !$omp end parallel
    deallocate (hinv, hnorm)
  end subroutine grav_correction

end module sph_gravity
