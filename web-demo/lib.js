// Pure helpers of the verification page: no DOM, no network. Kept apart from
// app.js so that each piece can be read (and reasoned about) on its own.

/** Error shown to the user: a short title and a message saying what and where. */
export class UserError extends Error {
  constructor(title, message) {
    super(message);
    this.title = title;
  }
}

// glTF is what the page is for; the module reads the OpenMesh formats too.
const MODEL_EXT = ['.glb', '.gltf', '.obj', '.ply', '.off', '.stl'];
const RESOURCE_EXT = ['.bin', '.png', '.jpg', '.jpeg', '.webp', '.ktx2'];

function ext(name) {
  const i = name.lastIndexOf('.');
  return i < 0 ? '' : name.slice(i).toLowerCase();
}

/**
 * Sorts dropped or picked files into { model, record, resources, ignored }.
 * A .json file is the record; .glb/.gltf is the model; .bin and images are
 * resources a .gltf may refer to. Throws UserError on two models or two records.
 */
export function classifyFiles(files) {
  const out = { model: null, record: null, resources: new Map(), ignored: [] };
  for (const f of files) {
    const e = ext(f.name);
    if (MODEL_EXT.includes(e)) {
      if (out.model) throw new UserError('Two models', `Drop one model at a time (got ${out.model.name} and ${f.name}).`);
      out.model = f;
    } else if (e === '.json') {
      if (out.record) throw new UserError('Two records', `Drop one record at a time (got ${out.record.name} and ${f.name}).`);
      out.record = f;
    } else if (RESOURCE_EXT.includes(e)) {
      out.resources.set(f.name, f);
    } else {
      out.ignored.push(f.name);
    }
  }
  return out;
}

function bytesToBase64(bytes) {
  let s = '';
  const chunk = 0x8000;
  for (let i = 0; i < bytes.length; i += chunk) {
    s += String.fromCharCode.apply(null, bytes.subarray(i, i + chunk));
  }
  return btoa(s);
}

function isGlb(bytes) {
  // "glTF" magic, little-endian 0x46546C67
  return bytes.length >= 4 && bytes[0] === 0x67 && bytes[1] === 0x6c && bytes[2] === 0x54 && bytes[3] === 0x46;
}

/**
 * Returns the bytes to hand to the module. A .glb goes as it is. A .gltf whose
 * buffers (or images) live in separate files gets them inlined as data: URIs
 * from the files dropped with it, since the page has no file system; a missing
 * buffer file is an error that names it. readBytes(file) → Promise<Uint8Array>.
 */
export async function modelBytes(modelFile, resources, readBytes) {
  const bytes = await readBytes(modelFile);
  if (bytes.length === 0) throw new UserError('Empty model file', `${modelFile.name} is empty (0 bytes).`);
  if (ext(modelFile.name) !== '.gltf' || isGlb(bytes)) return bytes;

  let doc;
  try {
    doc = JSON.parse(new TextDecoder('utf-8', { fatal: true }).decode(bytes));
  } catch (e) {
    throw new UserError('Unreadable glTF', `${modelFile.name} is not a valid glTF JSON file: ${e.message}`);
  }
  if (!doc || typeof doc !== 'object' || !doc.asset) {
    throw new UserError('Unreadable glTF', `${modelFile.name} is JSON but not glTF (no "asset" object).`);
  }
  let changed = false;
  const inline = async (item, kind, index, required) => {
    const uri = item && item.uri;
    if (typeof uri !== 'string' || uri.startsWith('data:')) return;
    let name;
    try { name = decodeURIComponent(uri); } catch { name = uri; }
    const base = name.split('/').pop();
    const res = resources.get(name) || resources.get(base);
    if (!res) {
      if (!required) return;
      throw new UserError('Missing glTF buffer',
        `${modelFile.name} keeps ${kind} ${index} in the separate file "${name}". ` +
        `Drop or pick it together with the .gltf file.`);
    }
    const mime = kind === 'buffer' ? 'application/octet-stream' : (res.type || 'application/octet-stream');
    item.uri = `data:${mime};base64,${bytesToBase64(await readBytes(res))}`;
    changed = true;
  };
  const buffers = Array.isArray(doc.buffers) ? doc.buffers : [];
  for (let i = 0; i < buffers.length; i++) await inline(buffers[i], 'buffer', i, true);
  const images = Array.isArray(doc.images) ? doc.images : [];
  for (let i = 0; i < images.length; i++) await inline(images[i], 'image', i, false);
  return changed ? new TextEncoder().encode(JSON.stringify(doc)) : bytes;
}

/**
 * Checks that the record file is JSON and looks like a record before it goes
 * to the module (which checks it fully: version, checksum, fields).
 */
export function checkRecordText(name, text) {
  if (text.trim() === '') throw new UserError('Empty record', `${name} is empty.`);
  let obj;
  try {
    obj = JSON.parse(text);
  } catch (e) {
    throw new UserError('Record is not JSON', `${name} is not valid JSON: ${e.message}`);
  }
  if (!obj || typeof obj !== 'object' || Array.isArray(obj)) {
    throw new UserError('Not a record', `${name} is JSON but not a meshmark record (expected an object).`);
  }
  if (obj.asset && (obj.meshes || obj.accessors)) {
    throw new UserError('Not a record', `${name} is a glTF file, not a meshmark record. Pick it as the model instead.`);
  }
  return obj;
}

/** Colour of patch k among n, red (first) → yellow (last), as the paper's Fig. 1c and 4. */
export function patchColor(k, n) {
  const t = n > 1 ? Math.min(1, Math.max(0, k / (n - 1))) : 0;
  return [1, t, 0];
}

export function cssColor(rgb) {
  return `rgb(${rgb.map((c) => Math.round(c * 255)).join(', ')})`;
}

/** Per-bit comparison: [{ index, expected, read, state: 'match'|'wrong'|'unread' }]. */
export function compareBits(expected, read) {
  const exp = String(expected || '');
  const got = String(read || '');
  const n = Math.max(exp.length, got.length);
  const out = [];
  for (let i = 0; i < n; i++) {
    const e = exp[i] ?? '?';
    const r = got[i] ?? '?';
    const state = r !== '0' && r !== '1' ? 'unread' : r === e ? 'match' : 'wrong';
    out.push({ index: i, expected: e, read: r, state });
  }
  return out;
}

export function formatPValue(p) {
  if (typeof p !== 'number' || Number.isNaN(p)) return '—';
  if (p === 0) return '0';
  if (p >= 0.001) return p.toPrecision(3);
  return p.toExponential(2);
}

export function formatRate(x) {
  if (typeof x !== 'number' || Number.isNaN(x)) return '—';
  return `${(x * 100).toFixed(1)} %`;
}

export function formatNumber(x) {
  if (typeof x === 'boolean') return x ? 'yes' : 'no';
  if (typeof x !== 'number') return String(x);
  if (Number.isInteger(x)) return String(x);
  if (Math.abs(x) >= 1e-3 && Math.abs(x) < 1e6) return x.toPrecision(4);
  return x.toExponential(2);
}

/** Turns whatever the module threw into a UserError with a readable message. */
const TITLES = {
  invalid_mesh: 'The model could not be read',
  invalid_record: 'The record could not be read',
  invalid_argument: 'Invalid input',
  io_error: 'The file could not be read',
  capacity: 'The model cannot carry this mark',
  not_enough_capacity: 'The model cannot carry this mark',
  internal: 'Internal error',
};

export function describeModuleError(err, fallbackTitle) {
  if (err instanceof UserError) return err;
  let message = err && typeof err === 'object' && 'message' in err ? String(err.message) : String(err);
  const code = err && typeof err === 'object' ? (err.code ?? err.status) : undefined;
  if (!message || message === 'undefined') message = 'unknown error';
  // status names come as invalid_record or "invalid record"
  const norm = (x) => String(x).toLowerCase().replace(/[\s-]+/g, '_');
  const named = Object.keys(TITLES).find((k) => norm(code ?? '') === k || norm(message).includes(k));
  // the title says what kind of error it is; an unknown code stays in the message
  if (!named && code !== undefined && code !== null && !message.includes(String(code))) message = `${code}: ${message}`;
  return new UserError(named ? TITLES[named] : fallbackTitle, message);
}

/** The list of meshes of an analyze() result, whatever its outer shape. */
export function meshList(result) {
  if (!result) return [];
  if (Array.isArray(result)) return result;
  if (Array.isArray(result.meshes)) return result.meshes;
  return [result];
}
