// Detect time of the WASM module in node against the native CLI, on one
// asset (default: a ~50k-vertex corpus mesh), median of several runs.
//   node tests/wasm/bench-detect.mjs [corpus-relative path] [runs]
// Environment as for the tests: MESHMARK_WASM_PKG, MESHMARK_NATIVE_BIN, MESHMARK_CORPUS.
// The native figure is the whole `meshmark detect --json` process (start, read,
// parse, detect); the WASM figure is mm.detect(bytes, record) (parse + detect)
// with the module already instantiated, plus, separately, the instantiation.
import { spawnSync } from 'node:child_process';
import { copyFileSync, readFileSync } from 'node:fs';
import { extname, join } from 'node:path';
import { performance } from 'node:perf_hooks';
import { corpusFile, loadModule, nativeBin, readBytes, tempDir } from './helpers.mjs';

const rel = process.argv[2] || 'classic/euclid/dragon.ply';
const runs = Number(process.argv[3] || 7);
const median = (xs) => { const s = [...xs].sort((a, b) => a - b); return s[s.length >> 1]; };

const dir = tempDir('bench');
const input = join(dir, `in${extname(rel)}`);
copyFileSync(corpusFile(rel), input);
const marked = join(dir, `marked${extname(rel)}`);
const rec = join(dir, 'record.json');
let r = spawnSync(nativeBin, ['embed', input, marked, '--record', rec, '--nbits', process.env.BENCH_NBITS || '12',
  '--seed', '1', '--force'], { encoding: 'utf8' });
if (r.status !== 0) { console.error(`native embed failed: ${r.stderr}`); process.exit(1); }
const record = readFileSync(rec, 'utf8');
const bytes = readBytes(marked);

const nat = [];
for (let i = 0; i < runs; i++) {
  const t0 = performance.now();
  r = spawnSync(nativeBin, ['detect', marked, '--record', rec, '--json'], { encoding: 'utf8' });
  nat.push(performance.now() - t0);
  if (r.status !== 0) { console.error(`native detect: exit ${r.status} ${r.stderr}`); process.exit(1); }
}
const nativeReport = JSON.parse(r.stdout);

const t0 = performance.now();
const mm = await loadModule();
const init = performance.now() - t0;
const wasm = [];
let rep;
for (let i = 0; i < runs; i++) {
  const t1 = performance.now();
  rep = mm.detect(bytes, record);
  wasm.push(performance.now() - t1);
}
const info = mm.info(bytes);
const out = {
  asset: rel, vertices: info.vertices ?? info.meshes?.[0]?.vertices, runs,
  native_ms: +median(nat).toFixed(1), wasm_node_ms: +median(wasm).toFixed(1),
  ratio: +(median(wasm) / median(nat)).toFixed(2), wasm_instantiate_ms: +init.toFixed(1),
  same_bits: rep.bits === (nativeReport.bits ?? nativeReport.overall?.bits), detected: rep.detected,
};
console.log(JSON.stringify(out));
