// Browser tests of the verification page: Debian's Chromium, headless, driven
// by playwright-core against the built page served on 127.0.0.1.
//
// Environment (tests/run-web.sh sets it):
//   MESHMARK_WEB_DIST        the built page with its module (web-demo/build.sh)
//   MESHMARK_WEB_DIST_BARE   the same page built --without-module
//   MESHMARK_WEB_FIXTURES    folder with marked.glb, marked.json, marked-draco.glb,
//                            marked-meshopt.glb (gltfpack -cc), probable.glb and
//                            probable.json (8 carriers: p 5.5e-3), original.glb,
//                            corrupt.glb, tampered.json, other.glb, stretched.glb and
//                            stretched-native.json (made by run-web.sh with the native CLI,
//                            draco_transcoder, gltfpack and stretch.js)
//   MESHMARK_CORPUS          the shared corpus (for a .gltf with a separate .bin)
//   MESHMARK_WEB_ARTIFACTS   where screenshots go
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { startServer } from './server.js';
import { launch, openPage, waitForState } from './browser.js';

const env = process.env;
const DIST = env.MESHMARK_WEB_DIST || '';
const BARE = env.MESHMARK_WEB_DIST_BARE || '';
const FIX = env.MESHMARK_WEB_FIXTURES || '';
const CORPUS = env.MESHMARK_CORPUS || '';
const ARTIFACTS = env.MESHMARK_WEB_ARTIFACTS || path.resolve('artifacts');
fs.mkdirSync(ARTIFACTS, { recursive: true });

const fix = (name) => path.join(FIX, name);
const haveModule = DIST && fs.existsSync(path.join(DIST, 'meshmark', 'meshmark.js'));
const haveFixtures = FIX && fs.existsSync(fix('marked.glb')) && fs.existsSync(fix('marked.json'));
const noModule = haveModule ? false : `no built page with its module (MESHMARK_WEB_DIST=${DIST || 'unset'})`;
const noFixtures = noModule || (haveFixtures ? false : `no marked fixtures (MESHMARK_WEB_FIXTURES=${FIX || 'unset'})`);

let browser;
const servers = {};

before(async () => {
  browser = await launch();
  if (haveModule) servers.full = await startServer(DIST);
  if (BARE) servers.bare = await startServer(BARE);
});

after(async () => {
  if (browser) await browser.close();
  for (const s of Object.values(servers)) await s.close();
});

/** Opens the page and waits until it says it is ready (or that its module failed). */
async function open(server, states = ['ready']) {
  const page = await openPage(browser.context, server.url);
  const s = await waitForState(page, [...states, 'ready', 'module-error']);
  assert.ok(states.includes(s), `page state ${s}, wanted ${states.join('/')}; error: ${await errorText(page)}`);
  await page.waitForLoadState('networkidle');
  page.phase = 'after-load';
  return page;
}

async function errorText(page) {
  return page.evaluate(() => {
    const e = document.getElementById('error');
    return e && !e.hidden ? `${e.querySelector('h2').textContent}: ${e.querySelector('p').textContent}` : '';
  });
}

/** Every request went to the page's own server, and none at all after load. */
function assertOnlyOwnRequests(page, server) {
  const origin = new URL(server.url).origin;
  const network = page.requests.filter((r) => !r.url.startsWith('data:') && !r.url.startsWith('blob:'));
  const foreign = network.filter((r) => new URL(r.url).origin !== origin);
  assert.deepEqual(foreign, [], `requests to other hosts: ${JSON.stringify(foreign)}`);
  const late = network.filter((r) => r.phase !== 'loading');
  assert.deepEqual(late, [], `requests after the page loaded: ${JSON.stringify(late)}`);
  assert.ok(network.length >= 3, `expected the page's own files among the requests, saw ${network.length}`);
  // what the browser asked for is what the server answered
  for (const r of network) {
    const p = new URL(r.url).pathname;
    assert.ok(server.served.some((s) => s.path === p || s.path.startsWith(`${p}?`)), `server never saw ${p}`);
  }
}

// The payload of a record: a mesh record has it at the top; a glTF asset
// record (kind meshmark-asset-record) keeps one mesh record per entry.
function recordBits(rec) {
  if (typeof rec.bits === 'string') return rec.bits;
  assert.ok(Array.isArray(rec.entries) && rec.entries.length === 1, 'a single-mesh asset record');
  return rec.entries[0].record.bits;
}

// The bit each carrier (record patch) should read: its code bit's, the
// payload followed by the parity checks of a format 5 record (row k: '1' at
// the payload bits check k adds up), computed here from the JSON.
function carrierBits(rec) {
  const r = typeof rec.bits === 'string' ? rec : rec.entries[0].record;
  const checks = (r.parity || []).map((row) =>
    String([...row].reduce((v, c, b) => v ^ (c === '1' && r.bits[b] === '1' ? 1 : 0), 0)));
  const code = r.bits + checks.join('');
  return r.patches.map((p) => code[p.payload_bit]).join('');
}

async function shot(page, name) {
  const file = path.join(ARTIFACTS, `${name}.png`);
  await page.screenshot({ path: file, fullPage: true });
  return file;
}

// The record first: with it in place, picking the model starts one verification.
async function pick(page, modelPaths, recordPath) {
  if (recordPath) await page.setInputFiles('#record-input', recordPath);
  if (modelPaths) await page.setInputFiles('#model-input', [].concat(modelPaths));
}

async function bitsShown(page) {
  return page.evaluate(() => {
    const b = document.getElementById('bits');
    const cells = [...b.querySelectorAll('.bit')];
    return {
      read: b.dataset.read,
      expected: b.dataset.expected,
      readCells: cells.map((c) => c.querySelector('.got').textContent).join(''),
      expectedCells: cells.map((c) => c.querySelector('.exp').textContent).join(''),
      states: cells.map((c) => c.classList[1]),
      verdict: document.getElementById('verdict').textContent,
      ber: document.getElementById('ber').textContent,
      p: document.getElementById('pvalue').textContent,
      signer: document.getElementById('signer').textContent,
      rows: document.querySelectorAll('#mesh-table tbody tr').length,
      ms: Number(document.body.dataset.detectMs),
    };
  });
}

async function waitForView(page) {
  await page.waitForFunction(() => ['ready', 'none', 'unavailable'].includes(document.body.dataset.view), null, { timeout: 60_000 });
  return page.evaluate(() => ({ view: document.body.dataset.view, patches: Number(document.getElementById('viewer').dataset.patches || 0) }));
}

/** The colours of the 3D view's pixels: counts of reddish, yellowish and orange patch pixels. */
async function patchPixels(page) {
  const png = await page.locator('#viewer canvas').screenshot();
  // Decode through the browser itself: draw the PNG on a canvas and count pixels.
  return page.evaluate(async (b64) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = document.createElement('canvas');
    c.width = img.width; c.height = img.height;
    const g = c.getContext('2d');
    g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let patch = 0, grey = 0;
    for (let i = 0; i < d.length; i += 4) {
      const [r, gg, b] = [d[i], d[i + 1], d[i + 2]];
      if (r > 90 && b < 0.45 * r && r - b > 60) patch++;          // red..yellow (blue channel low)
      else if (Math.abs(r - gg) < 18 && Math.abs(gg - b) < 18 && r > 60) grey++;  // lit grey surface
    }
    return { patch, grey };
  }, png.toString('base64'));
}

// ------------------------------------------------------------------ tests

test('without its module the page says so in a readable message', { skip: BARE ? false : 'MESHMARK_WEB_DIST_BARE unset' }, async () => {
  const page = await open(servers.bare, ['module-error']);
  const msg = await errorText(page);
  assert.match(msg, /verification module could not be loaded/);
  assert.match(msg, /meshmark\/meshmark\.js/);
  // picking files now changes nothing and breaks nothing
  await shot(page, 'module-missing');
  assertOnlyOwnRequests(page, servers.bare);
  assert.deepEqual(page.problems.filter((p) => !/404|Failed to load|Failed to fetch/.test(p)), []);
  await page.close();
});

// The request check itself: a request made after load must make it fail.
test('the request recorder catches a request made after the page loaded', { skip: BARE ? false : 'MESHMARK_WEB_DIST_BARE unset' }, async () => {
  const page = await open(servers.bare, ['module-error']);
  assertOnlyOwnRequests(page, servers.bare);
  await page.evaluate(() => fetch('./style.css?late').then((r) => r.text()));
  assert.throws(() => assertOnlyOwnRequests(page, servers.bare), /requests after the page loaded/);
  await page.close();
});

test('a marked corpus asset and its record show "detected" with the right bits', { skip: noFixtures }, async (t) => {
  const page = await open(servers.full);
  await pick(page, fix('marked.glb'), fix('marked.json'));
  assert.equal(await waitForState(page, ['detected', 'not-detected', 'error']), 'detected', await errorText(page));
  const bits = recordBits(JSON.parse(fs.readFileSync(fix('marked.json'), 'utf8')));
  assert.match(bits, /^[01]{10,}$/, 'the record has a bit string');
  const shown = await bitsShown(page);
  assert.match(shown.verdict, /^Watermark detected/);
  assert.equal(shown.expected, bits, 'expected bits shown are the record\'s');
  assert.equal(shown.expectedCells, bits);
  assert.equal(shown.read, bits, 'bits read from the marked model are the record\'s');
  assert.equal(shown.readCells, bits);
  assert.ok(shown.states.every((s) => s === 'match'), `bit states ${shown.states}`);
  assert.equal(shown.ber, '0.0 %');
  const signer = fs.readFileSync(fix('signer.txt'), 'utf8').trim();
  assert.match(signer, /^ed25519:[0-9a-f]{16}$/, 'keygen printed the fingerprint');
  assert.equal(shown.signer, signer, 'the page shows who signed the record');
  assert.ok(shown.rows >= 1, 'per-mesh table has a row');
  const perPatch = await page.$$eval('#patch-table tbody tr', (rows) => rows.map((r) => [...r.cells].map((c) => c.textContent)));
  const carriers = carrierBits(JSON.parse(fs.readFileSync(fix('marked.json'), 'utf8')));
  assert.ok(carriers.length >= bits.length);
  assert.equal(perPatch.length, carriers.length, 'one per-patch row per carrier');
  assert.deepEqual(perPatch.map((r) => r[6]).join(''), carriers, 'per-patch "read" column');
  assert.deepEqual(perPatch.map((r) => r[7]).join(''), carriers, 'per-patch "expected" column');
  assert.ok(perPatch.every((r) => Number(r[3]) > 0 && Number(r[4]) > 0), 'salient values of record and model shown');
  const view = await waitForView(page);
  assert.equal(view.view, 'ready');
  assert.ok(view.patches >= bits.length, `3D view colours ${view.patches} patches for ${bits.length} bits`);
  const px = await patchPixels(page);
  assert.ok(px.patch > 500 && px.grey > 500, `3D view shows coloured patches on a grey model: ${JSON.stringify(px)}`);
  t.diagnostic(`browser detect time: ${shown.ms} ms (marked.glb)`);
  await shot(page, 'detected');
  assertOnlyOwnRequests(page, servers.full);
  assert.deepEqual(page.problems, []);
  await page.close();
});

test('a re-posed copy: the page reads what the native CLI reads and says which regions the pose reshaped', { skip: noFixtures }, async () => {
  const native = JSON.parse(fs.readFileSync(fix('stretched-native.json'), 'utf8')).overall;
  assert.ok(native.reshaped >= 1, `the fixture has windows the stretch reshaped: ${JSON.stringify(native)}`);
  const page = await open(servers.full);
  await pick(page, fix('stretched.glb'), fix('marked.json'));
  const s = await waitForState(page, ['detected', 'not-detected', 'error']);
  assert.equal(s, native.detected ? 'detected' : 'not-detected', await errorText(page));
  const shown = await bitsShown(page);
  assert.equal(shown.read, native.bits, 'the browser build reads the bits the native build reads');
  const warnings = await page.$$eval('#warnings li', (li) => li.map((x) => x.textContent));
  const line = warnings.find((w) => /re-posed/.test(w));
  assert.ok(line, `a warning names the re-pose: ${JSON.stringify(warnings)}`);
  assert.match(line, new RegExp(`: ${native.reshaped} of the mark's regions`), 'the count is the native one');
  assert.deepEqual(page.problems, []);
  await page.close();
});

test('the marked asset, Draco-compressed after marking, still shows "detected"', { skip: noFixtures }, async () => {
  const glb = fs.readFileSync(fix('marked-draco.glb'));
  const jsonChunk = glb.subarray(20, 20 + glb.readUInt32LE(12)).toString('utf8');
  assert.match(jsonChunk, /KHR_draco_mesh_compression/, 'the fixture really is Draco-compressed');
  const page = await open(servers.full);
  await pick(page, fix('marked-draco.glb'), fix('marked.json'));
  assert.equal(await waitForState(page, ['detected', 'not-detected', 'error']), 'detected', await errorText(page));
  const bits = recordBits(JSON.parse(fs.readFileSync(fix('marked.json'), 'utf8')));
  const shown = await bitsShown(page);
  assert.equal(shown.read, bits);
  assert.equal((await waitForView(page)).view, 'ready');
  await shot(page, 'detected-draco');
  assertOnlyOwnRequests(page, servers.full);
  assert.deepEqual(page.problems, []);
  await page.close();
});

test('the marked asset after gltfpack -cc (EXT_meshopt_compression) still shows "detected"', { skip: noFixtures }, async () => {
  const glb = fs.readFileSync(fix('marked-meshopt.glb'));
  const jsonChunk = glb.subarray(20, 20 + glb.readUInt32LE(12)).toString('utf8');
  assert.match(jsonChunk, /"extensionsRequired":\[[^\]]*"EXT_meshopt_compression"/, 'the fixture really is meshopt-compressed');
  const page = await open(servers.full);
  await pick(page, fix('marked-meshopt.glb'), fix('marked.json'));
  assert.equal(await waitForState(page, ['detected', 'not-detected', 'error']), 'detected', await errorText(page));
  const bits = recordBits(JSON.parse(fs.readFileSync(fix('marked.json'), 'utf8')));
  assert.equal((await bitsShown(page)).read, bits);
  await shot(page, 'detected-meshopt');
  assertOnlyOwnRequests(page, servers.full);
  assert.deepEqual(page.problems, []);
  await page.close();
});

test('a 50 k-vertex Draco scan marked natively shows "detected"; browser and native detect times', { skip: noFixtures }, async (t) => {
  const page = await open(servers.full);
  await pick(page, fix('large-marked.glb'), fix('large-marked.json'));
  assert.equal(await waitForState(page, ['detected', 'not-detected', 'error'], 300_000), 'detected', await errorText(page));
  const bits = recordBits(JSON.parse(fs.readFileSync(fix('large-marked.json'), 'utf8')));
  const shown = await bitsShown(page);
  assert.equal(shown.read, bits);
  assert.match(shown.signer, /^unsigned/, 'an unsigned record is shown as unsigned');
  assert.ok(shown.ms > 0);
  // the first call runs on a cold module; pick the model again for a warm time
  const before = await page.evaluate(() => document.body.dataset.detectMs);
  await page.setInputFiles('#model-input', fix('large-marked.glb'));
  await page.waitForFunction((b) => document.body.dataset.state === 'detected' && document.body.dataset.detectMs !== b,
    before, { timeout: 120_000 });
  const warm = (await bitsShown(page)).ms;
  const native = fs.readFileSync(fix('large-native.txt'), 'utf8');
  const core = native.match(/timing: detect[^\n]*?([0-9.]+) s/);
  const wall = native.match(/^wall ([0-9.]+) s/m);
  t.diagnostic(`50k-vertex Draco asset: browser detect ${shown.ms.toFixed(0)} ms (first call), ${warm.toFixed(0)} ms (second); native CLI detect ` +
    `${core ? `${(Number(core[1]) * 1000).toFixed(0)} ms (its own timing)` : 'n/a'}, ` +
    `${wall ? `${(Number(wall[1]) * 1000).toFixed(0)} ms wall` : ''}`);
  await waitForView(page);
  await shot(page, 'detected-50k-draco');
  assertOnlyOwnRequests(page, servers.full);
  assert.deepEqual(page.problems, []);
  await page.close();
});

test('a mark read in full at p just above alpha shows "probable" with its p-value', { skip: noFixtures }, async () => {
  const page = await open(servers.full);
  await pick(page, fix('probable.glb'), fix('probable.json'));
  assert.equal(await waitForState(page, ['detected', 'probable', 'not-detected', 'error']), 'probable', await errorText(page));
  const shown = await bitsShown(page);
  assert.match(shown.verdict, /^Watermark probable/);
  assert.match(shown.verdict, /at most 0\.01/);
  assert.equal(shown.read, shown.expected);
  await shot(page, 'probable');
  assertOnlyOwnRequests(page, servers.full);
  assert.deepEqual(page.problems, []);
  await page.close();
});

test('the unmarked original shows "not detected"', { skip: noFixtures }, async () => {
  const page = await open(servers.full);
  await pick(page, fix('original.glb'), fix('marked.json'));
  assert.equal(await waitForState(page, ['detected', 'not-detected', 'error']), 'not-detected', await errorText(page));
  const shown = await bitsShown(page);
  assert.match(shown.verdict, /^Watermark not detected/);
  assert.notEqual(shown.read, shown.expected);
  assert.ok(shown.states.some((s) => s !== 'match'));
  await waitForView(page);
  await shot(page, 'not-detected');
  assertOnlyOwnRequests(page, servers.full);
  assert.deepEqual(page.problems, []);
  await page.close();
});

test('a corrupt model shows a readable error, and the page still verifies afterwards', { skip: noFixtures }, async () => {
  const page = await open(servers.full);
  await pick(page, fix('corrupt.glb'), fix('marked.json'));
  assert.equal(await waitForState(page, ['detected', 'not-detected', 'error']), 'error');
  const msg = await errorText(page);
  assert.ok(msg.length > 20 && !/undefined|\[object/.test(msg), `readable message: ${msg}`);
  assert.match(msg, /corrupt\.glb/, `the message names the file: ${msg}`);
  assert.ok(await page.locator('#result').isHidden(), 'no verdict shown for a corrupt file');
  await shot(page, 'corrupt-file');
  await pick(page, fix('marked.glb'));
  assert.equal(await waitForState(page, ['detected', 'not-detected', 'error']), 'detected', await errorText(page));
  assert.equal(await errorText(page), '', 'the error is cleared');
  assertOnlyOwnRequests(page, servers.full);
  await page.close();
});

test('a damaged record shows a readable error', { skip: noFixtures }, async () => {
  const page = await open(servers.full);
  await pick(page, fix('marked.glb'), fix('tampered.json'));
  assert.equal(await waitForState(page, ['detected', 'not-detected', 'error']), 'error');
  const msg = await errorText(page);
  assert.match(msg, /record/i, `message says the record is at fault: ${msg}`);
  assert.match(msg, /tampered\.json/, `the message names the file: ${msg}`);
  assert.ok(!/undefined|\[object/.test(msg), msg);
  await shot(page, 'wrong-record');
  assertOnlyOwnRequests(page, servers.full);
  await page.close();
});

test('a JSON file that is not a record shows a readable error', { skip: noModule || (CORPUS ? false : 'MESHMARK_CORPUS unset') }, async () => {
  const page = await open(servers.full);
  // the corpus manifest: valid JSON, but an array, not a record
  await pick(page, path.join(CORPUS, 'classic/threedscans/tennyson_10k.glb'), path.join(CORPUS, 'manifest.json'));
  assert.equal(await waitForState(page, ['detected', 'not-detected', 'error']), 'error');
  const msg = await errorText(page);
  assert.match(msg, /manifest\.json/);
  assert.match(msg, /not a meshmark record/);
  await shot(page, 'not-a-record');
  assertOnlyOwnRequests(page, servers.full);
  await page.close();
});

test('a record for another model does not show "detected"', { skip: noFixtures }, async () => {
  const page = await open(servers.full);
  await pick(page, fix('other.glb'), fix('marked.json'));
  const s = await waitForState(page, ['detected', 'not-detected', 'error']);
  assert.notEqual(s, 'detected');
  if (s === 'error') {
    const msg = await errorText(page);
    assert.ok(msg.length > 20 && !/undefined|\[object/.test(msg), msg);
  } else {
    const shown = await bitsShown(page);
    assert.match(shown.verdict, /^Watermark not detected/);
  }
  await shot(page, 'other-model');
  assertOnlyOwnRequests(page, servers.full);
  await page.close();
});

// A .gltf whose buffer is a separate .bin: dropped together the page reads it
// (no record yet: it shows the model and its patches); alone, it names the missing file.
const GLTF = CORPUS && path.join(CORPUS, 'game/kenney_craft_speederD/craft_speederD.gltf');
const GLTF_BIN = CORPUS && path.join(CORPUS, 'game/kenney_craft_speederD/craft_speederD_data.bin');

async function drop(page, files) {
  const payload = files.map((f) => ({ name: path.basename(f), b64: fs.readFileSync(f).toString('base64') }));
  const dt = await page.evaluateHandle((items) => {
    const d = new DataTransfer();
    for (const it of items) {
      const bytes = Uint8Array.from(atob(it.b64), (c) => c.charCodeAt(0));
      d.items.add(new File([bytes], it.name));
    }
    return d;
  }, payload);
  await page.dispatchEvent('#dropzone', 'drop', { dataTransfer: dt });
}

test('a .gltf dropped with its .bin is read; dropped alone, the missing .bin is named', { skip: noModule || (CORPUS ? false : 'MESHMARK_CORPUS unset') }, async () => {
  const page = await open(servers.full);
  await drop(page, [GLTF]);
  assert.equal(await waitForState(page, ['model', 'error']), 'error');
  assert.match(await errorText(page), /craft_speederD_data\.bin/);
  await shot(page, 'gltf-missing-bin');
  await drop(page, [GLTF, GLTF_BIN]);
  assert.equal(await waitForState(page, ['model', 'error']), 'model', await errorText(page));
  assert.equal(await errorText(page), '');
  const view = await waitForView(page);
  assert.equal(view.view, 'ready');
  await shot(page, 'model-only');
  assertOnlyOwnRequests(page, servers.full);
  assert.deepEqual(page.problems, []);
  await page.close();
});
