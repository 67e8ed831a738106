! The f2py boundary: plain subroutines with explicit-shape arrays, one per operation.
!
! f2py scans only this file; the physics lives in the modules it calls. Every array is owned
! by Python and passed in: outputs are intent(inout), so f2py hands Fortran the caller's memory
! (it refuses, rather than copies, an array of the wrong dtype or order), and inputs must be
! Fortran-contiguous of the right dtype; the extension is built with
! F2PY_REPORT_ON_ARRAY_COPY=1, so any copy f2py does make is reported on stderr (a test checks
! that a whole step makes none). Nothing is kept between calls. Kinds are literal (real(8))
! because f2py maps only literal kinds; the modules' dp (sph_kinds) is kind(1.0d0), the same
! on gfortran. The integer ids (scheme, EOS and kernel kinds) are sph_kinds' named
! constants; named_constants returns them to Python.

subroutine named_constants(scheme_std, scheme_iad0, scheme_vector, scheme_hybrid, eos_ideal, &
                           eos_polytrope, kernel_sinc, kernel_m4, eos_table)
  ! The ids of sph_kinds, so that the Python side derives its name -> id tables (the
  ! `scheme`, `kind` and kernel `kind` arguments below) from the Fortran instead of repeating
  ! the numbers.
  ! (renamed on use: Fortran names are case-blind, so the dummies would clash with them)
  use sph_kinds, only: id_std => SCHEME_STD, id_iad0 => SCHEME_IAD0, &
                       id_vector => SCHEME_IAD0_VECTOR, id_hybrid => SCHEME_HYBRID, &
                       id_ideal => EOS_IDEAL, id_polytrope => EOS_POLYTROPE, &
                       id_sinc => KERNEL_SINC, id_m4 => KERNEL_M4, id_table => EOS_TABLE
  implicit none
  integer, intent(out) :: scheme_std, scheme_iad0, scheme_vector, scheme_hybrid
  integer, intent(out) :: eos_ideal, eos_polytrope, kernel_sinc, kernel_m4, eos_table
  scheme_std = id_std
  scheme_iad0 = id_iad0
  scheme_vector = id_vector
  scheme_hybrid = id_hybrid
  eos_ideal = id_ideal
  eos_polytrope = id_polytrope
  kernel_sinc = id_sinc
  kernel_m4 = id_m4
  eos_table = id_table
end subroutine named_constants

subroutine omp_threads(nset, nmax)
  !$ use omp_lib
  implicit none
  integer, intent(in) :: nset
  integer, intent(out) :: nmax
  !$ if (nset > 0) call omp_set_num_threads(nset)
  nmax = 1
  !$ nmax = omp_get_max_threads()
end subroutine omp_threads

subroutine kernel_table(kind, nidx, ndim, ntab, tab, bnorm, tau_coef)
  use sph_kernels, only: kernel_build_table, kernel_tau_coef
  implicit none
  integer, intent(in) :: kind, ndim, ntab
  real(8), intent(in) :: nidx
  real(8), intent(inout) :: tab(4, ntab)
  real(8), intent(out) :: bnorm, tau_coef
  call kernel_build_table(kind, nidx, ndim, ntab, tab, bnorm)
  tau_coef = kernel_tau_coef(kind, nidx, ndim)
end subroutine kernel_table

subroutine kernel_eval(kind, nidx, ndim, m, v, f, df, bnorm)
  ! closed-form kernel (normalised) at m points: the reference the tables are tested against
  use sph_kernels, only: kernel_shape, kernel_norm
  implicit none
  integer, intent(in) :: kind, ndim, m
  real(8), intent(in) :: nidx, v(m)
  real(8), intent(inout) :: f(m), df(m)
  real(8), intent(out) :: bnorm
  integer :: i
  bnorm = kernel_norm(kind, nidx, ndim)
  do i = 1, m
    call kernel_shape(kind, nidx, v(i), f(i), df(i))
  end do
  f = bnorm*f
  df = bnorm*df
end subroutine kernel_eval

subroutine kernel_interp(m, v, ntab, tab, w, dw)
  use sph_kernels, only: kernel_lookup
  implicit none
  integer, intent(in) :: m, ntab
  real(8), intent(in) :: v(m), tab(4, ntab)
  real(8), intent(inout) :: w(m), dw(m)
  integer :: i
  do i = 1, m
    call kernel_lookup(v(i), ntab, tab, w(i), dw(i))
  end do
end subroutine kernel_interp

subroutine tree_capacity(n, leafsize, maxnode)
  ! The node count build_tree makes for n particles with this leafsize (exact: the partition
  ! depends on n and leafsize alone): size the node arrays with it.
  use sph_tree, only: capacity => tree_capacity
  implicit none
  integer, intent(in) :: n, leafsize
  integer, intent(out) :: maxnode
  maxnode = capacity(n, leafsize)
end subroutine tree_capacity

subroutine build_tree(n, ndim, pos, leafsize, maxnode, order, node_lo, node_hi, node_start, &
                      node_end, node_child, nnode, ierr)
  use sph_tree, only: tree_build
  implicit none
  integer, intent(in) :: n, ndim, leafsize, maxnode
  real(8), intent(in) :: pos(3, n)
  integer, intent(inout) :: order(n), node_start(maxnode), node_end(maxnode), node_child(2, maxnode)
  real(8), intent(inout) :: node_lo(3, maxnode), node_hi(3, maxnode)
  integer, intent(out) :: nnode, ierr
  call tree_build(n, ndim, pos, leafsize, maxnode, order, node_lo, node_hi, node_start, node_end, &
                  node_child, nnode, ierr)
end subroutine build_tree

subroutine tree_ranges(n, leafsize, maxnode, node_start, node_end, node_child, nnode, ierr)
  ! the partition build_tree makes of n particles (sph_tree's tree_ranges)
  use sph_tree, only: ranges => tree_ranges
  implicit none
  integer, intent(in) :: n, leafsize, maxnode
  integer, intent(inout) :: node_start(maxnode), node_end(maxnode), node_child(2, maxnode)
  integer, intent(out) :: nnode, ierr
  call ranges(n, leafsize, maxnode, node_start, node_end, node_child, nnode, ierr)
end subroutine tree_ranges

subroutine refit_tree(n, ndim, pos, maxnode, nnode, node_start, node_end, node_child, pad, &
                      node_lo, node_hi, cost)
  ! the node boxes for the current positions, the partition kept (block steps' substeps);
  ! cost: sum over leaves of count x padded box volume (sph_tree's tree_refit)
  use sph_tree, only: tree_refit
  implicit none
  integer, intent(in) :: n, ndim, maxnode, nnode
  real(8), intent(in) :: pos(3, n), pad
  integer, intent(in) :: node_start(maxnode), node_end(maxnode), node_child(2, maxnode)
  real(8), intent(inout) :: node_lo(3, maxnode), node_hi(3, maxnode)
  real(8), intent(out) :: cost
  call tree_refit(n, ndim, pos, nnode, node_start(1:nnode), node_end(1:nnode), &
                  node_child(:, 1:nnode), pad, node_lo(:, 1:nnode), node_hi(:, 1:nnode), cost)
end subroutine refit_tree

subroutine update_hmax(n, h, maxnode, nnode, node_start, node_end, node_child, node_hmax)
  use sph_tree, only: tree_update_hmax
  implicit none
  integer, intent(in) :: n, maxnode, nnode
  real(8), intent(in) :: h(n)
  integer, intent(in) :: node_start(maxnode), node_end(maxnode), node_child(2, maxnode)
  real(8), intent(inout) :: node_hmax(maxnode)
  call tree_update_hmax(n, h, nnode, node_start(1:nnode), node_end(1:nnode), &
                        node_child(:, 1:nnode), node_hmax(1:nnode))
end subroutine update_hmax

subroutine density(n, ndim, pos, mass, h, rho, omega, nneigh, maxnode, nnode, node_lo, node_hi, &
                   node_start, node_end, node_child, boxsize, periodic, ntab, tab, eta, &
                   htol, hmax, use_list, noff, nnb, nl, nlist, slack, nfail, hratio_max, nmin, &
                   nfloor, floored, nact, act, nmax, nceil, use_w2, w2, rho2, ntau, tau, &
                   ncollapse, collapsed)
  ! nmax: the neighbour-count ceiling (0: none); nceil: how many particles it lowered
  ! (floored(a) = 2 for those); use_w2 /= 0: rho2 = sum_b w2_b W(r_ab, h_a) at the solved h;
  ! use_w2 = 2 and ntau = n: also tau = the IAD0 sums with the volumes w2 at that h (before the
  ! 1/h^d: iad_from_tau's input; ntau = 1: a dummy, not written);
  ! nmin: the neighbour-count floor (particles within 2 h, itself included; 0: none);
  ! nfloor: how many particles it raised, floored(a) = 1 for those; act(1:nact): the
  ! particles solved for (block steps)
  use sph_density, only: density_h
  implicit none
  integer, intent(in) :: n, ndim, maxnode, nnode, ntab, periodic(3), use_list, nl, nmin
  integer, intent(in) :: nact, act(nact)
  real(8), intent(in) :: pos(3, n), mass(n), node_lo(3, maxnode), node_hi(3, maxnode)
  integer, intent(in) :: node_start(maxnode), node_end(maxnode), node_child(2, maxnode)
  real(8), intent(in) :: boxsize(3), tab(4, ntab), eta, htol, hmax, slack
  integer(8), intent(in) :: noff(n + 1)
  integer, intent(in) :: nnb(n), nlist(nl)
  real(8), intent(inout) :: h(n), rho(n), omega(n)
  integer, intent(inout) :: nneigh(n)
  integer, intent(out) :: nfail, nfloor
  integer, intent(inout) :: floored(n)
  real(8), intent(out) :: hratio_max
  integer, intent(in) :: nmax, use_w2
  integer, intent(out) :: nceil
  real(8), intent(in) :: w2(n)
  real(8), intent(inout) :: rho2(n)
  integer, intent(in) :: ntau
  real(8), intent(inout) :: tau(6, ntau)
  ! the solve's collapse to h -> 0 (sph_density): how many, and the largest such index
  integer, intent(out) :: ncollapse, collapsed
  call density_h(n, ndim, pos, mass, h, rho, omega, nneigh, nnode, node_lo(:, 1:nnode), &
                 node_hi(:, 1:nnode), node_start(1:nnode), node_end(1:nnode), &
                 node_child(:, 1:nnode), boxsize, periodic, ntab, tab, eta, htol, hmax, &
                 use_list, noff, nnb, nlist, nl, slack, nfail, hratio_max, nmin, nfloor, floored, nact, act, &
                 nmax, nceil, use_w2, w2, rho2, ntau, tau, ncollapse, collapsed)
end subroutine density

subroutine density_at_h(n, ndim, pos, mass, h, noff, nnb, nl, nlist, boxsize, periodic, ntab, tab, &
                        rho_sum, nneigh)
  ! rho_sum = sum_b m_b W(r_ab, h_a) at the given h over the exact lists, nneigh the particles
  ! within 2 h_a (continuity density: no h solve)
  use sph_density, only: density_at_h_ => density_at_h
  implicit none
  integer, intent(in) :: n, ndim, nl, ntab, periodic(3)
  real(8), intent(in) :: pos(3, n), mass(n), h(n), boxsize(3), tab(4, ntab)
  integer(8), intent(in) :: noff(n + 1)
  integer, intent(in) :: nnb(n), nlist(nl)
  real(8), intent(inout) :: rho_sum(n)
  integer, intent(inout) :: nneigh(n)
  call density_at_h_(n, ndim, pos, mass, h, noff, nnb, nlist, nl, boxsize, periodic, ntab, tab, &
                     rho_sum, nneigh)
end subroutine density_at_h

subroutine continuity_diffusion(n, ndim, pos, mass, rho, rho_sum, h, q, cs, noff, nnb, nl, nlist, &
                                boxsize, periodic, ntab, tab, kappa, nact, act, rate)
  ! d ln rho/dt of the continuity density's ell diffusion for act(1:nact) (sph_density)
  use sph_density, only: diffusion => continuity_diffusion
  implicit none
  integer, intent(in) :: n, ndim, nl, ntab, periodic(3), nact
  integer, intent(in) :: act(nact)
  real(8), intent(in) :: pos(3, n), mass(n), rho(n), rho_sum(n), h(n), q(n), cs(n)
  real(8), intent(in) :: boxsize(3), tab(4, ntab), kappa
  integer(8), intent(in) :: noff(n + 1)
  integer, intent(in) :: nnb(n), nlist(nl)
  real(8), intent(inout) :: rate(n)
  call diffusion(n, ndim, pos, mass, rho, rho_sum, h, q, cs, noff, nnb, nlist, nl, boxsize, periodic, &
                 ntab, tab, kappa, nact, act, rate)
end subroutine continuity_diffusion

subroutine neighbour_lists(n, pos, h, maxnode, nnode, node_lo, node_hi, node_start, node_end, &
                           node_child, node_hmax, boxsize, periodic, slack, noff, nnb, nl, nlist, &
                           novf, mask)
  ! Symmetric neighbour lists (every b /= a with r_ab < 2 slack max(h_a, h_b)) in padded CSR
  ! form: particle a owns nlist(noff(a)+1 : noff(a+1)) and fills nnb(a) of it. novf > 0:
  ! that many particles did not fit (nnb holds their true counts); call again with larger
  ! segments.
  use sph_neighbours, only: build_lists
  implicit none
  integer, intent(in) :: n, maxnode, nnode, periodic(3), nl
  integer, intent(in) :: mask(n)   ! 0: no list for this particle (nnb = 0); < 0: list kept
  real(8), intent(in) :: pos(3, n), h(n), node_lo(3, maxnode), node_hi(3, maxnode)
  real(8), intent(in) :: node_hmax(maxnode), boxsize(3), slack
  integer, intent(in) :: node_start(maxnode), node_end(maxnode), node_child(2, maxnode)
  integer(8), intent(in) :: noff(n + 1)
  integer, intent(inout) :: nlist(nl), nnb(n)
  integer, intent(out) :: novf
  call build_lists(n, pos, h, nnode, node_lo(:, 1:nnode), node_hi(:, 1:nnode), node_start(1:nnode), &
                   node_end(1:nnode), node_child(:, 1:nnode), node_hmax(1:nnode), boxsize, periodic, &
                   slack, noff, nnb, nl, nlist, novf, mask)
end subroutine neighbour_lists

subroutine block_drift(n, ndim, tick, tick_next, t_start, length, ticks, box_lo, box_size, periodic, &
                       tick0, tick1, pos, vel, acc, u, dudt, rho, drhodt, h, cij, vel_pred, u_pred, &
                       active, continuity, rho_half, rho_rate)
  ! Block steps: one substep's opening kicks, drift, drift of rho/h/c_ij and prediction of
  ! v and u, over every particle (sph_blocks)
  use sph_blocks, only: drift => block_drift
  implicit none
  integer, intent(in) :: n, ndim, periodic(3)
  integer(8), intent(in) :: tick, tick_next, tick0(n), tick1(n)
  real(8), intent(in) :: t_start, length, ticks, box_lo(3), box_size(3)
  real(8), intent(in) :: acc(3, n), dudt(n), drhodt(n)
  real(8), intent(inout) :: pos(3, n), vel(3, n), u(n), rho(n), h(n), cij(6, n)
  real(8), intent(inout) :: vel_pred(3, n), u_pred(n)
  integer(1), intent(inout) :: active(n)
  integer, intent(in) :: continuity
  real(8), intent(inout) :: rho_half(n), rho_rate(n)
  call drift(n, ndim, tick, tick_next, t_start, length, ticks, box_lo, box_size, periodic, tick0, &
             tick1, pos, vel, acc, u, dudt, rho, drhodt, h, cij, vel_pred, u_pred, active, &
             continuity, rho_half, rho_rate)
end subroutine block_drift

subroutine list_gather_limit(n, noff, nnb, nl, nlist, nact, act, active, dt_part, dt_limit, &
                             drhodt, rho, dlnrho, factor, cap)
  ! Block steps: over the active particles' lists, the smallest neighbour limit times the
  ! limiter's factor (1 for a pair with a strict member); see sph_neighbours.
  use sph_neighbours, only: gather => list_gather_limit
  implicit none
  integer, intent(in) :: n, nl, nact, act(nact)
  integer(8), intent(in) :: noff(n + 1)
  integer, intent(in) :: nnb(n), nlist(nl)
  integer(1), intent(in) :: active(n)
  real(8), intent(in) :: dt_part(n), dt_limit(n), drhodt(n), rho(n), dlnrho, factor
  real(8), intent(inout) :: cap(n)
  call gather(n, noff, nnb, nl, nlist, nact, act, active, dt_part, dt_limit, drhodt, rho, dlnrho, &
              factor, cap)
end subroutine list_gather_limit

subroutine list_scatter_level(n, noff, nnb, nl, nlist, nact, act, level, dlevel, need)
  ! Block steps: the largest active neighbour level less dlevel, per particle (-1: in no
  ! active list); see sph_neighbours.
  use sph_neighbours, only: scatter => list_scatter_level
  implicit none
  integer, intent(in) :: n, nl, nact, act(nact), dlevel
  integer(8), intent(in) :: noff(n + 1)
  integer, intent(in) :: nnb(n), nlist(nl), level(n)
  integer, intent(inout) :: need(n)
  call scatter(n, noff, nnb, nl, nlist, nact, act, level, dlevel, need)
end subroutine list_scatter_level

subroutine filter_lists(n, pos, h, boxsize, periodic, noff, nnb, nl, nlist)
  ! Shrink superset lists (built with slack > 1) to the exact symmetric neighbours of the
  ! current h, in place: afterwards nnb(a) entries of each segment are valid.
  use sph_neighbours, only: filter_all
  implicit none
  integer, intent(in) :: n, nl, periodic(3)
  real(8), intent(in) :: pos(3, n), h(n), boxsize(3)
  integer(8), intent(in) :: noff(n + 1)
  integer, intent(inout) :: nnb(n), nlist(nl)
  call filter_all(n, pos, h, boxsize, periodic, noff, nnb, nl, nlist)
end subroutine filter_lists

subroutine iad_coefficients(n, ndim, pos, mass, rho, h, noff, nnb, nl, nlist, boxsize, periodic, ntab, &
                            tab, scheme, tau_coef, beta0, cond_min, min_neigh, filter_lists, cij, &
                            fallback, nfallback, nact, act)
  ! The IAD0 coefficients c_ij = tau^-1 per particle (symmetric: xx, yy, zz, xy, xz, yz) and
  ! the fallback flags. filter_lists = 1: the lists are the step's superset (slack > 1) and
  ! this pass also shrinks them in place to the exact symmetric neighbours of the current h
  ! (sph_neighbours' list_filter, called per particle inside the IAD loop: the step needs no
  ! separate filter_lists pass); nnb then holds the exact counts. filter_lists = 0: the lists
  ! are left as they are (already exact, or kept as a superset); c is the same either way,
  ! since pairs beyond 2 h_a carry no weight in tau. A particle with fewer than min_neigh
  ! particles (itself and its exact list) falls back to the vector form, flagged.
  use sph_iad, only: iad_matrix
  implicit none
  integer, intent(in) :: n, ndim, nl, ntab, scheme, periodic(3), filter_lists, min_neigh
  integer, intent(in) :: nact, act(nact)   ! the particles computed (the others keep cij)
  integer(8), intent(in) :: noff(n + 1)
  integer, intent(inout) :: nnb(n), nlist(nl)
  real(8), intent(in) :: pos(3, n), mass(n), rho(n), h(n), boxsize(3), tab(4, ntab)
  real(8), intent(in) :: tau_coef, beta0, cond_min
  real(8), intent(inout) :: cij(6, n)
  integer, intent(inout) :: fallback(n)
  integer, intent(out) :: nfallback
  call iad_matrix(n, ndim, pos, mass, rho, h, noff, nnb, nlist, nl, boxsize, periodic, ntab, tab, &
                  scheme, tau_coef, beta0, cond_min, min_neigh, filter_lists, cij, fallback, nfallback, &
                  nact, act)
end subroutine iad_coefficients

subroutine iad_from_tau(n, ndim, h, tau, nsum, scheme, tau_coef, beta0, cond_min, min_neigh, cij, &
                        fallback, nfallback, nact, act)
  ! iad_coefficients' c_ij and fall-back flags of the particles act(1:nact) from tau summed in
  ! the h solve (density with use_w2 = 2); nsum: the particles in each sum (nneigh of that
  ! solve), which the tiny-group fall-back counts. Reads no list.
  use sph_iad, only: iad_from_tau_ => iad_from_tau
  implicit none
  integer, intent(in) :: n, ndim, scheme, min_neigh, nact, act(nact), nsum(n)
  real(8), intent(in) :: h(n), tau(6, n), tau_coef, beta0, cond_min
  real(8), intent(inout) :: cij(6, n)
  integer, intent(inout) :: fallback(n)
  integer, intent(out) :: nfallback
  call iad_from_tau_(n, ndim, h, tau, nsum, scheme, tau_coef, beta0, cond_min, min_neigh, cij, &
                     fallback, nfallback, nact, act)
end subroutine iad_from_tau

subroutine eos(kind, params, n, rho, u, ye, temp, pres, cs, nr, nt, ny, logrho, logtemp, yeax, &
               logpress, logenergy, logcs2, energy_shift, nbad, nclamp)
  ! The one EOS entry (sph_eos.eos_evaluate): P and c_s from rho and u for every particle,
  ! kind EOS_IDEAL / EOS_POLYTROPE (params = gamma, K) or EOS_TABLE (a stellarcollapse.org
  ! table: pysph_iad.physics.eos_table.EosTable, uniform axes log10 rho, log10 T[MeV], Ye; logpress,
  ! logenergy, log10 cs2 as Fortran (nr, nt, ny), passed in on every call), which also
  ! returns T (in K; its value on entry is the u -> T inversion's guess, <= 0: none) and
  ! nclamp = particles clamped to the table's edge in (rho, T, Ye). An analytic kind reads
  ! neither Ye nor T nor the table (a 1-point dummy will do). cgs: rho g/cm^3, u erg/g,
  ! P dyn/cm^2, c_s cm/s. A barotropic kind overwrites u with u(rho).
  use sph_eos, only: eos_evaluate
  implicit none
  integer, intent(in) :: kind, n, nr, nt, ny
  real(8), intent(in) :: params(4), rho(n), ye(n), logrho(nr), logtemp(nt), yeax(ny)
  real(8), intent(in) :: logpress(nr, nt, ny), logenergy(nr, nt, ny), logcs2(nr, nt, ny), energy_shift
  real(8), intent(inout) :: u(n), temp(n), pres(n), cs(n)
  integer, intent(out) :: nbad
  integer, intent(inout) :: nclamp(3)
  call eos_evaluate(kind, params, n, rho, u, ye, temp, pres, cs, nr, nt, ny, logrho, logtemp, yeax, &
                    logpress, logenergy, logcs2, energy_shift, nbad, nclamp)
end subroutine eos

subroutine forces(n, ndim, pos, vel, mass, rho, h, omega, pres, cs, cij, noff, nnb, nl, nlist, boxsize, &
                  periodic, ntab, tab, scheme, alpha, beta, acc, dudt, mumax, alphas, beta_scaled, radial, &
                  vmode, xv, amin, amax, vsig, nact, act, drhodt, kappa, rho_sum, qd, rate, &
                  filter_lists)
  ! The one pair loop of sph_forces for every scheme and both volume elements.
  ! filter_lists /= 0: the active particles' lists are supersets, shrunk in place to the exact
  ! ones in the pair loop.
  ! vsig: the largest pair signal velocity per particle; act(1:nact): the particles evaluated
  ! (the others keep their rates: block steps); drhodt: drho/dt of each (block-step prediction).
  ! alphas: per-particle factor of alpha (the &viscosity switch's alpha with alpha = 1, or
  ! ones); beta_scaled /= 0: beta times the pair's mean factor too; radial /= 0: the viscous
  ! pair force along r_ab (heating >= 0 per pair).
  ! vmode = 0: standard volumes (xv, amin, amax unused); 1: generalised volume elements with
  ! the estimator X = xv per particle, rho the generalised density m k/X, Omega from k, and the
  ! pressure-term pair weights blended by the Atwood number between amin and amax
  ! (sph_forces). kappa > 0 (vmode = 1 in the callers): the continuity density's ell diffusion in
  ! the same pass, rate = its d ln rho/dt from ell = ln(rho/rho_sum) and qd = P/rho (the
  ! separate continuity_diffusion's, pair for pair); kappa = 0: rho_sum, qd, rate unused.
  use sph_forces, only: hydro_forces
  implicit none
  integer, intent(in) :: n, ndim, nl, ntab, scheme, periodic(3), beta_scaled, radial, vmode, nact
  integer, intent(in) :: act(nact), filter_lists
  integer(8), intent(in) :: noff(n + 1)
  integer, intent(inout) :: nnb(n), nlist(nl)
  real(8), intent(in) :: pos(3, n), vel(3, n), mass(n), rho(n), h(n), omega(n), pres(n), cs(n)
  real(8), intent(in) :: cij(6, n), boxsize(3), tab(4, ntab), alpha, beta
  real(8), intent(inout) :: acc(3, n), dudt(n), mumax(n), vsig(n), drhodt(n)
  real(8), intent(in) :: alphas(n)
  real(8), intent(in) :: xv(n), amin, amax, kappa, rho_sum(n), qd(n)
  real(8), intent(inout) :: rate(n)
  call hydro_forces(n, ndim, pos, vel, mass, rho, h, omega, pres, cs, cij, noff, nnb, nlist, nl, &
                    boxsize, periodic, ntab, tab, scheme, alpha, beta, acc, dudt, mumax, &
                    alphas, beta_scaled, radial, vmode, xv, amin, amax, vsig, nact, act, drhodt, &
                    kappa, rho_sum, qd, rate, filter_lists)
end subroutine forces

subroutine timestep(n, h, cs, mumax, acc, u, dudt, alpha, beta, c_cour, c_force, c_energy, &
                    dt_part, dt_min, which, imin, alphas, beta_scaled)
  use sph_timestep, only: timestep_criteria
  implicit none
  integer, intent(in) :: n, beta_scaled
  real(8), intent(in) :: h(n), cs(n), mumax(n), acc(3, n), u(n), dudt(n)
  real(8), intent(in) :: alpha, beta, c_cour, c_force, c_energy
  real(8), intent(inout) :: dt_part(n)
  real(8), intent(out) :: dt_min
  integer, intent(out) :: which, imin
  real(8), intent(in) :: alphas(n)
  call timestep_criteria(n, h, cs, mumax, acc, u, dudt, alpha, beta, c_cour, c_force, c_energy, &
                         dt_part, dt_min, which, imin, alphas, beta_scaled)
end subroutine timestep

subroutine timestep_signal(n, h, vsig, acc, u, dudt, alpha, c_cour, c_force, c_energy, &
                           dt_part, dt_min, which, imin, nact, act)
  use sph_timestep, only: timestep_signal_ => timestep_signal
  implicit none
  integer, intent(in) :: n, nact, act(nact)
  real(8), intent(in) :: h(n), vsig(n), acc(3, n), u(n), dudt(n)
  real(8), intent(in) :: alpha, c_cour, c_force, c_energy
  real(8), intent(inout) :: dt_part(n)
  real(8), intent(out) :: dt_min
  integer, intent(out) :: which, imin
  call timestep_signal_(n, h, vsig, acc, u, dudt, alpha, c_cour, c_force, c_energy, &
                        dt_part, dt_min, which, imin, nact, act)
end subroutine timestep_signal

subroutine conduction(n, ndim, pos, mass, rho, h, u, c_v, kappa, cij, noff, nnb, nl, nlist, boxsize, &
                      periodic, ntab, tab, scheme, dudt)
  ! Adds the conductive heating rate (eqs. 24-25) to dudt; T = u / c_v, kappa and c_v per
  ! particle; the lists, cij and scheme as for forces.
  use sph_conduction, only: conduction_rates
  implicit none
  integer, intent(in) :: n, ndim, nl, ntab, scheme, periodic(3)
  integer(8), intent(in) :: noff(n + 1)
  integer, intent(in) :: nnb(n), nlist(nl)
  real(8), intent(in) :: pos(3, n), mass(n), rho(n), h(n), u(n), c_v(n), kappa(n)
  real(8), intent(in) :: cij(6, n), boxsize(3), tab(4, ntab)
  real(8), intent(inout) :: dudt(n)
  call conduction_rates(n, ndim, pos, mass, rho, h, u, c_v, kappa, cij, noff, nnb, nlist, nl, &
                        boxsize, periodic, ntab, tab, scheme, dudt)
end subroutine conduction

subroutine conduction_timestep(n, rho, h, c_v, kappa, c_cond, dt_part, dt_min, imin, limited)
  ! Lowers dt_part to the diffusion limit c_cond rho c_v h^2 / kappa; limited = 1 when that
  ! limit set the global minimum dt_min (at particle imin, 1-based).
  use sph_conduction, only: conduction_dt_limit
  implicit none
  integer, intent(in) :: n
  real(8), intent(in) :: rho(n), h(n), c_v(n), kappa(n), c_cond
  real(8), intent(inout) :: dt_part(n)
  real(8), intent(out) :: dt_min
  integer, intent(out) :: imin, limited
  call conduction_dt_limit(n, rho, h, c_v, kappa, c_cond, dt_part, dt_min, imin, limited)
end subroutine conduction_timestep

subroutine field_gradient(n, ndim, nf, pos, mass, rho, h, f, cij, noff, nnb, nl, nlist, boxsize, &
                          periodic, ntab, tab, scheme, grad)
  ! The SPH gradient of nf field components (sph_interpolate; eqs. 5-7 / 15):
  ! grad(i, k, a) = sum_b m_b/rho_b (f(k, b) - f(k, a)) G_i(a, b), G = grad_a W_ab(h_a) (std)
  ! or c_a (x_b - x_a) W_ab(h_a) (the IAD0 schemes; cij from iad_coefficients). The lists
  ! and cij as for forces.
  use sph_interpolate, only: gradient_of_field => field_gradient
  implicit none
  integer, intent(in) :: n, ndim, nf, nl, ntab, scheme, periodic(3)
  integer(8), intent(in) :: noff(n + 1)
  integer, intent(in) :: nnb(n), nlist(nl)
  real(8), intent(in) :: pos(3, n), mass(n), rho(n), h(n), f(nf, n), cij(6, n)
  real(8), intent(in) :: boxsize(3), tab(4, ntab)
  real(8), intent(inout) :: grad(3, nf, n)
  call gradient_of_field(n, ndim, nf, pos, mass, rho, h, f, cij, noff, nnb, nlist, nl, boxsize, &
                         periodic, ntab, tab, scheme, grad)
end subroutine field_gradient

subroutine av_switch(n, ndim, pos, vel, acc, mass, rho, h, cs, cij, noff, nnb, nl, nlist, boxsize, &
                     periodic, ntab, tab, scheme, alpha_max, decay, divv, ddivvdt, alpha_loc, rate)
  ! The sources of the Cullen & Dehnen viscosity switch (sph_av_switch): div v, d(div v)/dt
  ! (from the gradient of the acceleration acc), alpha_loc and the decay rate 1/tau =
  ! decay v_sig / h; the lists, cij and scheme as for forces.
  use sph_av_switch, only: av_switch_sources
  implicit none
  integer, intent(in) :: n, ndim, nl, ntab, scheme, periodic(3)
  integer(8), intent(in) :: noff(n + 1)
  integer, intent(in) :: nnb(n), nlist(nl)
  real(8), intent(in) :: pos(3, n), vel(3, n), acc(3, n), mass(n), rho(n), h(n), cs(n), cij(6, n)
  real(8), intent(in) :: boxsize(3), tab(4, ntab), alpha_max, decay
  real(8), intent(inout) :: divv(n), ddivvdt(n), alpha_loc(n), rate(n)
  call av_switch_sources(n, ndim, pos, vel, acc, mass, rho, h, cs, cij, noff, nnb, nlist, nl, &
                         boxsize, periodic, ntab, tab, scheme, alpha_max, decay, divv, ddivvdt, &
                         alpha_loc, rate)
end subroutine av_switch

subroutine state_sums(n, mass, pos, vel, vel_pred, u, u_pred, phi, open, sums)
  ! E_kin, E_int, E_pot, momentum, angular momentum, sum m x, sum m of a state, open(a) /= 0
  ! counting a particle with its predicted v and u (block steps); serial (sph_sums)
  use sph_sums, only: sums_ => state_sums
  implicit none
  integer, intent(in) :: n
  real(8), intent(in) :: mass(n), pos(3, n), vel(3, n), vel_pred(3, n), u(n), u_pred(n), phi(n)
  integer(1), intent(in) :: open(n)
  real(8), intent(inout) :: sums(13)
  call sums_(n, mass, pos, vel, vel_pred, u, u_pred, phi, open, sums)
end subroutine state_sums

subroutine field_power(n, v, p, out)
  ! out = v**p per particle, in parallel (sph_sums)
  use sph_sums, only: power => field_power
  implicit none
  integer, intent(in) :: n
  real(8), intent(in) :: v(n), p
  real(8), intent(inout) :: out(n)
  call power(n, v, p, out)
end subroutine field_power
