// WASM vs native: on corpus assets, the module and the native CLI read the
// same bits, reach the same decision and compute the same salient values (to
// REL_TOL), a record made natively verifies in WASM, a record made in WASM
// verifies natively, and the same embedding gives the same record on both.
// The native CLI must be built from the same sources as the module (make test
// builds both from the working tree).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { copyFileSync, readFileSync, writeFileSync } from 'node:fs';
import { basename, extname, join } from 'node:path';
import {
  REL_TOL, corpusFile, haveNative, loadModule, native, nativeBin, nativeDetect, nativeRequired,
  readBytes, relDiff, repo, tempDir,
} from './helpers.mjs';

const ABS_TOL = 1e-12; // for values that are zero up to rounding (e.g. an alignment offset)

const mm = await loadModule();
const skip = !haveNative && !nativeRequired
  ? `native CLI not found at ${nativeBin} (run make build, or set MESHMARK_NATIVE_BIN)` : false;
if (nativeRequired && !haveNative) throw new Error(`MESHMARK_NATIVE_BIN=${nativeBin} does not exist`);

// 12-bit payloads: a p-value below the default alpha (1e-3) needs at least 10 bits.
const assets = [
  { rel: 'classic/correspondence/dragon.obj', bits: '101100111000', seed: '7' },
  { rel: 'classic/libigl/bunny.off', bits: '011010011101', seed: '11' },
  { rel: 'classic/alecjacobson/spot.obj', bits: '110001011010', seed: '3' },
  { rel: 'classic/threedscans/tennyson_10k.glb', bits: '100110101100', seed: '5', gltf: true },
  { rel: 'draco/threedscans_einstein.glb', bits: '010111001011', seed: '9', gltf: true },
  // 19 meshes, none holding 12 bits: one whole-asset mark (docs/gltf.md)
  { rel: 'game/RobotExpressive.glb', bits: '101100111000', seed: '7', gltf: true },
];

// Deep comparison: same keys, same strings/booleans, numbers within tol.
let maxRel = 0;
function sameValues(n, w, path, diffs, tol = REL_TOL) {
  if (typeof n === 'number' && typeof w === 'number') {
    if (Math.abs(n - w) > ABS_TOL) maxRel = Math.max(maxRel, relDiff(n, w));
    if (!(Math.abs(n - w) <= tol * Math.max(Math.abs(n), Math.abs(w)) + ABS_TOL)) {
      diffs.push(`${path}: native ${n} vs wasm ${w} (rel ${relDiff(n, w).toExponential(2)})`);
    }
    return;
  }
  if (Array.isArray(n) && Array.isArray(w)) {
    if (n.length !== w.length) { diffs.push(`${path}: length ${n.length} vs ${w.length}`); return; }
    n.forEach((x, i) => sameValues(x, w[i], `${path}[${i}]`, diffs, tol));
    return;
  }
  if (n && w && typeof n === 'object' && typeof w === 'object') {
    const keys = new Set([...Object.keys(n), ...Object.keys(w)]);
    for (const k of keys) {
      if (k === 'checksum') continue; // a hash of the text: equal only if every last bit is
      if (!(k in n) || !(k in w)) { diffs.push(`${path}.${k}: present only in ${k in n ? 'native' : 'wasm'}`); continue; }
      sameValues(n[k], w[k], `${path}.${k}`, diffs, tol);
    }
    return;
  }
  if (n !== w) diffs.push(`${path}: native ${JSON.stringify(n)} vs wasm ${JSON.stringify(w)}`);
}

function assertSame(n, w, what, tol = REL_TOL) {
  const diffs = [];
  sameValues(n, w, what, diffs, tol);
  assert.deepEqual(diffs, [], `${what} differs:\n${diffs.slice(0, 20).join('\n')}`);
}

// The wrapper lifts an asset report's `overall` fields to the top; undo that
// for a like-for-like comparison with the CLI's JSON.
function unlift(w, n) {
  if (n.kind !== 'meshmark-asset-report') return w;
  const out = {};
  for (const k of Object.keys(n)) out[k] = w[k];
  return out;
}

function salientValues(report) {
  const per = report.per_patch || (report.meshes || []).flatMap((m) => m.report.per_patch);
  return per.map((p) => p.salient_found);
}

for (const a of assets) {
  test(`native and WASM agree on ${a.rel}`, { skip }, async (t) => {
    if (a.gltf && !mm.hasGltf) {
      assert.fail('this module was built without glTF support, but the library has it');
    }
    maxRel = 0;
    const dir = tempDir(basename(a.rel, extname(a.rel)));
    const ext = extname(a.rel);
    const input = join(dir, `in${ext}`);
    copyFileSync(corpusFile(a.rel), input);
    const inBytes = readBytes(input);

    // 1. a record made natively verifies in WASM, with the same report
    const nOut = join(dir, `native-marked${ext}`);
    const nRec = join(dir, 'native-record.json');
    const e = native(['embed', input, nOut, '--record', nRec, '--bits', a.bits, '--seed', a.seed, '--force']);
    assert.equal(e.status, 0, `native embed failed: ${e.stderr}`);
    const nRecText = readFileSync(nRec, 'utf8');
    const nRep = nativeDetect(nOut, nRec);
    const wRep = mm.detect(readBytes(nOut), nRecText);
    assert.equal(nRep.detected, true, 'native detects its own mark');
    assert.equal(wRep.detected, true, 'WASM detects the native mark');
    assert.equal(wRep.bits, a.bits);
    assert.equal(wRep.bits, nRep.bits ?? nRep.overall.bits);
    assertSame(nRep, unlift(wRep, nRep), 'report on the native-marked file');
    const sv = salientValues(wRep);
    assert.ok(sv.length >= a.bits.length && sv.some((x) => x > 0), 'salient values were compared');

    // 2. a record made in WASM verifies natively
    const w = mm.embed(inBytes, { bits: a.bits, seed: a.seed });
    const wOut = join(dir, `wasm-marked${ext}`);
    const wRec = join(dir, 'wasm-record.json');
    writeFileSync(wOut, w.bytes);
    writeFileSync(wRec, w.record);
    const nOnW = nativeDetect(wOut, wRec);
    assert.equal(nOnW.detected, true, 'native detects the WASM mark');
    assert.equal(nOnW.bits ?? nOnW.overall.bits, a.bits);
    const wOnW = mm.detect(w.bytes, w.record);
    assertSame(nOnW, unlift(wOnW, nOnW), 'report on the WASM-marked file');

    // 3. the same embedding on both sides gives the same record
    const reportMaxSoFar = maxRel;
    maxRel = 0;
    assertSame(JSON.parse(nRecText), JSON.parse(w.record), 'record');
    const recordIdentical = nRecText.trim() === w.record.trim();
    if (a.gltf) {
      // one glTF writer on both sides: the marked assets are the same bytes
      assert.ok(Buffer.compare(readFileSync(nOut), Buffer.from(w.bytes)) === 0,
        'the WASM-marked asset differs from the native-marked one');
    }
    const recordMax = maxRel;
    maxRel = reportMaxSoFar;

    // 4. the unmarked original: the same "not detected" on both sides
    const nOrig = nativeDetect(input, nRec);
    const wOrig = mm.detect(inBytes, nRecText);
    assert.equal(nOrig.detected, false);
    assert.equal(wOrig.detected, false);
    assertSame(nOrig, unlift(wOrig, nOrig), 'report on the original');
    t.diagnostic(`${a.rel}: bits ${wRep.bits}, p ${wRep.p_value.toExponential(2)}, ` +
      `${sv.length} salient values; largest relative difference: reports ${maxRel.toExponential(2)} ` +
      `(tol ${REL_TOL}), records ${recordMax.toExponential(2)}; record text identical: ${recordIdentical}`);
  });
}

// A signed record made natively verifies in WASM and names its signer; the
// issue's forgery 2 of it (salient values fitted, checksum and signature
// left as the forger can make them: here unsigned) is refused in WASM as in
// the native reader, because the keyed pattern no longer derives from it.
test('a natively signed record verifies in WASM; a fitted one is refused', { skip }, () => {
  const dir = tempDir('claims');
  const input = join(dir, 'in.obj');
  copyFileSync(corpusFile('classic/alecjacobson/spot.obj'), input);
  const key = join(dir, 'owner.key');
  const k = native(['keygen', key]);
  assert.equal(k.status, 0, `keygen failed: ${k.stderr}`);
  const fingerprint = /key (ed25519:[0-9a-f]{16})/.exec(k.stdout)[1];
  const out = join(dir, 'marked.obj');
  const rec = join(dir, 'signed.json');
  const e = native(['embed', input, out, '--record', rec, '--bits', '110001011010', '--seed', '3', '--sign', key, '--force']);
  assert.equal(e.status, 0, `native signed embed failed: ${e.stderr}`);
  const hit = mm.detect(readBytes(out), readFileSync(rec, 'utf8'));
  assert.equal(hit.detected, true);
  assert.equal(hit.signer, fingerprint, 'WASM names the signer');
  const plain = join(dir, 'plain.json');
  assert.equal(native(['embed', input, join(dir, 'm2.obj'), '--record', plain, '--seed', '3', '--force']).status, 0);
  const forged = join(dir, 'forged.json');
  const edit = spawnSync('python3', [join(repo, 'tests', 'cli', 'edit_record.py'), plain, forged, 'divide-salient'],
    { encoding: 'utf8' });
  assert.equal(edit.status, 0, `edit_record.py failed: ${edit.stderr}`);
  assert.throws(() => mm.detect(readBytes(input), readFileSync(forged, 'utf8')),
    (err) => err.code === 'invalid_record' && /disagrees with the key derived/.test(err.message));
  assert.equal(native(['detect', input, '--record', forged]).status, 3);
});
