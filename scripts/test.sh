#!/usr/bin/env bash
# Runs every test: installs what is missing (scripts/bootstrap.sh), builds the C++ library, its
# Catch2 tests and benchmarks with CMake; ctest then runs the Catch2 tests, the outside-project
# consumer check and the pytest suite (against the package installed in .venv). Then the
# Catch2 tests run again in a build with AddressSanitizer and UndefinedBehaviorSanitizer. Then the
# documentation site is built (mkdocs, warnings as errors) and the format check runs (ruff, clang-format).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/bootstrap.sh"
JOBS="$(nproc 2>/dev/null || echo 2)"

BUILD="$ROOT/build/cpp"
cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DPKMSENS_BUILD_TESTS=ON -DPKMSENS_BUILD_BENCH=ON \
  -DPKMSENS_PYTHON="$ROOT/.venv/bin/python" >/dev/null
cmake --build "$BUILD" -j "$JOBS"
ctest --test-dir "$BUILD" --output-on-failure --no-tests=error -j "$JOBS"

echo "== Catch2 tests under AddressSanitizer + UndefinedBehaviorSanitizer =="
ASAN="$ROOT/build/asan"
# -O0 with line tables only: the sanitised tests take seconds, compiling is what costs.
cmake -S "$ROOT" -B "$ASAN" -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG=-g1 -DPKMSENS_SANITIZE=ON -DPKMSENS_BUILD_TESTS=ON \
  -DPKMSENS_BUILD_BENCH=OFF -DPKMSENS_PYTHON= >/dev/null
cmake --build "$ASAN" -j "$JOBS"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir "$ASAN" --output-on-failure --no-tests=error -j "$JOBS"

echo "== Documentation site: mkdocs build --strict (warnings are errors; notebooks executed) =="
# NO_MKDOCS_2_WARNING: mkdocs-material's banner about MkDocs 2.0 (not a warning of this build).
( cd "$ROOT" && NO_MKDOCS_2_WARNING=1 MPLBACKEND=Agg "$ROOT/.venv/bin/python" -m mkdocs build --strict --quiet \
    --site-dir "$ROOT/build/docs" )

echo "== Format and lint check: ruff, clang-format (scripts/check_format.sh) =="
bash "$ROOT/scripts/check_format.sh"
