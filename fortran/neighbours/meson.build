# min_image.inc, filter_pair.inc: included, not compiled alone
fortran_modules += files('tree.f90', 'neighbours.f90')
