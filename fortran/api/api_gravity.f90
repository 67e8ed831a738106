! The f2py boundary of self-gravity (fortran/gravity: sph_gravity, sph_grav_softening), scanned by f2py with api.f90.
!
! Same rules as api.f90: plain subroutines with explicit-shape arrays, literal kinds, every
! output array intent(inout) and owned by Python, nothing kept between calls. The octree is
! scratch memory of one call (built, walked and freed inside gravity_tree_forces), so there is
! no tree state to keep in step with the particles. Positions are (3, n), i.e. the transpose
! of the C-ordered (n, 3) arrays of the Python side; any particle order.

subroutine gravity_table(kind, nidx, ngtab, gtab)
  ! The softened-gravity table of a kernel (3D): M(v)/v^3, psi(v), P(v) and increments.
  use sph_grav_softening, only: grav_build_table
  implicit none
  integer, intent(in) :: kind, ngtab
  real(8), intent(in) :: nidx
  real(8), intent(inout) :: gtab(6, ngtab)
  call grav_build_table(kind, nidx, ngtab, gtab)
end subroutine gravity_table

subroutine gravity_interp(m, v, ngtab, gtab, fa, pot, dpdh)
  ! The table interpolated at m points v = r/h (h = 1): phi'/r, phi and dphi/dh.
  use sph_grav_softening, only: grav_lookup
  implicit none
  integer, intent(in) :: m, ngtab
  real(8), intent(in) :: v(m), gtab(6, ngtab)
  real(8), intent(inout) :: fa(m), pot(m), dpdh(m)
  integer :: i
  do i = 1, m
    call grav_lookup(v(i), ngtab, gtab, fa(i), pot(i), dpdh(i))
  end do
end subroutine gravity_interp

subroutine gravity_tree_forces(n, pos, mass, h, gconst, theta, use_quadrupole, leafsize, ngroup, ngtab, &
                               gtab, mask, acc, phi, nnode, ninter_node, ninter_part, ierr)
  ! Barnes-Hut octree: accelerations and potentials (b /= a) with the softened pair law of
  ! the table, symmetrised in h_a, h_b. h = a constant array is a fixed softening.
  ! ngroup > 0: targets walk in groups (nodes of <= ngroup particles) sharing one
  ! interaction list; ngroup <= 0: one walk per particle. mask(a) /= 0: a is a target (its
  ! acc and phi written; the others' left as they are; every particle is a source: block
  ! time steps pass the active ones). ierr = 1: out of memory.
  use sph_gravity, only: grav_tree
  implicit none
  integer, intent(in) :: n, use_quadrupole, leafsize, ngroup, ngtab, mask(n)
  real(8), intent(in) :: pos(3, n), mass(n), h(n), gconst, theta, gtab(6, ngtab)
  real(8), intent(inout) :: acc(3, n), phi(n)
  integer, intent(out) :: nnode, ierr
  integer(8), intent(out) :: ninter_node, ninter_part
  call grav_tree(n, pos, mass, h, gconst, theta, use_quadrupole, leafsize, ngroup, ngtab, gtab, mask, acc, &
                 phi, nnode, ninter_node, ninter_part, ierr)
end subroutine gravity_tree_forces

subroutine gravity_kdtree_forces(n, pos, mass, h, gconst, theta, use_quadrupole, leafsize, ngroup, ngtab, &
                                 gtab, maxnode, nnode, node_start, node_end, node_child, mask, acc, phi, &
                                 ninter_node, ninter_part, ierr)
  ! The same forces on the neighbour search's k-d tree (build_tree's arrays, nodes 1..nnode
  ! of maxnode), so a hydro step builds one tree: pos, mass, h (and acc, phi) in the tree
  ! order the particles were permuted into after build_tree, at the positions it was built
  ! for. The k-d leaves are split further into sub-leaves of <= leafsize particles and the
  ! multipoles computed in each call (h may have changed since the build). mask: the targets,
  ! as in gravity_tree_forces. ierr = 1: out of memory.
  use sph_gravity, only: grav_kdtree
  implicit none
  integer, intent(in) :: n, use_quadrupole, leafsize, ngroup, ngtab, maxnode, nnode, mask(n)
  real(8), intent(in) :: pos(3, n), mass(n), h(n), gconst, theta, gtab(6, ngtab)
  integer, intent(in) :: node_start(maxnode), node_end(maxnode), node_child(2, maxnode)
  real(8), intent(inout) :: acc(3, n), phi(n)
  integer, intent(out) :: ierr
  integer(8), intent(out) :: ninter_node, ninter_part
  call grav_kdtree(n, pos, mass, h, gconst, theta, use_quadrupole, leafsize, ngroup, ngtab, gtab, nnode, &
                   node_start(1:nnode), node_end(1:nnode), node_child(:, 1:nnode), mask, acc, phi, &
                   ninter_node, ninter_part, ierr)
end subroutine gravity_kdtree_forces

subroutine gravity_direct(n, pos, mass, h, gconst, ngtab, gtab, acc, phi)
  ! Direct O(N^2) summation with the same pair law: the reference for tests and benchmarks.
  use sph_gravity, only: grav_direct
  implicit none
  integer, intent(in) :: n, ngtab
  real(8), intent(in) :: pos(3, n), mass(n), h(n), gconst, gtab(6, ngtab)
  real(8), intent(inout) :: acc(3, n), phi(n)
  call grav_direct(n, pos, mass, h, gconst, ngtab, gtab, acc, phi)
end subroutine gravity_direct

subroutine gravity_correction(n, pos, mass, h, rho, omega, noff, nnb, nl, nlist, ntab, tab, ngtab, gtab, &
                              gconst, zmask, amask, acc_corr, zeta)
  ! The adaptive-softening correction (Price & Monaghan 2007) over the SPH neighbour lists
  ! (padded CSR as built by neighbour_lists, 1-based, same particle order as pos) with the
  ! SPH kernel table tab (3D) and rho, Omega of the density pass. acc_corr is overwritten
  ! where amask(a) /= 0 and zeta where zmask(a) /= 0 (the others left as they are; every
  ! neighbour of an amask particle needs zmask and a fresh list: block time steps pass the
  ! active particles and the active particles with their halo).
  use sph_grav_softening, only: grav_correction
  implicit none
  integer, intent(in) :: n, nl, ntab, ngtab, zmask(n), amask(n)
  real(8), intent(in) :: pos(3, n), mass(n), h(n), rho(n), omega(n), tab(4, ntab), gtab(6, ngtab), gconst
  integer(8), intent(in) :: noff(n + 1)
  integer, intent(in) :: nnb(n), nlist(nl)
  real(8), intent(inout) :: acc_corr(3, n), zeta(n)
  call grav_correction(n, pos, mass, h, rho, omega, noff, nnb, nl, nlist, ntab, tab, ngtab, gtab, &
                       gconst, zmask, amask, acc_corr, zeta)
end subroutine gravity_correction
