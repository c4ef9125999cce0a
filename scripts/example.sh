#!/usr/bin/env bash
# Builds and installs the C++ library to a prefix, then builds and runs the downstream examples
# against it with find_package(graspxfer): register_clouds (CPD) and cell_app (templates + PCD
# scene -> plan).
#
# What it needs: the Debian packages of scripts/install-deps.sh (C++), and for cell_app's demo cell
# the graspxfer Python package (the cell's templates and scene are written by it). It checks both
# first; a missing Python package is installed into .venv (scripts/setup-python.sh, then
# pip install ., about 10 minutes on 2 cores) unless GRASPXFER_NO_SETUP=1, in which case it stops
# and says what to run. scripts/test.sh leaves .venv with the package installed.
set -euo pipefail
cd "$(dirname "$0")/.."
prefix=${1:-$PWD/build/prefix}
step=0
steps=6
say() { step=$((step + 1)); echo "==> [$step/$steps] $*" >&2; }

for tool in cmake ninja c++; do
  command -v "$tool" >/dev/null || { echo "example.sh: '$tool' not found: run bash scripts/install-deps.sh" >&2; exit 1; }
done
py=python3
[ -x .venv/bin/python ] && py=.venv/bin/python
say "checking for the graspxfer Python package (cell_app's demo cell is written by it) with $py"
if ! "$py" -c "import graspxfer" 2>/dev/null; then
  if [ "${GRASPXFER_NO_SETUP:-0}" = 1 ]; then
    echo "example.sh: $py cannot import graspxfer. Run: bash scripts/setup-python.sh && . .venv/bin/activate" \
         "&& pip install --no-build-isolation ." >&2
    exit 1
  fi
  echo "example.sh: graspxfer is not installed: setting up .venv and installing it (about 10 minutes)" >&2
  bash scripts/setup-python.sh
  py=.venv/bin/python
  "$py" -m pip install --no-build-isolation -q . -C build-dir=build/wheel
fi
say "configuring the C++ library (build/cxx, Release, no tests, no Python)"
cmake -S . -B build/cxx -G Ninja -DCMAKE_BUILD_TYPE=Release -DGRASPXFER_BUILD_TESTS=OFF \
  -DGRASPXFER_BUILD_PYTHON=OFF -DCMAKE_INSTALL_PREFIX="$prefix" -Wno-dev >/dev/null
say "building the C++ library (ninja shows [done/total]; several minutes on 2 cores)"
cmake --build build/cxx -j2
cmake --install build/cxx >/dev/null
echo "example.sh: installed to $prefix" >&2
say "building the examples against the installed library: $(ls -d examples/*/ | xargs -n1 basename | tr '\n' ' ')"
for ex in examples/*/; do
  name=$(basename "$ex")
  [ -f "$ex/CMakeLists.txt" ] || continue
  cmake -S "$ex" -B "build/examples/$name" -G Ninja -DCMAKE_PREFIX_PATH="$prefix" -Wno-dev >/dev/null
  cmake --build "build/examples/$name" -j2
done
say "running register_clouds"
build/examples/register_clouds/register_clouds
say "writing the demo cell (build/demo_cell) and running cell_app on it"
cell=$("$py" examples/cell_app/make_demo_cell.py build/demo_cell)
build/examples/cell_app/cell_app "$cell/templates" "$cell/scene.pcd" "$cell/cell.yaml"
echo "example.sh: done" >&2
