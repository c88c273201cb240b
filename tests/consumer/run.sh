#!/usr/bin/env bash
# Installs the pkmsens build in $1 to a prefix, builds tests/consumer against it with
# find_package(pkmsens) and runs it; then checks that add_subdirectory(pkmsens) works with
# tests and Python off by default. Registered in ctest.
set -euo pipefail
BUILD="$1"
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
WORK="$BUILD/consumer-check"
rm -rf "$WORK"
cmake --install "$BUILD" --prefix "$WORK/prefix" >/dev/null
cmake -S "$HERE" -B "$WORK/build" -DCMAKE_PREFIX_PATH="$WORK/prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$WORK/build" -j 2 >/dev/null
"$WORK/build/consumer"
cmake -S "$HERE/../consumer_subdir" -B "$WORK/subdir" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$WORK/subdir" -j 2 >/dev/null
"$WORK/subdir/subdir_consumer"
