#!/usr/bin/env bash
# Creates .venv with the Python packages the Python suites and the evaluation
# use (requirements in scripts/requirements-dev.txt). Reinstalls only when that
# file changes.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
venv="$here/.venv"
req="$here/scripts/requirements-dev.txt"
req_eval="$here/scripts/requirements-eval.txt"
py=${PYTHON:-python3}
if [ ! -x "$venv/bin/python" ]; then
  "$py" -m venv "$venv"
fi
stamp="$venv/.req-$(cat "$req" "$req_eval" | sha256sum | cut -c1-16)"
if [ ! -f "$stamp" ]; then
  "$venv/bin/python" -m pip install -q --upgrade pip
  "$venv/bin/python" -m pip install -q -r "$req" -r "$req_eval"
  rm -f "$venv"/.req-*; touch "$stamp"
fi
# The evaluation (tools/meshmark_eval) is a tool of the repository, not part of
# the wheel: the venv finds it through a path file.
site=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
echo "$here/tools" > "$site/meshmark-tools.pth"
