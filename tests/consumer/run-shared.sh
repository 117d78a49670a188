#!/usr/bin/env bash
# Builds libmeshmark as a shared library (-DBUILD_SHARED_LIBS=ON, the library
# alone, unoptimised to keep the test short), installs it and builds the
# consumer project against it: its C++ program uses the C++ API the shared
# library exports. Usage: run-shared.sh SOURCE_DIR
set -euo pipefail
src=$1
t=$(mktemp -d)
trap 'rm -rf "$t"' EXIT
cmake -S "$src" -B "$t/lib" -G Ninja -DBUILD_SHARED_LIBS=ON -DCMAKE_BUILD_TYPE= \
  -DMESHMARK_BUILD_TESTS=OFF -DMESHMARK_BUILD_CLI=OFF -DMESHMARK_BUILD_BENCH=OFF >/dev/null
cmake --build "$t/lib" -j "${MESHMARK_JOBS:-2}" --target meshmark >/dev/null
cmake --install "$t/lib" --prefix "$t/prefix" >/dev/null
[ -n "$(find "$t/prefix" -name 'libmeshmark.so*' -print -quit)" ] \
  || { echo "no shared libmeshmark installed" >&2; exit 1; }
cmake -S "$src/tests/consumer" -B "$t/b" -G Ninja -DCMAKE_PREFIX_PATH="$t/prefix" >/dev/null
cmake --build "$t/b" >/dev/null
"$t/b/consumer_c" | sed 's/^/shared: /'
"$t/b/consumer_cpp" | sed 's/^/shared: /'
