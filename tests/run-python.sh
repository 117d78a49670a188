#!/usr/bin/env bash
# The Python package's suite (called by `make test` with the native build dir).
#  1. the venv (.venv) with scripts/requirements-dev.txt (scripts/setup-deps.sh --python)
#  2. pip install . into it (incremental: scikit-build-core keeps build-py/<wheel tag>)
#  3. pytest tests/python (MESHMARK_CLI = the native program, for the parity tests)
#  4. pip wheel, auditwheel repair where the platform allows, install the wheel
#     into a fresh venv and import it there
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-build}
case "$build" in /*) ;; *) build="$here/$build" ;; esac
cd "$here"

"$here/scripts/setup-deps.sh" --python
py="$here/.venv/bin/python"
export PATH="$here/.venv/bin:$PATH"
export CMAKE_BUILD_PARALLEL_LEVEL=${CMAKE_BUILD_PARALLEL_LEVEL:-2}
export MESHMARK_CORPUS=${MESHMARK_CORPUS:-$(cd "$here/.." && pwd)/shared/corpus}
[ -x "$build/bin/meshmark" ] && export MESHMARK_CLI="$build/bin/meshmark"

echo "python suite: building and installing the package (pip install .)"
t0=$(date +%s)
"$py" -m pip install -q --no-build-isolation --no-deps . \
  || { echo "python suite: pip install . failed"; exit 1; }
echo "python suite: installed in $(( $(date +%s) - t0 )) s"

rc=0
(cd "$here/tests/python" && "$py" -m pytest -q -p no:cacheprovider .) || rc=$?

echo "python suite: wheel in a clean venv"
dist="$here/build-py/dist"; wheelhouse="$here/build-py/wheelhouse"; clean="$here/build-py/venv-clean"
rm -rf "$dist" "$wheelhouse"
"$py" -m pip wheel -q --no-build-isolation --no-deps -w "$dist" . || { echo "python suite: pip wheel failed"; exit 1; }
wheel=$(ls "$dist"/meshmark-*.whl)
if "$here/.venv/bin/auditwheel" repair -w "$wheelhouse" "$wheel" >"$here/build-py/auditwheel.log" 2>&1; then
  wheel=$(ls "$wheelhouse"/meshmark-*.whl)
  echo "python suite: auditwheel repaired: $(basename "$wheel")"
else
  echo "python suite: auditwheel repair not possible here (see build-py/auditwheel.log); testing the plain wheel $(basename "$wheel")"
fi
rm -rf "$clean"
"${PYTHON:-python3}" -m venv "$clean"
"$clean/bin/python" -m pip install -q "$wheel"
(cd / && "$clean/bin/python" -c "
import meshmark, numpy as np, os
v = np.array([[0,0,0],[1,0,0],[0,1,0],[0,0,1]], float); f = np.array([[0,2,1],[0,1,3],[0,3,2],[1,2,3]])
a = meshmark.info(v, f)
pkg = os.path.dirname(meshmark.__file__)
assert os.path.isfile(os.path.join(pkg, 'py.typed')) and os.path.isfile(os.path.join(pkg, '_core.pyi'))
print('clean venv: import meshmark', meshmark.__version__, 'from', pkg, '| info on a tetrahedron: capacity', a.capacity)
") && "$clean/bin/meshmark" version \
  || { echo "python suite: the wheel does not import in a clean venv"; rc=1; }
exit $rc
