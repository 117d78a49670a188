#!/usr/bin/env bash
# Claims a stranger cannot make (issue 23, docs/claims.md), through the CLI:
# a forger marks someone else's mesh, throws the output away, edits the
# record (checksum made anew) and asks `detect` about the untouched mesh.
# Usage: run-claims-tests.sh path/to/meshmark
set -u
MM=${1:?usage: run-claims-tests.sh path/to/meshmark}
FIX="$(dirname "$MM")/meshmark-fixture"
EDIT="$(dirname "$0")/edit_record.py"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0; fail=0
ok() { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAIL: $*" >&2; }
expect_exit() {  # expect_exit CODE DESCRIPTION -- command...
  local want=$1 what=$2; shift 3
  "$@" >"$T/out" 2>"$T/err"; local got=$?
  if [ "$got" = "$want" ]; then ok; else bad "$what: exit $got, wanted $want; stderr: $(head -c 300 "$T/err")"; fi
  if [ "$want" -ge 2 ]; then
    if grep -q '^meshmark: error: ' "$T/err" && [ "$(wc -l <"$T/err")" -eq 1 ]; then ok; else bad "$what: stderr is not one 'meshmark: error:' line: $(cat "$T/err")"; fi
  fi
}

"$FIX" bumpy "$T/stranger.obj"
expect_exit 0 "forger's embed" -- "$MM" embed "$T/stranger.obj" "$T/discarded.obj" --record "$T/forger.json" --seed 11
expect_exit 0 "the forger's own output reads detected" -- "$MM" detect "$T/discarded.obj" --record "$T/forger.json"
expect_exit 1 "the stranger's mesh with the forger's record" -- "$MM" detect "$T/stranger.obj" --record "$T/forger.json"

# The record cannot choose the detector's threshold.
python3 "$EDIT" "$T/forger.json" "$T/alpha.json" alpha-one && ok || bad "edit alpha-one"
expect_exit 1 "alpha_detect 1 in the record" -- "$MM" detect "$T/stranger.obj" --record "$T/alpha.json"
grep -q "no watermark found" "$T/out" && ok || bad "alpha forgery: $(cat "$T/out")"
# Forgeries 2 and 3: salient values fitted where a 1 is embedded, or nothing
# embedded and the mask set to the code bits. Format 6 derives the keyed
# pattern from a commitment to the recorded values, so both are refused
# (exit 3, one line naming the field); before it both read DETECTED.
for edit in divide-salient mask-to-code; do
  python3 "$EDIT" "$T/forger.json" "$T/$edit.json" "$edit" && ok || bad "edit $edit"
  expect_exit 3 "$edit on the stranger's mesh" -- "$MM" detect "$T/stranger.obj" --record "$T/$edit.json"
  grep -q "disagrees with the key derived" "$T/err" && ok || bad "$edit message: $(cat "$T/err")"
  grep -q "DETECTED" "$T/out" && bad "$edit: the stranger's mesh reads DETECTED" || ok
done
# The detector's --alpha decides: the genuine mark is not detected below its p-value.
expect_exit 1 "--alpha below the mark's p-value" -- "$MM" detect "$T/discarded.obj" --record "$T/forger.json" --alpha 1e-12
expect_exit 2 "--alpha out of range" -- "$MM" detect "$T/discarded.obj" --record "$T/forger.json" --alpha 1

# A dispute's check: the stranger's mesh is the original of the forger's
# record (he marked it), the discarded marked copy is not.
expect_exit 0 "verify-original, the original" -- "$MM" verify-original "$T/stranger.obj" "$T/forger.json"
grep -q "the original of this record" "$T/out" && ok || bad "verify-original output: $(cat "$T/out")"
expect_exit 1 "verify-original, another mesh" -- "$MM" verify-original "$T/discarded.obj" "$T/forger.json"
grep -q "NOT the original" "$T/out" && ok || bad "verify-original other: $(cat "$T/out")"
# recover takes the detector's --alpha too.
expect_exit 0 "recover --alpha" -- "$MM" recover "$T/discarded.obj" "$T/recovered.obj" --record "$T/forger.json" --alpha 0.01
expect_exit 2 "recover --alpha out of range" -- "$MM" recover "$T/discarded.obj" "$T/recovered2.obj" --record "$T/forger.json" --alpha 2

# --- signed records -----------------------------------------------------------
expect_exit 0 "keygen" -- "$MM" keygen "$T/owner.key"
[ -s "$T/owner.key" ] && [ -s "$T/owner.key.pub" ] && ok || bad "keygen did not write both files"
[ "$(stat -c %a "$T/owner.key")" = 600 ] && ok || bad "secret key mode $(stat -c %a "$T/owner.key")"
fp=$(sed -n 's/^key \(ed25519:[0-9a-f]\{16\}\):.*/\1/p' "$T/out")
[ -n "$fp" ] && ok || bad "keygen output: $(cat "$T/out")"
expect_exit 2 "keygen over an existing key" -- "$MM" keygen "$T/owner.key"
expect_exit 0 "keygen, other key" -- "$MM" keygen "$T/other.key" "$T/other.pub"
expect_exit 0 "signed embed" -- "$MM" embed "$T/stranger.obj" "$T/signed.obj" --record "$T/signed.json" --seed 11 --sign "$T/owner.key"
grep -q "record signed by $fp" "$T/out" && ok || bad "signed embed output: $(cat "$T/out")"
expect_exit 0 "detect signed" -- "$MM" detect "$T/signed.obj" --record "$T/signed.json"
grep -q "signed by $fp" "$T/out" && ok || bad "detect does not name the signer: $(cat "$T/out")"
expect_exit 0 "detect --trust the signer" -- "$MM" detect "$T/signed.obj" --record "$T/signed.json" --trust "$T/owner.key.pub"
grep -q "the signer is the trusted key $fp" "$T/out" && ok || bad "trusted line: $(cat "$T/out")"
expect_exit 1 "detect --trust another key" -- "$MM" detect "$T/signed.obj" --record "$T/signed.json" --trust "$T/other.pub"
grep -q "NOT signed by the trusted key" "$T/out" && ok || bad "untrusted line: $(cat "$T/out")"
expect_exit 0 "detect --json signed" -- "$MM" detect "$T/signed.obj" --record "$T/signed.json" --json --trust "$T/owner.key.pub"
python3 -c "import json,sys; j=json.load(open('$T/out')); assert j['signer']=='$fp' and j['trusted'] is True, j" && ok || bad "json signer: $(head -c 300 "$T/out")"
expect_exit 1 "unsigned record with --trust" -- "$MM" detect "$T/discarded.obj" --record "$T/forger.json" --trust "$T/owner.key.pub"
grep -q "unsigned record" "$T/out" && ok || bad "unsigned line: $(cat "$T/out")"
# A signed record edited after signing (checksum made anew) is refused.
python3 "$EDIT" "$T/signed.json" "$T/signed-edited.json" divide-salient && ok || bad "edit divide-salient"
expect_exit 3 "edited signed record" -- "$MM" detect "$T/stranger.obj" --record "$T/signed-edited.json"
grep -q "signature does not verify" "$T/err" && ok || bad "edited signed record message: $(cat "$T/err")"
echo "not a key" > "$T/bad.key"
expect_exit 3 "embed --sign with a bad key file" -- "$MM" embed "$T/stranger.obj" "$T/o.obj" --record "$T/o.json" --sign "$T/bad.key"
[ ! -e "$T/o.obj" ] && [ ! -e "$T/o.json" ] && ok || bad "output left after a bad key"
expect_exit 3 "detect --trust with a secret key file" -- "$MM" detect "$T/signed.obj" --record "$T/signed.json" --trust "$T/owner.key"

echo "$pass passed, $fail failed"
[ "$fail" = 0 ]
