#!/usr/bin/env bash
# The glTF path on every .glb/.gltf of the corpus: embed, detect, content
# comparison, Khronos validator, draco_transcoder at qp 11 and 14, detect.
#   tests/gltf/corpus-check.sh [BUILD_DIR] [OUT_DIR]     (defaults: build, /tmp/meshmark-gltf-sweep)
# MESHMARK_GLTF_SWEEP_ONLY=substring limits the assets. Takes several minutes.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-build}
out=${2:-/tmp/meshmark-gltf-sweep}
"$here/setup.sh"
mkdir -p "$out"
export MESHMARK_CORPUS=${MESHMARK_CORPUS:-$(cd "$here/../.." && pwd)/../shared/corpus}
status=0
MESHMARK_GLTF_SWEEP="$out" "$build/bin/meshmark_tests" --gtest_filter='GltfCorpus.Sweep' || status=$?
node "$here/summarize.js" "$out/sweep.jsonl"
exit $status
