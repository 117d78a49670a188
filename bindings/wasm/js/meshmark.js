// meshmark WebAssembly module: the ES-module wrapper users import.
//
//   import createMeshmark from 'meshmark-wasm';
//   const mm = await createMeshmark();
//   const report = mm.detect(bytes, recordJson);   // plain object
//
// Every function takes plain values (Uint8Array bytes, strings, plain
// objects) and returns plain values copied out of the module, so there is
// nothing to free. Failures throw a MeshmarkError with a `code` (the core's
// status name: invalid_mesh, invalid_record, capacity, ...) and a message
// naming what is wrong.
import createMeshmarkCore from './meshmark_core.js';

export class MeshmarkError extends Error {
  constructor(code, message) {
    super(message);
    this.name = 'MeshmarkError';
    this.code = code;
  }
}

const isNode = typeof process === 'object' && process !== null &&
  typeof process.versions === 'object' && typeof process.versions.node === 'string' &&
  typeof window === 'undefined';

function asBytes(what, bytes) {
  if (bytes instanceof Uint8Array) return bytes;
  if (bytes instanceof ArrayBuffer) return new Uint8Array(bytes);
  if (ArrayBuffer.isView(bytes)) return new Uint8Array(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  throw new MeshmarkError('invalid_argument', `${what}: bytes must be a Uint8Array or ArrayBuffer, got ${typeof bytes}`);
}

function asRecordText(what, record) {
  if (typeof record === 'string') return record;
  if (record instanceof Uint8Array) return new TextDecoder().decode(record);
  if (record !== null && typeof record === 'object') return JSON.stringify(record);
  throw new MeshmarkError('invalid_argument', `${what}: the record must be a JSON string or object, got ${typeof record}`);
}

function formatOf(what, options) {
  if (options === undefined || options === null) return '';
  if (typeof options !== 'object') throw new MeshmarkError('invalid_argument', `${what}: options must be an object`);
  const f = options.format;
  if (f === undefined || f === null) return '';
  if (typeof f !== 'string') throw new MeshmarkError('invalid_argument', `${what}: options.format must be a string`);
  return f;
}

// The detector's threshold (options.alpha, default 0.001): a record cannot set it.
function alphaOf(what, options) {
  if (options === undefined || options === null || options.alpha === undefined || options.alpha === null) return 1e-3;
  const a = options.alpha;
  if (typeof a !== 'number' || !(a > 0 && a < 1)) {
    throw new MeshmarkError('invalid_argument', `${what}: options.alpha must be a number in (0, 1)`);
  }
  return a;
}

function unwrap(result) {
  if (result !== null && typeof result === 'object' && result.error && typeof result.error === 'object') {
    throw new MeshmarkError(result.error.code, result.error.message);
  }
  return result;
}

async function loadWasmBinaryInNode() {
  const { readFile } = await import('node:fs/promises');
  return readFile(new URL('./meshmark_core.wasm', import.meta.url));
}

/**
 * Instantiates the module. Options (all optional):
 *   wasmBinary: the bytes of meshmark_core.wasm (skips fetching/reading it)
 *   locateFile: (name, scriptDirectory) => URL of a module file (browser)
 */
export async function createMeshmark(options = {}) {
  const args = {};
  if (options.locateFile) args.locateFile = options.locateFile;
  if (options.wasmBinary) args.wasmBinary = options.wasmBinary;
  else if (isNode) args.wasmBinary = await loadWasmBinaryInNode();
  args.print = options.print || (() => {});
  args.printErr = options.printErr || (() => {});
  const core = await createMeshmarkCore(args);

  return Object.freeze({
    /** Library version, e.g. "0.1.0". */
    version: core.version(),
    /** True when this build reads and writes glTF/GLB (with Draco). */
    hasGltf: core.hasGltf(),

    /** Format the bytes look like: glb, gltf, obj, ply, off, stl, or ''. */
    sniff(bytes) {
      return core.sniff(asBytes('sniff', bytes));
    },

    /** Detection report of the mark of `record` on the model in `bytes`. */
    detect(bytes, record, options) {
      const r = unwrap(core.detect(asBytes('detect', bytes), asRecordText('detect', record), formatOf('detect', options),
                                   alphaOf('detect', options)));
      // An asset report keeps its summary under `overall`; lift those fields
      // so every report has detected/bits/expected_bits/ber/p_value/patches
      // at the top (and, for assets, `meshes` beside them).
      if (r && r.kind === 'meshmark-asset-report' && r.overall && typeof r.overall === 'object') {
        return { ...r.overall, ...r, detected: Boolean(r.detected) };
      }
      return r;
    },

    /** Mesh statistics and capacity. */
    info(bytes, options) {
      return unwrap(core.info(asBytes('info', bytes), formatOf('info', options)));
    },

    /**
     * Marks the model. options: {bits?: '0101…', nbits?: 12, seed?: string|number,
     * params?: {h, min_psnr, max_iterations, ...}, target_psnr?: dB, global_layer?: bool (default true), format?}.
     * Returns {bytes: Uint8Array (same format as the input), record: string, summary}.
     */
    embed(bytes, options = {}) {
      if (options === null || typeof options !== 'object') {
        throw new MeshmarkError('invalid_argument', 'embed: options must be an object');
      }
      const { format, ...rest } = options;
      if (typeof rest.seed === 'bigint') rest.seed = rest.seed.toString();
      return unwrap(core.embed(asBytes('embed', bytes), JSON.stringify(rest), formatOf('embed', { format })));
    },

    /**
     * Per-mesh geometry and patches for display: {format, meshes: [{index, name,
     * positions: Float32Array, faces: Uint32Array, labels: Int32Array (patch order
     * per vertex, -1 outside patches), curvature: Float64Array, summary}]}.
     */
    analyze(bytes, options) {
      return unwrap(core.analyze(asBytes('analyze', bytes), formatOf('analyze', options)));
    },

    /**
     * The library's diagnostics (stage times, the embedder's loop, the
     * reading's registration), one string each, to `callback`; null turns them
     * off (the default). Called synchronously inside the call that logs.
     */
    setLogCallback(callback) {
      if (callback !== null && callback !== undefined && typeof callback !== 'function') {
        throw new MeshmarkError('invalid_argument', 'setLogCallback: the callback must be a function or null');
      }
      core.setLogCallback(callback ?? null);
    },
  });
}

export default createMeshmark;
