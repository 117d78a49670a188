#!/usr/bin/env bash
# make fuzz: each reader's libFuzzer target for FUZZ_SECONDS (default 60)
# under ASan + UBSan. Seeds are taken at run time (never copied into the
# repository): small files of each variant made by make_seeds.py, corpus files of the target's format up to 64 KB
# ($MESHMARK_CORPUS or ../shared/corpus), the hostile cases, the regressions,
# and for Draco a few corpus meshes encoded with draco_encoder. Findings are
# written to BUILD/fuzz-findings/TARGET/; the summary gives each target's
# executions. Usage: run-fuzz.sh BUILD [TARGET...]
set -u
here=$(cd "$(dirname "$0")" && pwd)
build=${1:?usage: run-fuzz.sh BUILD [TARGET...]}; shift
seconds=${FUZZ_SECONDS:-60}
hang=${FUZZ_TIMEOUT:-10}  # seconds one input may take; raise it on a loaded machine
corpus=${MESHMARK_CORPUS:-$here/../../../shared/corpus}
hostile=${MESHMARK_HOSTILE:-$here/../../../shared/hostile}
. "$here/targets.sh"
mkdir -p "$build"
[ $# -gt 0 ] && TARGETS="$*"
"$here/build.sh" libfuzzer "$build/fuzz-libfuzzer" >"$build/fuzz-libfuzzer.log" 2>&1 || { tail -30 "$build/fuzz-libfuzzer.log"; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 "$here/make_seeds.py" "$work/made"  # small valid files of every reader's variants
status=0
for t in $TARGETS; do
  seeds="$work/seeds-$t"; mkdir -p "$seeds" "$work/out-$t" "$build/fuzz-findings/$t"
  n=0
  while IFS= read -r f; do  # links, not copies
    [ "$(stat -c %s "$f")" -le 65536 ] || continue
    n=$((n + 1)); ln -s "$(readlink -f "$f")" "$seeds/$n-$(basename "$f")"
    [ $n -ge 300 ] && break
  done < <({ target_files "$t" "$work/made"; target_files "$t" "$corpus"; target_files "$t" "$hostile"; [ -d "$here/regressions/$t" ] && find "$here/regressions/$t" -type f; } | sort)
  if [ "$t" = draco ] && command -v draco_encoder >/dev/null; then
    for f in $(target_files obj "$corpus" | head -40); do
      [ "$(stat -c %s "$f")" -le 65536 ] || continue
      n=$((n + 1)); draco_encoder -i "$f" -o "$seeds/$n.drc" >/dev/null 2>&1 || true
    done
  fi
  t0=$(date +%s)
  "$build/fuzz-libfuzzer/fuzz_$t" -max_total_time="$seconds" -timeout="$hang" -rss_limit_mb=1024 -max_len=65536 \
      -print_final_stats=1 -artifact_prefix="$build/fuzz-findings/$t/" "$work/out-$t" "$seeds" >"$build/fuzz-$t.log" 2>&1
  rc=$?
  ran=$(( $(date +%s) - t0 ))
  execs=$(grep -m1 'stat::number_of_executed_units' "$build/fuzz-$t.log" | awk '{print $2}')
  found=$(ls "$build/fuzz-findings/$t" | wc -l)
  echo "fuzz_$t: ${execs:-?} executions in ${ran} s (of ${seconds}) from $n seeds, exit $rc, findings $found"
  for a in "$build/fuzz-findings/$t"/timeout-*; do  # a hang, or a stall of a loaded machine?
    [ -e "$a" ] || continue
    s0=$(date +%s%N); timeout "$hang" "$build/fuzz-libfuzzer/fuzz_$t" "$a" >/dev/null 2>&1; arc=$?
    echo "  $(basename "$a") run alone: exit $arc in $(( ($(date +%s%N) - s0) / 1000000 )) ms"
  done
  [ $rc = 0 ] && [ "$found" = 0 ] || status=1
done
exit $status
