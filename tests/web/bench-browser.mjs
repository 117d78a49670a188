// Detection time of the WebAssembly module inside headless Chromium, for the
// benchmark table (docs/benchmarks.md): the built page is served on
// 127.0.0.1 and the module is driven from the page itself.
//
//   node tests/web/bench-browser.mjs DIST MODEL RECORD [RUNS]
//
// Prints one JSON line: {model, vertices?, runs, ms: [...], median_ms, detected}.
import fs from 'node:fs';
import path from 'node:path';
import { startServer } from './server.js';
import { launch, openPage } from './browser.js';

const [dist, model, record, runsArg] = process.argv.slice(2);
if (!dist || !model || !record) {
  console.error('usage: node bench-browser.mjs DIST MODEL RECORD [RUNS]');
  process.exit(2);
}
const runs = Number(runsArg || 5);
const server = await startServer(dist);
const browser = await launch();
try {
  const page = await openPage(browser.context, server.url);
  const result = await page.evaluate(async ({ b64, rec, runs }) => {
    const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    const mod = await import('./meshmark/meshmark.js');
    const mm = await (mod.createMeshmark || mod.default)();
    const ms = [];
    let report;
    for (let i = 0; i < runs; i++) {
      const t0 = performance.now();
      report = mm.detect(bytes, rec);
      ms.push(performance.now() - t0);
    }
    return { ms, detected: report.detected, bits: report.bits };
  }, { b64: fs.readFileSync(model).toString('base64'), rec: fs.readFileSync(record, 'utf8'), runs });
  const sorted = [...result.ms].sort((a, b) => a - b);
  const median = sorted[Math.floor(sorted.length / 2)];
  console.log(JSON.stringify({
    model: path.basename(model), runs, ms: result.ms.map((x) => Number(x.toFixed(1))),
    median_ms: Number(median.toFixed(1)), detected: result.detected, bits: result.bits,
  }));
} finally {
  await browser.close();
  await server.close();
}
