! The f2py boundary of the renderer (module sph_render), scanned by f2py with api.f90.
!
! Same rules as api.f90: plain subroutines with explicit-shape arrays, literal kinds, every
! output array intent(inout) and owned by Python, nothing kept between calls. A picture
! img(nx, ny) is the transpose of the C-ordered (ny, nx) array of the Python side.

subroutine render_column(kind, nidx, ntab, nz, ftab)
  ! The column kernel F(q) = int W(sqrt(q^2 + z^2)) dz (3D, h = 1) and its increments.
  use sph_render, only: render_column_table
  implicit none
  integer, intent(in) :: kind, ntab, nz
  real(8), intent(in) :: nidx
  real(8), intent(inout) :: ftab(2, ntab)
  call render_column_table(kind, nidx, ntab, nz, ftab)
end subroutine render_column

subroutine render_image(n, pu, pv, dw, h, wa, wb, ntab, tab, hpow, nx, ny, u0, v0, du, dv, &
                        per_u, per_v, lu, lv, img, nrm, nsprite, ierr)
  ! img += sum_b wa_b K(q)/h^hpow, nrm += sum_b wb_b K(q)/h^hpow at the pixel centres (see
  ! sph_render: render_grid). ierr = 1: out of memory.
  use sph_render, only: render_grid
  implicit none
  integer, intent(in) :: n, ntab, hpow, nx, ny, per_u, per_v
  real(8), intent(in) :: pu(n), pv(n), dw(n), h(n), wa(n), wb(n), tab(2, ntab)
  real(8), intent(in) :: u0, v0, du, dv, lu, lv
  real(8), intent(inout) :: img(nx, ny), nrm(nx, ny)
  integer, intent(out) :: nsprite, ierr
  call render_grid(n, pu, pv, dw, h, wa, wb, ntab, tab, hpow, nx, ny, u0, v0, du, dv, &
                   per_u, per_v, lu, lv, img, nrm, nsprite, ierr)
end subroutine render_image
