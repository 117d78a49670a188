#!/usr/bin/env python3
"""Marks every mesh-file corpus model (OBJ/PLY/OFF) with the CLI and reports,
per model: capacity, whether 12 bits were embedded (or the capacity error),
watermarked and recovered PSNR, BER unattacked and after a random similarity
transform with vertex/face permutation, and the never-marked checks (the
model against its own would-be record, and against another model's record).

    python3 bench/corpus_sweep.py [--cli build/bin/meshmark] [--corpus DIR] [--min-vertices 5000] [--out FILE.md]

--out writes FILE.md, a summary (the counts and ranges, and the models refused),
and FILE.csv beside it with one row per model. Needs numpy. This is an
evaluation (docs/corpus-results.md, docs/corpus-results.csv), not a test."""
import argparse, csv, json, os, subprocess, sys, tempfile, time
import numpy as np

def read_obj(p):
    V, F = [], []
    with open(p) as f:
        for l in f:
            if l.startswith('v '):
                V.append([float(x) for x in l.split()[1:4]])
            elif l.startswith('f '):
                # Polygons are fanned into triangles (beast.obj has quads):
                # keeping only the first three corners drops half its surface.
                idx = [int(x.split('/')[0]) - 1 for x in l.split()[1:]]
                F.extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
    return np.array(V), np.array(F, dtype=np.int64)

def write_obj(p, V, F):
    with open(p, 'w') as f:
        f.write(''.join('v %.17g %.17g %.17g\n' % tuple(v) for v in V))
        f.write(''.join('f %d %d %d\n' % tuple(t + 1) for t in F))

def psnr(a, b):
    d = np.linalg.norm(a.max(0) - a.min(0))
    r = np.sqrt(((a - b) ** 2).sum(1).mean())
    return float('inf') if r == 0 else 20 * np.log10(d / r)

def run(cmd):
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr, time.perf_counter() - t

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--cli', default='build/bin/meshmark')
    ap.add_argument('--corpus', default=os.environ.get('MESHMARK_CORPUS', '../shared/corpus'))
    ap.add_argument('--min-vertices', type=int, default=5000)
    ap.add_argument('--out', default='')
    ap.add_argument('--only', default='')
    args = ap.parse_args()
    manifest = json.load(open(os.path.join(args.corpus, 'manifest.json')))
    entries = manifest if isinstance(manifest, list) else manifest.get('files', manifest)
    rows = []
    tmp = tempfile.mkdtemp(prefix='mm-sweep-')
    models = []
    for e in entries:
        path = e['file'] if 'file' in e else e['path']
        if not path.endswith(('.obj', '.ply', '.off')) or e.get('V', e.get('vertices', 0)) < args.min_vertices:
            continue
        if args.only and args.only not in path:
            continue
        models.append((path, e))
    records = {}
    for path, e in models:
        src = os.path.join(args.corpus, path)
        name = path.replace('/', '_')
        row = {'model': path, 'V': e.get('V'), 'closed': e.get('closed_manifold_welded')}
        code, out, err, _ = run([args.cli, 'info', src, '--json'])
        if code != 0:
            row['status'] = 'unreadable: ' + err.strip().replace('meshmark: error: ', '')
            rows.append(row); print(row, flush=True); continue
        row['capacity'] = json.loads(out)['capacity']
        # own would-be record: made from the unmarked model by marking a copy
        marked = os.path.join(tmp, name + '.marked.obj')
        rec = os.path.join(tmp, name + '.json')
        code, out, err, dt = run([args.cli, 'embed', src, marked, '--record', rec, '--seed', '12345', '--force'])
        row['embed_s'] = round(dt, 2)
        if code != 0:
            row['status'] = 'refused (exit %d): %s' % (code, err.strip().replace('meshmark: error: ', ''))
            rows.append(row); print(row, flush=True); continue
        row['status'] = 'marked'
        records[path] = rec
        recf = os.path.join(tmp, name + '.rec.obj')
        code2, _, err2, _ = run([args.cli, 'recover', marked, recf, '--record', rec, '--force'])
        Vm, F = read_obj(marked)
        Vr = read_obj(recf)[0] if code2 == 0 else None
        j = json.load(open(rec))
        row['psnr_marked'] = round(j['psnr'], 2)
        # unmarked positions: read the source through the CLI (info does not write), so use numpy readers via OBJ writer:
        code, out, err, dt = run([args.cli, 'detect', marked, '--record', rec, '--json'])
        rep = json.loads(out) if out.strip() else {}
        row['ber'] = rep.get('ber'); row['detected'] = rep.get('detected'); row['detect_s'] = round(dt, 2)
        rng = np.random.default_rng(7)
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        s = rng.uniform(0.1, 10)
        Vs = (Vm @ q.T) * s + rng.normal(size=3) * 5
        perm = rng.permutation(len(Vm)); inv = np.argsort(perm)
        simf = os.path.join(tmp, name + '.sim.obj')
        write_obj(simf, Vs[perm], inv[F][rng.permutation(len(F))])
        code, out, err, _ = run([args.cli, 'detect', simf, '--record', rec, '--json'])
        rep = json.loads(out) if out.strip() else {}
        row['ber_similarity'] = rep.get('ber'); row['detected_similarity'] = rep.get('detected')
        row['recover_ok'] = code2 == 0
        row['Vm'] = Vm; row['Vr'] = Vr
        rows.append(row)
        print({k: v for k, v in row.items() if k not in ('Vm', 'Vr')}, flush=True)
    # recovered PSNR against the source positions (the CLI keeps the input vertex order)
    for row in rows:
        if 'Vm' not in row:
            continue
        src = os.path.join(args.corpus, row['model'])
        V0 = load_positions(src)
        if V0 is not None and len(V0) == len(row['Vm']) and row['Vr'] is not None:
            row['psnr_recovered'] = round(psnr(V0, row['Vr']), 2)
            row['psnr_marked_check'] = round(psnr(V0, row['Vm']), 2)
        del row['Vm'], row['Vr']
    # never marked: each unmarked model against its own would-be record and the next model's record
    keys = list(records)
    for i, path in enumerate(keys):
        src = os.path.join(args.corpus, path)
        row = next(r for r in rows if r['model'] == path)
        code, out, _, _ = run([args.cli, 'detect', src, '--record', records[path], '--json'])
        row['unmarked_own'] = json.loads(out)['detected'] if out.strip() else 'error'
        other = keys[(i + 1) % len(keys)]
        code, out, _, _ = run([args.cli, 'detect', src, '--record', records[other], '--json'])
        row['unmarked_other'] = json.loads(out)['detected'] if out.strip() else 'error'
    text = summary_md(rows)
    print(text)
    if args.out:
        open(args.out, 'w').write(text)
        write_csv(rows, os.path.splitext(args.out)[0] + '.csv')

HEADER = ['model', 'V', 'closed', 'capacity', 'result', 'PSNR marked', 'PSNR recovered', 'BER', 'BER sim+perm',
          'unmarked own rec.', 'unmarked other rec.', 'embed s', 'detect s']

def table_row(r):
    """A model's row of HEADER; blank where the sweep did not get that far."""
    return [r['model'], r['V'], 'yes' if r.get('closed') else 'no', r.get('capacity', ''), r['status'],
            r.get('psnr_marked', ''), r.get('psnr_recovered', ''), r.get('ber', ''), r.get('ber_similarity', ''),
            r.get('unmarked_own', ''), r.get('unmarked_other', ''), r.get('embed_s', ''), r.get('detect_s', '')]

def write_csv(rows, path):
    with open(path, 'w', newline='') as f:
        w = csv.writer(f, lineterminator='\n')
        w.writerow(HEADER)
        w.writerows(table_row(r) for r in rows)

def _span(xs, unit=''):
    return '%g–%g%s' % (min(xs), max(xs), unit) if xs else '–'

def summary_md(rows):
    """The sweep in two tables: counts and ranges over the models, and one row per model refused or unreadable."""
    marked = [r for r in rows if r.get('status') == 'marked']
    paired = [r['psnr_recovered'] for r in marked if r.get('psnr_recovered', '') != '']
    checks = [r.get(k) for r in marked for k in ('unmarked_own', 'unmarked_other') if r.get(k, '') != '']
    lines = ['| sweep | result |', '|---|---|',
             '| models | %d, %d marked with 12 bits |' % (len(rows), len(marked)),
             '| capacity (bits) | %s |' % _span([r['capacity'] for r in rows if r.get('capacity', '') != '']),
             '| PSNR marked | %s |' % _span([r['psnr_marked'] for r in marked], ' dB'),
             '| PSNR recovered | %s on the %d models paired with their source |' % (_span(paired, ' dB'), len(paired)),
             '| BER 0 unattacked, after similarity + permutation | %d, %d of %d |' % (
                 sum(r.get('ber') == 0 for r in marked), sum(r.get('ber_similarity') == 0 for r in marked), len(marked)),
             '| never marked: detected | %d of %d checks |' % (sum(c is True for c in checks), len(checks)),
             '', '| model not marked | V | capacity | why |', '|---|---|---|---|']
    lines += ['| %s | %s | %s | %s |' % (r['model'], r['V'], r.get('capacity', ''), r['status'])
              for r in rows if r.get('status') != 'marked']
    return '\n'.join(lines) + '\n'

def load_positions(path):
    if path.endswith('.obj'):
        return read_obj(path)[0]
    if path.endswith('.off'):
        with open(path) as f:
            toks = f.read().split()
        i = 1 if toks[0].upper().endswith('OFF') else 0
        nv = int(toks[i]); i += 3
        return np.array(toks[i:i + 3 * nv], dtype=float).reshape(nv, 3)
    try:
        import trimesh
        m = trimesh.load(path, process=False)
        return np.asarray(m.vertices)
    except Exception:
        return None

if __name__ == '__main__':
    main()
