#!/usr/bin/env bash
# The readers built with AddressSanitizer and UBSan (gcc), run once over every
# hostile-input case (../shared/hostile or $MESHMARK_HOSTILE) and every fuzz
# regression (tests/fuzz/regressions/TARGET/): a sanitizer report, a crash or
# an exception other than meshmark::Error fails. Usage: run-sanitized.sh BUILD
set -u
here=$(cd "$(dirname "$0")" && pwd)
build=${1:?usage: run-sanitized.sh BUILD}
hostile=${MESHMARK_HOSTILE:-$here/../../../shared/hostile}
. "$here/targets.sh"
[ -d "$hostile" ] || { echo "FAIL: hostile cases not found at $hostile (set MESHMARK_HOSTILE)"; exit 1; }
"$here/build.sh" driver "$build/fuzz-driver" >"$build/fuzz-driver.log" 2>&1 || { tail -30 "$build/fuzz-driver.log"; echo "FAIL: sanitizer build"; exit 1; }
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
pass=0; fail=0
for t in $TARGETS; do
  mapfile -t files < <({ target_files "$t" "$hostile"; [ -d "$here/regressions/$t" ] && find "$here/regressions/$t" -type f; } | sort)
  [ ${#files[@]} -gt 0 ] || continue
  if "$build/fuzz-driver/fuzz_$t" "${files[@]}" >"$build/fuzz-$t.out" 2>&1 && ! grep -q "Sanitizer\|runtime error" "$build/fuzz-$t.out"; then
    pass=$((pass + 1)); echo "ok: fuzz_$t over ${#files[@]} files"
  else
    fail=$((fail + 1)); echo "FAIL: fuzz_$t: $(grep -m3 "ERROR\|runtime error\|terminate" "$build/fuzz-$t.out")"
  fi
done
echo "sanitized readers: $pass passed, $fail failed"
[ $fail = 0 ]
