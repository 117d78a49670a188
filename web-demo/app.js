// meshmark verification page. Loads the WebAssembly module once, at start-up,
// from this page's own folder; after that it reads only the files the user
// gives it (File objects, read locally) and makes no network request.
import {
  UserError, classifyFiles, modelBytes, checkRecordText, compareBits, patchColor, cssColor,
  formatPValue, formatRate, formatNumber, describeModuleError, meshList,
} from './lib.js';

const MODULE_URL = './meshmark/meshmark.js';

const $ = (id) => document.getElementById(id);
const state = {
  mm: null,          // the module instance
  model: null,       // { name, bytes }
  record: null,      // { name, text }
  resources: new Map(),
  viewer: null,
  PatchViewer: null,
  viewerFailed: null,
  runId: 0,
};

function setState(s) {
  document.body.dataset.state = s;
}

function setStatus(text) {
  $('status').textContent = text;
}

function showError(err) {
  const e = err instanceof UserError ? err : describeModuleError(err, 'Error');
  $('error-title').textContent = e.title;
  $('error-message').textContent = e.message;
  $('error').hidden = false;
}

function clearError() {
  $('error').hidden = true;
  $('error-title').textContent = '';
  $('error-message').textContent = '';
}

function clearResult() {
  $('result').hidden = true;
  $('meshes').hidden = true;
  $('bits').replaceChildren();
  $('warnings').replaceChildren();
  $('mesh-table').replaceChildren();
  $('patch-table').replaceChildren();
  $('per-patch').hidden = true;
}

const nextFrame = () => new Promise((r) => requestAnimationFrame(() => setTimeout(r, 0)));

async function readBytes(file) {
  try {
    return new Uint8Array(await file.arrayBuffer());
  } catch (e) {
    throw new UserError('The file could not be read', `${file.name}: ${e.message}`);
  }
}

// ------------------------------------------------------------------ module
async function loadModule() {
  let mod;
  try {
    mod = await import(MODULE_URL);
  } catch (e) {
    throw new UserError('The verification module could not be loaded',
      `${MODULE_URL} did not load (${e.message}). Serve the built page folder (web-demo/build.sh) ` +
      'from a static file server; opening index.html as a file does not work.');
  }
  const create = mod.createMeshmark || mod.default;
  if (typeof create !== 'function') {
    throw new UserError('The verification module could not be loaded',
      `${MODULE_URL} has no createMeshmark export.`);
  }
  try {
    return await create();
  } catch (e) {
    throw new UserError('The verification module could not be started', String(e && e.message || e));
  }
}

// ------------------------------------------------------------------ inputs
async function takeFiles(fileList) {
  clearError();
  if (state.mm) setState('working');
  let sorted;
  try {
    sorted = classifyFiles(Array.from(fileList));
  } catch (e) {
    failInput(e);
    return;
  }
  for (const [k, v] of sorted.resources) state.resources.set(k, v);
  try {
    if (sorted.model) {
      const bytes = await modelBytes(sorted.model, state.resources, readBytes);
      state.model = { name: sorted.model.name, bytes, file: sorted.model };
      $('model-name').textContent = `${sorted.model.name} (${formatBytes(sorted.model.size)})`;
    } else if (sorted.resources.size && state.model && state.model.file) {
      // a .bin dropped after its .gltf: read the model again with it
      state.model.bytes = await modelBytes(state.model.file, state.resources, readBytes);
    }
    if (sorted.record) {
      const text = new TextDecoder().decode(await readBytes(sorted.record));
      state.record = { name: sorted.record.name, text };
      $('record-name').textContent = `${sorted.record.name} (${formatBytes(sorted.record.size)})`;
    }
  } catch (e) {
    failInput(e);
    return;
  }
  if (!sorted.model && !sorted.record && !sorted.resources.size) {
    failInput(new UserError('Nothing to verify',
      `None of the files is a model (.glb, .gltf) or a record (.json): ${sorted.ignored.join(', ')}`));
    return;
  }
  await run(sorted.model != null || sorted.resources.size > 0);
}

function failInput(e) {
  showError(e);
  setStatus('The files could not be used; see the message above.');
  setState('error');
}

function formatBytes(n) {
  if (n < 1024) return `${n} B`;
  if (n < 1024 * 1024) return `${(n / 1024).toFixed(1)} KB`;
  return `${(n / 1024 / 1024).toFixed(1)} MB`;
}

// Puts the name of the file an error is about in front of the module's message.
function nameFile(userError, raw) {
  if (raw instanceof UserError) return userError;
  const code = String((raw && raw.code) || '').replace(/\s+/g, '_');
  const file = code === 'invalid_record' ? state.record : code === 'invalid_mesh' || code === 'io_error' ? state.model : null;
  if (file && !userError.message.startsWith(file.name)) userError.message = `${file.name}: ${userError.message}`;
  return userError;
}

// ------------------------------------------------------------------ run
async function run(modelChanged) {
  if (!state.mm) return;
  const id = ++state.runId;
  clearResult();
  clearError();
  setState('working');
  let report = null;
  let colourCount = 0;
  state.report = null;

  if (state.model && state.record) {
    setStatus(`Verifying ${state.model.name} against ${state.record.name}…`);
    await nextFrame();
    try {
      checkRecordText(state.record.name, state.record.text);
      const t0 = performance.now();
      report = state.mm.detect(state.model.bytes, state.record.text);
      state.report = report;
      const ms = performance.now() - t0;
      if (id !== state.runId) return;
      showReport(report, ms);
      colourCount = (report.expected_bits || '').length;
    } catch (e) {
      if (id !== state.runId) return;
      showError(nameFile(describeModuleError(e, 'Verification failed'), e));
      setStatus('Verification failed; see the message above.');
      setState('error');
      // still show the model below when it can be read
      await showView(colourCount);
      return;
    }
  } else if (state.model) {
    setStatus(`Model ${state.model.name} loaded. Add its record (.json) to verify it.`);
  } else {
    setStatus(`Record ${state.record.name} loaded. Add the suspect model (.glb or .gltf).`);
    setState('ready');
    return;
  }

  if (modelChanged || report) await showView(colourCount);
  if (id !== state.runId) return;
  if (report) {
    setState(verdictState(report));
  } else if (document.body.dataset.state === 'working') {
    setState('model');
  }
}

// The page's state for the module's graded verdict (report.verdict):
// 'detected', 'probable' or 'not-detected'.
function verdictState(r) {
  if (r.verdict === 'probable') return 'probable';
  return r.detected ? 'detected' : 'not-detected';
}

const VERDICT_TEXT = { detected: 'Watermark detected', probable: 'Watermark probable', 'not-detected': 'Watermark not detected' };

function showReport(r, ms) {
  const verdict = verdictState(r);
  const v = $('verdict');
  v.className = `verdict ${verdict}`;
  v.replaceChildren(document.createTextNode(VERDICT_TEXT[verdict]));
  const small = document.createElement('small');
  const bitsRead = String(r.bits || '');
  const unread = [...bitsRead].filter((c) => c !== '0' && c !== '1').length;
  const alpha = typeof r.alpha === 'number' ? r.alpha : 1e-3;
  small.textContent = verdict === 'detected'
    ? `The model carries the mark of ${state.record.name}.`
    : verdict === 'probable'
      ? `The model reads like the mark of ${state.record.name}, but its p-value is above ${alpha}: ` +
        `an unmarked model reads this well with probability at most ${10 * alpha}.`
    : unread * 2 > bitsRead.length
      ? `Most bits of ${state.record.name} could not be read from this model: it is likely another model, or one changed beyond recognition.`
      : `The bits read from this model do not match ${state.record.name} better than chance.`;
  v.appendChild(small);

  $('ber').textContent = formatRate(r.ber);
  $('pvalue').textContent = formatPValue(r.p_value);
  $('patches').textContent = r.patches === undefined ? '—' : formatNumber(r.patches);
  $('elapsed').textContent = `${ms.toFixed(0)} ms`;
  // who signed the record (its signature verified in the module), or that nobody did
  $('signer').textContent = r.signer && r.signer !== 'unsigned' ? r.signer : 'unsigned (anyone could have made it)';
  document.body.dataset.detectMs = ms.toFixed(1);

  const cmp = compareBits(r.expected_bits, r.bits);
  const n = cmp.length;
  const bits = $('bits');
  for (const b of cmp) {
    const cell = document.createElement('div');
    cell.className = `bit ${b.state}`;
    cell.title = `bit ${b.index + 1}: expected ${b.expected}, read ${b.read === '?' ? 'nothing' : b.read}`;
    const exp = document.createElement('span'); exp.className = 'exp'; exp.textContent = b.expected;
    const got = document.createElement('span'); got.className = 'got'; got.textContent = b.read;
    const idx = document.createElement('span'); idx.className = 'idx'; idx.textContent = String(b.index + 1);
    idx.style.background = cssColor(patchColor(b.index, n));
    cell.dataset.index = String(b.index);
    cell.append(exp, got, idx);
    bits.appendChild(cell);
  }
  bits.dataset.read = String(r.bits ?? '');
  bits.dataset.expected = String(r.expected_bits ?? '');

  const warnings = [].concat(r.warnings || []);
  // A re-posed copy (it kept the marked model's vertices): windows the pose
  // stretched or bent read the deformation, not the mark, and were left unread.
  if (Number(r.reshaped) > 0) {
    warnings.unshift(`This copy is re-posed: ${r.reshaped} of the mark's regions were stretched or bent by the pose ` +
      'and left unread (they would read the deformation, not the mark).');
  }
  for (const w of warnings) {
    const li = document.createElement('li');
    li.textContent = String(w);
    $('warnings').appendChild(li);
  }
  showPatchTable(r);
  $('result').hidden = false;
  showMeshTable(r);
  setStatus(`Verified ${state.model.name} against ${state.record.name}.`);
}

// The per-patch list of a report: the core's for one mesh, or that of the
// only marked mesh of a glTF asset report; null when there is not one list.
function perPatchOf(r) {
  if (!r) return null;
  if (Array.isArray(r.per_patch)) return r.per_patch;
  if (Array.isArray(r.meshes) && r.meshes.length === 1) {
    const inner = r.meshes[0] && r.meshes[0].report;
    if (inner && Array.isArray(inner.per_patch)) return inner.per_patch;
  }
  return null;
}

// The payload length of a report (a mesh report, or a one-mesh asset report).
function payloadLengthOf(r) {
  if (r && typeof r.expected_bits === 'string') return r.expected_bits.length;
  const inner = r && Array.isArray(r.meshes) && r.meshes.length === 1 && r.meshes[0].report;
  return inner && typeof inner.expected_bits === 'string' ? inner.expected_bits.length : 0;
}

// What a carrier carries: a payload bit (1-based) or, beyond the payload,
// parity check k of a format 5 record.
function carriedLabel(e, i, nb) {
  const b = e.payload_bit ?? e.record_index ?? e.index ?? i;
  return nb > 0 && b >= nb ? `check ${b - nb + 1}` : String(b + 1);
}

function showPatchTable(r) {
  const rows = perPatchOf(r) || [];
  const nb = payloadLengthOf(r);
  // A patch's window can be read without a matched patch (registration).
  const isLocated = (e) => (typeof e.located === 'boolean' ? e.located : e.found_patch >= 0);
  $('per-patch').hidden = rows.length === 0;
  const cols = [
    ['carrier', (e, i) => String((e.record_index ?? e.index ?? i) + 1)],
    ['bit', (e, i) => carriedLabel(e, i, nb)],
    ['patch on model', (e) => (typeof e.found_patch === 'number' && e.found_patch >= 0 ? String(e.found_patch + 1) : '—')],
    ['S (record)', (e) => formatNumber(e.salient_record)],
    ['S* (model)', (e) => (isLocated(e) ? formatNumber(e.salient_found) : '—')],
    ['relative change', (e) => (isLocated(e) && typeof e.relative_change === 'number' ? `${(e.relative_change * 100).toFixed(2)} %` : '—')],
    ['read', (e) => String(e.bit ?? '?')],
    ['expected', (e) => String(e.expected ?? '?')],
  ];
  const head = document.createElement('tr');
  for (const [name] of cols) { const th = document.createElement('th'); th.textContent = name; head.appendChild(th); }
  const thead = document.createElement('thead'); thead.appendChild(head);
  const tbody = document.createElement('tbody');
  for (const [i, e] of rows.entries()) {
    const tr = document.createElement('tr');
    for (const [, get] of cols) { const td = document.createElement('td'); td.textContent = get(e, i); td.className = 'num'; tr.appendChild(td); }
    tbody.appendChild(tr);
  }
  $('patch-table').replaceChildren(thead, tbody);
}

// Columns of the per-mesh table, in this order when present; other scalar
// fields of the module's per-mesh objects follow.
const PREFERRED = ['index', 'entry', 'name', 'mesh', 'record_mesh', 'record_name', 'matched_mesh', 'matched_name',
  'vertices', 'vertex_count', 'faces', 'face_count', 'detected', 'bits', 'expected_bits', 'ber', 'p_value', 'patches', 'matched'];
// bookkeeping fields of the asset report that say nothing to a reader
const HIDDEN = ['entry', 'by_index', 'kind'];
const LABELS = {
  p_value: 'p-value', ber: 'BER', ber_read: 'BER of read bits', vertex_count: 'vertices', face_count: 'faces',
  expected_bits: 'expected', record_mesh: 'record mesh', record_name: 'marked mesh', matched_mesh: 'model mesh',
  matched_name: 'found as',
};

function showMeshTable(r) {
  // a glTF asset report row keeps the mesh's own report inside: lift its counts
  let rows = Array.isArray(r.meshes) && r.meshes.length
    ? r.meshes.map((m) => {
      const inner = m && m.report && typeof m.report === 'object' ? m.report : {};
      return { ...m, patches: m.patches ?? inner.patches, matched: m.matched ?? inner.matched };
    })
    : null;
  if (!rows) {
    // one mesh: the report itself is the row
    rows = [{ index: 0, detected: r.detected, bits: r.bits, ber: r.ber, p_value: r.p_value, patches: r.patches, matched: r.matched }];
  }
  const keys = [];
  for (const row of rows) {
    for (const [k, val] of Object.entries(row)) {
      const scalar = val === null || ['string', 'number', 'boolean'].includes(typeof val);
      if (scalar && !keys.includes(k) && !HIDDEN.includes(k)) keys.push(k);
    }
  }
  keys.sort((a, b) => {
    const ia = PREFERRED.indexOf(a), ib = PREFERRED.indexOf(b);
    return (ia < 0 ? 99 : ia) - (ib < 0 ? 99 : ib);
  });
  const table = $('mesh-table');
  const head = document.createElement('tr');
  for (const k of keys) {
    const th = document.createElement('th');
    th.textContent = LABELS[k] || k.replace(/_/g, ' ');
    head.appendChild(th);
  }
  const thead = document.createElement('thead'); thead.appendChild(head);
  const tbody = document.createElement('tbody');
  for (const row of rows) {
    const tr = document.createElement('tr');
    if (typeof row.detected === 'boolean') tr.className = row.detected ? 'yes' : 'no';
    for (const k of keys) {
      const td = document.createElement('td');
      const val = row[k];
      if (val === undefined || val === null || val === '') td.textContent = '—';
      else if (k === 'ber') td.textContent = formatRate(val);
      else if (k === 'p_value') td.textContent = formatPValue(val);
      else td.textContent = formatNumber(val);
      if (typeof val === 'number') td.className = 'num';
      if (k === 'bits' || k === 'expected_bits') td.className = 'bits-cell';
      tr.appendChild(td);
    }
    tbody.appendChild(tr);
  }
  table.replaceChildren(thead, tbody);
  $('meshes').hidden = false;
}

// Each bit's chip takes the colour of the suspect patch it was read from (the
// report's per_patch.found_patch), so a bit can be found in the 3D view; grey
// when no patch matched. Without per-patch data (or with several meshes),
// chip k takes the colour of patch k.
function recolourBitChips(meshCount, count) {
  const perPatch = meshCount === 1 ? perPatchOf(state.report) : null;
  for (const cell of $('bits').querySelectorAll('.bit')) {
    const i = Number(cell.dataset.index);
    const idx = cell.querySelector('.idx');
    let p = i;
    if (perPatch) {
      // the bit's carrier (format 4 records may have several; the first)
      const entry = perPatch.find((e) => (e.payload_bit ?? e.record_index ?? e.index) === i) || perPatch[i];
      p = entry && typeof entry.found_patch === 'number' ? entry.found_patch : -1;
      cell.title += p >= 0 ? `; read from patch ${p + 1} of the model` : '; no matching patch on the model';
    }
    idx.style.background = p >= 0 ? cssColor(patchColor(p, count)) : 'var(--unread)';
  }
}

// ------------------------------------------------------------------ 3D view
async function showView(colourCount) {
  const view = $('view');
  document.body.dataset.view = 'pending';
  if (!state.model) return;
  let meshes, unusable;
  try {
    const all = meshList(state.mm.analyze(state.model.bytes));
    meshes = all.filter((m) => m && m.positions && m.faces);
    unusable = all.filter((m) => !(m && m.positions && m.faces));
  } catch (e) {
    view.hidden = true;
    document.body.dataset.view = 'none';
    // Without a record, an unreadable model is the main message.
    if (!state.record) {
      showError(nameFile(describeModuleError(e, 'The model could not be read'), e));
      setStatus('The model could not be read; see the message above.');
      setState('error');
    }
    return;
  }
  let maxLabel = -1;
  for (const m of meshes) for (const l of m.labels || []) if (l > maxLabel) maxLabel = l;
  const count = Math.max(colourCount, maxLabel + 1);

  view.hidden = false;
  if (!state.viewer && !state.viewerFailed) {
    try {
      state.viewer = new state.PatchViewer($('viewer'));
    } catch (e) {
      state.viewerFailed = e;
    }
  }
  if (!state.viewer) {
    $('viewer').hidden = true;
    $('viewer-note').textContent = `3D view unavailable (${state.viewerFailed.message}); the verdict above does not depend on it.`;
    document.body.dataset.view = 'unavailable';
    return;
  }
  recolourBitChips(meshes.length, count);
  const shown = state.viewer.show(meshes, count);
  const skipped = unusable.length
    ? ` Not shown: ${unusable.map((m) => `mesh ${m.index ?? '?'}${m.name ? ` “${m.name}”` : ''} (${m.unusable || 'unusable'})`).join('; ')}.`
    : '';
  $('viewer-note').textContent =
    `${meshes.length > 1 ? `${meshes.length} meshes, each in its own space: ` : ''}` +
    `${shown.vertices.toLocaleString('en')} vertices (welded), ${shown.faces.toLocaleString('en')} triangles, ` +
    `${shown.patches} significant patch${shown.patches === 1 ? '' : 'es'}. Drag to rotate, scroll to zoom.${skipped}`;
  $('viewer').dataset.patches = String(shown.patches);
  await nextFrame();
  document.body.dataset.view = 'ready';
}

// ------------------------------------------------------------------ wiring
function wire() {
  const dz = $('dropzone');
  for (const ev of ['dragenter', 'dragover']) {
    dz.addEventListener(ev, (e) => { e.preventDefault(); dz.classList.add('over'); });
  }
  for (const ev of ['dragleave', 'drop']) {
    dz.addEventListener(ev, (e) => { e.preventDefault(); dz.classList.remove('over'); });
  }
  dz.addEventListener('drop', (e) => { if (e.dataTransfer && e.dataTransfer.files.length) takeFiles(e.dataTransfer.files); });
  // a file dropped next to the zone must not make the browser navigate to it
  window.addEventListener('dragover', (e) => e.preventDefault());
  window.addEventListener('drop', (e) => e.preventDefault());
  // The inputs are emptied once read, so that picking the same file again
  // (after changing it on disk, say) runs again; the chosen names are listed.
  for (const id of ['model-input', 'record-input']) {
    $(id).addEventListener('change', (e) => {
      const files = [...e.target.files];
      e.target.value = '';
      if (files.length) takeFiles(files);
    });
  }
}

async function main() {
  wire();
  // Everything the page will ever fetch is fetched now: the module and the
  // 3D viewer (three.js). Files the user gives are read locally.
  const viewer = import('./viewer.js').then(
    (m) => { state.PatchViewer = m.PatchViewer; },
    (e) => { state.viewerFailed = new Error(`the 3D viewer did not load: ${e.message}`); });
  try {
    state.mm = await loadModule();
    await viewer;
  } catch (e) {
    showError(e);
    setStatus('The page cannot verify anything without its module.');
    setState('module-error');
    return;
  }
  const version = typeof state.mm.version === 'function' ? state.mm.version() : state.mm.version;
  if (version) $('version').textContent = `meshmark ${version}.`;
  setStatus(state.mm.hasGltf === false
    ? 'Ready, but this build of the module reads only OBJ, PLY, OFF and STL (no glTF).'
    : 'Ready. Drop a model and its record, or pick them above.');
  setState('ready');
  // files picked before the module was ready
  const pending = [...$('model-input').files, ...$('record-input').files];
  if (pending.length) takeFiles(pending);
}

main();
