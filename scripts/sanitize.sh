#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer build of the GoogleTest suite (build/asan, -O1),
# run with ctest; then the Python extension with the same flags, and the fuzz corpus against it
# (libasan preloaded into the interpreter). Any sanitizer report fails the script.
#   scripts/sanitize.sh            # C++ tests + 600 fuzz cases
#   FUZZ_CASES=0 scripts/sanitize.sh   # C++ tests only
# Leak detection is off: PCL/VTK and the Python interpreter keep allocations until exit, which
# LeakSanitizer reports as leaks that are not ours.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -f .venv/bin/activate ]; then . .venv/bin/activate; fi
build=build/asan
# EIGEN_MALLOC_ALREADY_ALIGNED=1: Eigen turns its glibc-malloc shortcut off under ASan and pads
# allocations by hand instead; PCL's prebuilt libraries (no ASan) use plain malloc/free on the same
# inline functions, and the mix frees a padded pointer ("attempting free on address which was not
# malloc()-ed" in RANSAC). ASan's malloc is 16-byte aligned like glibc's, so the shortcut is right.
flags="-O1 -g1 -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined -DEIGEN_MALLOC_ALREADY_ALIGNED=1"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DGRASPXFER_BUILD_TESTS=ON -DGRASPXFER_BUILD_PYTHON=ON -DGRASPXFER_INPLACE_EXTENSION=OFF -Wno-dev >/dev/null
export ASAN_OPTIONS=detect_leaks=0:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
cmake --build "$build" -j2 --target graspxfer_tests
ctest --test-dir "$build" --output-on-failure -j2

cases=${FUZZ_CASES:-600}
if [ "$cases" -gt 0 ]; then
  cmake --build "$build" -j2 --target _core
  # the package from the source tree with the sanitized extension next to it
  rm -rf "$build/py" && mkdir -p "$build/py" && cp -r python/graspxfer "$build/py/"
  find "$build/py" -name '_core*.so' -delete
  mkdir -p "$build/py/graspxfer/data" && cp -r data/robots "$build/py/graspxfer/data/"
  cp "$build"/_core*.so "$build/py/graspxfer/"
  asan=$(gcc -print-file-name=libasan.so)
  ubsan=$(gcc -print-file-name=libubsan.so)
  # ASan's allocator is slower: a longer watchdog, one job per core.
  PYTHONPATH="$PWD/$build/py" LD_PRELOAD="$asan $ubsan" GRASPXFER_FUZZ_TIMEOUT=60 \
    python tests/python/fuzzing.py run "$cases" "${FUZZ_SEED:-14}"
fi
