#!/usr/bin/env bash
# The main job on the default model: a generated 41k-vertex bumpy sphere (the
# repository holds no copied models). Marks it, checks the mark, checks the
# unmarked original, recovers the original. Usage: scripts/demo.sh BUILD_DIR
set -euo pipefail
build=${1:-build}
mm="$build/bin/meshmark"
out=out/demo
mkdir -p "$out"
rm -f "$out"/model.obj "$out"/marked.obj "$out"/record.json "$out"/recovered.obj
"$build/bin/meshmark-fixture" bumpy "$out/model.obj"
echo "== info"
"$mm" info "$out/model.obj"
echo "== embed (12 bits)"
"$mm" embed "$out/model.obj" "$out/marked.obj" --record "$out/record.json" --bits 101100111000 --seed 2026
echo "== detect on the marked model"
"$mm" detect "$out/marked.obj" --record "$out/record.json"
echo "== detect on the unmarked original (expected: no watermark, exit 1)"
"$mm" detect "$out/model.obj" --record "$out/record.json" || true
echo "== recover"
"$mm" recover "$out/marked.obj" "$out/recovered.obj" --record "$out/record.json"
printf "watermarked: "; "$mm" compare "$out/model.obj" "$out/marked.obj"
printf "recovered:   "; "$mm" compare "$out/model.obj" "$out/recovered.obj"
echo "files in $out/"
