#!/usr/bin/env bash
# Installs the built library into a temporary prefix and builds consumers
# against it: a C and C++ project with find_package(meshmark), a project in C
# alone, and a C program built with pkg-config alone.
# Usage: run.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1; build=$2
t=$(mktemp -d)
trap 'rm -rf "$t"' EXIT
cmake --install "$build" --prefix "$t/prefix" >/dev/null
cmake -S "$src/tests/consumer" -B "$t/b" -G Ninja -DCMAKE_PREFIX_PATH="$t/prefix" >/dev/null
cmake --build "$t/b" >/dev/null
"$t/b/consumer_c"
"$t/b/consumer_cpp"
cmake -S "$src/tests/consumer/c-only" -B "$t/c" -G Ninja -DCMAKE_PREFIX_PATH="$t/prefix" >/dev/null
cmake --build "$t/c" >/dev/null
"$t/c/consumer_c_only"
pc=$(find "$t/prefix" -name meshmark.pc)
[ -n "$pc" ] || { echo "no meshmark.pc installed" >&2; exit 1; }
static=$(grep -q -- '-DMESHMARK_STATIC' "$pc" && echo --static || true)
# shellcheck disable=SC2046  # the flags are words
cc -std=c99 -o "$t/consumer_pc" "$src/tests/consumer/consumer.c" \
  $(PKG_CONFIG_PATH="$(dirname "$pc")" pkg-config $static --cflags --libs meshmark)
"$t/consumer_pc" | sed 's/^consumer_c:/consumer_pkg_config:/'
