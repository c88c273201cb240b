#!/usr/bin/env bash
# With the system's packages hidden from CMake and no cmeel package visible, configuring stops
# with a message that says which dependency is missing and how to get it. Registered in ctest.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
WORK="$1/missing-deps-check"
rm -rf "$WORK" "$WORK.log"
mkdir -p "$1"
if cmake -S "$HERE" -B "$WORK" "-DCMAKE_IGNORE_PREFIX_PATH=/usr;/usr/local;/;/opt/local" \
     -DPKMSENS_PYTHON=/bin/false >"$WORK.log" 2>&1; then
  echo "configuring succeeded although Eigen was hidden" >&2; exit 1
fi
for want in "pkmsens needs Eigen 3.3 or newer" "apt install libeigen3-dev" "pip install cmeel-eigen" "-DEigen3_DIR="; do
  grep -F -- "$want" "$WORK.log" >/dev/null || { echo "the message lacks: $want" >&2; cat "$WORK.log" >&2; exit 1; }
done
echo "missing Eigen: CMake says which and how to get it"

# Without Catch2, a top-level configure still succeeds and builds no tests (an install build
# needs no test framework); with PKMSENS_BUILD_TESTS=ON asked for, it says that Catch2 is missing.
ROOT="$(cd "$HERE/../.." && pwd)"
NOTESTS="$1/no-catch2-check"
rm -rf "$NOTESTS"
cmake -S "$ROOT" -B "$NOTESTS" -DCMAKE_DISABLE_FIND_PACKAGE_Catch2=ON -DPKMSENS_BUILD_BENCH=OFF >"$NOTESTS.log" 2>&1 ||
  { echo "configuring without Catch2 failed" >&2; cat "$NOTESTS.log" >&2; exit 1; }
grep -F "Catch2 not found, the tests are not built" "$NOTESTS.log" >/dev/null ||
  { echo "configuring without Catch2 did not say that the tests are off" >&2; cat "$NOTESTS.log" >&2; exit 1; }
if cmake --build "$NOTESTS" --target help | grep -q pkmsens_tests; then
  echo "configuring without Catch2 still has the pkmsens_tests target" >&2; exit 1
fi
if cmake -S "$ROOT" -B "$NOTESTS-on" -DCMAKE_DISABLE_FIND_PACKAGE_Catch2=ON -DPKMSENS_BUILD_TESTS=ON \
     -DPKMSENS_BUILD_BENCH=OFF >"$NOTESTS-on.log" 2>&1; then
  echo "PKMSENS_BUILD_TESTS=ON without Catch2 configured" >&2; exit 1
fi
grep -F "Catch2" "$NOTESTS-on.log" >/dev/null || { echo "the error does not name Catch2" >&2; exit 1; }
echo "no Catch2: the tests are off by default and required when asked for"
