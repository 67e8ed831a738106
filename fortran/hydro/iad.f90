! sph_iad: the IAD0 matrix tau and its inverse c per particle (the paper's eqs. 5-7, 16-18).
!
! tau_ij,a = sum_b (m_b/rho_b) (x_i,b - x_i,a)(x_j,b - x_j,a) W_ab(h_a); c_a = tau_a^-1.
! tau is never inverted blindly: with few or coplanar neighbours it is singular (the paper's
! "complete breakdown"). We normalise tau by its analytic value for a uniform medium,
! tau^a = tau_coef h_a^2 (eq. 17), and where the ratio of its smallest to largest eigenvalue
! falls below cond_min, or it is not positive definite, the particle falls back to the
! vector form c_ij = delta_ij / tau^a and is flagged; so does a particle of a tiny group,
! with fewer than min_neigh particles (itself and its exact symmetric list) to sum tau over.
! cond_min < 0 is the test-only unguarded inversion (never set by a namelist: &sph iad_cond_min
! is > 0): every tau is inverted as it is, singular or not, so a test can show what the guard
! prevents (Inf/NaN coefficients for a particle alone or on a plane).
! Schemes: 1 std (c unused), 2 iad0 (tensor), 3 iad0_vector, 4 hybrid (eq. 18:
! beta = tr(tau)/tr(tau^a); where beta < beta0 the vector form is used).
! c is stored symmetric as (xx, yy, zz, xy, xz, yz). With filter_lists /= 0 the pass also
! shrinks a superset neighbour list (built with slack) to the exact one, in place: each pair
! it visits goes through sph_neighbours' filter_pair (included here) with the r^2 the tau sum needs anyway,
! so the step saves a separate filtering pass. tau does not depend on it: pairs beyond
! 2 h_a have W_ab(h_a) = 0. iad_from_tau inverts a tau summed elsewhere: the integrated
! density's, whose volumes are known before the h solve, so the count solve sums it over
! the candidates it holds at the solved h (sph_density's density_h, use_w2 = 2) and the list
! filter moves to the force pass (sph_forces, filter_lists): no IAD pass over the lists.
module sph_iad
  !$ use omp_lib
  use sph_kinds, only: dp, pi, SCHEME_STD, SCHEME_IAD0_VECTOR, SCHEME_HYBRID
  implicit none
  private
  public :: iad_matrix, iad_from_tau, sym_eigen_extremes

contains

  ! the table look-up and the minimum image, compiled into this module so that they inline
  include 'kernel_lookup.inc'
  include 'min_image.inc'

  ! sph_neighbours' filter_pair, compiled into this module so that the IAD0 loop inlines it
  include 'filter_pair.inc'
  ! one pair's term of the matrix, shared with sph_density's count solve
  include 'tau_pair.inc'

  !> Smallest and largest eigenvalue of a symmetric matrix t = (xx, yy, zz, xy, xz, yz)
  !> (closed form, Smith 1961); in 2D only xx, yy, xy are used.
  pure subroutine sym_eigen_extremes(ndim, t, lmin, lmax)
    integer, intent(in) :: ndim
    real(dp), intent(in) :: t(6)
    real(dp), intent(out) :: lmin, lmax
    real(dp) :: q, p1, p2, p, b(6), r, phi, disc
    if (ndim == 2) then
      q = 0.5_dp*(t(1) + t(2))
      disc = sqrt(0.25_dp*(t(1) - t(2))**2 + t(4)**2)
      lmin = q - disc
      lmax = q + disc
      return
    end if
    p1 = t(4)**2 + t(5)**2 + t(6)**2
    q = (t(1) + t(2) + t(3))/3.0_dp
    p2 = (t(1) - q)**2 + (t(2) - q)**2 + (t(3) - q)**2 + 2.0_dp*p1
    if (p2 <= 0.0_dp) then
      lmin = q
      lmax = q
      return
    end if
    p = sqrt(p2/6.0_dp)
    b(1:3) = (t(1:3) - q)/p
    b(4:6) = t(4:6)/p
    r = 0.5_dp*(b(1)*(b(2)*b(3) - b(6)**2) - b(4)*(b(4)*b(3) - b(6)*b(5)) &
                + b(5)*(b(4)*b(6) - b(2)*b(5)))
    r = max(-1.0_dp, min(1.0_dp, r))
    phi = acos(r)/3.0_dp
    lmax = q + 2.0_dp*p*cos(phi)
    lmin = q + 2.0_dp*p*cos(phi + 2.0_dp*pi/3.0_dp)
  end subroutine sym_eigen_extremes


  !> c from the summed tau of one particle (t: sum_b V_b r r^T W_ab(h_a), before the 1/h_a^d),
  !> and its fall-back: the vector form for the vector and std schemes (use_vector on entry),
  !> for a tiny group (few: too few particles in tau's sum: flagged), where hybrid's beta is
  !> below beta0, and where tau/tau^a is ill-conditioned (cond_min >= 0: flagged, fallback 1).
  pure subroutine iad_invert(ndim, scheme, tau_coef, beta0, cond_min, few, ha, use_vector, t, c, fallback)
    integer, intent(in) :: ndim, scheme
    real(dp), intent(in) :: tau_coef, beta0, cond_min, ha
    logical, intent(in) :: few
    logical, intent(inout) :: use_vector
    real(dp), intent(inout) :: t(6)
    real(dp), intent(out) :: c(6)
    integer, intent(out) :: fallback
    real(dp) :: tau_an, hinv, lmin, lmax, det, cof(6)
    tau_an = tau_coef*ha**2
    hinv = 1.0_dp/ha
    fallback = 0
    if (.not. use_vector .and. few) then
      ! a tiny group (itself and its exact list, the pairs tau sums): too few for the tensor
      use_vector = .true.
      fallback = 1
    end if
    if (.not. use_vector) then
      t = t*hinv**ndim
      if (ndim == 2) then
        t(3) = 0.0_dp
        t(5:6) = 0.0_dp
      end if
      if (scheme == SCHEME_HYBRID) use_vector = (t(1) + t(2) + t(3))/(ndim*tau_an) < beta0
      if (.not. use_vector) then
        call sym_eigen_extremes(ndim, t/tau_an, lmin, lmax)
        if (cond_min >= 0.0_dp .and. .not. (lmin > 0.0_dp .and. lmin >= cond_min*lmax)) then
          ! also catches NaN: singular or nearly so -> recover with the vector form
          use_vector = .true.
          fallback = 1
        end if
      end if
    end if
    if (use_vector) then
      c(1:3) = 1.0_dp/tau_an
      c(4:6) = 0.0_dp
      if (ndim == 2) c(3) = 0.0_dp
    else if (ndim == 2) then
      det = t(1)*t(2) - t(4)**2
      c = [t(2)/det, t(1)/det, 0.0_dp, -t(4)/det, 0.0_dp, 0.0_dp]
    else
      ! inverse of a symmetric 3x3 by cofactors
      cof(1) = t(2)*t(3) - t(6)**2
      cof(2) = t(1)*t(3) - t(5)**2
      cof(3) = t(1)*t(2) - t(4)**2
      cof(4) = t(5)*t(6) - t(4)*t(3)
      cof(5) = t(4)*t(6) - t(5)*t(2)
      cof(6) = t(4)*t(5) - t(1)*t(6)
      det = t(1)*cof(1) + t(4)*cof(4) + t(5)*cof(5)
      c = cof/det
    end if
  end subroutine iad_invert

  subroutine iad_matrix(n, ndim, pos, mass, rho, h, noff, nnb, nlist, nl, boxsize, periodic, ntab, &
                        tab, scheme, tau_coef, beta0, cond_min, min_neigh, filter_lists, cij, fallback, &
                        nfallback, nact, act)
    integer, intent(in) :: n, ndim, nl, ntab, scheme, periodic(3), filter_lists, min_neigh
    ! the particles computed (1-based); the others keep cij and fallback (block steps)
    integer, intent(in) :: nact, act(nact)
    integer(8), intent(in) :: noff(n + 1)
    integer, intent(inout) :: nnb(n), nlist(nl)
    real(dp), intent(in) :: pos(3, n), mass(n), rho(n), h(n), boxsize(3), tab(4, ntab)
    real(dp), intent(in) :: tau_coef, beta0, cond_min
    real(dp), intent(inout) :: cij(6, n)
    integer, intent(inout) :: fallback(n)
    integer, intent(out) :: nfallback
    integer :: a, b, ia
    integer(8) :: k
    real(dp) :: t(6), dx(3), r2, hinv, v, w, dw, vol
    logical :: use_vector, keep
    integer :: kept
    real(dp), allocatable :: volb(:)

    nfallback = 0
    ! the neighbours' volumes m_b/rho_b once per particle, not once per pair
    allocate (volb(n))
    volb = mass/rho
    !$omp parallel do if (nact >= 256) schedule(dynamic, 64) default(none) &
    !$omp shared(n, ndim, pos, mass, rho, h, noff, nnb, nlist, boxsize, periodic, ntab, tab, &
    !$omp        scheme, tau_coef, beta0, cond_min, min_neigh, filter_lists, cij, fallback, volb, &
    !$omp        nact, act) &
    !$omp private(ia, a, b, k, t, dx, r2, hinv, v, w, dw, vol, use_vector, keep, kept) &
    !$omp reduction(+:nfallback)
    do ia = 1, nact
      a = act(ia)
      use_vector = (scheme == SCHEME_IAD0_VECTOR .or. scheme == SCHEME_STD)
      hinv = 1.0_dp/h(a)
      t = 0.0_dp
      kept = 0
      if (filter_lists /= 0 .or. .not. use_vector) then
        do k = noff(a) + 1, noff(a) + nnb(a)
          b = nlist(k)
          dx = pos(:, b) - pos(:, a)
          call min_image(dx, boxsize, periodic)
          r2 = dx(1)*dx(1) + dx(2)*dx(2) + dx(3)*dx(3)
          if (filter_lists /= 0) then
            call filter_pair(b, r2, h(a), h(b), noff(a), kept, nlist, keep)
            if (.not. keep) cycle
          end if
          if (use_vector) cycle
          v = sqrt(r2)*hinv
          if (v >= 2.0_dp) cycle
          call kernel_lookup(v, ntab, tab, w, dw)
          vol = volb(b)*w
          call tau_add(t, vol, dx)
        end do
        if (filter_lists /= 0) nnb(a) = kept
      end if
      call iad_invert(ndim, scheme, tau_coef, beta0, cond_min, nnb(a) + 1 < min_neigh, h(a), &
                      use_vector, t, cij(:, a), fallback(a))
      nfallback = nfallback + fallback(a)
    end do
    !$omp end parallel do
    deallocate (volb)
  end subroutine iad_matrix

  !> iad_matrix's c and fall-back for the particles act(1:nact) from their tau summed
  !> elsewhere (sph_density's density_h with use_w2 = 2: the integrated density's volumes
  !> known before the h solve, tau is summed over the solve's candidates at the solved h);
  !> nsum(a): the particles in that sum (itself and those within 2 h_a), which the tiny-group
  !> fall-back counts. The lists are not read (their filter is the force pass's).
  subroutine iad_from_tau(n, ndim, h, tau, nsum, scheme, tau_coef, beta0, cond_min, min_neigh, &
                          cij, fallback, nfallback, nact, act)
    integer, intent(in) :: n, ndim, scheme, min_neigh, nact, act(nact), nsum(n)
    real(dp), intent(in) :: h(n), tau(6, n), tau_coef, beta0, cond_min
    real(dp), intent(inout) :: cij(6, n)
    integer, intent(inout) :: fallback(n)
    integer, intent(out) :: nfallback
    integer :: a, ia
    real(dp) :: t(6)
    logical :: use_vector
    nfallback = 0
    !$omp parallel do if (nact >= 2048) schedule(static) default(none) &
    !$omp shared(n, ndim, h, tau, nsum, scheme, tau_coef, beta0, cond_min, min_neigh, cij, &
    !$omp        fallback, nact, act) private(ia, a, t, use_vector) reduction(+:nfallback)
    do ia = 1, nact
      a = act(ia)
      use_vector = (scheme == SCHEME_IAD0_VECTOR .or. scheme == SCHEME_STD)
      t = tau(:, a)
      call iad_invert(ndim, scheme, tau_coef, beta0, cond_min, nsum(a) < min_neigh, h(a), &
                      use_vector, t, cij(:, a), fallback(a))
      nfallback = nfallback + fallback(a)
    end do
    !$omp end parallel do
  end subroutine iad_from_tau

end module sph_iad
