fortran_modules += files('render.f90')
