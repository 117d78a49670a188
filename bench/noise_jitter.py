#!/usr/bin/env python3
"""How far Gaussian noise moves the salient values the bits ride on.

Marks each model with the CLI, reads the marked mesh (the unattacked reading),
then reads copies with Gaussian noise of sigma = LEVEL x the bounding-box
diagonal (one copy per noise seed) and prints, per model and level, the
per-patch change of the aligned relative change against the unattacked
reading (median, 90th percentile), the number of patches not located and the
mean BER. An evaluation for docs/method.md §2, not a test.

    python3 bench/noise_jitter.py [--cli build/bin/meshmark] [--corpus DIR]
        [--levels 0.0002,0.0004] [--seeds 3] [--embed-args "--sigma 0.025"]
        classic/correspondence/dragon.obj classic/alecjacobson/rocker-arm.obj

Needs numpy. OBJ models only (the noise copy is written by replacing `v` lines).
"""
import argparse
import json
import os
import shlex
import subprocess
import sys
import tempfile

import numpy as np


def read_obj(path):
    lines = open(path).read().splitlines()
    V = np.array([[float(x) for x in l.split()[1:4]] for l in lines if l.startswith('v ')])
    return lines, V


def write_obj(lines, V, path):
    out, k = [], 0
    for l in lines:
        if l.startswith('v '):
            out.append('v %.17g %.17g %.17g' % tuple(V[k]))
            k += 1
        else:
            out.append(l)
    open(path, 'w').write('\n'.join(out) + '\n')


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('models', nargs='+')
    ap.add_argument('--cli', default='build/bin/meshmark')
    ap.add_argument('--corpus', default=os.environ.get('MESHMARK_CORPUS', '../shared/corpus'))
    ap.add_argument('--levels', default='0.0001,0.0002,0.0004,0.0006')
    ap.add_argument('--seeds', type=int, default=3)
    ap.add_argument('--embed-args', default='')
    a = ap.parse_args()
    levels = [float(x) for x in a.levels.split(',')]
    work = tempfile.mkdtemp(prefix='meshmark-jitter-')

    def detect(path, rec):
        r = subprocess.run([a.cli, 'detect', path, '--record', rec, '--json'], capture_output=True, text=True)
        if r.returncode not in (0, 1):
            sys.exit('detect failed: ' + r.stderr.strip())
        return json.loads(r.stdout)

    for rel in a.models:
        src = rel if os.path.isabs(rel) else os.path.join(a.corpus, rel)
        name = os.path.splitext(os.path.basename(src))[0]
        marked, rec = os.path.join(work, name + '_m.obj'), os.path.join(work, name + '.json')
        r = subprocess.run([a.cli, 'embed', src, marked, '--record', rec, '--seed', '7', '--force']
                           + shlex.split(a.embed_args), capture_output=True, text=True)
        if r.returncode:
            print(f'{name}: embed failed: {r.stderr.strip()}')
            continue
        psnr = r.stdout.split('PSNR ')[1].split(' dB')[0]
        base = np.array([p['relative_change'] for p in detect(marked, rec)['per_patch']])
        lines, V = read_obj(marked)
        diag = np.linalg.norm(V.max(0) - V.min(0))
        for lv in levels:
            errs, missing, bers = [], 0, []
            for s in range(a.seeds):
                rng = np.random.default_rng(100 + s)
                noisy = os.path.join(work, 'noisy.obj')
                write_obj(lines, V + rng.normal(0, lv * diag, V.shape), noisy)
                d = detect(noisy, rec)
                for i, p in enumerate(d['per_patch']):
                    if p.get('located', p['found_patch'] >= 0):
                        errs.append(abs(p['relative_change'] - base[i]))
                    else:
                        missing += 1
                bers.append(d['ber'])
            e = np.array(errs) if errs else np.array([np.nan])
            print(f'{name} (marked {psnr} dB) noise {lv * 100:.3f}% of the diagonal: per-patch change '
                  f'median {np.median(e) * 100:.2f}% p90 {np.percentile(e, 90) * 100:.2f}%, '
                  f'not located {missing}/{a.seeds * len(base)}, mean BER {np.mean(bers):.2f}', flush=True)


if __name__ == '__main__':
    main()
