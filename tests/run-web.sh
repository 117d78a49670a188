#!/usr/bin/env bash
# Browser tests of the verification page (web-demo/), run by `make test`:
#   tests/run-web.sh NATIVE_BUILD_DIR
# Installs what they need (Debian's chromium, playwright-core from npm), makes
# sure the WebAssembly module is built, builds the page, makes the fixtures
# with the native CLI, and runs the tests with node's test runner.
# Screenshots land in build-web/artifacts/ (MESHMARK_WEB_ARTIFACTS overrides).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
native="${1:-build}"
case "$native" in /*) ;; *) native="$root/$native" ;; esac
work="${MESHMARK_WEB_BUILD:-$root/build-web}"
artifacts="${MESHMARK_WEB_ARTIFACTS:-$work/artifacts}"
corpus="${MESHMARK_CORPUS:-$root/../shared/corpus}"
[ -f "$corpus/manifest.json" ] || { echo "run-web: error: no corpus at $corpus (set MESHMARK_CORPUS)" >&2; exit 1; }
corpus="$(cd "$corpus" && pwd)"
SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo

log() { echo "run-web: $*" >&2; }
die() { log "error: $*"; exit 1; }

# ---------------------------------------------------------------- chromium, node
installed() { dpkg-query -W -f='${Status}\n' "$1" 2>/dev/null | grep -q '^install ok installed'; }
missing=()
for p in chromium draco; do installed "$p" || missing+=("$p"); done   # draco: draco_transcoder
command -v node >/dev/null || missing+=(nodejs)
command -v npm >/dev/null || missing+=(npm)
if [ ${#missing[@]} -gt 0 ]; then
    log "installing ${missing[*]} (apt)"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
[ -x /usr/bin/chromium ] || die "/usr/bin/chromium is missing after installing the chromium package"

# ---------------------------------------------------------------- npm packages
# npm ci from the lock file when a pinned package is missing or at another version.
npm_ready() {  # dir
    node -e '
const path = require("path"), dir = path.resolve(process.argv[1]);
const deps = require(path.join(dir, "package.json")).devDependencies || {};
for (const [name, want] of Object.entries(deps)) {
  let have = "";
  try { have = require(path.join(dir, "node_modules", name, "package.json")).version; } catch {}
  if (have !== want) process.exit(1);
}' "$1"
}
for d in "$root/tests/web" "$root/web-demo"; do
    if ! npm_ready "$d"; then
        log "npm ci in ${d#"$root"/}"
        (cd "$d" && npm ci --no-audit --no-fund --loglevel=error >&2)
    fi
done

# ---------------------------------------------------------------- the WebAssembly module
wasm_build="${MESHMARK_WASM_BUILD:-$root/build-wasm}"
wasm_pkg="$wasm_build/bindings/wasm/pkg"
# The same configure and build as tests/run-wasm.sh (which `make test` runs
# first, so this is normally a no-op check).
build_wasm() {
    local prefix
    prefix="$("$root/scripts/build-wasm-deps.sh" | tail -n 1)"
    export NODE_PATH=/usr/share/nodejs   # emcc's optimizer needs acorn from here
    if [ ! -f "$wasm_build/build.ninja" ] || ! grep -q "^MESHMARK_WASM_PREFIX:PATH=$prefix\$" "$wasm_build/CMakeCache.txt"; then
        mkdir -p "$wasm_build"
        emcmake cmake -S "$root" -B "$wasm_build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
            -DMESHMARK_BUILD_WASM=ON -DMESHMARK_WASM_PREFIX="$prefix" >"$wasm_build/configure-web.log" 2>&1 \
            || { cat "$wasm_build/configure-web.log" >&2; die "configuring the WebAssembly build failed"; }
    fi
    cmake --build "$wasm_build" -j 2 --target meshmark_wasm >&2
}
if [ -n "${MESHMARK_WASM_PKG:-}" ]; then
    wasm_pkg="$MESHMARK_WASM_PKG"   # a module built elsewhere
elif [ -f "$root/bindings/wasm/CMakeLists.txt" ]; then
    log "building the WebAssembly module in ${wasm_build#"$root"/} (up to date is quick)"
    build_wasm
fi
[ -f "$wasm_pkg/meshmark.js" ] || die "no WebAssembly module at $wasm_pkg (meshmark.js missing)"

# ---------------------------------------------------------------- the page
"$root/web-demo/build.sh" "$work/dist" "$wasm_pkg"
"$root/web-demo/build.sh" "$work/dist-bare" --without-module

# ---------------------------------------------------------------- fixtures
cli="$native/bin/meshmark"
[ -x "$cli" ] || die "no native CLI at $cli (run make build first)"
fixtures="$(mktemp -d "${TMPDIR:-/tmp}/meshmark-web-fixtures.XXXXXX")"
trap 'rm -rf "$fixtures"' EXIT

asset="$corpus/classic/threedscans/tennyson_10k.glb"   # 10.5 k vertices, closed, no Draco
other="$corpus/classic/threedscans/beethoven_13k.glb"  # another statue scan
cp "$asset" "$fixtures/original.glb"
cp "$other" "$fixtures/other.glb"
log "marking ${asset#"$corpus"/} with $cli"
# signed with a fresh key, whose fingerprint the page must show (signer.txt)
"$cli" keygen "$fixtures/signer.key" > "$fixtures/keygen.txt" || die "meshmark keygen failed"
sed -n 's/^key \([^:]*:[0-9a-f]*\):.*/\1/p' "$fixtures/keygen.txt" > "$fixtures/signer.txt"
"$cli" embed "$fixtures/original.glb" "$fixtures/marked.glb" --record "$fixtures/marked.json" \
    --sign "$fixtures/signer.key" >&2 || die "meshmark embed failed on ${asset#"$corpus"/}"
# the marked asset Draco-compressed (KHR_draco_mesh_compression), positions
# quantised to 16 bits: what a pipeline would do to a model after marking
draco_transcoder -i "$fixtures/marked.glb" -o "$fixtures/marked-draco.glb" -qp 16 >/dev/null \
    || die "draco_transcoder failed on the marked asset"
# a mark every bit of which reads right but whose p-value is just above the
# default alpha: 8 bits on 8 carriers, patches only (p = 1/182 = 5.5e-3), the
# graded verdict "probable"
"$cli" embed "$fixtures/original.glb" "$fixtures/probable.glb" --record "$fixtures/probable.json" --seed 7 \
    --nbits 8 --carriers 8 --alpha-detect 0.01 --no-global-layer >&2 || die "meshmark embed (8 carriers) failed"
# the marked asset through gltfpack -cc (EXT_meshopt_compression, quantized
# positions): what a web pipeline's one-shot optimisation does to it
"$root/tests/pipeline/setup.sh" >&2
"$root/tests/pipeline/node_modules/.bin/gltfpack" -i "$fixtures/marked.glb" -o "$fixtures/marked-meshopt.glb" -cc >/dev/null \
    || die "gltfpack -cc failed on the marked asset"
# a 50 k-vertex Draco-compressed scan, marked (the CLI keeps it Draco), and the
# native detection time on this machine to compare the browser's with
large="$corpus/draco/threedscans_Hundepaar.glb"
log "marking ${large#"$corpus"/} (50 k vertices, Draco)"
"$cli" embed "$large" "$fixtures/large-marked.glb" --record "$fixtures/large-marked.json" >&2 \
    || die "meshmark embed failed on ${large#"$corpus"/}"
start=$(date +%s.%N)
"$cli" detect "$fixtures/large-marked.glb" --record "$fixtures/large-marked.json" --timings \
    > "$fixtures/large-native.txt" 2>&1 || die "native detect did not detect the mark on large-marked.glb"
awk -v s="$start" -v e="$(date +%s.%N)" 'BEGIN { printf "wall %.3f s\n", e - s }' >> "$fixtures/large-native.txt"
# a deformed copy in the file's vertex order (the top fifth stretched by 25 %
# along x): a re-posed copy whose windows there changed their shape; the
# native reading of it, for the page to agree with (docs/method.md §5)
node "$root/tests/web/stretch.js" "$fixtures/marked.glb" "$fixtures/stretched.glb" \
    || die "could not make the stretched copy of the marked asset"
"$cli" detect "$fixtures/stretched.glb" --record "$fixtures/marked.json" --json > "$fixtures/stretched-native.json" \
    || [ $? -eq 1 ] || die "native detect failed on stretched.glb"
# a corrupt model: the marked file cut in the middle of its binary chunk
size=$(stat -c %s "$fixtures/marked.glb")
head -c $((size / 2)) "$fixtures/marked.glb" > "$fixtures/corrupt.glb"
# a damaged record: one payload bit flipped, everything else (checksum included)
# as it was; a glTF asset record keeps one mesh record per entry
node -e '
const fs = require("fs");
const [src, dst] = process.argv.slice(1);
const rec = JSON.parse(fs.readFileSync(src, "utf8"));
const inner = typeof rec.bits === "string" ? rec : rec.entries && rec.entries[0] && rec.entries[0].record;
if (!inner || !/^[01]+$/.test(inner.bits || "")) { console.error("record has no bit string"); process.exit(1); }
inner.bits = (inner.bits[0] === "0" ? "1" : "0") + inner.bits.slice(1);
fs.writeFileSync(dst, JSON.stringify(rec, null, 1));
' "$fixtures/marked.json" "$fixtures/tampered.json"

# ---------------------------------------------------------------- run
mkdir -p "$artifacts"
rm -f "$artifacts"/*.png
log "screenshots go to $artifacts"
cd "$root/tests/web"
# the runner's summary is the last thing printed
MESHMARK_WEB_DIST="$work/dist" \
MESHMARK_WEB_DIST_BARE="$work/dist-bare" \
MESHMARK_WEB_FIXTURES="$fixtures" \
MESHMARK_WEB_ARTIFACTS="$artifacts" \
MESHMARK_CORPUS="$corpus" \
    node --test --test-concurrency=1 lib.test.js page.test.js
