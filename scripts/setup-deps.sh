#!/usr/bin/env bash
# Installs what the build and the tests need on Debian 12, and nothing that is
# already there. Idempotent; quick when nothing is missing.
#   scripts/setup-deps.sh            native build + C/C++ tests
#   scripts/setup-deps.sh --python   also the Python venv (.venv) for the Python suites
#   scripts/setup-deps.sh --wasm     also Emscripten (+ the WASM build's sources)
#   scripts/setup-deps.sh --web      also Chromium + node packages for browser tests
#   scripts/setup-deps.sh --fuzz     also clang-14 with libFuzzer (make fuzz)
#   scripts/setup-deps.sh --all      everything
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)

want_python=0; want_wasm=0; want_web=0; want_fuzz=0
for a in "$@"; do
  case "$a" in
    --python) want_python=1 ;;
    --wasm) want_wasm=1 ;;
    --web) want_web=1 ;;
    --fuzz) want_fuzz=1 ;;
    --all) want_python=1; want_wasm=1; want_web=1; want_fuzz=1 ;;
    *) echo "setup-deps: unknown option $a" >&2; exit 2 ;;
  esac
done

pkgs=(build-essential cmake ninja-build pkg-config libeigen3-dev libopenmesh-dev libdraco-dev draco libmeshoptimizer-dev
      libtinygltf-dev nlohmann-json3-dev libstb-dev libgtest-dev libsodium-dev)
[ $want_python = 1 ] && pkgs+=(python3-venv)
[ $want_wasm = 1 ] && pkgs+=(emscripten nodejs)
[ $want_web = 1 ] && pkgs+=(chromium nodejs)
[ $want_fuzz = 1 ] && pkgs+=(clang-14 libclang-rt-14-dev)

missing=()
for p in "${pkgs[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup-deps: installing ${missing[*]}"
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

if [ $want_python = 1 ]; then
  "$here/scripts/setup-python.sh"
fi
if [ $want_web = 1 ] && [ -f "$here/tests/web/package.json" ]; then
  (cd "$here/tests/web" && { [ -d node_modules ] && [ node_modules -nt package.json ] || npm install --no-audit --no-fund --silent; })
fi
exit 0
