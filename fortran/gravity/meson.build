# pair_law.inc: included, not compiled alone
fortran_modules += files('softening.f90', 'moments.f90', 'walk.f90', 'gravity.f90')
