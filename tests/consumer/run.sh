#!/usr/bin/env bash
# Installs the built library into a temporary prefix and builds a consumer
# project against it with find_package(meshmark). Usage: run.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1; build=$2
t=$(mktemp -d)
trap 'rm -rf "$t"' EXIT
cmake --install "$build" --prefix "$t/prefix" >/dev/null
cmake -S "$src/tests/consumer" -B "$t/b" -G Ninja -DCMAKE_PREFIX_PATH="$t/prefix" >/dev/null
cmake --build "$t/b" >/dev/null
"$t/b/consumer_c"
"$t/b/consumer_cpp"
