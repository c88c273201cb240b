#!/usr/bin/env bash
# Runs every test: installs what is missing (scripts/bootstrap.sh), builds the C++ library and
# its Catch2 tests with CMake, then ctest runs the Catch2 tests and the pytest suite (against the
# package installed in .venv).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/bootstrap.sh"
JOBS="$(nproc 2>/dev/null || echo 2)"
BUILD="$ROOT/build/cpp"
cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DPKMSENS_BUILD_TESTS=ON -DPKMSENS_BUILD_BENCH=ON \
  -DPKMSENS_PYTHON="$ROOT/.venv/bin/python" >/dev/null
cmake --build "$BUILD" -j "$JOBS"
ctest --test-dir "$BUILD" --output-on-failure --no-tests=error -j "$JOBS"
