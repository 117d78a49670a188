#!/usr/bin/env bash
# Builds the sanitized reader targets of tests/fuzz into DIR.
#   build.sh driver DIR      gcc, ASan + UBSan, each target runs the files it is given (make test)
#   build.sh libfuzzer DIR   clang-14 with libFuzzer (make fuzz; scripts/setup-deps.sh --fuzz installs it)
set -euo pipefail
engine=${1:?usage: build.sh driver|libfuzzer DIR}
dir=${2:?usage: build.sh driver|libfuzzer DIR}
here=$(cd "$(dirname "$0")" && pwd)
case "$engine" in
  driver) cxx=${CXX:-g++} ;;
  libfuzzer) cxx=clang++-14 ;;
  *) echo "build.sh: unknown engine $engine" >&2; exit 2 ;;
esac
if [ ! -f "$dir/build.ninja" ]; then
  cmake -S "$here" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_COMPILER="$cxx" \
        -DMESHMARK_FUZZ_ENGINE="$engine" >/dev/null
fi
cmake --build "$dir" -j "${JOBS:-$(nproc)}"
