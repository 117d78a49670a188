// The WASM module on its own: loads, sniffs formats, reads corpus meshes with
// the counts the corpus manifest states, and turns bad input into
// MeshmarkErrors that name the problem (no crash, module still usable after).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { corpus, corpusFile, loadModule, pkgDir, readBytes } from './helpers.mjs';

const mm = await loadModule();
const manifest = JSON.parse(readFileSync(join(corpus, 'manifest.json'), 'utf8'));
const entry = (rel) => manifest.find((e) => e.path === rel);

test('version matches the package version', () => {
  const pkg = JSON.parse(readFileSync(join(pkgDir, 'package.json'), 'utf8'));
  assert.equal(mm.version, pkg.version);
  assert.match(mm.version, /^\d+\.\d+\.\d+$/);
});

test('sniff tells formats apart from their bytes', () => {
  assert.equal(mm.sniff(readBytes(corpusFile('classic/correspondence/dragon.obj'))), 'obj');
  assert.equal(mm.sniff(readBytes(corpusFile('classic/libigl/bunny.off'))), 'off');
  assert.equal(mm.sniff(readBytes(corpusFile('classic/alecjacobson/horse.ply'))), 'ply');
  assert.equal(mm.sniff(readBytes(corpusFile('classic/threedscans/tennyson_10k.glb'))), 'glb');
  assert.equal(mm.sniff(new TextEncoder().encode('hello world')), '');
});

for (const rel of ['classic/correspondence/dragon.obj', 'classic/libigl/bunny.off', 'classic/alecjacobson/horse.ply']) {
  test(`info on ${rel} reports the manifest's vertex and face counts`, () => {
    const info = mm.info(readBytes(corpusFile(rel)));
    const e = entry(rel);
    assert.ok(e, `${rel} in manifest`);
    assert.equal(info.vertices, e.V);
    assert.equal(info.faces, e.F);
    assert.equal(info.components, e.components);
    assert.ok(info.capacity >= 1, `capacity ${info.capacity}`);
    assert.equal(info.patches.length >= info.capacity, true);
  });
}

test('analyze returns typed arrays sized to the mesh, labels in patch range', () => {
  const rel = 'classic/correspondence/kitten.obj';
  const a = mm.analyze(readBytes(corpusFile(rel)));
  assert.equal(a.format, 'obj');
  assert.equal(a.meshes.length, 1);
  const m = a.meshes[0];
  const e = entry(rel);
  assert.ok(m.positions instanceof Float32Array);
  assert.ok(m.faces instanceof Uint32Array);
  assert.ok(m.labels instanceof Int32Array);
  assert.equal(m.positions.length, 3 * e.V);
  assert.equal(m.faces.length, 3 * e.F);
  assert.equal(m.labels.length, e.V);
  const npatch = m.summary.patches.length;
  assert.ok(npatch > 0);
  let inside = 0;
  for (const l of m.labels) {
    assert.ok(l >= -1 && l < npatch, `label ${l}`);
    if (l >= 0) inside++;
  }
  assert.equal(inside, m.summary.patches.reduce((s, p) => s + p.vertices, 0));
  for (const f of m.faces) assert.ok(f < e.V);
});

test('analyze on a multi-mesh glTF: one entry per glTF mesh, with arrays or a reason', () => {
  const bytes = readBytes(corpusFile('game/kenney_alien.glb'));
  const info = mm.info(bytes);
  const a = mm.analyze(bytes);
  assert.equal(a.format, 'glb');
  assert.equal(a.meshes.length, info.meshes.length);
  a.meshes.forEach((m, i) => {
    assert.equal(m.index, info.meshes[i].mesh);
    if (m.unusable !== undefined) {
      assert.equal(typeof m.unusable, 'string');
      assert.ok(m.unusable.length > 0);
    } else {
      assert.equal(m.positions.length, 3 * info.meshes[i].vertices);
      assert.equal(m.labels.length, info.meshes[i].vertices);
      assert.equal(m.faces.length, 3 * info.meshes[i].faces);
    }
  });
});

test('garbage bytes: invalid_mesh error, then the module still works', () => {
  assert.throws(() => mm.info(new Uint8Array([1, 2, 3, 4, 5])),
    (e) => e.name === 'MeshmarkError' && e.code === 'invalid_mesh' && /unrecognised input/.test(e.message));
  const info = mm.info(readBytes(corpusFile('classic/libigl/bunny.off')));
  assert.ok(info.vertices > 0);
});

test('truncated OBJ/OFF/GLB inputs are refused with a message, never crash', () => {
  const off = readBytes(corpusFile('classic/libigl/bunny.off'));
  assert.throws(() => mm.info(off.subarray(0, 200)), (e) => e.name === 'MeshmarkError' && e.message.length > 0);
  const glb = readBytes(corpusFile('classic/threedscans/tennyson_10k.glb'));
  assert.throws(() => mm.info(glb.subarray(0, glb.length >> 1)),
    (e) => e.name === 'MeshmarkError' && ['invalid_mesh', 'invalid_argument'].includes(e.code));
});

test('a malformed record is refused as invalid_record', () => {
  const bytes = readBytes(corpusFile('classic/libigl/bunny.off'));
  assert.throws(() => mm.detect(bytes, '{"not": "a record"}'), (e) => e.code === 'invalid_record');
  assert.throws(() => mm.detect(bytes, 'not json at all'), (e) => e.code === 'invalid_record');
});

test('wrong argument types are refused as invalid_argument', () => {
  assert.throws(() => mm.info('a string'), (e) => e.code === 'invalid_argument');
  assert.throws(() => mm.detect(new Uint8Array(4), 42), (e) => e.code === 'invalid_argument');
  assert.throws(() => mm.embed(new Uint8Array(4), 'x'), (e) => e.code === 'invalid_argument');
  const bytes = readBytes(corpusFile('classic/libigl/bunny.off'));
  assert.throws(() => mm.embed(bytes, { bits: 101 }), (e) => e.code === 'invalid_argument' && /bits/.test(e.message));
  assert.throws(() => mm.embed(bytes, { seed: -3 }), (e) => e.code === 'invalid_argument' && /seed/.test(e.message));
  assert.throws(() => mm.info(bytes, { format: 'xyz' }), (e) => e.code === 'invalid_argument');
});

test('embed then detect in WASM reads the payload back; the original does not carry it', () => {
  const bytes = readBytes(corpusFile('classic/correspondence/dragon.obj'));
  const bits = '101100111000';
  const out = mm.embed(bytes, { bits, seed: '12345' });
  assert.ok(out.bytes instanceof Uint8Array && out.bytes.length > 0);
  const rec = JSON.parse(out.record);
  assert.equal(rec.bits, bits);
  assert.ok(out.summary.psnr > 60, `psnr ${out.summary.psnr}`);
  const hit = mm.detect(out.bytes, out.record);
  assert.equal(hit.detected, true);
  assert.equal(hit.bits, bits);
  assert.equal(hit.expected_bits, bits);
  assert.equal(hit.ber, 0);
  const miss = mm.detect(bytes, out.record);
  assert.equal(miss.detected, false);
  assert.ok(miss.p_value > hit.p_value);
  // the detector's own threshold decides, never the record's
  assert.equal(mm.detect(out.bytes, out.record, { alpha: hit.p_value / 2 }).detected, false);
  // the graded verdict: detected at p <= alpha, probable at p <= 10 alpha, else not found
  assert.equal(hit.verdict, 'detected');
  assert.equal(mm.detect(out.bytes, out.record, { alpha: hit.p_value / 2 }).verdict, 'probable');
  assert.equal(mm.detect(out.bytes, out.record, { alpha: hit.p_value / 20 }).verdict, 'not found');
  assert.equal(miss.verdict, miss.p_value <= 1e-2 ? 'probable' : 'not found');
  assert.throws(() => mm.detect(out.bytes, out.record, { alpha: 1 }), (e) => e.code === 'invalid_argument');
});

test('a PSNR budget buys a stronger mark that keeps it, and reads back', () => {
  // the patches' strength search (global_layer false): kitten's mark with these bits and seed
  // is at 78.0 dB, a budget 4 dB lower buys h 0.03 or more
  const bytes = readBytes(corpusFile('classic/correspondence/kitten.obj'));
  const bits = '101100111000';
  const alone = { bits, seed: '7', global_layer: false };
  const plain = mm.embed(bytes, alone);
  assert.equal(JSON.parse(plain.record).global, undefined);
  const target = plain.summary.psnr - 4;
  const out = mm.embed(bytes, { ...alone, target_psnr: target });
  const rec = JSON.parse(out.record);
  assert.ok(out.summary.psnr >= target && out.summary.psnr < plain.summary.psnr, `${out.summary.psnr} dB for ${target}`);
  assert.ok(rec.params.h > JSON.parse(plain.record).params.h, `h ${rec.params.h}`);
  const hit = mm.detect(out.bytes, out.record);
  assert.equal(hit.detected, true);
  assert.equal(hit.bits, bits);
  assert.throws(() => mm.embed(bytes, { bits, target_psnr: 'loud' }), (e) => e.code === 'invalid_argument' && /target_psnr/.test(e.message));
  assert.throws(() => mm.embed(bytes, { bits, target_psnr: 50 }), (e) => e.code === 'invalid_argument' && /min_psnr/.test(e.message));
  assert.throws(() => mm.embed(bytes, { bits, global_layer: 'no' }), (e) => e.code === 'invalid_argument' && /global_layer/.test(e.message));
});

test('both layers (the default) spend one budget and read back', () => {
  // the two layers' default mark sits near min_psnr: a budget 1 dB above it makes both weaker
  const bytes = readBytes(corpusFile('classic/correspondence/kitten.obj'));
  const bits = '101100111000';
  const plain = mm.embed(bytes, { bits, seed: '7' });
  assert.ok(JSON.parse(plain.record).global, 'the default mark has the global layer');
  const target = plain.summary.psnr + 1;
  const out = mm.embed(bytes, { bits, seed: '7', target_psnr: target });
  const rec = JSON.parse(out.record);
  assert.ok(out.summary.psnr >= target, `${out.summary.psnr} dB for ${target}`);
  assert.ok(rec.global, 'the budget keeps the global layer');
  const hit = mm.detect(out.bytes, out.record);
  assert.equal(hit.detected, true);
  assert.equal(hit.bits, bits);
  assert.equal(hit.global.carriers_correct, hit.global.carriers);
});

test('the module is under 1 MB gzipped (wasm + JS glue + wrapper)', async () => {
  const { gzipSync } = await import('node:zlib');
  let gz = 0;
  for (const f of ['meshmark_core.wasm', 'meshmark_core.js', 'meshmark.js']) {
    gz += gzipSync(readFileSync(join(pkgDir, f)), { level: 9 }).length;
  }
  assert.ok(gz < 1 << 20, `gzipped size ${gz} bytes`);
});

test('setLogCallback receives the library diagnostics, and null stops them', () => {
  const bytes = readBytes(corpusFile('classic/euclid/kitten.off'));
  const got = [];
  mm.setLogCallback((m) => got.push(m));
  let out;
  try {
    out = mm.embed(bytes, { nbits: 6, seed: '7', global_layer: false });
  } finally {
    mm.setLogCallback(null);
  }
  assert.ok(got.some((m) => m.startsWith('time: ')), `no stage time among ${got.length} messages`);
  assert.ok(got.every((m) => typeof m === 'string' && !m.includes('\n')));
  const seen = got.length;
  mm.detect(out.bytes, out.record);
  assert.equal(got.length, seen);
  assert.throws(() => mm.setLogCallback('not a function'), (e) => e.code === 'invalid_argument');
});
