#!/usr/bin/env python3
"""What the Python bindings cost: meshmark.embed on a ~50 k-vertex corpus
model against the command-line program's compute time for the same work
(same file, bits and seed; the CLI's `--timings` reports its embed stage).

    .venv/bin/python bench/python_overhead.py [--model REL] [--bits B] [--seed S] [--repeat N] [--cli PATH]

Prints both figures (best and median of N runs, wall clock and CPU time) and
their ratios; the goal is a Python embed within 10 % of the CLI's. On a
loaded machine the wall-clock figures are noisy; the CPU times are steadier
(the CLI's CPU time is its whole process: read + embed + write, so that
ratio errs against Python). A benchmark, not a test.
"""

import argparse
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def corpus_dir():
    for d in (os.environ.get("MESHMARK_CORPUS"), os.path.join(ROOT, "..", "shared", "corpus")):
        if d and os.path.isdir(d):
            return os.path.abspath(d)
    sys.exit("python_overhead: no corpus (set MESHMARK_CORPUS)")


def cli_embed(cli, path, bits, seed, workdir):
    out = os.path.join(workdir, "cli-out" + os.path.splitext(path)[1])
    rec = os.path.join(workdir, "cli-rec.json")
    cmd = [cli, "embed", path, out, "--record", rec, "--bits", bits, "--seed", str(seed), "--timings", "--force"]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    if p.returncode != 0:
        sys.exit(f"python_overhead: the CLI failed: {p.stderr.strip()}")
    stages = {m.group(1): float(m.group(2)) for m in re.finditer(r"timing: (\S+(?: \(asset\))?) ([0-9.]+) s", p.stderr)}
    if "embed" not in stages:
        sys.exit(f"python_overhead: no embed timing in the CLI's output: {p.stderr.strip()}")
    return stages, wall, cpu, out, rec


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", default="classic/euclid/dragon.ply", help="corpus-relative path (default: the 50 k-vertex dragon)")
    ap.add_argument("--bits", default="101100111000")
    ap.add_argument("--seed", type=int, default=20261214)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--whole", action="store_true", help="also time the whole job (read, embed, write) in Python")
    ap.add_argument("--cli", default=os.environ.get("MESHMARK_CLI") or os.path.join(ROOT, "build", "bin", "meshmark"))
    args = ap.parse_args()

    import meshmark

    if not os.access(args.cli, os.X_OK):
        sys.exit(f"python_overhead: no CLI at {args.cli} (make build, or --cli PATH)")
    path = os.path.join(corpus_dir(), args.model)
    mesh = meshmark.load(path)
    v, f = mesh.vertices, mesh.faces.astype(np.int64)  # a typical caller's dtypes: the conversion is timed too
    print(f"model {args.model}: {len(v)} vertices, {len(f)} faces; bits {args.bits}, seed {args.seed}; "
          f"{args.repeat} runs each, alternating")

    py_embed, py_cpu, py_total, cli_stage, cli_cpu, cli_total = [], [], [], [], [], []
    ext = os.path.splitext(path)[1]
    with tempfile.TemporaryDirectory() as work:
        for _ in range(args.repeat):
            c0, t0 = time.process_time(), time.perf_counter()
            marked, rec = meshmark.embed(v, f, bits=args.bits, seed=args.seed)
            py_embed.append(time.perf_counter() - t0)
            py_cpu.append(time.process_time() - c0)
            if args.whole:  # the whole job as the CLI does it: read, embed, write mesh and record
                t0 = time.perf_counter()
                m2 = meshmark.load(path)
                mk2, rec2 = meshmark.embed(m2, bits=args.bits, seed=args.seed)
                meshmark.save(os.path.join(work, "whole" + ext), mk2, like=m2)
                rec2.save(os.path.join(work, "whole.json"))
                py_total.append(time.perf_counter() - t0)

            stages, wall, cpu, out, rec_path = cli_embed(args.cli, path, args.bits, args.seed, work)
            cli_stage.append(stages["embed"])
            cli_cpu.append(cpu)
            cli_total.append(wall)
        meshmark.save(os.path.join(work, "py-out" + ext), marked, like=mesh)
        same = open(rec_path).read() == rec.to_json()
        same_file = open(out, "rb").read() == open(os.path.join(work, "py-out" + ext), "rb").read()

    def fmt(xs):
        return f"best {min(xs):.3f} s, median {statistics.median(xs):.3f} s"

    def ratio(a, b):
        return f"best {min(a) / min(b):.3f}, median {statistics.median(a) / statistics.median(b):.3f}"

    print(f"  meshmark.embed, wall (numpy in/out)  {fmt(py_embed)}")
    print(f"  CLI embed stage, wall (--timings)    {fmt(cli_stage)}")
    print(f"  ratio python/CLI, wall               {ratio(py_embed, cli_stage)}")
    print(f"  meshmark.embed, CPU                  {fmt(py_cpu)}")
    print(f"  CLI whole process, CPU               {fmt(cli_cpu)}")
    print(f"  ratio python/CLI, CPU                {ratio(py_cpu, cli_cpu)}")
    if py_total:
        print(f"  whole job: python load+embed+save    {fmt(py_total)}")
    print(f"  whole job: CLI process, wall         {fmt(cli_total)}")
    print(f"  same record JSON as the CLI: {same}; same output file: {same_file}")
    print(f"  machine load average: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
