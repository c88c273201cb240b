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

echo "== Documentation site: mkdocs build --strict (warnings are errors; notebooks executed) =="
# NO_MKDOCS_2_WARNING: mkdocs-material's banner about MkDocs 2.0 (not a warning of this build).
( cd "$ROOT" && NO_MKDOCS_2_WARNING=1 MPLBACKEND=Agg "$ROOT/.venv/bin/python" -m mkdocs build --strict --quiet \
    --site-dir "$ROOT/build/docs" )

echo "== Format and lint check: ruff, clang-format (scripts/check_format.sh) =="
bash "$ROOT/scripts/check_format.sh"
