// Shared by the WASM node tests: where things are, and how to run the native CLI.
import { spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

export const repo = resolve(dirname(fileURLToPath(import.meta.url)), '..', '..');
export const pkgDir = process.env.MESHMARK_WASM_PKG || join(repo, 'build-wasm', 'bindings', 'wasm', 'pkg');
export const corpus = process.env.MESHMARK_CORPUS || resolve(repo, '..', 'shared', 'corpus');
export const nativeBin = process.env.MESHMARK_NATIVE_BIN || join(repo, 'build', 'bin', 'meshmark');
// Required unless nothing says where it is and the default is absent (a bare
// `node --test` on a machine without the native build).
export const nativeRequired = Boolean(process.env.MESHMARK_NATIVE_BIN);
export const haveNative = existsSync(nativeBin);

/** Relative tolerance for values computed natively and in WASM. Both use IEEE
 * doubles without fast-math or FMA contraction; only libm (glibc vs musl) may
 * differ in the last bits, so agreement is expected far below this (measured:
 * reports and records bit-identical when both are built from one source tree;
 * a native CLI built from older sources shows differences up to ~1e-6 in the
 * embedder's gains, which is how a stale build shows up here). */
export const REL_TOL = 1e-9;


export async function loadModule() {
  const { createMeshmark } = await import(join(pkgDir, 'meshmark.js'));
  return createMeshmark();
}

export function corpusFile(rel) {
  const p = join(corpus, rel);
  if (!existsSync(p)) throw new Error(`corpus file missing: ${p} (set MESHMARK_CORPUS)`);
  return p;
}

export function readBytes(path) {
  const b = readFileSync(path);
  return new Uint8Array(b.buffer, b.byteOffset, b.byteLength);
}

export function tempDir(tag) {
  return mkdtempSync(join(process.env.MESHMARK_WASM_TMP || tmpdir(), `meshmark-wasm-${tag}-`));
}

/** Runs the native CLI; returns {status, stdout, stderr}. */
export function native(args) {
  const r = spawnSync(nativeBin, args, { encoding: 'utf8', maxBuffer: 64 << 20 });
  if (r.error) throw r.error;
  return { status: r.status, stdout: r.stdout, stderr: r.stderr };
}

/** `meshmark detect FILE --record REC --json` → parsed report (exit 0 or 1). */
export function nativeDetect(file, recordPath) {
  const r = native(['detect', file, '--record', recordPath, '--json']);
  if (r.status !== 0 && r.status !== 1) {
    throw new Error(`native detect failed (${r.status}): ${r.stderr}`);
  }
  const report = JSON.parse(r.stdout);
  if ((r.status === 0) !== Boolean(report.detected)) {
    throw new Error(`native detect exit ${r.status} disagrees with detected=${report.detected}`);
  }
  return report;
}

export function relDiff(a, b) {
  if (a === b) return 0;
  const scale = Math.max(Math.abs(a), Math.abs(b));
  return scale === 0 ? 0 : Math.abs(a - b) / scale;
}
