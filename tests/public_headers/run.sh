#!/usr/bin/env bash
# The public headers, as installed: include/pkmsens/ is installed whole, and every installed header
#  - includes only other installed pkmsens headers (<pkmsens/...>), Eigen (<Eigen/...>) or the
#    C++ standard library (a private header, src/detail/, or a quoted include fails the test);
#  - compiles on its own, in ISO C++17 with -Wall -Wextra -Wpedantic -Werror (no compiler
#    extension such as __int128 in a public header: the portability check for other compilers).
# $1: the CMake build folder; $2: Eigen's include folder. Registered in ctest (public_headers).
set -euo pipefail
BUILD="$1"
EIGEN="$2"
WORK="$BUILD/public-headers-check"
rm -rf "$WORK"
mkdir -p "$WORK"
cmake --install "$BUILD" --prefix "$WORK/prefix" >/dev/null
INC="$WORK/prefix/include"
[ -d "$INC/pkmsens" ] || { echo "public_headers: nothing installed under include/pkmsens" >&2; exit 1; }
[ ! -e "$INC/pkmsens/detail" ] || { echo "public_headers: a detail/ folder is installed" >&2; exit 1; }

status=0
count=0
while IFS= read -r -d '' header; do
  count=$((count + 1))
  rel="${header#"$INC"/}"
  while IFS= read -r line; do
    target="$(sed -E 's/^[[:space:]]*#[[:space:]]*include[[:space:]]*//' <<<"$line")"
    case "$target" in
      \<pkmsens/*\>)
        name="${target#<}"; name="${name%>}"
        [ -f "$INC/$name" ] || { echo "$rel: includes $target, which is not an installed public header" >&2; status=1; } ;;
      \<Eigen/*\>) ;;
      \<[a-z_]*\>) ;;  # the C++ standard library (<vector>, <cstdint>, ...)
      *) echo "$rel: includes $target: a public header may include only <pkmsens/...>, <Eigen/...> and standard headers" >&2
         status=1 ;;
    esac
  done < <(grep -E '^[[:space:]]*#[[:space:]]*include' "$header")
  printf '#include <%s>\nint main() { return 0; }\n' "$rel" > "$WORK/$(echo "$rel" | tr / _).cpp"
done < <(find "$INC/pkmsens" -name '*.hpp' -print0)
[ "$count" -gt 0 ] || { echo "public_headers: no header found" >&2; exit 1; }

# Each header alone, two at a time.
if ! find "$WORK" -maxdepth 1 -name '*.cpp' -print0 |
  xargs -0 -n 1 -P 2 "${CXX:-c++}" -std=c++17 -Wall -Wextra -Wpedantic -Werror -fsyntax-only -I "$INC" -I "$EIGEN"; then
  echo "public_headers: a public header does not compile alone with -Wpedantic -Werror (see above)" >&2
  status=1
fi
[ "$status" -eq 0 ] && echo "public_headers: $count installed headers, each self-contained, ISO C++17 with -Wpedantic -Werror"
exit "$status"
