#!/usr/bin/env bash
# Installs what the glTF tests need beyond scripts/setup-deps.sh: npm (Debian)
# and the Khronos glTF validator (npm gltf-validator, pinned in package.json)
# into tests/gltf/node_modules. Idempotent; quick when nothing is missing.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
need=()
command -v node >/dev/null 2>&1 || need+=(nodejs)
command -v npm >/dev/null 2>&1 || need+=(npm)
command -v draco_transcoder >/dev/null 2>&1 || need+=(draco)
if [ ${#need[@]} -gt 0 ]; then
  echo "tests/gltf/setup.sh: installing ${need[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi
cd "$here"
if [ ! -f node_modules/gltf-validator/package.json ] || [ package.json -nt node_modules/.meshmark-stamp ]; then
  npm install --no-audit --no-fund --silent --no-package-lock
  touch node_modules/.meshmark-stamp
fi
