#!/usr/bin/env bash
# The WebAssembly suite (called by `make test` with the native build dir):
# installs Emscripten if missing, builds the emcc dependencies (cached outside
# the clone) and the module, packs the npm package and installs the tarball
# into an empty folder, then runs the node tests (module on its own, parity
# with the native CLI, the installed package).
#   tests/run-wasm.sh [NATIVE_BUILD_DIR]        default: build
# Environment: MESHMARK_WASM_BUILD (default build-wasm), MESHMARK_CORPUS.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
native_build=$(cd "${1:-build}" 2>/dev/null && pwd) || { echo "run-wasm: native build dir '${1:-build}' not found (run make build)" >&2; exit 1; }
wasm_build=${MESHMARK_WASM_BUILD:-$repo/build-wasm}
export MESHMARK_CORPUS=${MESHMARK_CORPUS:-$(cd "$repo/.." && pwd)/shared/corpus}
export NODE_PATH=/usr/share/nodejs   # emcc's optimizer needs acorn from here

SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
missing=()
for p in emscripten nodejs npm; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    # npm may come with nodejs from another origin: only ask apt when there is none
    if [ "$p" = npm ] && command -v npm >/dev/null; then continue; fi
    if [ "$p" = nodejs ] && command -v node >/dev/null; then continue; fi
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "run-wasm: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

prefix=$("$repo/scripts/build-wasm-deps.sh" | tail -n 1)

if [ ! -f "$wasm_build/build.ninja" ] || ! grep -q "^MESHMARK_WASM_PREFIX:PATH=$prefix\$" "$wasm_build/CMakeCache.txt"; then
  mkdir -p "$wasm_build"
  emcmake cmake -S "$repo" -B "$wasm_build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DMESHMARK_BUILD_WASM=ON -DMESHMARK_WASM_PREFIX="$prefix" >"$wasm_build/configure.log" 2>&1 \
    || { cat "$wasm_build/configure.log" >&2; echo "run-wasm: configure failed" >&2; exit 1; }
fi
cmake --build "$wasm_build" -j 2 --target meshmark_wasm
pkg="$wasm_build/bindings/wasm/pkg"

wasm_raw=$(stat -c %s "$pkg/meshmark_core.wasm")
wasm_gz=$(gzip -9 -c "$pkg/meshmark_core.wasm" | wc -c)
js_raw=$(( $(stat -c %s "$pkg/meshmark_core.js") + $(stat -c %s "$pkg/meshmark.js") ))
js_gz=$(( $(gzip -9 -c "$pkg/meshmark_core.js" | wc -c) + $(gzip -9 -c "$pkg/meshmark.js" | wc -c) ))
echo "run-wasm: module size: wasm ${wasm_raw} B (gzip ${wasm_gz} B), js ${js_raw} B (gzip ${js_gz} B)"

# npm pack, then install the tarball into an empty folder (no registry needed:
# the package has no dependencies).
work=$(mktemp -d "${TMPDIR:-/tmp}/meshmark-wasm-pack.XXXXXX")
trap 'rm -rf "$work"' EXIT
(cd "$pkg" && npm pack --silent --pack-destination "$work" >/dev/null)
tarball=$(ls "$work"/meshmark-wasm-*.tgz)
mkdir "$work/consumer"
(cd "$work/consumer" && printf '{"name":"consumer","private":true,"type":"module"}\n' >package.json \
  && npm install --silent --no-audit --no-fund --offline "$tarball" >/dev/null)
cp "$repo/tests/wasm/pack_smoke.mjs" "$work/consumer/pack_smoke.test.mjs"

export MESHMARK_WASM_PKG="$pkg"
export MESHMARK_NATIVE_BIN="$native_build/bin/meshmark"
export MESHMARK_WASM_TMP="$work"
node --test "$repo"/tests/wasm/*.test.mjs "$work/consumer/pack_smoke.test.mjs"
