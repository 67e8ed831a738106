! sph_density: density by kernel summation with a smoothing length per particle.
!
! rho_a = sum_b m_b W(r_ab, h_a) (self included), with h_a = eta (m_a/rho_a)^(1/d) solved by
! Newton-Raphson on f(h) = rho_sum(h) - m_a (eta/h)^d (Price & Monaghan 2007), falling back
! to bisection where Newton does not converge. eta follows from the target neighbour number
! (3D: nb = (32 pi/3) eta^3; 2D: nb = 4 pi eta^2). The grad-h term is
! Omega_a = 1 - (dh_a/drho_a) sum_b m_b dW_ab(h_a)/dh_a = 1 + h_a/(d rho_a) sum_b m_b dW/dh.
!
! Neighbour-count floor: the solution is unique (rho_sum(h) h^d / m rises with h), but where a
! few particles sit close together (a random or clumped distribution, a peaked kernel: sinc
! n = 5 at nb = 50) it is reached with a handful of neighbours. A particle with fewer than
! nmin particles (itself included) within 2 h_a gets instead the smallest h that holds nmin:
! half the distance to its nmin-th nearest particle (times 1 + 1e-6, so that one is inside),
! unless that is more than floor_reach times its solved h (a group apart keeps its h).
! There h no longer follows from rho, so dh/drho = 0 and Omega_a = 1. nfloor counts them,
! floored_flag marks them (1): their time step must use the length rho resolves, eta
! (m/rho)^(1/d), not the raised h (a compressed sheet is thinner than the raised kernel).
module sph_density
  !$ use omp_lib
  use sph_kinds, only: dp
  use sph_tree, only: tree_gather
  implicit none
  private
  public :: density_h, density_at_h, continuity_diffusion

  real(dp), parameter :: search_slack = 1.15_dp   ! gather radius = 2 h * slack: room for h to grow
  integer, parameter :: newton_iter = 30, bisect_iter = 80
  !> the count floor raises h by at most this factor: a particle that needs more is a group
  !> apart (a split-off clump), not a clumping artefact, and keeps its solved h
  real(dp), parameter :: floor_reach = 3.0_dp

contains

  ! the table look-up and the minimum image, compiled into this module so that they inline
  include 'kernel_lookup.inc'
  include 'min_image.inc'

  ! the pair geometry (sph_gradient's pair_geometry), compiled into this module
  include 'gradient.inc'
  ! the ell diffusion's pair term (sph_ell_pair), shared with sph_forces
  include 'ell_pair.inc'
  ! one pair's term of the IAD0 matrix (sph_iad's, for the integrated density's solve)
  include 'tau_pair.inc'

  !> rho_sum(hh) and its h-derivative over the gathered candidates (d2 holds their distances,
  !> not squared: the square root is taken once per gather); cnt = number within 2 hh.
  pure subroutine density_sums(ndim, hh, nf, idx, d2, n, mass, ntab, tab, rs, drs, cnt)
    integer, intent(in) :: ndim, nf, n, ntab
    real(dp), intent(in) :: hh, d2(nf), mass(n), tab(4, ntab)
    integer, intent(in) :: idx(nf)
    real(dp), intent(out) :: rs, drs
    integer, intent(out) :: cnt
    integer :: k
    real(dp) :: hinv, v, w, dw, hd
    hinv = 1.0_dp/hh
    rs = 0.0_dp
    drs = 0.0_dp
    cnt = 0
    do k = 1, nf
      v = d2(k)*hinv
      if (v >= 2.0_dp) cycle
      call kernel_lookup(v, ntab, tab, w, dw)
      cnt = cnt + 1
      rs = rs + mass(idx(k))*w
      drs = drs - mass(idx(k))*(ndim*w + v*dw)
    end do
    hd = hinv**ndim
    rs = rs*hd
    drs = drs*hd*hinv
  end subroutine density_sums

  !> With use_list = 1 the candidates come from the superset lists of build_lists with
  !> the given slack (segments nlist(noff(a)+1 : noff(a)+nnb(a)), built with the h on entry):
  !> they hold every particle within 2 slack h_a, so only a particle whose h grows by more
  !> than the slack walks the tree again. hratio_max = max_a h_new/h_old tells the caller
  !> whether the lists still cover the symmetric neighbours.
  subroutine density_h(n, ndim, pos, mass, h, rho, omega, nneigh, nnode, node_lo, node_hi, &
                       node_start, node_end, node_child, boxsize, periodic, ntab, tab, &
                       eta, htol, hmax, use_list, noff, nnb, nlist, nl, slack, nfail, hratio_max, &
                       nmin, nfloor, floored_flag, nact, act, nmax, nceil, use_w2, w2, rho2, &
                       ntau, tau, ncollapse, collapsed)
    integer, intent(in) :: n, ndim, nnode, ntab, use_list, nl, nmin
    ! the neighbour-count ceiling (0: none) and how many particles it lowered
    integer, intent(in) :: nmax
    integer, intent(out) :: nceil
    ! use_w2 /= 0: also rho2(a) = sum_b w2_b W(r_ab, h_a) at the solved h (the generalised
    ! volumes' kernel sum of an integrated density whose h comes from the count); use_w2 = 2
    ! also the IAD0 matrix with the volumes w2 at that h (ntau = n), tau(:, a) = sum_b w2_b
    ! (x_b - x_a)(x_b - x_a) W(r_ab/h_a) as (xx, yy, zz, xy, xz, yz) (the factor h_a^-d is
    ! sph_iad's iad_from_tau's, which inverts it): sph_iad's
    ! iad_matrix with mass = w2, rho = 1, term for term in the lists' order (to round-off: the
    ! compiler contracts the sums differently; after a tree re-gather in the tree's order), from
    ! the candidates this pass holds (no second pass over the lists: the volumes of an integrated
    ! density are known before the h solve, as those of a summation density are not)
    integer, intent(in) :: use_w2, ntau
    ! the collapse of the solve to h -> 0: particles whose own kernel value (with those at zero
    ! distance) holds rho h^d = m eta^d alone, so that no h > 0 solves it (coincident
    ! particles, or nb at or below the kernel's nb_min: pysph_iad/geometry/kernel_norms.py); their count
    ! and the largest such particle's index (0: none)
    integer, intent(out) :: ncollapse, collapsed
    real(dp), intent(in) :: w2(n)
    real(dp), intent(inout) :: rho2(n), tau(6, ntau)
    ! the particles solved for (1-based); the others keep h, rho, omega, nneigh (block steps)
    integer, intent(in) :: nact, act(nact)
    real(dp), intent(in) :: pos(3, n), mass(n), node_lo(3, nnode), node_hi(3, nnode)
    integer, intent(in) :: node_start(nnode), node_end(nnode), node_child(2, nnode), periodic(3)
    real(dp), intent(in) :: boxsize(3), tab(4, ntab), eta, htol, hmax, slack
    integer(8), intent(in) :: noff(n + 1)
    integer, intent(in) :: nnb(n), nlist(nl)
    real(dp), intent(inout) :: h(n)
    real(dp), intent(inout) :: rho(n), omega(n)
    real(dp), intent(out) :: hratio_max
    integer, intent(inout) :: nneigh(n), floored_flag(n)
    integer, intent(out) :: nfail, nfloor
    integer, allocatable :: idx(:)
    real(dp), allocatable :: d2(:), dxs(:, :)
    integer :: a, b, it, cap, nf, cnt, ia, cnt2, j
    integer(8) :: k
    real(dp) :: hh, hnew, radius, rs, drs, rhoh, f, df, hlo, hhi, dx(3), hold, rs2, drs2
    real(dp) :: t6(6), hinv, v, w, dw, vol, m0
    logical :: converged, floored, ceiled, have_dx, want_tau

    nfail = 0
    nfloor = 0
    nceil = 0
    ncollapse = 0
    collapsed = 0
    hratio_max = 0.0_dp
    want_tau = (use_w2 == 2 .and. ntau == n)
    !$omp parallel if (nact >= 256) default(none) &
    !$omp shared(n, ndim, pos, mass, h, rho, omega, nneigh, nnode, node_lo, node_hi, node_start, &
    !$omp        node_end, node_child, boxsize, periodic, ntab, tab, eta, htol, hmax, &
    !$omp        use_list, noff, nnb, nlist, slack, nmin, floored_flag, nact, act, nmax, &
    !$omp        use_w2, w2, rho2, want_tau, tau) &
    !$omp private(idx, d2, a, b, k, it, cap, nf, cnt, hh, hnew, radius, rs, drs, rhoh, f, df, ia, &
    !$omp         cnt2, rs2, drs2, dxs, have_dx, t6, hinv, v, w, dw, vol, j, &
    !$omp         hlo, hhi, dx, hold, converged, floored, ceiled, m0) &
    !$omp reduction(+:nfail, nfloor, nceil, ncollapse) reduction(max:hratio_max, collapsed)
    cap = 256
    allocate (idx(cap), d2(cap), dxs(3, merge(cap, 1, want_tau)))
    !$omp do schedule(dynamic, 64)
    do ia = 1, nact
      a = act(ia)
      hold = h(a)
      hh = min(h(a), hmax)
      radius = 0.0_dp
      have_dx = .false.
      if (use_list /= 0) then
        ! the particle itself, then its candidates (distances, not squared; with want_tau
        ! their separations too, for the IAD0 matrix at the solved h)
        if (nnb(a) + 1 > cap) then
          cap = 2*(nnb(a) + 1)
          deallocate (idx, d2)
          allocate (idx(cap), d2(cap))
        end if
        if (want_tau) then
          if (nnb(a) + 1 > size(dxs, 2)) then
            deallocate (dxs)
            allocate (dxs(3, cap))
          end if
          dxs(:, 1) = 0.0_dp
        end if
        nf = 1
        idx(1) = a
        d2(1) = 0.0_dp
        do k = noff(a) + 1, noff(a) + nnb(a)
          b = nlist(k)
          dx = pos(:, a) - pos(:, b)
          call min_image(dx, boxsize, periodic)
          nf = nf + 1
          idx(nf) = b
          d2(nf) = sqrt(dx(1)*dx(1) + dx(2)*dx(2) + dx(3)*dx(3))
          if (want_tau) dxs(:, nf) = dx
        end do
        radius = 2.0_dp*slack*hold
        have_dx = want_tau
      end if
      converged = .false.
      do it = 1, newton_iter
        if (2.0_dp*hh > radius) have_dx = .false.
        if (2.0_dp*hh > radius) call regather(search_slack*2.0_dp*hh, a, n, pos, nnode, node_lo, node_hi, node_start, &
                      node_end, node_child, boxsize, periodic, cap, idx, d2, nf, radius)
        call density_sums(ndim, hh, nf, idx, d2, n, mass, ntab, tab, rs, drs, cnt)
        rhoh = mass(a)*(eta/hh)**ndim
        f = rs - rhoh
        df = drs + ndim*rhoh/hh
        if (df > 0.0_dp) then
          hnew = hh - f/df
        else
          hnew = eta*(mass(a)/rs)**(1.0_dp/ndim)   ! fixed-point step where Newton is unsafe
        end if
        hnew = max(0.7_dp*hh, min(1.3_dp*hh, hnew))
        if (abs(hnew - hh) < htol*hh) then
          converged = .true.
          exit
        end if
        hh = min(hnew, hmax)
      end do
      if (.not. converged) then
        ! f(h) rises from negative (only the self term) to positive (h large): bisect
        have_dx = .false.
        hlo = hh
        hhi = hh
        do it = 1, 60
          hlo = 0.5_dp*hlo
          call regather(2.0_dp*hlo, a, n, pos, nnode, node_lo, node_hi, node_start, &
                      node_end, node_child, boxsize, periodic, cap, idx, d2, nf, radius)
          call density_sums(ndim, hlo, nf, idx, d2, n, mass, ntab, tab, rs, drs, cnt)
          if (rs - mass(a)*(eta/hlo)**ndim < 0.0_dp) exit
        end do
        do it = 1, 60
          hhi = min(2.0_dp*hhi, hmax)
          call regather(2.0_dp*hhi, a, n, pos, nnode, node_lo, node_hi, node_start, &
                      node_end, node_child, boxsize, periodic, cap, idx, d2, nf, radius)
          call density_sums(ndim, hhi, nf, idx, d2, n, mass, ntab, tab, rs, drs, cnt)
          if (rs - mass(a)*(eta/hhi)**ndim > 0.0_dp .or. hhi >= hmax) exit
        end do
        do it = 1, bisect_iter
          hh = 0.5_dp*(hlo + hhi)
          call density_sums(ndim, hh, nf, idx, d2, n, mass, ntab, tab, rs, drs, cnt)
          if (rs - mass(a)*(eta/hh)**ndim < 0.0_dp) then
            hlo = hh
          else
            hhi = hh
          end if
          if (hhi - hlo < htol*hh) exit
        end do
        converged = (hhi - hlo < htol*hh) .and. hh < hmax
        if (2.0_dp*hh > radius) call regather(2.0_dp*hh, a, n, pos, nnode, node_lo, node_hi, node_start, &
                      node_end, node_child, boxsize, periodic, cap, idx, d2, nf, radius)
        call density_sums(ndim, hh, nf, idx, d2, n, mass, ntab, tab, rs, drs, cnt)
        if (.not. converged) nfail = nfail + 1
      end if
      floored = .false.
      if (cnt < nmin .and. hh < hmax) then
        have_dx = .false.          ! the floor may gather again
        call count_floor(nmin, hh, a, n, pos, nnode, node_lo, node_hi, node_start, node_end, &
                         node_child, boxsize, periodic, hmax, cap, idx, d2, nf, radius, floored)
        if (floored) then
          call density_sums(ndim, hh, nf, idx, d2, n, mass, ntab, tab, rs, drs, cnt)
          nfloor = nfloor + 1
        end if
      end if
      ceiled = .false.
      if (nmax > 0 .and. cnt > nmax) then
        call count_ceiling(nmax, hh, nf, d2, ceiled)
        if (ceiled) then
          call density_sums(ndim, hh, nf, idx, d2, n, mass, ntab, tab, rs, drs, cnt)
          nceil = nceil + 1
        end if
      end if
      if (want_tau) then
        ! the second sum and the IAD0 matrix at the solved h over the candidates within 2 h,
        ! one table look-up for both (rho2 as density_sums has it, term for term; the self
        ! term of the matrix is 0)
        hinv = 1.0_dp/hh
        rs2 = 0.0_dp
        t6 = 0.0_dp
        do j = 1, nf
          v = d2(j)*hinv
          if (v >= 2.0_dp) cycle
          b = idx(j)
          if (have_dx) then
            dx = dxs(:, j)
          else
            dx = pos(:, a) - pos(:, b)
            call min_image(dx, boxsize, periodic)
          end if
          call kernel_lookup(v, ntab, tab, w, dw)
          rs2 = rs2 + w2(b)*w
          vol = w2(b)*w
          call tau_add(t6, vol, dx)
        end do
        rho2(a) = rs2*hinv**ndim
        tau(:, a) = t6
      else if (use_w2 /= 0) then
        call density_sums(ndim, hh, nf, idx, d2, n, w2, ntab, tab, rs2, drs2, cnt2)
        rho2(a) = rs2
      end if
      if (hh < 0.5_dp*hold .or. cnt <= 1) then
        ! a solve that shrank h, or a kernel that holds only the particle: is it the collapse?
        ! (the mass at zero distance times W(0) against m eta^d, independent of h)
        m0 = 0.0_dp
        do j = 1, nf
          if (d2(j) == 0.0_dp) m0 = m0 + mass(idx(j))
        end do
        if (m0*tab(1, 1) >= mass(a)*eta**ndim) then
          ncollapse = ncollapse + 1
          collapsed = max(collapsed, a)
        end if
      end if
      h(a) = hh
      hratio_max = max(hratio_max, hh/hold)
      rho(a) = rs
      floored_flag(a) = merge(1, 0, floored)
      if (ceiled) floored_flag(a) = 2
      if (floored) then
        omega(a) = 1.0_dp
      else
        omega(a) = 1.0_dp + hh*drs/(ndim*rs)
        ! below the ceiling h no longer follows rho: the grad-h term at that h where it is
        ! above 1 (the kernel's edge in a denser shell: the term the particle had before the
        ! ceiling bit, continuous across it), 1 where it is below (a clump inside the kernel
        ! drives it to 0, and a small Omega multiplies the pressure force)
        if (ceiled) omega(a) = max(omega(a), 1.0_dp)
      end if
      nneigh(a) = cnt
    end do
    !$omp end do
    deallocate (idx, d2, dxs)
    !$omp end parallel
  end subroutine density_h

  !> The summation density at the given h over the exact symmetric lists (continuity density,
  !> &sph density = 'continuity': h follows from the integrated rho, and this pass gives what
  !> the particles' own summation would be at that h, for the snapshot and the drift between
  !> the two), rho_sum_a = sum_b m_b W(r_ab, h_a) with the self term, and nneigh_a, the
  !> particles (itself included) within 2 h_a. One pass, no h solve.
  subroutine density_at_h(n, ndim, pos, mass, h, noff, nnb, nlist, nl, boxsize, periodic, &
                          ntab, tab, rho_sum, nneigh)
    integer, intent(in) :: n, ndim, nl, ntab, periodic(3)
    real(dp), intent(in) :: pos(3, n), mass(n), h(n), boxsize(3), tab(4, ntab)
    integer(8), intent(in) :: noff(n + 1)
    integer, intent(in) :: nnb(n), nlist(nl)
    real(dp), intent(out) :: rho_sum(n)
    integer, intent(out) :: nneigh(n)
    integer :: a, b, cnt
    integer(8) :: k
    real(dp) :: dx(3), r, hinv, v, w, dw, rs
    !$omp parallel do if (n >= 256) schedule(dynamic, 64) default(none) &
    !$omp shared(n, ndim, pos, mass, h, noff, nnb, nlist, boxsize, periodic, ntab, tab, rho_sum, nneigh) &
    !$omp private(a, b, cnt, k, dx, r, hinv, v, w, dw, rs)
    do a = 1, n
      hinv = 1.0_dp/h(a)
      call kernel_lookup(0.0_dp, ntab, tab, w, dw)
      rs = mass(a)*w
      cnt = 1
      do k = noff(a) + 1, noff(a) + nnb(a)
        b = nlist(k)
        dx = pos(:, a) - pos(:, b)
        call min_image(dx, boxsize, periodic)
        r = sqrt(dx(1)*dx(1) + dx(2)*dx(2) + dx(3)*dx(3))
        v = r*hinv
        if (v >= 2.0_dp) cycle
        call kernel_lookup(v, ntab, tab, w, dw)
        rs = rs + mass(b)*w
        cnt = cnt + 1
      end do
      rho_sum(a) = rs*hinv**ndim
      nneigh(a) = cnt
    end do
    !$omp end parallel do
  end subroutine density_at_h

  !> Continuity density's diffusion of ell = ln(rho/rho_sum) (&sph continuity_diffusion =
  !> kappa): for the particles act(1:nact),
  !>   rate_a = (1/q_a) sum_b m_b qh_ab Wbar_ab / rhobar_ab * kappa ch_ab / hbar_ab * (ell_b - ell_a)
  !> with q = P/rho, qh and ch the pair's harmonic means of q and of the sound speed, rhobar,
  !> hbar the arithmetic ones and Wbar the mean of W(r_ab, h_a) and W(r_ab, h_b):
  !> d ln rho_a/dt gains rate_a (and du_a/dt q_a rate_a, adiabatic). m_a q_a rate_a is a sum of
  !> pair terms antisymmetric in (a, b), so sum_a m_a q_a rate_a = 0: the energy is unchanged
  !> exactly, and only ell's particle-scale part is damped (a smooth ell diffuses at the rate
  !> kappa c h / lambda^2 of its wavelength lambda). Over the symmetric lists (every b /= a
  !> with r_ab < 2 max(h_a, h_b)); the sums do not depend on the thread count.
  subroutine continuity_diffusion(n, ndim, pos, mass, rho, rho_sum, h, q, cs, noff, nnb, nlist, &
                                  nl, boxsize, periodic, ntab, tab, kappa, nact, act, rate)
    integer, intent(in) :: n, ndim, nl, ntab, periodic(3), nact
    integer, intent(in) :: act(nact)
    real(dp), intent(in) :: pos(3, n), mass(n), rho(n), rho_sum(n), h(n), q(n), cs(n)
    real(dp), intent(in) :: boxsize(3), tab(4, ntab), kappa
    integer(8), intent(in) :: noff(n + 1)
    integer, intent(in) :: nnb(n), nlist(nl)
    real(dp), intent(inout) :: rate(n)
    real(dp), allocatable :: ell(:), hinv(:), hnorm(:)
    integer :: a, b, ia
    integer(8) :: k
    real(dp) :: dx(3), r2, r, ella, s, qa, ca, xa(3)
    allocate (ell(n), hinv(n), hnorm(n))
    !$omp parallel if (nact >= 256) default(none) &
    !$omp shared(n, ndim, pos, mass, rho, rho_sum, h, q, cs, noff, nnb, nlist, boxsize, periodic, &
    !$omp        ntab, tab, kappa, nact, act, rate, ell, hinv, hnorm) &
    !$omp private(a, b, ia, k, dx, r2, r, ella, s, qa, ca, xa)
    !$omp do schedule(static)
    do a = 1, n
      ell(a) = log(rho(a)/rho_sum(a))
      hinv(a) = 1.0_dp/h(a)
      hnorm(a) = hinv(a)**ndim
    end do
    !$omp end do
    !$omp do schedule(dynamic, 64)
    do ia = 1, nact
      a = act(ia)
      ella = ell(a)
      qa = q(a)
      ca = cs(a)
      xa = pos(:, a)
      s = 0.0_dp
      do k = noff(a) + 1, noff(a) + nnb(a)
        b = nlist(k)
        call pair_geometry(xa, pos(:, b), boxsize, periodic, dx, r2, r)
        s = s + pair_ell_diffusion(r, hinv(a), hnorm(a), hinv(b), hnorm(b), mass(b), qa, q(b), &
                                   ca, cs(b), ell(b) - ella, rho(a), rho(b), h(a), h(b), ntab, tab)
      end do
      rate(a) = ell_diffusion_rate(kappa, s, qa)
    end do
    !$omp end do
    !$omp end parallel
    deallocate (ell, hinv, hnorm)
  end subroutine continuity_diffusion

  !> The smallest h (at most hmax, at least hh) with nmin particles, a itself included,
  !> within 2 h: the candidates are regathered until the radius they are complete within
  !> holds nmin, then the nmin-th smallest distance is selected (a rare path: a partial
  !> selection sort on a copy is cheap enough). ok = .false. (hh unchanged) where fewer than
  !> nmin particles lie within 2 hmax: an isolated particle or a tiny group keeps its solved h,
  !> bounded by hmax and Omega's floor as before.
  subroutine count_floor(nmin, hh, a, n, pos, nnode, node_lo, node_hi, node_start, node_end, &
                         node_child, boxsize, periodic, hmax, cap, idx, d2, nf, radius, ok)
    integer, intent(in) :: nmin, a, n, nnode
    real(dp), intent(inout) :: hh
    real(dp), intent(in) :: pos(3, n), node_lo(3, nnode), node_hi(3, nnode), boxsize(3), hmax
    integer, intent(in) :: node_start(nnode), node_end(nnode), node_child(2, nnode), periodic(3)
    integer, intent(inout) :: cap, nf
    integer, allocatable, intent(inout) :: idx(:)
    real(dp), allocatable, intent(inout) :: d2(:)
    real(dp), intent(inout) :: radius
    logical, intent(out) :: ok
    real(dp), allocatable :: dd(:)
    real(dp) :: r, tmp
    integer :: i, j, jmin
    r = radius   ! the candidates hold every particle within radius (>= 2 hh)
    do
      if (count(d2(1:nf) < r) >= nmin .or. r >= 2.0_dp*hmax .or. nf >= n) exit
      r = min(1.5_dp*r, 2.0_dp*hmax)
      call regather(r, a, n, pos, nnode, node_lo, node_hi, node_start, node_end, node_child, &
                    boxsize, periodic, cap, idx, d2, nf, radius)
    end do
    ok = count(d2(1:nf) < r) >= nmin
    if (ok) then
      dd = d2(1:nf)
      do i = 1, nmin
        jmin = i
        do j = i + 1, nf
          if (dd(j) < dd(jmin)) jmin = j
        end do
        tmp = dd(i)
        dd(i) = dd(jmin)
        dd(jmin) = tmp
      end do
      r = 0.5_dp*dd(nmin)*(1.0_dp + 1.0e-6_dp)
      ok = r < hmax .and. r <= floor_reach*hh
      if (ok) hh = max(hh, r)
    end if
    if (2.0_dp*hh > radius) call regather(2.0_dp*hh, a, n, pos, nnode, node_lo, node_hi, &
                  node_start, node_end, node_child, boxsize, periodic, cap, idx, d2, nf, radius)
  end subroutine count_floor

  !> The neighbour-count ceiling: a particle with more than nmax particles (itself included)
  !> within 2 hh gets 2 h midway between its nmax-th and (nmax+1)-th nearest distances, so
  !> that exactly nmax lie within 2 h (fewer where several lie at the nmax-th distance, a
  !> lattice's shell: 2 h is then just inside it). The candidates d(1:nf) hold every
  !> particle within 2 hh (more than nmax of them), so both distances are among them; they
  !> are found by a selection on a copy (a rare path: the hollow centre of a blast, a
  !> particle whose kernel reaches into a dense shell). ok = .false. leaves hh unchanged.
  subroutine count_ceiling(nmax, hh, nf, d, ok)
    integer, intent(in) :: nmax, nf
    real(dp), intent(inout) :: hh
    real(dp), intent(in) :: d(nf)
    logical, intent(out) :: ok
    real(dp), allocatable :: w(:)
    real(dp) :: dk, dk1, x
    ok = .false.
    if (nf <= nmax) return
    w = d(1:nf)
    dk = select_kth(w, nf, nmax)
    dk1 = minval(w(nmax + 1:nf))
    if (.not. (dk1 > 0.0_dp)) return
    if (dk1 - dk > 1.0e-9_dp*dk1) then
      x = 0.25_dp*(dk + dk1)
    else
      ! a tie at the boundary (a lattice): below all of the tied particles, so that the
      ! recount cannot take them in by rounding
      x = 0.5_dp*dk*(1.0_dp - 1.0e-9_dp)
    end if
    if (x >= hh) return
    hh = x
    ok = .true.
  end subroutine count_ceiling

  !> The k-th smallest of w(1:n) (Hoare's selection, in place): on return w(1:k) hold the k
  !> smallest, w(k) the k-th, w(k+1:n) the rest.
  function select_kth(w, n, k) result(x)
    integer, intent(in) :: n, k
    real(dp), intent(inout) :: w(n)
    real(dp) :: x, pivot, tmp
    integer :: lo, hi, i, j
    lo = 1
    hi = n
    do while (lo < hi)
      pivot = w((lo + hi)/2)
      i = lo
      j = hi
      do while (i <= j)
        do while (w(i) < pivot)
          i = i + 1
        end do
        do while (w(j) > pivot)
          j = j - 1
        end do
        if (i <= j) then
          tmp = w(i)
          w(i) = w(j)
          w(j) = tmp
          i = i + 1
          j = j - 1
        end if
      end do
      if (k <= j) then
        hi = j
      else if (k >= i) then
        lo = i
      else
        exit
      end if
    end do
    x = w(k)
  end function select_kth

  !> Candidates within r of particle a into the thread's buffers, growing them if needed.
  !> (A module procedure, not an internal one: an internal procedure would see the host's
  !> shared variables, not the OpenMP private copies.)
  subroutine regather(r, a, n, pos, nnode, node_lo, node_hi, node_start, node_end, node_child, &
                      boxsize, periodic, cap, idx, d2, nf, radius)
    real(dp), intent(in) :: r
    integer, intent(in) :: a, n, nnode
    real(dp), intent(in) :: pos(3, n), node_lo(3, nnode), node_hi(3, nnode), boxsize(3)
    integer, intent(in) :: node_start(nnode), node_end(nnode), node_child(2, nnode), periodic(3)
    integer, intent(inout) :: cap
    integer, allocatable, intent(inout) :: idx(:)
    real(dp), allocatable, intent(inout) :: d2(:)
    integer, intent(out) :: nf
    real(dp), intent(out) :: radius
    radius = r
    call tree_gather(pos(:, a), radius, n, pos, nnode, node_lo, node_hi, node_start, node_end, &
                     node_child, boxsize, periodic, cap, idx, d2, nf)
    if (nf > cap) then
      cap = 2*nf
      deallocate (idx, d2)
      allocate (idx(cap), d2(cap))
      call tree_gather(pos(:, a), radius, n, pos, nnode, node_lo, node_hi, node_start, node_end, &
                       node_child, boxsize, periodic, cap, idx, d2, nf)
    end if
    d2(1:nf) = sqrt(d2(1:nf))
  end subroutine regather

end module sph_density
