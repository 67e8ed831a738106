# The physics modules, in dependency order; api.f90, api_gravity.f90 and api_render.f90 are the only files f2py scans.
fortran_modules = files(
  'kinds.f90',
  'kernels.f90',
  'tree.f90',
  'neighbours.f90',
  'eos.f90',
  'density.f90',
  'iad.f90',
  'forces.f90',
  'forces_ve.f90',
  'conduction.f90',
  'gravity.f90',
  'interpolate.f90',
  'av_switch.f90',
  'render.f90',
  'blocks.f90',
  'sums.f90',
)
# gradient.f90, min_image.f90, filter_pair.f90, ell_pair.f90 and tau_pair.f90 are not compiled alone: the
# modules that run them once per pair include them, so that they inline (their headers say which)
api_source = files('api.f90')
gravity_api_source = files('api_gravity.f90')   # scanned by f2py too
render_api_source = files('api_render.f90')     # scanned by f2py too
