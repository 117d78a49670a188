#!/usr/bin/env bash
# What the command-line program writes, and what it reads beside a glTF asset:
# a size-limited write of every output format fails and leaves nothing;
# interrupted embeds (SIGINT, SIGKILL at random points) leave nothing or a
# complete output with its record; a .gltf output never touches the input's
# files; symbolic links planted at outputs are replaced, not followed; buffer
# uris leading out of the asset's folder are refused; STL is marked end to end.
# Usage: run-write-tests.sh path/to/meshmark
set -u
MM=${1:?usage: run-write-tests.sh path/to/meshmark}
HERE=$(cd "$(dirname "$0")" && pwd)
CORPUS=${MESHMARK_CORPUS:-$(cd "$HERE/../../.." && pwd)/shared/corpus}
HOSTILE=${MESHMARK_HOSTILE:-$(cd "$HERE/../../.." && pwd)/shared/hostile}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0; fail=0
ok() { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAIL: $*" >&2; }
check() {  # check DESCRIPTION -- command...: the command must succeed
  local what=$1; shift 2
  if "$@"; then ok; else bad "$what"; fi
}
# run CODE DESCRIPTION -- command...: exit CODE, and for errors one stderr line
run() {
  local want=$1 what=$2; shift 3
  "$@" >"$T/out" 2>"$T/err"; local got=$?
  if [ "$got" = "$want" ]; then ok; else bad "$what: exit $got, wanted $want; stderr: $(head -c 300 "$T/err")"; fi
  if [ "$want" -ge 2 ]; then
    if grep -q '^meshmark: error: ' "$T/err" && [ "$(wc -l <"$T/err")" -eq 1 ]; then ok; else bad "$what: stderr: $(cat "$T/err")"; fi
  fi
}
empty_dir() { [ -z "$(ls -A "$1")" ]; }
fingerprint() { (cd "$1" && find . -type f -o -type l | LC_ALL=C sort | xargs -d '\n' sha256sum); }

STL="$HOSTILE/stl_spot_b.stl"
DRAGON="$CORPUS/classic/correspondence/dragon.obj"
SPOT="$HOSTILE/gltf_uri_outside_dir/a"
for f in "$STL" "$DRAGON" "$SPOT/spot.gltf"; do
  [ -f "$f" ] || { echo "FAIL: $f not found (set MESHMARK_CORPUS / MESHMARK_HOSTILE)"; echo "0 passed, 1 failed"; exit 1; }
done

# --- STL in, STL and OBJ out ------------------------------------------------
mkdir "$T/stl"
run 0 "binary STL -> STL" -- "$MM" embed "$STL" "$T/stl/m.stl" --record "$T/stl/m.stl.json" --seed 3
run 0 "detect the marked STL" -- "$MM" detect "$T/stl/m.stl" --record "$T/stl/m.stl.json"
run 0 "binary STL -> OBJ" -- "$MM" embed "$STL" "$T/stl/m.obj" --record "$T/stl/m.obj.json" --seed 3
run 0 "detect the marked OBJ" -- "$MM" detect "$T/stl/m.obj" --record "$T/stl/m.obj.json"
run 0 "OBJ -> ascii STL" -- "$MM" embed "$T/stl/m.obj" "$T/stl/a.stl" --record "$T/stl/a.json" --seed 4
head -c 5 "$T/stl/a.stl" | grep -q solid && ok || bad "OBJ -> STL is not ascii STL"
run 0 "ascii STL -> STL" -- "$MM" embed "$T/stl/a.stl" "$T/stl/b.stl" --record "$T/stl/b.json" --seed 5
run 0 "detect the marked ascii STL" -- "$MM" detect "$T/stl/b.stl" --record "$T/stl/b.json"
run 0 "recover STL" -- "$MM" recover "$T/stl/m.stl" "$T/stl/r.stl" --record "$T/stl/m.stl.json"

# --- a size-limited write, every output format -------------------------------
# A .gltf with one external buffer: the hostile case's asset without the
# buffer that leads out of its folder (scene.gltf + spot.bin).
mkdir "$T/spot"; cp "$SPOT/spot.bin" "$T/spot/"; chmod u+w "$T/spot/spot.bin"
python3 - "$SPOT/spot.gltf" "$T/spot/scene.gltf" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
d["buffers"] = d["buffers"][:1]
d["bufferViews"] = [v for v in d["bufferViews"] if v["buffer"] == 0]
json.dump(d, open(sys.argv[2], "w"))
PY
G="$T/spot/scene.gltf"
# `ulimit -f 64`: at most 64 KiB per file, SIGXFSZ ignored as a shell would.
limited() { ( trap '' XFSZ; ulimit -f "$1"; shift; exec "$@" ); }
for ext in obj ply off stl glb gltf; do
  mkdir "$T/lim-$ext"
  in=$STL
  case $ext in glb|gltf) in=$G ;; esac
  limited 64 "$MM" embed "$in" "$T/lim-$ext/o.$ext" --record "$T/lim-$ext/r.json" >"$T/out" 2>"$T/err"
  code=$?
  [ $code -ne 0 ] && ok || bad "$ext: a write beyond the size limit exits 0"
  grep -q "File too large" "$T/err" && ok || bad "$ext: message does not say why: $(cat "$T/err")"
  empty_dir "$T/lim-$ext" && ok || bad "$ext: a size-limited write left $(ls -A "$T/lim-$ext")"
done
# the record alone beyond the limit (4 KiB): nothing either
mkdir "$T/lim-rec"
limited 4 "$MM" embed "$STL" "$T/lim-rec/o.obj" --record "$T/lim-rec/r.json" >/dev/null 2>&1 && bad "record beyond the limit exits 0" || ok
empty_dir "$T/lim-rec" && ok || bad "record beyond the limit left $(ls -A "$T/lim-rec")"

# --- interrupted embeds --------------------------------------------------------
# A reference run gives the exact bytes every complete output must have.
mkdir "$T/ref"
"$MM" embed "$DRAGON" "$T/ref/o.ply" --record "$T/ref/r.json" --bits 101100111000 --seed 5 >/dev/null || bad "reference embed"
start=$(date +%s%N)
"$MM" embed "$DRAGON" "$T/ref/o2.ply" --record "$T/ref/r2.json" --bits 101100111000 --seed 5 >/dev/null
took_ms=$(( ($(date +%s%N) - start) / 1000000 ))
# Kills at random points over the whole run, a quarter of them in its last
# tenth, where the files are written.
RANDOM=24
interrupted=0; complete=0; leftovers_after_kill=0
for i in $(seq 1 50); do
  d="$T/sig$i"; mkdir "$d"
  sig=INT; [ $((i % 2)) = 0 ] && sig=KILL
  if [ $((i % 4)) -lt 2 ]; then at=$(( took_ms * 9 / 10 + RANDOM % (took_ms / 5 + 1) ))
  else at=$(( RANDOM % (took_ms + took_ms / 5 + 1) )); fi
  "$MM" embed "$DRAGON" "$d/o.ply" --record "$d/r.json" --bits 101100111000 --seed 5 >/dev/null 2>&1 &
  pid=$!
  sleep "$(printf '%d.%03d' $((at / 1000)) $((at % 1000)))"
  kill -s $sig $pid 2>/dev/null
  wait $pid 2>/dev/null
  if [ -e "$d/o.ply" ]; then
    complete=$((complete + 1))
    [ -e "$d/r.json" ] && ok || bad "$sig at ${at} ms: the marked file exists without its record"
    cmp -s "$d/o.ply" "$T/ref/o.ply" && ok || bad "$sig at ${at} ms: the marked file is not complete"
  else
    interrupted=$((interrupted + 1))
  fi
  if [ -e "$d/r.json" ]; then
    cmp -s "$d/r.json" "$T/ref/r.json" && ok || bad "$sig at ${at} ms: the record is not complete"
    [ $sig = KILL ] || [ -e "$d/o.ply" ] && ok || bad "$sig at ${at} ms: a record without its marked file"
  fi
  tmp=$(ls -A "$d" | grep -c 'tmp-meshmark')
  if [ $sig = INT ]; then
    [ "$tmp" = 0 ] && ok || bad "SIGINT at ${at} ms left temporary files: $(ls -A "$d")"
  else
    leftovers_after_kill=$((leftovers_after_kill + tmp))
  fi
done
echo "interrupted embeds: $interrupted left nothing, $complete complete with their record (run ${took_ms} ms; temporary files after SIGKILL: $leftovers_after_kill)"
[ $interrupted -gt 0 ] && [ $complete -gt 0 ] && ok || bad "the kills did not reach both sides of the write ($interrupted / $complete)"
# .glb: the asset and its record published together
"$MM" embed "$G" "$T/ref/s.glb" --record "$T/ref/s.json" --seed 2 >/dev/null || bad "reference glTF embed"
start=$(date +%s%N)
"$MM" embed "$G" "$T/ref/s2.glb" --record "$T/ref/s2.json" --seed 2 >/dev/null
took_ms=$(( ($(date +%s%N) - start) / 1000000 ))
for i in $(seq 1 10); do
  d="$T/gsig$i"; mkdir "$d"
  at=$(( took_ms * 8 / 10 + RANDOM % (took_ms * 3 / 10 + 1) ))
  "$MM" embed "$G" "$d/s.glb" --record "$d/s.json" --seed 2 >/dev/null 2>&1 &
  pid=$!
  sleep "$(printf '%d.%03d' $((at / 1000)) $((at % 1000)))"
  kill -s INT $pid 2>/dev/null
  wait $pid 2>/dev/null
  if [ -e "$d/s.glb" ]; then
    [ -e "$d/s.json" ] && cmp -s "$d/s.glb" "$T/ref/s.glb" && cmp -s "$d/s.json" "$T/ref/s.json" && ok ||
      bad "glb, SIGINT at ${at} ms: output without a complete record"
  else
    [ -e "$d/s.json" ] && bad "glb, SIGINT at ${at} ms: a record without its output" || ok
  fi
  ls -A "$d" | grep -q 'tmp-meshmark' && bad "glb, SIGINT at ${at} ms left temporary files" || ok
done

# --- a .gltf output never touches the input's files ------------------------
before=$(fingerprint "$T/spot")
# the output's side file would be the input's own buffer, with or without --force
run 2 "output stem = the input's buffer" -- "$MM" embed "$G" "$T/spot/spot.gltf" --record "$T/sd.json"
run 2 "the same with --force" -- "$MM" embed "$G" "$T/spot/spot.gltf" --record "$T/sd.json" --force
[ "$(fingerprint "$T/spot")" = "$before" ] && ok || bad "the input's folder changed"
[ ! -e "$T/sd.json" ] && ok || bad "a refused embed left its record"
# another name for the input's buffer (a hard link) is the same file
mkdir "$T/g2"; ln "$T/spot/spot.bin" "$T/g2/m.bin"
run 2 "output .bin is a hard link to the input's buffer" -- "$MM" embed "$G" "$T/g2/m.gltf" --record "$T/g2/m.json" --force
[ "$(fingerprint "$T/spot")" = "$before" ] && ok || bad "the input's buffer changed through a hard link"
# an existing side file is not replaced without --force
mkdir "$T/g3"; echo keep >"$T/g3/m.bin"
run 2 "existing OUT.bin without --force" -- "$MM" embed "$G" "$T/g3/m.gltf" --record "$T/g3/m.json"
[ "$(cat "$T/g3/m.bin")" = keep ] && [ ! -e "$T/g3/m.gltf" ] && [ ! -e "$T/g3/m.json" ] && ok || bad "OUT.bin replaced without --force"
run 0 "existing OUT.bin with --force" -- "$MM" embed "$G" "$T/g3/m.gltf" --record "$T/g3/m.json" --force
! grep -qx keep "$T/g3/m.bin" && ok || bad "--force did not replace OUT.bin"
run 0 "detect the .gltf output" -- "$MM" detect "$T/g3/m.gltf" --record "$T/g3/m.json"
# the record cannot be written: neither out.gltf nor out.bin stays
mkdir "$T/g4"
run 3 "record in a missing folder" -- "$MM" embed "$G" "$T/g4/m.gltf" --record "$T/g4/no/such/r.json"
empty_dir "$T/g4" && ok || bad "a failed record left $(ls -A "$T/g4")"
[ "$(fingerprint "$T/spot")" = "$before" ] && ok || bad "the input's folder changed"

# --- planted symbolic links are replaced, never followed ---------------------
mkdir "$T/ln"; echo victim >"$T/ln/victim"
ln -s "$T/ln/victim" "$T/ln/o.obj"; ln -s "$T/ln/victim" "$T/ln/r.json"
run 2 "symlink at the output without --force" -- "$MM" embed "$STL" "$T/ln/o.obj" --record "$T/ln/r.json"
run 0 "symlink at the output with --force" -- "$MM" embed "$STL" "$T/ln/o.obj" --record "$T/ln/r.json" --force
[ "$(cat "$T/ln/victim")" = victim ] && ok || bad "the symlink's target was written"
[ -f "$T/ln/o.obj" ] && [ ! -L "$T/ln/o.obj" ] && [ ! -L "$T/ln/r.json" ] && ok || bad "the output is still a symlink"
# a symlink to the input at the output is the input
ln -s "$STL" "$T/ln/in.stl"
run 2 "output is a symlink to the input" -- "$MM" embed "$STL" "$T/ln/in.stl" --record "$T/ln/r2.json" --force
[ -L "$T/ln/in.stl" ] && ok || bad "the link to the input was replaced"
ls -A "$T/ln" | grep -q 'tmp-meshmark' && bad "temporary files left in $T/ln" || ok

# --- buffer uris outside the asset's folder ----------------------------------
mkdir "$T/uri"
run 3 "uri ../../secret.txt" -- "$MM" embed "$HOSTILE/gltf_uri_outside_dir/a/spot.gltf" "$T/uri/o.glb" --record "$T/uri/r.json"
grep -q "outside\|climbs" "$T/err" && ok || bad "the message does not say the uri leads out: $(cat "$T/err")"
empty_dir "$T/uri" && ok || bad "a refused asset left $(ls -A "$T/uri")"
run 3 "info on the same asset" -- "$MM" info "$HOSTILE/gltf_uri_outside_dir/a/spot.gltf"
run 0 "the same with --resource-dir allowing the folder" -- "$MM" info "$HOSTILE/gltf_uri_outside_dir/a/spot.gltf" --resource-dir "$HOSTILE"
# an absolute uri, and a symlink inside the folder that leads out
mkdir "$T/uri/abs" "$T/uri/lnk"
sed "s|spot.bin|$T/spot/spot.bin|" "$G" >"$T/uri/abs/a.gltf"
run 3 "absolute uri" -- "$MM" info "$T/uri/abs/a.gltf"
cp "$G" "$T/uri/lnk/a.gltf"; ln -s "$T/spot/spot.bin" "$T/uri/lnk/spot.bin"
run 3 "symlink leading out of the folder" -- "$MM" info "$T/uri/lnk/a.gltf"
run 0 "the same with --resource-dir" -- "$MM" info "$T/uri/lnk/a.gltf" --resource-dir "$T/spot"

echo "$pass passed, $fail failed"
[ "$fail" = 0 ]
