#!/usr/bin/env bash
# Runs every test, one step after another (each step a function below; add a step by writing a
# function and listing it in STEPS):
#   bootstrap  installs what is missing (scripts/bootstrap.sh) and the package into .venv;
#   gcc        builds the C++ library, its Catch2 tests and benchmarks with CMake (GCC); ctest runs
#              the Catch2 tests, the outside-project consumer check and the pytest suite (against
#              the package installed in .venv);
#   asan       the Catch2 tests again in a build with AddressSanitizer and UndefinedBehaviorSanitizer;
#   clang      the Catch2 tests built and run with Clang (Debian's clang; only the test binary);
#   types      the _core stubs against pybind11-stubgen and stubtest, mypy --strict on the examples;
#   docs       the documentation site (mkdocs, warnings as errors);
#   format     the format and lint check (ruff, clang-format).
# After every ctest run, scripts/check_ctest_catch.sh fails unless ctest ran every test that the
# Catch2 binary lists. `bash scripts/test.sh STEP...` runs only the steps named.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
JOBS="$(nproc 2>/dev/null || echo 2)"
[ "$JOBS" -gt 2 ] || JOBS=2

# ctest of the build folder $1 (more ctest arguments after it), then the Catch2 count check.
run_ctest() {
  local build="$1"
  shift
  ctest --test-dir "$build" --output-on-failure --no-tests=error -j "$JOBS" "$@"
  bash "$ROOT/scripts/check_ctest_catch.sh" "$build"
}

step_bootstrap() {
  bash "$ROOT/scripts/bootstrap.sh"
}

# The GCC builds are the presets of CMakePresets.json: release (build/cpp) and asan (build/asan).
step_gcc() {
  (cd "$ROOT" && cmake --preset release >/dev/null && cmake --build --preset release -j "$JOBS" &&
    ctest --preset release -j "$JOBS")
  bash "$ROOT/scripts/check_ctest_catch.sh" "$ROOT/build/cpp"
}

step_asan() {
  # -O0 with line tables only: the sanitised tests take seconds, compiling is what costs.
  (cd "$ROOT" && cmake --preset asan >/dev/null && cmake --build --preset asan -j "$JOBS" &&
    ctest --preset asan -j "$JOBS")
  bash "$ROOT/scripts/check_ctest_catch.sh" "$ROOT/build/asan"
}

step_clang() {
  local build="$ROOT/build/clang"
  # Only the Catch2 binary (the library and the tests): the second compiler checks the code,
  # not the benchmarks or the Python extension. -O1 keeps the compile short.
  cmake -S "$ROOT" -B "$build" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE=-O1 \
    -DPKMSENS_BUILD_TESTS=ON -DPKMSENS_BUILD_BENCH=OFF -DPKMSENS_PYTHON= >/dev/null
  cmake --build "$build" -j "$JOBS" --target pkmsens_tests
  run_ctest "$build" -R '^cpp\.'
}

step_types() {
  bash "$ROOT/scripts/check_types.sh"
}

step_docs() {
  # NO_MKDOCS_2_WARNING: mkdocs-material's banner about MkDocs 2.0 (not a warning of this build).
  (cd "$ROOT" && NO_MKDOCS_2_WARNING=1 MPLBACKEND=Agg "$ROOT/.venv/bin/python" -m mkdocs build --strict --quiet \
    --site-dir "$ROOT/build/docs")
}

step_format() {
  bash "$ROOT/scripts/check_format.sh"
}

STEPS=(bootstrap gcc asan clang types docs format)
[ $# -eq 0 ] || STEPS=("$@")
for s in "${STEPS[@]}"; do
  echo "== scripts/test.sh: $s =="
  start=$SECONDS
  "step_$s"
  echo "== $s: $((SECONDS - start)) s =="
done
