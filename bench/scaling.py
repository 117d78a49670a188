#!/usr/bin/env python3
"""One surface at several resolutions: does it keep its capacity, and what do
embedding and detection cost as the vertex count grows?

Writes the model and its Loop subdivisions (MeshLab, every edge split, one
round per level) as OBJ files into --out, then marks each with the CLI and
detects the mark, timing both with /usr/bin/time. Prints one markdown row per
resolution: vertices, embed CPU (user) and wall time, peak RSS, PSNR,
carriers, detect CPU and the verdict; with --stages, then one row per
resolution of the embedder's own stage times (CPU seconds, from the
MESHMARK_DEBUG lines of a second run), so that the stage whose cost grows
fastest shows. An evaluation for docs/scale.md, not a test.

    python3 bench/scaling.py [--cli build/bin/meshmark] [--corpus DIR]
        [--levels 0,1,2,3] [--bits 101100111000] [--seed 9] [--out DIR] [--stages]
        classic/alecjacobson/rocker-arm.obj

Needs numpy, trimesh and pymeshlab (the evaluation's extras).
"""
import argparse
import json
import os
import re
import subprocess
import sys

import numpy as np


def write_obj(path, V, F):
    with open(path, "w") as f:
        f.write("".join("v %.17g %.17g %.17g\n" % tuple(v) for v in V))
        f.write("".join("f %d %d %d\n" % tuple(t + 1) for t in F))


def resolutions(src, levels, out):
    """The model subdivided `level` times, for each level: (level, path, vertices)."""
    import trimesh
    from meshmark_eval.attacks import subdivide_loop

    mesh = trimesh.load(src, force="mesh", process=False)
    V0, F0 = np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)
    base = os.path.splitext(os.path.basename(src))[0]
    rows = []
    for level in levels:
        path = os.path.join(out, "%s_loop%d.obj" % (base, level))
        if not os.path.exists(path):
            V, F = (V0, F0) if level == 0 else subdivide_loop(V0, F0, level)
            write_obj(path, V, F)
        with open(path) as f:
            n = sum(1 for line in f if line.startswith("v "))
        rows.append((level, path, n))
    return rows


def timed(cmd):
    """Runs cmd under /usr/bin/time: (returncode, stdout, stderr, user s, wall s, peak KB)."""
    full = ["/usr/bin/time", "-f", "TIME %U %e %M"] + cmd
    p = subprocess.run(full, capture_output=True, text=True)
    m = re.findall(r"TIME ([\d.]+) ([\d.]+) (\d+)", p.stderr)
    user, wall, kb = (float(m[-1][0]), float(m[-1][1]), int(m[-1][2])) if m else (0.0, 0.0, 0)
    return p.returncode, p.stdout, p.stderr, user, wall, kb


def measure(cli, path, bits, seed):
    """Marks path and detects the mark: one table row's fields."""
    marked = path[:-4] + ".marked.obj"
    record = path[:-4] + ".record.json"
    rc, out, err, eu, ew, ekb = timed([cli, "embed", path, marked, "--record", record, "--bits", bits, "--seed", str(seed), "--force"])
    row = {"embed_user": eu, "embed_wall": ew, "embed_mb": ekb / 1024.0}
    if rc != 0:
        row["result"] = "refused: " + err.strip().splitlines()[0][:160]
        return row
    psnr = re.search(r"PSNR ([\d.]+) dB", out)
    row["psnr"] = float(psnr.group(1)) if psnr else float("nan")
    rc, out, err, du, dw, dkb = timed([cli, "detect", marked, "--record", record, "--json"])
    row.update(detect_user=du, detect_wall=dw, detect_mb=dkb / 1024.0)
    try:
        rep = json.loads(out)
    except ValueError:
        row["result"] = "detect failed: " + err.strip()[:160]
        return row
    row["carriers"] = len(rep.get("carrier_bits", ""))
    ok = rep.get("detected") and rep.get("bits") == bits
    row["result"] = "marked, detected, BER %.3f" % rep.get("ber", 1.0) if ok else "marked, NOT detected (BER %.3f)" % rep.get("ber", 1.0)
    return row


STAGES = ["filter factorised", "analysis", "windows", "probe", "system and responses", "phase 1", "code bits dealt out"]


def stage_times(cli, path, bits, seed):
    """The embedder's MESHMARK_DEBUG stage times of one run: {stage: CPU seconds}, summed over attempts."""
    env = dict(os.environ, MESHMARK_DEBUG="1")
    out = path[:-4] + ".stages.obj"
    p = subprocess.run([cli, "embed", path, out, "--record", out[:-4] + ".json", "--bits", bits, "--seed", str(seed), "--force"],
                       capture_output=True, text=True, env=env)
    times = {}
    for line in p.stderr.splitlines():
        m = re.match(r"time: (.*?)(?:, \d+ iterations,)? ([\d.]+) s$", line)
        if m and m.group(1) in STAGES:
            times[m.group(1)] = times.get(m.group(1), 0.0) + float(m.group(2))
    return times


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", help="corpus-relative path of the model")
    ap.add_argument("--cli", default="build/bin/meshmark")
    ap.add_argument("--corpus", default=os.environ.get("MESHMARK_CORPUS", "../shared/corpus"))
    ap.add_argument("--levels", default="0,1,2")
    ap.add_argument("--bits", default="101100111000")
    ap.add_argument("--seed", type=int, default=9)
    ap.add_argument("--out", default="out/scaling")
    ap.add_argument("--stages", action="store_true", help="also print the embedder's stage times per resolution")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    levels = [int(x) for x in a.levels.split(",")]
    print("| vertices | embed CPU (user) | embed wall | peak RSS | PSNR | carriers | detect CPU | detect RSS | result |")
    print("|---|---|---|---|---|---|---|---|---|")
    rows = resolutions(os.path.join(a.corpus, a.model), levels, a.out)
    for level, path, n in rows:
        r = measure(a.cli, path, a.bits, a.seed)
        psnr = "%.2f dB" % r["psnr"] if "psnr" in r else "–"
        det = "%.2f s" % r["detect_user"] if "detect_user" in r else "–"
        dmb = "%.0f MB" % r["detect_mb"] if "detect_mb" in r else "–"
        print("| %d (Loop ×%d) | %.2f s | %.2f s | %.0f MB | %s | %s | %s | %s | %s |" % (
            n, level, r["embed_user"], r["embed_wall"], r["embed_mb"], psnr, r.get("carriers", "–"), det, dmb, r["result"]))
        sys.stdout.flush()
    if a.stages:
        print()
        print("| vertices | " + " | ".join(STAGES) + " |")
        print("|---" * (len(STAGES) + 1) + "|")
        for level, path, n in rows:
            t = stage_times(a.cli, path, a.bits, a.seed)
            print("| %d | " % n + " | ".join("%.2f s" % t[k] if k in t else "–" for k in STAGES) + " |")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
