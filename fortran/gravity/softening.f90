! sph_grav_softening: the softened gravity of a pair and the conservative correction of
! adaptive softening.
!
! Softening is adaptive and consistent with the SPH kernel (Price & Monaghan 2007). For a pair,
! phi_ab = (phi(r,h_a) + phi(r,h_b))/2 with phi(r,h) the potential of the kernel's own mass
! profile (M(<r) = int W d^3r), tabulated per kernel by grav_build_table (sinc of any index or
! M4: the table is integrated from the kernel shape and checked against M4's closed forms),
! Newtonian beyond 2 max(h_a, h_b) (pair_law.inc: grav_lookup, pair_law).
! phi_a = G sum_{b/=a} m_b phi_ab, E_pot = (1/2) sum m_a phi_a.
! The conservative correction term (grav_correction) comes from the SPH neighbour lists (its
! kernel gradients from the STD form of the pair operator of gradient.inc), rho and Omega:
! with it, dE/dt = 0 for E = kinetic + thermal + E_pot while h follows rho. A fixed softening
! is the same code with h = eps for all particles (and no correction). Why adaptive, and why
! the correction is needed (an energy check on a cold collapse): NOTES.md.
module sph_grav_softening
  use sph_kinds, only: dp, pi
  use sph_kernels, only: kernel_shape, simpson_weight
  implicit none
  private
  public :: grav_build_table, grav_lookup, pair_law, grav_correction

contains

  ! the table look-up and the minimum image, compiled into this module so that they inline
  include 'kernel_lookup.inc'
  include 'min_image.inc'

  ! the pair geometry and gradient operator (sph_gradient), compiled into this module
  include 'gradient.inc'

  ! the softening table's look-up and the pair law (exported from here)
  include 'pair_law.inc'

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

end module sph_grav_softening
