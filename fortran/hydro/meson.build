# gradient.inc, ell_pair.inc, tau_pair.inc, signal.inc: included, not compiled alone
fortran_modules += files(
  'eos.f90',
  'density.f90',
  'iad.f90',
  'signal.f90',
  'forces.f90',
  'timestep.f90',
  'conduction.f90',
  'interpolate.f90',
  'av_switch.f90',
  'blocks.f90',
  'sums.f90',
)
