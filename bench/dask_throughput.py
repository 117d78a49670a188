#!/usr/bin/env python3
"""Models per minute through embed-dir on Dask: a local Dask cluster of 1 and
of 2 one-thread worker processes (distributed.LocalCluster), and the local
engine with --jobs 1 and 2 beside them, over one folder of validation models
(the mesh files of meshmark_eval.splits.VALIDATION_MODELS up to --max-bytes,
eight of 2.9 k-11 k vertices by default; fixed bits and seed).
Each configuration marks the folder --repeat times into a fresh output
folder; the table gives the median wall time and the models per minute it
makes, and checks that every run wrote the bytes of the first one. A
benchmark for docs/scale.md, not a test.

    .venv/bin/python bench/dask_throughput.py [--corpus DIR] [--copies 1] [--max-bytes 1000000] [--repeat 3]
        [--workers 1,2] [--bits 101100111000] [--seed 7]

Needs the dask extra (dask, distributed).
"""
import argparse
import hashlib
import os
import shutil
import statistics
import sys
import tempfile
import time

import meshmark
from meshmark.batch import MANIFEST_NAME
from meshmark_eval.splits import VALIDATION_MODELS

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def corpus_folder(given):
    for d in (given, os.environ.get("MESHMARK_CORPUS"), os.path.join(ROOT, "..", "shared", "corpus")):
        if d and os.path.isdir(d):
            return os.path.abspath(d)
    sys.exit("bench/dask_throughput.py: no corpus (give --corpus or set MESHMARK_CORPUS)")


def source_folder(corpus, copies, max_bytes, root):
    """A folder of links to the validation meshes up to max_bytes, `copies` times each."""
    src = os.path.join(root, "src")
    meshes = [m for m in VALIDATION_MODELS
              if m.endswith((".obj", ".off", ".ply")) and os.path.getsize(os.path.join(corpus, m)) <= max_bytes]
    for k in range(copies):
        for rel in meshes:
            link = os.path.join(src, f"copy{k}", rel)
            os.makedirs(os.path.dirname(link), exist_ok=True)
            os.symlink(os.path.join(corpus, rel), link)
    return src, len(meshes) * copies


def digest(folder):
    """One hash over every output and record (not the manifest: it has times)."""
    h = hashlib.sha256()
    for root, _, names in sorted(os.walk(folder)):
        for name in sorted(names):
            if name != MANIFEST_NAME:
                path = os.path.join(root, name)
                h.update(os.path.relpath(path, folder).encode())
                with open(path, "rb") as fh:
                    h.update(fh.read())
    return h.hexdigest()


def timed_runs(src, root, repeat, options):
    """Wall seconds of each run and the digest of each run's files."""
    times, digests = [], []
    for i in range(repeat):
        out = os.path.join(root, f"out{i}")
        t0 = time.perf_counter()
        r = meshmark.embed_dir(src, out, progress=False, **options)
        times.append(time.perf_counter() - t0)
        if r.failed:
            sys.exit(f"bench/dask_throughput.py: {r.failed} models failed; see {r.manifest}")
        digests.append(digest(out))
        shutil.rmtree(out)
    return times, digests


def dask_options(workers):
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    return cluster, Client(cluster)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--corpus")
    ap.add_argument("--copies", type=int, default=1)
    ap.add_argument("--max-bytes", type=int, default=1000000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--bits", default="101100111000")
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    root = tempfile.mkdtemp(prefix="meshmark-dask-bench-")
    try:
        src, n = source_folder(corpus_folder(args.corpus), args.copies, args.max_bytes, root)
        common = dict(bits=args.bits, seed=args.seed)
        print(f"{n} models ({args.copies} copies of the validation meshes up to {args.max_bytes} bytes), {args.repeat} runs each, "
              f"bits {args.bits}, seed {args.seed}, {os.cpu_count()} CPUs")
        print("\n| engine | workers | median wall | runs | models / minute | same bytes |\n|---|---|---|---|---|---|")
        first = None
        for workers in (int(w) for w in args.workers.split(",")):
            for engine in ("dask", "local"):
                if engine == "dask":
                    cluster, client = dask_options(workers)
                    try:
                        times, digests = timed_runs(src, root, args.repeat, dict(common, client=client))
                    finally:
                        client.close()
                        cluster.close()
                else:
                    times, digests = timed_runs(src, root, args.repeat, dict(common, jobs=workers))
                first = first or digests[0]
                median = statistics.median(times)
                runs = ", ".join(f"{t:.1f}" for t in times)
                same = "yes" if set(digests) == {first} else "NO"
                print(f"| {engine} | {workers} | {median:.1f} s | {runs} | {60 * n / median:.1f} | {same} |",
                      flush=True)
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
