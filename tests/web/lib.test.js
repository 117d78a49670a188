// Node tests of the page's pure helpers (web-demo/lib.js), on real corpus files.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const lib = await import(path.join(here, '../../web-demo/lib.js'));
const CORPUS = process.env.MESHMARK_CORPUS || path.join(here, '../../../shared/corpus');
const noCorpus = fs.existsSync(path.join(CORPUS, 'manifest.json')) ? false : `no corpus at ${CORPUS}`;

const fileOf = (p) => new File([fs.readFileSync(p)], path.basename(p));
const readBytes = async (f) => new Uint8Array(await f.arrayBuffer());

test('files are sorted into model, record and resources', () => {
  const s = lib.classifyFiles([new File(['{}'], 'rec.json'), new File(['x'], 'a.GLB'), new File(['b'], 'a.bin'), new File(['t'], 'notes.txt')]);
  assert.equal(s.model.name, 'a.GLB');
  assert.equal(s.record.name, 'rec.json');
  assert.deepEqual([...s.resources.keys()], ['a.bin']);
  assert.deepEqual(s.ignored, ['notes.txt']);
  assert.throws(() => lib.classifyFiles([new File([''], 'a.glb'), new File([''], 'b.gltf')]), /one model at a time.*a\.glb.*b\.gltf/);
});

test('a .gltf with a separate .bin gets it inlined; without it the .bin is named', { skip: noCorpus }, async () => {
  const dir = path.join(CORPUS, 'game/kenney_craft_speederD');
  const gltf = fileOf(path.join(dir, 'craft_speederD.gltf'));
  const binPath = path.join(dir, 'craft_speederD_data.bin');
  await assert.rejects(lib.modelBytes(gltf, new Map(), readBytes),
    (e) => e instanceof lib.UserError && /craft_speederD_data\.bin/.test(e.message) && /buffer 0/.test(e.message));
  const bytes = await lib.modelBytes(gltf, new Map([['craft_speederD_data.bin', fileOf(binPath)]]), readBytes);
  const doc = JSON.parse(new TextDecoder().decode(bytes));
  const uri = doc.buffers[0].uri;
  assert.match(uri, /^data:application\/octet-stream;base64,/);
  const inlined = Buffer.from(uri.slice(uri.indexOf(',') + 1), 'base64');
  assert.ok(inlined.equals(fs.readFileSync(binPath)), 'the inlined buffer is the .bin byte for byte');
  assert.equal(doc.buffers[0].byteLength, inlined.length);
});

test('a .glb and a self-contained .gltf go through unchanged', { skip: noCorpus }, async () => {
  for (const rel of ['classic/threedscans/tennyson_10k.glb', 'game/quaternius_Fox.gltf']) {
    const p = path.join(CORPUS, rel);
    const bytes = await lib.modelBytes(fileOf(p), new Map(), readBytes);
    assert.ok(Buffer.from(bytes).equals(fs.readFileSync(p)), rel);
  }
});

test('broken inputs give messages naming the file', async () => {
  await assert.rejects(lib.modelBytes(new File([], 'e.glb'), new Map(), readBytes), /e\.glb is empty/);
  await assert.rejects(lib.modelBytes(new File(['{"asset": '], 'cut.gltf'), new Map(), readBytes), /cut\.gltf is not a valid glTF JSON/);
  await assert.rejects(lib.modelBytes(new File(['{"a":1}'], 'x.gltf'), new Map(), readBytes), /x\.gltf is JSON but not glTF/);
  assert.throws(() => lib.checkRecordText('r.json', ''), /r\.json is empty/);
  assert.throws(() => lib.checkRecordText('r.json', '{"bits": "01"'), /r\.json is not valid JSON/);
  assert.throws(() => lib.checkRecordText('m.json', '[1, 2]'), /m\.json is JSON but not a meshmark record/);
  assert.throws(() => lib.checkRecordText('g.json', '{"asset": {"version": "2.0"}, "meshes": []}'), /g\.json is a glTF file/);
  assert.equal(lib.checkRecordText('ok.json', '{"bits": "0101"}').bits, '0101');
});

test('bit comparison, formatting and the colour ramp', () => {
  assert.deepEqual(lib.compareBits('0110', '01?0').map((b) => b.state), ['match', 'match', 'unread', 'match']);
  assert.deepEqual(lib.compareBits('0110', '1111').map((b) => b.state), ['wrong', 'match', 'match', 'wrong']);
  assert.deepEqual(lib.compareBits('01', '').map((b) => b.state), ['unread', 'unread']);
  assert.deepEqual(lib.patchColor(0, 5), [1, 0, 0]);      // first: red
  assert.deepEqual(lib.patchColor(4, 5), [1, 1, 0]);      // last: yellow
  assert.deepEqual(lib.patchColor(2, 5), [1, 0.5, 0]);
  assert.equal(lib.cssColor([1, 0.5, 0]), 'rgb(255, 128, 0)');
  assert.equal(lib.formatPValue(2.44e-4), '2.44e-4');
  assert.equal(lib.formatPValue(0.5), '0.500');
  assert.equal(lib.formatRate(0.25), '25.0 %');
  const err = Object.assign(new Error('checksum mismatch in record'), { code: 'invalid_record' });
  const u = lib.describeModuleError(err, 'Verification failed');
  assert.equal(u.title, 'The record could not be read');
  assert.equal(u.message, 'checksum mismatch in record');
  const v = lib.describeModuleError(Object.assign(new Error('boom'), { code: 'weird' }), 'Verification failed');
  assert.equal(v.title, 'Verification failed');
  assert.equal(v.message, 'weird: boom');
  assert.equal(lib.describeModuleError(Object.assign(new Error('x'), { code: 'invalid record' }), 'F').title, 'The record could not be read');
  assert.deepEqual(lib.meshList({ format: 'glb', meshes: [1, 2] }), [1, 2]);
});
