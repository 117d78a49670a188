#!/usr/bin/env python3
"""How an embedder change moves the closed loop's outcomes: embeds every
mesh-file corpus model of the corpus sweep (OBJ/PLY/OFF, 5 000 vertices or
more) with the CLI under MESHMARK_DEBUG, for one or more keys, and prints per
model and key the result (marked or the exit code), the carriers, the
attempts (failed attempts and PSNR retries counted from the debug output,
plus the one that ended) and the PSNR; then the totals. With --against, a
second CLI runs the same embeddings and the lines that differ are marked.

    python3 bench/attempt_sweep.py [--cli build/bin/meshmark] [--against OTHER_CLI]
                                   [--seeds 12345,20261214] [--corpus DIR] [--env NAME=VALUE ...]

The attempt sequence reacts to small changes of the probe's sensitivities
(docs/method.md §4): judge a change on several keys, not one. A benchmark
(minutes), not a test."""
import argparse, json, os, re, subprocess, sys, tempfile


def models(corpus, min_vertices):
    manifest = json.load(open(os.path.join(corpus, 'manifest.json')))
    entries = manifest if isinstance(manifest, list) else manifest.get('files', manifest)
    out = []
    for e in entries:
        path = e['file'] if 'file' in e else e['path']
        if path.endswith(('.obj', '.ply', '.off')) and e.get('V', e.get('vertices', 0)) >= min_vertices:
            out.append(path)
    return sorted(out)


def embed(cli, src, seed, env):
    d = tempfile.mkdtemp(prefix='mm-attempts-')
    p = subprocess.run([cli, 'embed', src, os.path.join(d, 'o.ply'), '--record', os.path.join(d, 'r.json'),
                        '--seed', str(seed)], capture_output=True, text=True, env=env)
    attempts = p.stderr.count('attempt with') + p.stderr.count('give PSNR') + 1
    if p.returncode != 0:
        return ('exit %d' % p.returncode, 0, attempts, None)
    rec = json.load(open(os.path.join(d, 'r.json')))
    m = re.search(r'PSNR ([0-9.]+)', p.stdout)
    return ('marked', len(rec['patches']), attempts, float(m.group(1)) if m else None)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--cli', default='build/bin/meshmark')
    ap.add_argument('--against', default='')
    ap.add_argument('--seeds', default='12345,20261214')
    ap.add_argument('--corpus', default=os.environ.get('MESHMARK_CORPUS', '../shared/corpus'))
    ap.add_argument('--min-vertices', type=int, default=5000)
    ap.add_argument('--env', action='append', default=[], help='NAME=VALUE for both CLIs (repeatable)')
    args = ap.parse_args()
    env = dict(os.environ, MESHMARK_DEBUG='1')
    for kv in args.env:
        k, v = kv.split('=', 1)
        env[k] = v
    clis = [args.cli] + ([args.against] if args.against else [])
    totals = {c: [0, 0] for c in clis}  # marked, attempts
    differ = 0
    for seed in [int(s) for s in args.seeds.split(',')]:
        for path in models(args.corpus, args.min_vertices):
            res = [embed(c, os.path.join(args.corpus, path), seed, env) for c in clis]
            for c, r in zip(clis, res):
                totals[c][0] += r[0] == 'marked'
                totals[c][1] += r[2]
            cells = ['%-7s carriers %2d attempts %2d PSNR %6s' % (r[0], r[1], r[2], '%.2f' % r[3] if r[3] else '-')
                     for r in res]
            mark = ''
            if len(res) == 2 and (res[0][0], res[0][1], res[0][3]) != (res[1][0], res[1][1], res[1][3]):
                mark = '  *'
                differ += 1
            print('%-45s %9d  %s%s' % (path, seed, ' | '.join(cells), mark), flush=True)
    for c in clis:
        print('%s: %d marked, %d attempts' % (c, totals[c][0], totals[c][1]))
    if args.against:
        print('%d embeddings differ in result, carriers or PSNR' % differ)


if __name__ == '__main__':
    sys.exit(main())
