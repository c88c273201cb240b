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
