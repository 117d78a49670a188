#!/usr/bin/env bash
# Assembles the static verification page into one folder that any static
# file server can serve, offline:
#   OUT/index.html app.js lib.js viewer.js style.css   the page
#   OUT/meshmark/                                       the WebAssembly module files
#   OUT/vendor/three/                                   three.js, copied from npm
#
# Usage: web-demo/build.sh OUT_DIR WASM_DIR
#        web-demo/build.sh OUT_DIR --without-module   (page only: it shows that the module is missing)
# WASM_DIR is the folder holding the module's meshmark.js (and its .wasm and
# helper .js files), as the WebAssembly build leaves it.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
usage() { echo "usage: $0 OUT_DIR (WASM_DIR | --without-module)" >&2; exit 2; }
[ $# -eq 2 ] || usage
out="$1"
wasm="$2"

if [ "$wasm" != "--without-module" ]; then
    if [ ! -f "$wasm/meshmark.js" ]; then
        echo "build.sh: no meshmark.js in the WebAssembly folder '$wasm' (build the module first)" >&2
        exit 1
    fi
fi

# three.js from npm, pinned in web-demo/package.json; installed only when missing or stale.
want="$(node -p "require('$here/package.json').devDependencies.three")"
have="$(node -p "try { require('$here/node_modules/three/package.json').version } catch { '' }" 2>/dev/null || true)"
if [ "$have" != "$want" ]; then
    echo "build.sh: installing three@$want from npm into web-demo/node_modules" >&2
    (cd "$here" && npm install --no-audit --no-fund --loglevel=error >&2)
fi
three="$here/node_modules/three"

# Build into a temporary folder next to OUT, then swap it in: no half-built page.
mkdir -p "$(dirname "$out")"
tmp="$(mktemp -d "$(dirname "$out")/.web-build.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT

cp "$here/index.html" "$here/app.js" "$here/lib.js" "$here/viewer.js" "$here/style.css" "$tmp/"

mkdir -p "$tmp/vendor/three"
cp "$three/build/three.module.js" "$three/build/three.core.js" "$three/LICENSE" "$tmp/vendor/three/"
# OrbitControls imports the bare specifier 'three'; point it at the copied file
# so that the page needs no import map (which the page's CSP would refuse inline).
sed "s#from 'three';#from './three.module.js';#" "$three/examples/jsm/controls/OrbitControls.js" \
    > "$tmp/vendor/three/OrbitControls.js"
if grep -q "from 'three'" "$tmp/vendor/three/OrbitControls.js"; then
    echo "build.sh: could not rewrite the 'three' import of OrbitControls.js" >&2
    exit 1
fi

if [ "$wasm" != "--without-module" ]; then
    mkdir -p "$tmp/meshmark"
    shopt -s nullglob
    files=("$wasm"/*.js "$wasm"/*.mjs "$wasm"/*.wasm)
    cp "${files[@]}" "$tmp/meshmark/"
    # the wasm helper may keep its ES module next to a package.json saying "type": "module"
    [ -f "$wasm/package.json" ] && cp "$wasm/package.json" "$tmp/meshmark/"
fi

rm -rf "$out"
mv "$tmp" "$out"
trap - EXIT
chmod -R a+rX "$out"
echo "build.sh: page built in $out$([ "$wasm" = "--without-module" ] && echo ' (without the module)')"
