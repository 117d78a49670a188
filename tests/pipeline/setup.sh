#!/usr/bin/env bash
# Installs the pipeline gauntlet's tools: node and npm (Debian), then
# glTF-Transform's CLI and gltfpack from npm (pinned in package-lock.json)
# into tests/pipeline/node_modules. Idempotent; quick when nothing is missing.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
need=()
command -v node >/dev/null 2>&1 || need+=(nodejs)
command -v npm >/dev/null 2>&1 || need+=(npm)
if [ ${#need[@]} -gt 0 ]; then
  echo "tests/pipeline/setup.sh: installing ${need[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi
cd "$here"
if [ ! -x node_modules/.bin/gltf-transform ] || [ ! -x node_modules/.bin/gltfpack ] \
   || [ package-lock.json -nt node_modules/.meshmark-stamp ]; then
  npm ci --no-audit --no-fund --silent
  touch node_modules/.meshmark-stamp
fi
