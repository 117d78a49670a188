#!/usr/bin/env node
// Runs the Khronos glTF validator (npm gltf-validator) on glTF/GLB files.
//   node validate.js FILE...            one JSON line per file: counts and issue codes
//   node validate.js --compare IN OUT   exit 1 if OUT has an issue (code at some
//                                       severity, errors included) more often than IN
const fs = require('fs');
const path = require('path');
const validator = require('gltf-validator');

const SEVERITY = ['error', 'warning', 'info', 'hint'];

async function validate(file) {
  const bytes = new Uint8Array(fs.readFileSync(file));
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 0,
    externalResourceFunction: (uri) => new Promise((resolve, reject) => {
      const p = path.resolve(path.dirname(file), decodeURIComponent(uri));
      fs.readFile(p, (err, data) => (err ? reject(err.toString()) : resolve(new Uint8Array(data))));
    }),
  });
  const codes = {};
  for (const m of report.issues.messages) {
    const key = `${SEVERITY[m.severity]}:${m.code}`;
    codes[key] = (codes[key] || 0) + 1;
  }
  return {
    file,
    errors: report.issues.numErrors,
    warnings: report.issues.numWarnings,
    infos: report.issues.numInfos,
    hints: report.issues.numHints,
    codes,
    messages: report.issues.messages.slice(0, 5).map((m) => `${SEVERITY[m.severity]} ${m.code} ${m.pointer || ''}: ${m.message}`),
  };
}

async function main() {
  const args = process.argv.slice(2);
  if (args[0] === '--compare') {
    const [a, b] = await Promise.all([validate(args[1]), validate(args[2])]);
    const added = [];
    for (const [k, n] of Object.entries(b.codes)) {
      if (n > (a.codes[k] || 0)) added.push(`${k} x${n - (a.codes[k] || 0)}`);
    }
    // errors the input already had are not ours; anything new is
    const ok = added.length === 0;
    console.log(JSON.stringify({ input: a.file, output: b.file, ok, output_errors: b.errors,
      input_issues: a.codes, output_issues: b.codes, new_issues: added,
      messages: ok ? [] : b.messages }));
    process.exit(ok ? 0 : 1);
  }
  let bad = 0;
  for (const f of args) {
    try {
      const r = await validate(f);
      console.log(JSON.stringify(r));
      if (r.errors) bad++;
    } catch (e) {
      console.log(JSON.stringify({ file: f, failed: String(e) }));
      bad++;
    }
  }
  process.exit(bad ? 1 : 0);
}
main();
