#!/usr/bin/env node
// Table of a corpus sweep (sweep.jsonl written by GltfCorpus.Sweep).
const fs = require('fs');
const lines = fs.readFileSync(process.argv[2], 'utf8').split('\n').filter(Boolean).map((l) => JSON.parse(l));
const f = (x, d = 2) => (x === undefined || x === null ? '-' : typeof x === 'number' ? x.toFixed(d) : String(x));
console.log('| asset | marked meshes | PSNR dB (min) | embed s | detect BER | moved | normals | unmoved normals changed | other diffs | validator new issues | 11-bit check: BER, strengthened | qp14 BER | qp11 BER |');
console.log('|---|---|---|---|---|---|---|---|---|---|---|---|---|');
for (const j of lines) {
  if (j.embed_error) {
    console.log(`| ${j.asset} | 0 (${j.embed_error.slice(0, 120)}) | | | | | | | | | | | |`);
    continue;
  }
  const ms = j.summary.meshes;
  const marked = ms.filter((m) => m.marked);
  const psnr = Math.min(...marked.map((m) => m.psnr));
  const d = j.diff || {};
  const v = j.validator && j.validator.new_issues ? (j.validator.new_issues.length ? j.validator.new_issues.join(' ') : 'none') : '-';
  // the embedder's re-quantization check per marked mesh: BER there, and where
  // the mark was made again, how (carriers left out, or h raised)
  const again = (m) => (m.avoided ? ` (${m.avoided} carrier${m.avoided > 1 ? 's' : ''} left out)` : ` (h ${f(m.h, 3)})`);
  const rq = marked.filter((m) => m.requantize_ber !== undefined)
    .map((m) => `${m.mesh}: ${f(m.requantize_ber)}${m.strengthened ? again(m) : ''}`).join(', ') || '-';
  const q = (k) => (j[k] ? (j[k].error ? 'error' : `${f(j[k].ber)}${j[k].detected ? '' : ' (not detected)'}`) : '-');
  console.log(`| ${j.asset} | ${marked.length}/${ms.length} | ${f(psnr, 1)} | ${f(j.embed_seconds, 1)} | ${f(j.detect.ber)} | ${d.positions_moved} | ${d.normals_changed} | ${d.normals_changed_unmoved} | ${(d.other_attribute_diffs || 0) + (d.structure_diffs || 0)} | ${v} | ${rq} | ${q('transcode_qp14')} | ${q('transcode_qp11')} |`);
}
