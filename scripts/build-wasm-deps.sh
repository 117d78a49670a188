#!/usr/bin/env bash
# Builds the WebAssembly module's compiled dependencies with Debian's emcc:
# OpenMesh Core, Draco and meshoptimizer, from their Debian source packages, so the WASM build
# runs the same pinned sources as the native one. Also copies the header-only
# dependencies the core needs (nlohmann/json.hpp, tiny_gltf.h) into the prefix,
# because under the Emscripten toolchain we never add -I/usr/include.
#
#   scripts/build-wasm-deps.sh            build (or confirm) the prefix; prints it last
#   scripts/build-wasm-deps.sh --prefix   only print the prefix it would use
#
# The prefix lives outside the clone and survives between runs on one machine:
#   ${MESHMARK_WASM_DEPS:-$HOME/.cache/meshmark-wasm-deps/<key>}
# where <key> names the emscripten, OpenMesh, Draco and meshoptimizer versions. A second run
# with everything present only checks a stamp file.
set -euo pipefail

log() { echo "build-wasm-deps: $*" >&2; }
die() { log "error: $*"; exit 1; }

SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo

pkg_version() {  # installed version of a binary package, empty if none
  dpkg-query -W -f='${Status} ${Version}\n' "$1" 2>/dev/null | awk '/install ok installed/ {print $4}'
}

need_pkgs() {  # installs the Debian packages among "$@" that are missing
  local missing=() p
  for p in "$@"; do
    [ -n "$(pkg_version "$p")" ] || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    log "installing ${missing[*]}"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi
}

# The versions come from the installed binary packages: the source we fetch is
# the one Debian built them from, so native and WASM run the same code.
need_pkgs emscripten python3 libstb-dev libopenmesh-dev libdraco-dev libmeshoptimizer-dev libtinygltf-dev nlohmann-json3-dev libeigen3-dev libsodium-dev dpkg-dev cmake make
em_ver=$(pkg_version emscripten)
om_ver=$(pkg_version libopenmesh-dev)
dr_ver=$(pkg_version libdraco-dev)
mo_ver=$(pkg_version libmeshoptimizer-dev)
om_ver=${om_ver%+b*}   # binNMU suffix: same source
dr_ver=${dr_ver%+b*}
mo_ver=${mo_ver%+b*}
so_ver=$(pkg_version libsodium-dev)
so_ver=${so_ver%+b*}
recipe=2   # bump when the way the dependencies are built changes
key="em${em_ver}_openmesh${om_ver}_draco${dr_ver}_meshopt${mo_ver}_r${recipe}"
key=${key//[^A-Za-z0-9._-]/_}
prefix=${MESHMARK_WASM_DEPS:-$HOME/.cache/meshmark-wasm-deps/$key}

if [ "${1:-}" = "--prefix" ]; then echo "$prefix"; exit 0; fi

stamp="$prefix/.meshmark-wasm-deps"
# libsodium is in the stamp rather than the key, so that adding it to an
# existing prefix builds it alone instead of every library again.
stamp_text="key=$key
json=$(pkg_version nlohmann-json3-dev)
tinygltf=$(pkg_version libtinygltf-dev)
sodium=$so_ver"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$stamp_text" ] \
   && [ -f "$prefix/include/nlohmann/adl_serializer.hpp" ] && [ -f "$prefix/include/tiny_gltf.h" ] \
   && [ -f "$prefix/lib/libsodium.a" ]; then
  log "up to date: $prefix"
  echo "$prefix"
  exit 0
fi

export NODE_PATH=/usr/share/nodejs
export EMSCRIPTEN=${EMSCRIPTEN:-/usr/share/emscripten}   # Draco's CMake insists on it
work="$prefix/.work"
mkdir -p "$prefix/include" "$work"

# ---- deb-src lines mirroring the deb lines (deb822 .sources and one-line .list)
ensure_deb_src() {
  if apt-get source --print-uris openmesh="$om_ver" >/dev/null 2>&1; then return 0; fi
  local out=/etc/apt/sources.list.d/meshmark-deb-src.sources
  log "adding deb-src entries ($out)"
  local tmp; tmp=$(mktemp)
  local f
  for f in /etc/apt/sources.list.d/*.sources; do
    [ -f "$f" ] || continue
    [ "$f" = "$out" ] && continue
    # each stanza whose Types has deb but not deb-src, copied with Types: deb-src
    awk 'BEGIN{RS=""; ORS="\n\n"}
         /(^|\n)Types:[^\n]*(^|[ \t])deb([ \t]|\n|$)/ && !/(^|\n)Types:[^\n]*deb-src/ {
           if ($0 ~ /(^|\n)Enabled:[ \t]*no/) next;
           sub(/(^|\n)Types:[^\n]*/, "\nTypes: deb-src"); sub(/^\n/, ""); print }' "$f" >>"$tmp"
  done
  local tmplist; tmplist=$(mktemp)
  for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list; do
    [ -f "$f" ] || continue
    [ "$f" = "${out%.sources}.list" ] && continue
    grep -E '^[[:space:]]*deb[[:space:]]' "$f" | sed -E 's/^[[:space:]]*deb[[:space:]]/deb-src /' >>"$tmplist" || true
  done
  if [ -s "$tmplist" ]; then $SUDO install -m 0644 "$tmplist" "${out%.sources}.list"; fi
  [ -s "$tmp" ] || [ -s "$tmplist" ] || die "found no deb lines in /etc/apt to mirror as deb-src"
  rm -f "$tmplist"
  if [ -s "$tmp" ]; then $SUDO install -m 0644 "$tmp" "$out"; fi
  rm -f "$tmp"
  $SUDO apt-get update -qq
}

fetch_source() {  # fetch_source <source package> <version> -> prints the source dir
  local src=$1 ver=$2 upstream
  upstream=${ver#*:}; upstream=${upstream%-*}
  local dir
  dir=$(find "$work" -maxdepth 1 -type d -name "${src}-${upstream%%+*}*" | head -n1)
  if [ -z "$dir" ] || [ ! -f "$dir/.meshmark-fetched" ]; then
    ensure_deb_src
    [ -n "$dir" ] && rm -rf "$dir"
    log "fetching source $src=$ver"
    (cd "$work" && apt-get source -qq "$src=$ver" >/dev/null) || die "apt-get source $src=$ver failed"
    dir=$(find "$work" -maxdepth 1 -type d -name "${src}-${upstream%%+*}*" | head -n1)
    [ -n "$dir" ] || die "source of $src not found under $work after apt-get source"
    touch "$dir/.meshmark-fetched"
  fi
  echo "$dir"
}

# ---- header-only dependencies
# (Debian's nlohmann/json.hpp includes the rest of its tree: copy all of it.)
rm -rf "$prefix/include/nlohmann"
cp -a /usr/include/nlohmann "$prefix/include/nlohmann"
cp -f /usr/include/tiny_gltf.h "$prefix/include/tiny_gltf.h"
# Draco's transcoder compiles tinygltf with its image loaders (stb).
cp -f /usr/include/stb/stb_image.h /usr/include/stb/stb_image_write.h "$prefix/include/"

jobs=${MESHMARK_JOBS:-2}
[ "$jobs" -le 2 ] 2>/dev/null || jobs=2
flags="-O2 -ffp-contract=off -fno-fast-math -fwasm-exceptions"

# ---- OpenMesh Core (static; OM_STATIC_BUILD so the reader/writer modules register)
if [ ! -f "$prefix/.openmesh-done" ]; then
  om_src=$(fetch_source openmesh "$om_ver")
  log "building OpenMesh Core from $om_src"
  rm -rf "$work/build-openmesh"
  emcmake cmake -S "$om_src" -B "$work/build-openmesh" -G "Unix Makefiles" \
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX="$prefix" \
    -DCMAKE_C_FLAGS="$flags -DOM_STATIC_BUILD" -DCMAKE_CXX_FLAGS="$flags -DOM_STATIC_BUILD" \
    -DBUILD_APPS=OFF -DOPENMESH_BUILD_SHARED=OFF -DOPENMESH_DOCS=OFF -DOPENMESH_BUILD_UNIT_TESTS=OFF \
    -DOPENMESH_BUILD_PYTHON_BINDINGS=OFF -DCMAKE_CXX_STANDARD=17 >"$work/openmesh-configure.log" 2>&1 \
    || { tail -n 30 "$work/openmesh-configure.log" >&2; die "OpenMesh configure failed (log: $work/openmesh-configure.log)"; }
  # OpenMesh's exported config names Core and Tools together, so both are built.
  { cmake --build "$work/build-openmesh" -j "$jobs" && cmake --install "$work/build-openmesh"; } \
    >"$work/openmesh-build.log" 2>&1 \
    || { tail -n 30 "$work/openmesh-build.log" >&2; die "OpenMesh build failed (log: $work/openmesh-build.log)"; }
  touch "$prefix/.openmesh-done"
fi

# ---- Draco (the static library only; no JS glue)
if [ ! -f "$prefix/.draco-done" ]; then
  dr_src=$(fetch_source draco "$dr_ver")
  log "building Draco from $dr_src"
  # Same features as Debian's native libdraco: attribute deduplication (which
  # Draco's CMake leaves out under Emscripten, though the transcoder API the
  # glTF code uses needs it) and the transcoder (C++17).
  perl -0pi -e 's/if\(NOT EMSCRIPTEN\)(\s*\n\s*# For now, enable deduplication)/if(TRUE)$1/' \
    "$dr_src/cmake/draco_options.cmake"
  grep -q 'if(TRUE)' "$dr_src/cmake/draco_options.cmake" || die "could not enable Draco's deduplication features"
  # Only the static library is needed: its command-line programs (which
  # recompile every source once more each) are neither built nor installed.
  sed -i -E 's/^([[:space:]]*)install\(TARGETS draco_(decoder|encoder|transcoder) /\1message(STATUS "meshmark: draco_\2 not installed") # /' \
    "$dr_src/cmake/draco_install.cmake"
  emcmake cmake -S "$dr_src" -B "$work/build-draco" -G "Unix Makefiles" \
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX="$prefix" \
    -DCMAKE_C_FLAGS="$flags" -DCMAKE_CXX_FLAGS="$flags" \
    -DDRACO_JS_GLUE=OFF -DDRACO_TESTS=OFF -DCMAKE_CXX_STANDARD=17 \
    -DDRACO_TRANSCODER_SUPPORTED=ON -DDRACO_EIGEN_PATH=/usr/include/eigen3 \
    -DDRACO_TINYGLTF_PATH="$prefix/include" -DDRACO_FILESYSTEM_PATH="$prefix/include" \
    >"$work/draco-configure.log" 2>&1 \
    || { tail -n 30 "$work/draco-configure.log" >&2; die "Draco configure failed (log: $work/draco-configure.log)"; }
  { cmake --build "$work/build-draco" -j "$jobs" --target draco_static && cmake --install "$work/build-draco"; } \
    >"$work/draco-build.log" 2>&1 \
    || { tail -n 30 "$work/draco-build.log" >&2; die "Draco build failed (log: $work/draco-build.log)"; }
  touch "$prefix/.draco-done"
fi

# ---- meshoptimizer (the static library: EXT_meshopt_compression's codec)
if [ ! -f "$prefix/.meshoptimizer-done" ]; then
  mo_src=$(fetch_source meshoptimizer "$mo_ver")
  log "building meshoptimizer from $mo_src"
  emcmake cmake -S "$mo_src" -B "$work/build-meshoptimizer" -G "Unix Makefiles" \
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX="$prefix" \
    -DCMAKE_C_FLAGS="$flags" -DCMAKE_CXX_FLAGS="$flags" \
    -DMESHOPT_BUILD_SHARED_LIBS=OFF -DMESHOPT_BUILD_DEMO=OFF -DMESHOPT_BUILD_GLTFPACK=OFF \
    >"$work/meshoptimizer-configure.log" 2>&1 \
    || { tail -n 30 "$work/meshoptimizer-configure.log" >&2; die "meshoptimizer configure failed (log: $work/meshoptimizer-configure.log)"; }
  { cmake --build "$work/build-meshoptimizer" -j "$jobs" && cmake --install "$work/build-meshoptimizer"; } \
    >"$work/meshoptimizer-build.log" 2>&1 \
    || { tail -n 30 "$work/meshoptimizer-build.log" >&2; die "meshoptimizer build failed (log: $work/meshoptimizer-build.log)"; }
  touch "$prefix/.meshoptimizer-done"
fi

# ---- libsodium (the static library: Ed25519 signatures and SHA-512 for records)
# Debian's source has no generated configure script: cmake/sodium-wasm
# compiles its C files directly (see there).
here=$(cd "$(dirname "$0")/.." && pwd)
so_done="$prefix/.sodium-done-$so_ver"
if [ ! -f "$so_done" ] || [ ! -f "$prefix/lib/libsodium.a" ]; then
  so_src=$(fetch_source libsodium "$so_ver")
  log "building libsodium from $so_src"
  rm -rf "$work/build-sodium"
  emcmake cmake -S "$here/cmake/sodium-wasm" -B "$work/build-sodium" -G "Unix Makefiles" \
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX="$prefix" -DSODIUM_SOURCE_DIR="$so_src" \
    >"$work/sodium-configure.log" 2>&1 \
    || { tail -n 30 "$work/sodium-configure.log" >&2; die "libsodium configure failed (log: $work/sodium-configure.log)"; }
  { cmake --build "$work/build-sodium" -j "$jobs" && cmake --install "$work/build-sodium"; } \
    >"$work/sodium-build.log" 2>&1 \
    || { tail -n 30 "$work/sodium-build.log" >&2; die "libsodium build failed (log: $work/sodium-build.log)"; }
  touch "$so_done"
fi

printf '%s' "$stamp_text" >"$stamp"
log "done: $prefix"
echo "$prefix"
