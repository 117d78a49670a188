// Copied by tests/run-wasm.sh into an empty folder where the packed npm
// tarball was installed: the package imports by its name and runs there.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import createMeshmark, { MeshmarkError, createMeshmark as named } from 'meshmark-wasm';

const corpus = process.env.MESHMARK_CORPUS;

test('the installed package imports by name and runs', async () => {
  assert.equal(createMeshmark, named);
  const mm = await createMeshmark();
  assert.match(mm.version, /^\d+\.\d+\.\d+$/);
  const bytes = new Uint8Array(readFileSync(`${corpus}/classic/libigl/bunny.off`));
  const info = mm.info(bytes);
  assert.ok(info.vertices > 1000 && info.faces > 1000);
  const out = mm.embed(bytes, { bits: '011010011101', seed: '11' });
  const rep = mm.detect(out.bytes, out.record);
  assert.equal(rep.detected, true);
  assert.equal(rep.bits, '011010011101');
  assert.throws(() => mm.info(new Uint8Array(3)), MeshmarkError);
});
