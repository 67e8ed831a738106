# kernel_lookup.inc: included, not compiled alone
fortran_modules += files('kinds.f90', 'kernels.f90')
