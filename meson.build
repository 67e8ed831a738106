project('pysph_iad', 'c', 'fortran',
  version: '0.1.0',
  meson_version: '>= 1.1.0',
  default_options: ['buildtype=release', 'b_ndebug=if-release', 'warning_level=1'],
)

py = import('python').find_installation(pure: false)
py_dep = py.dependency()
omp = dependency('openmp')

# numpy's and f2py's headers live in the virtual environment, which may sit inside this
# source tree: meson refuses include_directories() of such a path, so pass them as flags.
incdir_numpy = run_command(py, ['-c', 'import numpy; print(numpy.get_include())'],
  check: true).stdout().strip()
incdir_f2py = run_command(py, ['-c', 'import numpy.f2py; print(numpy.f2py.get_include())'],
  check: true).stdout().strip()

fc = meson.get_compiler('fortran')
fortran_flags = fc.get_supported_arguments(
  '-O3', '-march=native', '-funroll-loops', '-ffree-line-length-none',
  '-fno-range-check', '-std=f2008', '-fimplicit-none',
)
add_project_arguments(fortran_flags, language: 'fortran')
c_flags = ['-I' + incdir_numpy, '-I' + incdir_f2py,
  '-DNPY_NO_DEPRECATED_API=NPY_1_9_API_VERSION',
  # report (on stderr) any array f2py has to copy: the Python side must never cause one
  '-DF2PY_REPORT_ON_ARRAY_COPY=1']

subdir('fortran')

core_source = custom_target('_coremodule',
  input: [api_source, gravity_api_source, render_api_source],
  output: ['_coremodule.c', '_core-f2pywrappers.f'],
  command: [py, '-m', 'numpy.f2py', '@INPUT@', '-m', '_core', '--lower',
            '--build-dir', '@OUTDIR@'],
)

py.extension_module('_core',
  [core_source, fortran_modules, api_source, gravity_api_source, render_api_source, incdir_f2py / 'fortranobject.c'],
  c_args: c_flags,
  include_directories: fortran_includes,
  dependencies: [py_dep, omp],
  install: true,
  subdir: 'pysph_iad',
)

# the pure-Python package, whatever modules it holds
install_subdir('pysph_iad', install_dir: py.get_install_dir(), exclude_directories: ['__pycache__'])

# the shipped namelists, as package data (pysph_iad/inputs/*.nml in an installed copy; an
# editable install maps them to this tree's inputs/): pysph_iad.config.shipped finds them
install_subdir('inputs', install_dir: py.get_install_dir() / 'pysph_iad')
