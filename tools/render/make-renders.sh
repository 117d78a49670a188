#!/usr/bin/env bash
# Regenerates the before/after renders of docs/gltf.md ("How marked assets
# look"), run by `make renders`:
#   tools/render/make-renders.sh [NATIVE_BUILD_DIR [OUT_DIR]]
# For each asset below: marks a corpus asset with the native CLI into
# out/renders/ (never into the repository), checks that detect finds the mark,
# renders original | marked | difference with tools/render/render-pair.mjs,
# and writes OUT_DIR/<name>.png (default docs/renders/) and OUT_DIR/renders.json
# (every number the docs quote). Prints a Markdown table at the end.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
native="${1:-build}"
case "$native" in /*) ;; *) native="$root/$native" ;; esac
out="${2:-$root/docs/renders}"
case "$out" in /*) ;; *) out="$PWD/$out" ;; esac
work="${MESHMARK_RENDER_WORK:-$root/out/renders}"
corpus="${MESHMARK_CORPUS:-$root/../shared/corpus}"
cli="$native/bin/meshmark"

log() { echo "make-renders: $*" >&2; }
die() { log "error: $*"; exit 1; }

[ -f "$corpus/manifest.json" ] || die "no corpus at $corpus (set MESHMARK_CORPUS)"
corpus="$(cd "$corpus" && pwd)"
[ -x "$cli" ] || die "no native CLI at $cli (run make build first)"
[ -x /usr/bin/chromium ] || [ -n "${MESHMARK_CHROMIUM:-}" ] || die "no /usr/bin/chromium (apt-get install chromium)"

# three.js (web-demo) and playwright-core (tests/web), pinned by their lock
# files: npm ci only when a pinned package is missing or at another version.
for d in "$root/web-demo" "$root/tests/web"; do
    if ! node -e '
const path = require("path"), dir = path.resolve(process.argv[1]);
for (const [name, want] of Object.entries(require(path.join(dir, "package.json")).devDependencies || {})) {
  let have = "";
  try { have = require(path.join(dir, "node_modules", name, "package.json")).version; } catch {}
  if (have !== want) process.exit(1);
}' "$d"; then
        log "npm ci in ${d#"$root"/}"
        (cd "$d" && npm ci --no-audit --no-fund --loglevel=error >&2)
    fi
done

# name | corpus path | embed options | render options
# CesiumMan and the Stag have too few patches that read back for the default
# 12 bits (embed says so), hence --nbits 10; the Stag's seed 1 mask does not
# read back on any of its meshes at 10 bits, seed 2 does on mesh 0.
ASSETS=(
  "tennyson|classic/threedscans/tennyson_10k.glb|--seed 1|--material clay --zoom 1.05"
  "hundepaar|draco/threedscans_Hundepaar.glb|--seed 1|--material clay --azimuth 30 --zoom 1.1"
  "cesiumman|skinned/CesiumMan.glb|--seed 1 --nbits 10|--material asset --azimuth 90 --zoom 1.1"
  "stag|game/quaternius_Stag.gltf|--seed 2 --nbits 10|--material asset --azimuth 60 --zoom 1.1"
)

mkdir -p "$work" "$out"
parts=()
for spec in "${ASSETS[@]}"; do
    IFS='|' read -r name rel embed_opts render_opts <<<"$spec"
    src="$corpus/$rel"
    [ -f "$src" ] || die "missing corpus asset $rel"
    ext="${rel##*.}"
    marked="$work/$name.marked.$ext"
    record="$work/$name.record.json"
    log "$rel: embed"
    # shellcheck disable=SC2086  # the option strings are split on purpose
    "$cli" embed "$src" "$marked" --record "$record" $embed_opts --force > "$work/$name.embed.txt" \
        || { cat "$work/$name.embed.txt" >&2; die "meshmark embed failed on $rel"; }
    cat "$work/$name.embed.txt" >&2
    "$cli" detect "$marked" --record "$record" --json > "$work/$name.detect.json" \
        || die "meshmark detect does not find the mark in the marked $rel"
    # the core's PSNR of each marked mesh, as stored in the record
    psnr="$(node -e '
const r = JSON.parse(require("fs").readFileSync(process.argv[1], "utf8"));
console.log(r.entries.map((e) => e.record.psnr.toFixed(1) + " dB").join(", "));' "$record")"
    log "$rel: render"
    # shellcheck disable=SC2086
    node "$root/tools/render/render-pair.mjs" "$src" "$marked" "$out/$name.png" $render_opts \
        --label "PSNR $psnr" --json "$work/$name.render.json" >&2
    parts+=("$name|$rel|$embed_opts|$render_opts")
done

# One JSON with every number, paths relative to the repository or the corpus.
node - "$out/renders.json" "$work" "$corpus" "$root" "${parts[@]}" <<'EOF'
const fs = require('fs'), path = require('path');
const [dest, work, corpus, root, ...parts] = process.argv.slice(2);
const read = (f) => JSON.parse(fs.readFileSync(path.join(work, f), 'utf8'));
const assets = parts.map((p) => {
  const [name, rel, embedOpts, renderOpts] = p.split('|');
  const record = read(`${name}.record.json`), detect = read(`${name}.detect.json`), render = read(`${name}.render.json`);
  const ext = path.extname(rel);
  return {
    name, asset: rel,
    embed: `meshmark embed ${rel} out/renders/${name}.marked${ext} --record out/renders/${name}.record.json ${embedOpts}`,
    render: `node tools/render/render-pair.mjs ${rel} out/renders/${name}.marked${ext} docs/renders/${name}.png ${renderOpts}`,
    embed_output: fs.readFileSync(path.join(work, `${name}.embed.txt`), 'utf8').trim().split('\n')
      .map((line) => line.split(corpus + '/').join('').split(root + '/').join('')),
    marked_meshes: record.entries.map((e) => ({
      mesh: e.mesh, name: e.name, stored_vertices: e.stored_vertices, welded_vertices: e.welded_vertices,
      psnr_db: e.record.psnr, bits: e.record.bits,
    })),
    skipped: record.skipped || [],
    detect: { detected: detect.overall.detected, ber: detect.overall.ber, p_value: detect.overall.p_value },
    three_js_positions: render.meshes,
    pixels: render.pixels,
    self_check: render.self_check,
    render_settings: { size: render.size, threshold: render.threshold, amplify: render.amplify,
                       camera: render.camera, material: render.material, renderer: render.renderer },
    image: path.relative(root, render.image), image_bytes: render.image_bytes,
  };
});
fs.writeFileSync(dest, JSON.stringify({ generated_by: 'make renders (tools/render/make-renders.sh)', assets }, null, 1) + '\n');

console.log('| asset | marked mesh: PSNR (meshmark) | moved stored vertices (three.js) | pixels > ' +
  `${assets[0].render_settings.threshold}/255 | of covered | largest diff | image PSNR | largest move (diag, px) |`);
console.log('|---|---|---|---|---|---|---|---|');
for (const a of assets) {
  const meshes = a.marked_meshes.map((m) => `${m.mesh} '${m.name}': ${m.psnr_db.toFixed(1)} dB`).join(', ');
  const moved = a.three_js_positions.filter((m) => m.moved).map((m) => `${m.moved} / ${m.stored_vertices}`).join(', ');
  const p = a.pixels;
  console.log(`| ${a.asset} | ${meshes} | ${moved} | ${p.differing} | ${(100 * p.differing_fraction_of_covered).toFixed(2)} % | ` +
    `${p.max_channel_difference}/255 | ${p.image_psnr_covered_db.toFixed(1)} dB | ` +
    a.three_js_positions.filter((m) => m.moved).map((m) =>
      `${(100 * m.max_move_of_diagonal).toFixed(3)} %, ${m.max_screen_move_px.toFixed(2)} px`).join('; ') + ' |');
}
EOF
log "images and renders.json in ${out#"$root"/}"
