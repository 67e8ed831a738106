! sph_kinds: the real kind, pi and every named constant shared across the modules and the
! f2py boundary, in one place.
!
! The integer ids are the contract with the Python side: scheme kinds (the gradient operator
! of sph_gradient and the IAD0 matrix of sph_iad, the paper's eqs. 5-7 and 15-18), equation-
! of-state kinds (sph_eos) and kernel kinds (sph_kernels). The Python side must not keep its
! own copies of the numbers: api.f90's named_constants hands them over, and Python builds
! its name -> id tables from it. dp is kind(1.0d0); api.f90 writes real(8), the same kind on
! gfortran (f2py maps only literal kinds).
module sph_kinds
  implicit none
  private
  integer, parameter, public :: dp = kind(1.0d0)
  real(dp), parameter, public :: pi = 3.141592653589793238462643383279_dp
  !> gradient schemes: standard SPH kernel gradient; IAD0 tensor form (c = tau^-1, eq. 6);
  !> IAD0 vector form (c = delta/tau^a, eq. 17); hybrid (tensor or vector per particle, eq. 18)
  integer, parameter, public :: SCHEME_STD = 1, SCHEME_IAD0 = 2, SCHEME_IAD0_VECTOR = 3, &
                                SCHEME_HYBRID = 4
  !> equations of state: ideal gas P = (gamma - 1) rho u; polytrope P = K rho^gamma; a table
  !> in the stellarcollapse.org format (sph_eos's eos_table_update, the table passed in)
  integer, parameter, public :: EOS_IDEAL = 1, EOS_POLYTROPE = 2, EOS_TABLE = 3
  !> kernels: harmonic (sinc) of any index; cubic spline M4
  integer, parameter, public :: KERNEL_SINC = 1, KERNEL_M4 = 2
end module sph_kinds
