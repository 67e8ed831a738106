! tau_pair: one pair's term of the IAD0 matrix (the paper's eq. 7), not compiled alone: included
! in sph_iad (iad_matrix's pass over the lists) and in sph_density (the count solve, which sums
! the integrated density's matrix over its candidates), so that both sum the same term and it
! inlines in each. The host must use dp (sph_kinds).

  !> t += vol dx dx^T, t stored symmetric as (xx, yy, zz, xy, xz, yz).
  pure subroutine tau_add(t, vol, dx)
    real(dp), intent(inout) :: t(6)
    real(dp), intent(in) :: vol, dx(3)
    t(1) = t(1) + vol*dx(1)*dx(1)
    t(2) = t(2) + vol*dx(2)*dx(2)
    t(3) = t(3) + vol*dx(3)*dx(3)
    t(4) = t(4) + vol*dx(1)*dx(2)
    t(5) = t(5) + vol*dx(1)*dx(3)
    t(6) = t(6) + vol*dx(2)*dx(3)
  end subroutine tau_add
