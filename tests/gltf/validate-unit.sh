#!/usr/bin/env bash
# Runs the glTF unit tests with MESHMARK_GLTF_TEST_OUT set and the Khronos
# validator on what they wrote: every output must have no issue its input
# did not have.   tests/gltf/validate-unit.sh [BUILD_DIR]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-build}
"$here/setup.sh"
out=$(mktemp -d)
MESHMARK_GLTF_TEST_OUT="$out" "$build/bin/meshmark_tests" --gtest_filter='Gltf.*' >/dev/null
status=0
for o in "$out"/*.out.glb "$out"/*.nodraco.glb; do
  base=${o%.out.glb}; base=${base%.nodraco.glb}
  node "$here/validate.js" --compare "$base.in.glb" "$o" || status=1
done
rm -rf "$out"
exit $status
