# The Fortran sources, one folder per concern (meson orders the modules by their `use`s):
#   core/        kinds, kernels and the kernel table look-up
#   neighbours/  the k-d tree, the neighbour lists, the minimum image
#   hydro/       density, IAD, forces and time step, signal velocity, conduction, switch, EOS, ...
#   gravity/     self-gravity: softening, tree moments, walk, entry points
#   render/      column-density images
#   api/         the f2py-scanned interface (the only files f2py reads)
# The *.inc fragments are not compiled alone: the modules that run them once per pair include
# them (so that they inline: gfortran inlines only within a source file); their headers say where.
fortran_modules = []
subdir('core')
subdir('neighbours')
subdir('hydro')
subdir('gravity')
subdir('render')
# where the modules' `include` lines find the fragments
fortran_includes = include_directories('core', 'neighbours', 'hydro', 'gravity')
subdir('api')
