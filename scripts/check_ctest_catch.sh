#!/usr/bin/env bash
# Fails unless ctest in the build folder $1 registers exactly the Catch2 tests that the test
# binary lists (catch_discover_tests names them "cpp.<name>"): a test name that CMake splits
# (a ';' in it) or a test that is not discovered would otherwise run nothing, silently.
set -euo pipefail
BUILD="$1"
EXE="$BUILD/tests/pkmsens_tests"
# (Catch2 v2 exits with the number of tests it lists.)
listed="$({ "$EXE" --list-test-names-only || true; } | sed -e 's/[[:space:]]*$//' -e '/^$/d' | LC_ALL=C sort)"
registered="$(ctest --test-dir "$BUILD" -N | sed -n 's/^ *Test *#[0-9]*: cpp\.//p' | sed -e 's/[[:space:]]*$//' |
  LC_ALL=C sort)"
n_listed=$(printf '%s\n' "$listed" | grep -c . || true)
n_registered=$(printf '%s\n' "$registered" | grep -c . || true)
if [ "$n_listed" -eq 0 ] || [ "$listed" != "$registered" ]; then
  echo "check_ctest_catch: ctest registers $n_registered Catch2 tests in $BUILD, the binary lists $n_listed:" >&2
  diff <(printf '%s\n' "$listed") <(printf '%s\n' "$registered") >&2 || true
  exit 1
fi
echo "check_ctest_catch: ctest runs all $n_listed Catch2 tests of $EXE"
