// The WASM module and the native CLI read mesh files through one document
// layer (libmeshmark's io::Document): on generated files they must refuse the
// same inputs with the same message and read the same surface, triangle
// strips included, so that a mark made on one side is the same bytes as the
// mark made on the other.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { corpusFile, haveNative, loadModule, native, nativeBin, nativeDetect, nativeRequired, tempDir } from './helpers.mjs';

const mm = await loadModule();
const skip = !haveNative && !nativeRequired
  ? `native CLI not found at ${nativeBin} (run make build, or set MESHMARK_NATIVE_BIN)` : false;
if (nativeRequired && !haveNative) throw new Error(`MESHMARK_NATIVE_BIN=${nativeBin} does not exist`);

const dir = tempDir('document');

// ------------------------------------------------------------ fixtures

// A small closed mesh (an octahedron): 6 vertices, 8 triangles.
const OCTA_V = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]];
const OCTA_F = [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];

function objText(V, F) {
  return V.map((p) => `v ${p.join(' ')}\n`).join('') + F.map((f) => `f ${f.map((i) => i + 1).join(' ')}\n`).join('');
}

function offText(V, F) {
  return `OFF\n${V.length} ${F.length} 0\n` + V.map((p) => `${p.join(' ')}\n`).join('') +
    F.map((f) => `3 ${f.join(' ')}\n`).join('');
}

function asciiPly(V, F) {
  return `ply\nformat ascii 1.0\nelement vertex ${V.length}\nproperty float x\nproperty float y\nproperty float z\n` +
    `element face ${F.length}\nproperty list uchar int vertex_indices\nend_header\n` +
    V.map((p) => `${p.join(' ')}\n`).join('') + F.map((f) => `3 ${f.join(' ')}\n`).join('');
}

function binaryPly(V, F) {
  const head = `ply\nformat binary_little_endian 1.0\nelement vertex ${V.length}\nproperty float x\nproperty float y\n` +
    `property float z\nelement face ${F.length}\nproperty list uchar int vertex_indices\nend_header\n`;
  const body = Buffer.alloc(V.length * 12 + F.length * 13);
  let at = 0;
  for (const p of V) for (const x of p) { body.writeFloatLE(x, at); at += 4; }
  for (const f of F) { body.writeUInt8(3, at); at += 1; for (const i of f) { body.writeInt32LE(i, at); at += 4; } }
  return Buffer.concat([Buffer.from(head, 'latin1'), body]);
}

function asciiStl(V, F) {
  const facets = F.map((f) => ' facet normal 0 0 0\n  outer loop\n' +
    f.map((i) => `   vertex ${V[i].join(' ')}\n`).join('') + '  endloop\n endfacet\n');
  return `solid fixture\n${facets.join('')}endsolid fixture\n`;
}

function binaryStl(V, F) {
  const b = Buffer.alloc(84 + 50 * F.length);
  b.write('meshmark fixture', 0, 'latin1');
  b.writeUInt32LE(F.length, 80);
  F.forEach((f, t) => {
    let at = 84 + 50 * t + 12;
    for (const i of f) for (const x of V[i]) { b.writeFloatLE(x, at); at += 4; }
  });
  return b;
}

// Each format's writer, and its name for the files.
const WRITERS = {
  'obj': objText, 'off': offText, 'ascii.ply': asciiPly, 'binary.ply': binaryPly,
  'ascii.stl': asciiStl, 'binary.stl': binaryStl,
};

// The triangles of a mesh as strips of two where a neighbour across the
// second edge is free (the strip a b c d makes (a b c) and the rewound
// (c b d)), else of one, each strip ended by -1.
function strips(F) {
  const byEdge = new Map();
  F.forEach((f, t) => { for (let k = 0; k < 3; ++k) byEdge.set(`${f[k]},${f[(k + 1) % 3]}`, t); });
  const used = new Array(F.length).fill(false);
  const out = [];
  F.forEach(([a, b, c], t) => {
    if (used[t]) return;
    used[t] = true;
    const n = byEdge.get(`${c},${b}`);
    if (n !== undefined && !used[n]) {
      used[n] = true;
      const d = F[n].find((v) => v !== b && v !== c);
      out.push(a, b, c, d, -1);
    } else {
      out.push(a, b, c, -1);
    }
  });
  return out;
}

function readOff(path) {
  const tok = readFileSync(path, 'latin1').split(/\s+/).filter(Boolean);
  const nv = +tok[1], nf = +tok[2];
  let at = 4;
  const V = [];
  for (let i = 0; i < nv; ++i, at += 3) V.push([tok[at], tok[at + 1], tok[at + 2]].map(Number));
  const F = [];
  for (let i = 0; i < nf; ++i, at += 4) F.push([+tok[at + 1], +tok[at + 2], +tok[at + 3]]);
  return { V, F };
}

function stripPly(V, F, binary) {
  const s = strips(F);
  const head = `ply\nformat ${binary ? 'binary_little_endian' : 'ascii'} 1.0\ncomment strips of the corpus bunny\n` +
    `element vertex ${V.length}\nproperty float x\nproperty float y\nproperty float z\n` +
    `element tristrips 1\nproperty list int int vertex_indices\nend_header\n`;
  if (!binary) {
    return head + V.map((p) => `${p.join(' ')}\n`).join('') + `${s.length} ${s.join(' ')}\n`;
  }
  const body = Buffer.alloc(V.length * 12 + 4 + 4 * s.length);
  let at = 0;
  for (const p of V) for (const x of p) { body.writeFloatLE(x, at); at += 4; }
  body.writeInt32LE(s.length, at); at += 4;
  for (const i of s) { body.writeInt32LE(i, at); at += 4; }
  return Buffer.concat([Buffer.from(head, 'latin1'), body]);
}

function save(name, content) {
  const path = join(dir, name);
  writeFileSync(path, content);
  return path;
}

function bytesOf(path) {
  const b = readFileSync(path);
  return new Uint8Array(b.buffer, b.byteOffset, b.byteLength);
}

// What native `info` says of a file: its JSON, or its error line without the file's name.
function nativeInfo(path) {
  const r = native(['info', path, '--json']);
  if (r.status === 0) return { info: JSON.parse(r.stdout) };
  return { status: r.status, message: r.stderr.trim().replace('meshmark: error: ', '').replace(path, '') };
}

// The same through the module: its analysis, or its error without the name it gives the bytes.
function wasmInfo(bytes) {
  try {
    return { info: mm.info(bytes) };
  } catch (e) {
    return { code: e.code, message: e.message.replace(/^<[a-z]+ bytes>/, '') };
  }
}

// The counts both sides report of the surface they read.
function sameSurface(nativeInfo, wasmInfo, what) {
  for (const k of ['vertices', 'faces', 'welded_vertices', 'used_faces', 'components', 'boundary_edges',
    'nonmanifold_edges', 'capacity'])
    assert.equal(wasmInfo[k], nativeInfo[k], `${what}: ${k}`);
}

// ------------------------------------------------------------ tests

for (const [kind, write] of Object.entries(WRITERS)) {
  test(`${kind}: the same mesh read alike, and a NaN vertex refused alike`, { skip }, () => {
    const good = save(`octa.${kind}`, write(OCTA_V, OCTA_F));
    const n = nativeInfo(good), w = wasmInfo(bytesOf(good));
    assert.ok(n.info, `native reads the ${kind} fixture: ${n.message}`);
    assert.ok(w.info, `the module reads the ${kind} fixture: ${w.message}`);
    sameSurface(n.info, w.info, kind);

    const V = OCTA_V.map((p) => p.slice());
    V[3][1] = NaN;  // a vertex OpenMesh would drop, shifting every later index
    const bad = save(`nan.${kind}`, write(V, OCTA_F));
    const nb = nativeInfo(bad), wb = wasmInfo(bytesOf(bad));
    assert.equal(nb.status, 3, `native refuses the NaN vertex as invalid input (${JSON.stringify(nb)})`);
    assert.equal(wb.code, 'invalid_mesh', `the module refuses the NaN vertex (${JSON.stringify(wb)})`);
    assert.match(nb.message, /non-finite/);
    assert.equal(wb.message, nb.message, `${kind}: the same message`);
  });
}

for (const binary of [false, true]) {
  const kind = binary ? 'binary' : 'ascii';
  test(`${kind} PLY with triangle strips: the same surface, the same marked bytes`, { skip }, () => {
    const { V, F } = readOff(corpusFile('classic/libigl/bunny.off'));
    const input = save(`strips-${kind}.ply`, stripPly(V, F, binary));
    const inBytes = bytesOf(input);
    const n = nativeInfo(input), w = wasmInfo(inBytes);
    assert.ok(n.info && w.info, `both read the strips: ${n.message || ''} ${w.message || ''}`);
    assert.equal(n.info.faces, F.length, 'every triangle of the strips decoded');
    sameSurface(n.info, w.info, `${kind} strips`);
    assert.deepEqual(w.info.patches.map((p) => p.vertices), n.info.patch_sizes, 'the same patches');

    const bits = '011010011101', seed = '11';
    const nOut = join(dir, `strips-${kind}-native.ply`), nRec = join(dir, `strips-${kind}-native.json`);
    const e = native(['embed', input, nOut, '--record', nRec, '--bits', bits, '--seed', seed, '--force']);
    assert.equal(e.status, 0, `native embed: ${e.stderr}`);
    const marked = mm.embed(inBytes, { bits, seed });
    assert.equal(marked.record.trim(), readFileSync(nRec, 'utf8').trim(), 'the same record');
    assert.ok(Buffer.compare(Buffer.from(marked.bytes), readFileSync(nOut)) === 0,
      'the module writes the same marked file (the input with only x, y, z replaced)');
    const header = Buffer.from(marked.bytes.subarray(0, 400)).toString('latin1');
    assert.match(header, /element tristrips 1/, 'the strips are kept');
    assert.equal(nativeDetect(nOut, nRec).detected, true);
    assert.equal(mm.detect(marked.bytes, marked.record).bits, bits);
  });
}
