// TypeScript types of the meshmark WebAssembly module (meshmark.js).

/** Status names of the core library (meshmark::Status). */
export type MeshmarkErrorCode =
  | 'invalid_argument'
  | 'invalid_mesh'
  | 'invalid_record'
  | 'capacity'
  | 'io_error'
  | 'not_detected'
  | 'internal';

/** Thrown by every call that fails; `message` names what is wrong and where. */
export declare class MeshmarkError extends Error {
  readonly name: 'MeshmarkError';
  readonly code: MeshmarkErrorCode;
  constructor(code: MeshmarkErrorCode, message: string);
}

export type MeshFormat = 'glb' | 'gltf' | 'obj' | 'ply' | 'off' | 'stl';

export interface FormatOption {
  /** Input format; sniffed from the bytes when omitted. */
  format?: MeshFormat;
}

export interface DetectOptions extends FormatOption {
  /** The detector's threshold: detected iff the p-value is at most this, in (0, 1); default 0.001. A record cannot set it. */
  alpha?: number;
}

/** One record patch as read on the suspect (the core's PatchReport). */
// The report's fields: libmeshmark/schema/report.schema.json is the one list
// (tests/python/test_schema.py checks these declarations against it).

/** One record patch (carrier) in a detection report. */
export interface PatchReport {
  /** Position in the record. */
  index: number;
  /** The matched significant patch of the suspect, -1 if none. */
  found_patch: number;
  salient_record: number;
  salient_found: number;
  relative_change: number;
  match_cost: number;
  /** The window of this patch was found on the suspect. */
  located: boolean;
  /** The code bit this carrier carries. */
  payload_bit: number;
  /** The bit read: '0', '1' or '?'. */
  bit: string;
  expected: string;
  /** On a copy taken for re-posed: how much the window's shape changed; -1 not measured. */
  shape_change: number;
}

/** The global layer's reading in a detection report. */
export interface GlobalLayerReport {
  p_value: number;
  /** The pairs moved as a mark moves them (decided without the key); if not, the decision is the local layer's. */
  intact: boolean;
  /** Half the L1 distance of the bins' area shares from the original's equal shares (a crop moves it; part of intact). */
  area_shift: number;
  /** Each global carrier's reading, '?' where it gives no sign. */
  carrier_bits: string;
  carriers: number;
  carriers_read: number;
  carriers_correct: number;
}

/** The graded verdict: 'detected' (p <= alpha), 'probable' (p <= 10 alpha, a false-positive rate of at most 10 alpha), else 'not found'. */
export type Verdict = 'detected' | 'probable' | 'not found';

/** The report of one mesh (meshmark::Report::to_json, the CLI's `detect --json`). */
export interface DetectReport {
  detected: boolean;
  verdict: Verdict;
  /** The record's signer ('ed25519:' + 16 hex digits of its key's SHA-512), or 'unsigned' (docs/claims.md). */
  signer: string;
  /** The CLI's `detect --trust KEY.pub` only: whether the signer is that key. */
  trusted?: boolean;
  /** Payload bits read, '?' where none could be read. */
  bits: string;
  expected_bits: string;
  ber: number;
  /** Wrong / decoded payload bits (the paper's BER under cropping). */
  ber_read: number;
  /** The decision's p-value: local_p_value, or with a global layer min(1, 2 min(local, global)). */
  p_value: number;
  /** The local patches' own p-value. */
  local_p_value: number;
  /** Significant patches found on the suspect. */
  patches: number;
  matched: number;
  located: number;
  /** The record's centres were mapped by one similarity transform. */
  registered: boolean;
  offset: number;
  /** Each record patch's own reading, in record order. */
  carrier_bits: string;
  carriers_read: number;
  carriers_correct: number;
  /** Re-posed copy that kept the vertex order: windows read at the record's vertices. */
  hinted: number;
  /** ... and windows left unread because the pose changed their shape. */
  reshaped: number;
  per_patch: PatchReport[];
  /** Present when the record has a global layer (docs/method.md §8): what it read. */
  global?: GlobalLayerReport;
}

/** One entry of an asset record, read on the suspect asset. */
export interface AssetEntryReport {
  entry: number;
  record_mesh: number;
  whole_asset: boolean;
  record_name: string;
  matched_mesh: number;
  matched_name: string;
  by_index: boolean;
  tolerant_weld: boolean;
  chosen_by: string;
  /** Suspect meshes read as one from matched_mesh on (> 1: a tool wrote the recorded mesh's primitives as meshes of their own). */
  meshes_read: number;
  meshes_considered: number;
  welds_considered: number;
  tests: number;
  detected: boolean;
  mesh_detected: boolean;
  bits: string;
  ber: number;
  p_value: number;
  p_value_corrected: number;
  report: DetectReport;
}

/** The report of a glTF asset: the asset's reading at the top, named as in a mesh's report. */
export interface AssetReport {
  kind: "meshmark-asset-report";
  detected: boolean;
  verdict: Verdict;
  /** The entries' signer, 'unsigned', or 'mixed: A, B' where they differ (docs/claims.md). */
  signer: string;
  /** The CLI's `detect --trust KEY.pub` only: whether the signer is that key. */
  trusted?: boolean;
  bits: string;
  expected_bits: string;
  ber: number;
  ber_read: number;
  p_value: number;
  patches: number;
  alpha: number;
  /** How the entries' readings were combined. */
  overall: {
    detected: boolean; verdict: Verdict; bits: string; expected_bits: string; ber: number; ber_read: number; p_value: number;
    patches: number; matched: number; located: number; carriers_read: number; carriers_correct: number;
    hinted: number; reshaped: number; entries: number; tests: number; alpha: number;
    correction: "simes-hochberg" | "bonferroni";
  };
  meshes: AssetEntryReport[];
}

export interface PatchInfo {
  vertices: number;
  salient: number;
  area: number;
  representative: number;
}

export interface MeshInfo {
  vertices: number;
  faces: number;
  welded_vertices: number;
  used_faces: number;
  components: number;
  boundary_edges: number;
  nonmanifold_edges: number;
  capacity: number;
  patches: PatchInfo[];
  warnings: string[];
  [key: string]: unknown;
}

export interface InfoResult extends Partial<MeshInfo> {
  format?: MeshFormat;
  /** For glTF assets: one entry per mesh. */
  meshes?: Array<MeshInfo & { index?: number; name?: string }>;
  [key: string]: unknown;
}

export interface Params {
  sigma?: number;
  growing_fraction?: number;
  min_patch?: number;
  h?: number;
  alpha?: number;
  beta?: number;
  max_iterations?: number;
  min_psnr?: number;
  alpha_detect?: number;
  /** How the carriers' deformations combine: each window's own system (default) or one joint system. */
  deformation?: "superposed" | "joint";
}

export interface EmbedOptions extends FormatOption {
  /** Payload as '0'/'1' characters; random bits of length `nbits` from `seed` when omitted. */
  bits?: string;
  nbits?: number;
  /** 64-bit seed: a decimal string, a safe integer or a bigint; 0/omitted takes one from the clock (recorded). */
  seed?: string | number | bigint;
  params?: Params;
  /** A PSNR budget in dB: the strongest mark (h up to 11.4 x params.h) whose PSNR is at least this; 0/omitted: params.h.
   *  With the global layer the budget is spent across both layers. */
  target_psnr?: number;
  /** false: the paper's patches alone, without the resampling-invariant global layer (docs/method.md §8); default true. */
  global_layer?: boolean;
  /** glTF: Draco position quantization bits of the output (0: the input's). */
  draco_qp?: number;
  /** glTF: write Draco primitives plain. */
  no_draco?: boolean;
  /** glTF: one mark over all the asset's meshes, even where a mesh alone holds the payload. */
  whole_asset?: boolean;
}

export interface EmbedResult {
  /** The marked model, in the input's format. */
  bytes: Uint8Array;
  /** The record (JSON text) that `detect` needs. */
  record: string;
  summary: { psnr?: number; iterations?: number; bits?: string; seed?: string; warnings?: string[]; [key: string]: unknown };
}

export interface AnalyzedMesh {
  index: number;
  name: string;
  /** x0 y0 z0 x1 ... of the mesh the core analyses (for glTF: welded by position). */
  positions: Float32Array;
  /** i0 j0 k0 ... triangle vertex indices into positions. */
  faces: Uint32Array;
  /** Per vertex: the patch's position in the embedding order, -1 outside patches. */
  labels: Int32Array;
  /** Per vertex mean curvature (the detector's). */
  curvature: Float64Array;
  summary: MeshInfo;
}

export interface AnalyzeResult {
  format: MeshFormat;
  meshes: AnalyzedMesh[];
}

export interface Meshmark {
  readonly version: string;
  readonly hasGltf: boolean;
  sniff(bytes: Uint8Array | ArrayBuffer): MeshFormat | '';
  detect(bytes: Uint8Array | ArrayBuffer, record: string | object, options?: DetectOptions): DetectReport | AssetReport;
  info(bytes: Uint8Array | ArrayBuffer, options?: FormatOption): InfoResult;
  embed(bytes: Uint8Array | ArrayBuffer, options?: EmbedOptions): EmbedResult;
  analyze(bytes: Uint8Array | ArrayBuffer, options?: FormatOption): AnalyzeResult;
  /** The library's diagnostics, one string each, to `callback`; null turns them off (the default). */
  setLogCallback(callback: ((message: string) => void) | null): void;
}

export interface CreateOptions {
  /** Bytes of meshmark_core.wasm; read next to meshmark.js (node) or fetched (browser) when omitted. */
  wasmBinary?: ArrayBuffer | Uint8Array;
  /** Maps a module file name to its URL (browser). */
  locateFile?: (name: string, scriptDirectory: string) => string;
  print?: (text: string) => void;
  printErr?: (text: string) => void;
}

export declare function createMeshmark(options?: CreateOptions): Promise<Meshmark>;
export default createMeshmark;
