#!/usr/bin/env python3
"""How often detect and recover agree on crops (docs/reading.md): each model
of a development and a validation list is marked with the CLI (--seed 7),
cut by planes that keep 80 % of its extent from +x, +y and +z, and every crop
is read by `detect` and `recover`. They agree when recover recovers exactly
where detect reports the mark detected (recover also accepts a perfect read
below the threshold). With --before, a second CLI (e.g. main's build) makes
the same crops from its own marks and its agreement is printed beside.

    python3 bench/reading_agreement.py [--cli build/bin/meshmark] [--before OTHER_CLI]
                                       [--corpus DIR] [--keep 0.8]

A benchmark (minutes), not a test."""
import argparse, os, subprocess, sys, tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'tools'))
from meshmark_eval.splits import DEVELOPMENT, VALIDATION_MODELS  # noqa: E402

# OBJ and OFF models of each split, small enough for a quick run.
DEV = ['classic/correspondence/kitten.obj', 'classic/correspondence/horse.obj', 'classic/alecjacobson/rocker-arm.obj']
VAL = ['classic/alecjacobson/homer.obj', 'classic/alecjacobson/cheburashka.obj', 'classic/libigl/bunny.off']


def read_obj(path):
    v, f = [], []
    for line in open(path):
        if line.startswith('v '):
            v.append(tuple(float(x) for x in line.split()[1:4]))
        elif line.startswith('f '):
            f.append(tuple(int(t.split('/')[0]) - 1 for t in line.split()[1:4]))
    return v, f


def write_crop(v, f, axis, keep, path):
    """The faces whose centroid lies within `keep` of the extent from the low
    side of `axis` (the cut from +axis), unused vertices dropped."""
    lo = min(p[axis] for p in v)
    hi = max(p[axis] for p in v)
    cut = lo + keep * (hi - lo)
    index, out_v, out_f = {}, [], []
    for t in f:
        if sum(v[i][axis] for i in t) / 3 > cut:
            continue
        for i in t:
            if i not in index:
                index[i] = len(out_v)
                out_v.append(v[i])
        out_f.append(tuple(index[i] for i in t))
    with open(path, 'w') as o:
        o.writelines('v %.17g %.17g %.17g\n' % p for p in out_v)
        o.writelines('f %d %d %d\n' % (a + 1, b + 1, c + 1) for a, b, c in out_f)


def run(cli, *args):
    return subprocess.run([cli, *args], capture_output=True, text=True).returncode


def trial(cli, src, keep, work):
    """Per crop (+x, +y, +z): (detected, recovered); None if the model is not marked."""
    marked, rec = os.path.join(work, 'm.obj'), os.path.join(work, 'r.json')
    if run(cli, 'embed', src, marked, '--record', rec, '--seed', '7', '--force') != 0:
        return None
    v, f = read_obj(marked)
    out = []
    for axis in range(3):
        crop = os.path.join(work, 'c%d.obj' % axis)
        write_crop(v, f, axis, keep, crop)
        detected = run(cli, 'detect', crop, '--record', rec) == 0
        recovered = run(cli, 'recover', crop, os.path.join(work, 'u.obj'), '--record', rec, '--force') == 0
        out.append((detected, recovered))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--cli', default='build/bin/meshmark')
    ap.add_argument('--before', help='a second CLI read the same way (e.g. main\'s build)')
    ap.add_argument('--corpus', default=os.environ.get('MESHMARK_CORPUS', '../shared/corpus'))
    ap.add_argument('--keep', type=float, default=0.8)
    a = ap.parse_args()
    clis = [('before', a.before)] if a.before else []
    clis.append(('after', a.cli))
    totals = {name: [0, 0, 0, 0] for name, _ in clis}  # crops, detected, recovered, agree
    print('%-40s %-5s %s' % ('model', 'split', '  '.join('%s: det rec agree' % n for n, _ in clis)))
    for split, models in (('dev', DEV), ('val', VAL)):
        for rel in models:
            assert (rel in DEVELOPMENT) == (split == 'dev') and (split == 'dev' or rel in VALIDATION_MODELS), rel
            cells = []
            for name, cli in clis:
                with tempfile.TemporaryDirectory(prefix='mm-agree-') as work:
                    t = trial(cli, os.path.join(a.corpus, rel), a.keep, work)
                if t is None:
                    cells.append('%s: not marked' % name)
                    continue
                det = sum(d for d, _ in t)
                rec = sum(r for _, r in t)
                agree = sum(d == r for d, r in t)
                for k, x in enumerate((len(t), det, rec, agree)):
                    totals[name][k] += x
                cells.append('%s: %d/%d %d/%d %d/%d' % (name, det, len(t), rec, len(t), agree, len(t)))
            print('%-40s %-5s %s' % (rel, split, '  '.join(cells)), flush=True)
    for name, (n, det, rec, agree) in totals.items():
        print('%s: %d crops, detect detected %d, recover recovered %d, agree on %d' % (name, n, det, rec, agree))


if __name__ == '__main__':
    main()
