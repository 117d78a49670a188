#!/usr/bin/env node
// Renders an original glTF asset and its marked copy with three.js in
// Debian's Chromium (headless, software WebGL) from one fixed camera, and
// writes one PNG: original | marked | |marked - original| x AMPLIFY.
// Prints how many pixels differ by more than THRESHOLD (0..255, largest RGB
// channel difference) and the per-mesh position comparison of the two files.
//
//   node tools/render/render-pair.mjs ORIGINAL MARKED OUT.png
//        [--size 480] [--threshold 2] [--amplify 10]
//        [--azimuth DEG] [--elevation DEG] [--zoom F]
//        [--material asset|clay] [--label TEXT] [--json OUT.json]
//
// --material clay draws every mesh in one matte grey (the shape alone);
// asset (the default) keeps the asset's own materials and textures.
//
// three.js comes from web-demo/node_modules (npm, pinned in
// web-demo/package.json), playwright-core from tests/web/node_modules;
// `npm ci` in those folders installs them (tools/render/make-renders.sh does).
import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '..', '..');
const threeDir = path.join(root, 'web-demo', 'node_modules', 'three');
const webTests = path.join(root, 'tests', 'web');

function usage(message) {
  if (message) console.error(`render-pair: ${message}`);
  console.error('usage: render-pair.mjs ORIGINAL MARKED OUT.png [--size N] [--threshold T] [--amplify A]\n' +
    '       [--azimuth DEG] [--elevation DEG] [--zoom F] [--material asset|clay] [--label TEXT] [--json OUT.json]');
  process.exit(2);
}

function parseArgs(argv) {
  const opts = { size: 480, threshold: 2, amplify: 10, azimuth: 0, elevation: 10, zoom: 1, material: 'asset', label: '', json: '' };
  const files = [];
  const numeric = new Set(['size', 'threshold', 'amplify', 'azimuth', 'elevation', 'zoom']);
  for (let i = 0; i < argv.length; ++i) {
    const a = argv[i];
    if (!a.startsWith('--')) { files.push(a); continue; }
    const key = a.slice(2);
    if (!(key in opts)) usage(`unknown option ${a}`);
    if (i + 1 >= argv.length) usage(`${a} needs a value`);
    const v = argv[++i];
    if (numeric.has(key)) {
      const n = Number(v);
      if (!Number.isFinite(n)) usage(`${a} needs a number, got '${v}'`);
      opts[key] = n;
    } else {
      opts[key] = v;
    }
  }
  if (files.length !== 3) usage('need ORIGINAL MARKED OUT.png');
  if (!Number.isInteger(opts.size) || opts.size < 16 || opts.size > 4096) usage('--size must be an integer in 16..4096');
  if (opts.zoom <= 0) usage('--zoom must be positive');
  if (!['asset', 'clay'].includes(opts.material)) usage("--material is 'asset' or 'clay'");
  [opts.original, opts.marked, opts.out] = files;
  for (const f of [opts.original, opts.marked]) {
    if (!fs.existsSync(f) || !fs.statSync(f).isFile()) usage(`no such file: ${f}`);
  }
  return opts;
}

const TYPES = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8',
  '.mjs': 'text/javascript; charset=utf-8', '.wasm': 'application/wasm',
  '.json': 'application/json', '.gltf': 'model/gltf+json', '.glb': 'model/gltf-binary',
  '.png': 'image/png', '.jpg': 'image/jpeg', '.jpeg': 'image/jpeg',
};

/** Serves each URL prefix from its folder (read only, no listing, no escaping the folder). */
function serve(mounts) {
  const bases = Object.entries(mounts).map(([prefix, dir]) => [prefix, fs.realpathSync(dir)]);
  const server = http.createServer((req, res) => {
    const rel = decodeURIComponent(new URL(req.url, 'http://x').pathname);
    const mount = bases.find(([prefix]) => rel.startsWith(prefix));
    let file = null;
    if (mount && req.method === 'GET') {
      const f = path.resolve(mount[1], '.' + rel.slice(mount[0].length - 1));
      if (f.startsWith(mount[1] + path.sep) && fs.existsSync(f) && fs.statSync(f).isFile()) file = f;
    }
    if (!file) {
      res.writeHead(404, { 'content-type': 'text/plain' });
      res.end('404\n');
      return;
    }
    const body = fs.readFileSync(file);
    res.writeHead(200, {
      'content-type': TYPES[path.extname(file).toLowerCase()] || 'application/octet-stream',
      'content-length': body.length, 'cache-control': 'no-store',
    });
    res.end(body);
  });
  return new Promise((resolve, reject) => {
    server.once('error', reject);
    server.listen(0, '127.0.0.1', () => resolve({
      url: `http://127.0.0.1:${server.address().port}`,
      close: () => new Promise((r) => { server.closeAllConnections?.(); server.close(() => r()); }),
    }));
  });
}

const opts = parseArgs(process.argv.slice(2));
if (!fs.existsSync(path.join(threeDir, 'build', 'three.module.js'))) {
  console.error(`render-pair: three.js is not installed in ${path.relative(root, threeDir)} (run: cd web-demo && npm ci)`);
  process.exit(1);
}
if (!fs.existsSync(path.join(webTests, 'node_modules', 'playwright-core'))) {
  console.error('render-pair: playwright-core is not installed in tests/web (run: cd tests/web && npm ci)');
  process.exit(1);
}
const { launch } = await import(path.join(webTests, 'browser.js'));

const server = await serve({
  '/page/': here,
  '/three/': threeDir,
  '/a/': path.dirname(path.resolve(opts.original)),
  '/b/': path.dirname(path.resolve(opts.marked)),
});
const browser = await launch();
let result;
const problems = [];
try {
  const page = await browser.context.newPage();
  page.on('pageerror', (e) => problems.push(`pageerror: ${e.message}`));
  page.on('console', (m) => { if (m.type() === 'error') problems.push(`console: ${m.text()}`); });
  await page.goto(`${server.url}/page/page.html`, { waitUntil: 'load' });
  await page.waitForFunction(() => document.body.dataset.state === 'ready', null, { timeout: 60_000 });
  const name = (f) => encodeURIComponent(path.basename(f));
  const label = opts.label ? ` (${opts.label})` : '';
  result = await page.evaluate((o) => window.renderPair(o), {
    original: `/a/${name(opts.original)}`,
    marked: `/b/${name(opts.marked)}`,
    size: opts.size, threshold: opts.threshold, amplify: opts.amplify,
    azimuth: opts.azimuth, elevation: opts.elevation, zoom: opts.zoom, material: opts.material,
    labels: ['original', `marked${label}`, `|marked - original| x ${opts.amplify}`],
  });
} catch (e) {
  console.error(`render-pair: rendering failed: ${e.message}`);
  for (const p of problems) console.error(`  ${p}`);
  process.exitCode = 1;
} finally {
  await browser.close();
  await server.close();
}
if (!result) process.exit(process.exitCode || 1);

const png = Buffer.from(result.png.replace(/^data:image\/png;base64,/, ''), 'base64');
fs.mkdirSync(path.dirname(path.resolve(opts.out)), { recursive: true });
fs.writeFileSync(opts.out, png);
delete result.png;
result.original = opts.original;
result.marked = opts.marked;
result.image = opts.out;
result.image_bytes = png.length;
if (opts.json) fs.writeFileSync(opts.json, JSON.stringify(result, null, 1) + '\n');

const p = result.pixels;
const pct = (x) => `${(100 * x).toFixed(3)} %`;
console.log(`${opts.out}: ${result.size}x${result.size} per panel, ${png.length} bytes, renderer ${result.renderer}`);
console.log(`  pixels differing by more than ${result.threshold}/255: ${p.differing} of ${p.covered} covered ` +
  `(${pct(p.differing_fraction_of_covered)}; ${p.pixels} in the frame); any difference: ${p.any_difference}; ` +
  `largest channel difference ${p.max_channel_difference}/255`);
console.log(`  image PSNR over covered pixels: ${p.image_psnr_covered_db === null ? 'inf' : p.image_psnr_covered_db.toFixed(1) + ' dB'}`);
console.log(`  self-check (original rendered twice): ${result.self_check.any_difference} pixels differ`);
for (const m of result.meshes) {
  const db = m.psnr_stored_db === undefined ? m.note : m.psnr_stored_db === null ? 'identical' : `PSNR ${m.psnr_stored_db.toFixed(2)} dB over stored vertices`;
  console.log(`  mesh ${m.mesh} '${m.name}': ${m.stored_vertices} stored vertices${m.moved !== undefined ? `, ${m.moved} moved` : ''}, ${db}` +
    (m.max_screen_move_px ? `, largest move ${(100 * m.max_move_of_diagonal).toFixed(3)} % of the diagonal, ` +
      `${m.max_screen_move_px.toFixed(2)} px on screen` : '') +
    (m.matching && m.matching !== 'index' ? ` (matched by ${m.matching})` : ''));
}
if (result.self_check.any_difference !== 0) {
  console.error('render-pair: error: the renderer is not deterministic (the original rendered twice differs)');
  process.exitCode = 1;
}
