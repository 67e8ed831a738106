fortran_modules += files('gravity.f90')
