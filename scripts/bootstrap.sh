#!/usr/bin/env bash
# One command for everything a new machine needs, then one action:
#   bash scripts/bootstrap.sh test         set up, then the default test suite (what CI runs)
#   bash scripts/bootstrap.sh sedov        set up, then the default scene (inputs/sedov.nml)
#   bash scripts/bootstrap.sh validation   set up, then the heavier physics validation
#   bash scripts/bootstrap.sh bench        set up, then the step benchmark (quick)
#   bash scripts/bootstrap.sh docs         set up with the docs extra, then build the documentation
#                                          (docs/_build/html; every warning an error: what CI runs)
#   bash scripts/bootstrap.sh mpi          set up with the MPI extra (mpi4py, Open MPI's wheel: mpirun
#                                          in .venv/bin), then the default scene on 2 ranks
#   bash scripts/bootstrap.sh setup        set up only
# Set-up: Debian's gfortran through apt-get when it is missing, a virtual environment in
# .venv, the build tools, and an editable install of the package (meson-python compiles the
# Fortran with f2py and OpenMP). It is idempotent: a second run only rebuilds what changed.
set -euo pipefail
cd "$(dirname "$0")/.."
action="${1:-test}"
shift || true

as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

if ! command -v gfortran >/dev/null 2>&1; then
  echo "bootstrap: installing gfortran (Debian package) ..."
  as_root apt-get update -qq
  as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq gfortran >/dev/null
fi

PY="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  echo "bootstrap: creating .venv with $($PY --version 2>&1) ..."
  if ! "$PY" -m venv .venv 2>/dev/null; then
    # Debian's python3 needs python3-venv for ensurepip
    as_root apt-get update -qq
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv >/dev/null
    rm -rf .venv
    "$PY" -m venv .venv
  fi
fi
VPY="$PWD/.venv/bin/python"
export PATH="$PWD/.venv/bin:$PATH"   # meson-python's editable rebuilds need meson and ninja
"$VPY" -m pip install -q --disable-pip-version-check "meson-python>=0.15" "meson>=1.1" ninja "numpy>=1.26"
extras="test"
[ "$action" = docs ] && extras="test,docs"
[ "$action" = mpi ] && extras="test,mpi"
"$VPY" -m pip install -q --disable-pip-version-check --no-build-isolation -e ".[$extras]"
"$VPY" -c "import pysph_iad._core" || { echo "bootstrap: the extension does not import" >&2; exit 1; }

case "$action" in
  setup) echo "bootstrap: ready; run scenes with .venv/bin/python -m pysph_iad sedov (or any NAMELIST; the shipped ones: .venv/bin/python -m pysph_iad list)" ;;
  test) exec "$VPY" -m pytest -q "$@" ;;
  validation) exec "$VPY" -m pytest -q -m validation "$@" ;;
  sedov) exec "$VPY" -m pysph_iad inputs/sedov.nml "$@" ;;
  bench) exec "$VPY" benchmarks/bench_step.py --quick "$@" ;;
  mpi) [ "$(id -u)" -eq 0 ] && export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
       exec "$PWD/.venv/bin/mpirun" -n 2 --oversubscribe "$VPY" -m pysph_iad inputs/sedov.nml "$@" ;;
  docs) exec "$VPY" -m sphinx -W --keep-going -b html docs docs/_build/html "$@" ;;
  *) echo "bootstrap: unknown action '$action' (test, sedov, validation, bench, docs, mpi, setup)" >&2; exit 2 ;;
esac
