#!/usr/bin/env bash
# Runs every test: installs what is missing (scripts/bootstrap.sh), builds the C++ library, its
# Catch2 tests and benchmarks with CMake; ctest then runs the Catch2 tests, the outside-project
# consumer check and the pytest suite (against the package installed in .venv). Finally the
# Catch2 tests run again in a build with AddressSanitizer and UndefinedBehaviorSanitizer.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/bootstrap.sh"
JOBS="$(nproc 2>/dev/null || echo 2)"

# The builds are the presets of CMakePresets.json: release (build/cpp) and asan (build/asan).
cd "$ROOT"
cmake --preset release >/dev/null
cmake --build --preset release -j "$JOBS"
ctest --preset release -j "$JOBS"

echo "== Catch2 tests under AddressSanitizer + UndefinedBehaviorSanitizer =="
# -O0 with line tables only: the sanitised tests take seconds, compiling is what costs.
cmake --preset asan >/dev/null
cmake --build --preset asan -j "$JOBS"
ctest --preset asan -j "$JOBS"
