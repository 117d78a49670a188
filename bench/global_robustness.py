"""Both layers' readings under the issue-18 attacks (docs/method.md §8,
docs/robustness/global-layer.md): marks each model with the native CLI
(12 bits, seed 7), attacks it with meshmark_eval.attacks (trimesh,
fast-simplification, pymeshlab, DracoPy: not meshmark's code), detects with
the CLI and prints one line per attack with each layer's reading, then a
table over the models (markdown): per attack, the trials reading BER 0, the
trials detected, and the fewest, median and most agreeing global carriers;
GLOBAL_CSV=FILE writes each model's agreeing global carriers per attack.

    python bench/global_robustness.py MODEL [MODEL ...]
    MESHMARK_CLI=path/to/meshmark   (default build/bin/meshmark)
    GLOBAL_RUN_DIR=dir              (default a temporary directory)
    GLOBAL_ATTACKS=name,name        (default every attack below)
    GLOBAL_EMBED_FLAGS="--no-global-layer"  (extra embed flags: the patches alone)
    GLOBAL_CSV=file.csv             (rows attack, columns the models: agreeing global carriers)
"""
import csv
import json
import os
import re
import shlex
import subprocess
import sys
import tempfile

import numpy as np
import trimesh

from meshmark_eval import attacks as A

CLI = os.environ.get("MESHMARK_CLI", "build/bin/meshmark")
BITS = "101100111000"
EMBED_FLAGS = shlex.split(os.environ.get("GLOBAL_EMBED_FLAGS", ""))
ATTACKS = [
    ("sim+reorder", lambda V, F: A.reorder(*A.similarity(V, F, 1.3, 1), 1, 2)),
    ("noise.05", lambda V, F: A.noise_gaussian(V, F, 0.0005, 1)),
    ("noise.1", lambda V, F: A.noise_gaussian(V, F, 0.001, 1)),
    ("smooth10", lambda V, F: A.smooth_laplacian(V, F, 0.1)),
    ("smooth30", lambda V, F: A.smooth_laplacian(V, F, 0.3)),
    ("umb10", lambda V, F: A.smooth_umbrella(V, F, 10)),
    ("qem10", lambda V, F: A.simplify_qem(V, F, 0.1)),
    ("qem25", lambda V, F: A.simplify_qem(V, F, 0.25)),
    ("qem50", lambda V, F: A.simplify_qem(V, F, 0.5)),
    ("mid", lambda V, F: A.subdivide_midpoint(V, F, 1)),
    ("loop", lambda V, F: A.subdivide_loop(V, F, 1)),
    ("remesh", lambda V, F: A.remesh_isotropic(V, F, 1.0)),
    ("q9", lambda V, F: A.quantize(V, F, 9)),
    ("q10", lambda V, F: A.quantize(V, F, 10)),
    ("q11", lambda V, F: A.quantize(V, F, 11)),
    ("draco10", lambda V, F: A.draco(V, F, 10)),
    ("draco12", lambda V, F: A.draco(V, F, 12)),
    ("draco14", lambda V, F: A.draco(V, F, 14)),
    ("crop10", lambda V, F: A.crop_plane(V, F, 0.1, 1)),
    ("crop20", lambda V, F: A.crop_plane(V, F, 0.2, 1)),
]


def load(path):
    m = trimesh.load(path, force="mesh", process=False)
    return np.asarray(m.vertices, float), np.asarray(m.faces)


def write_obj(path, V, F):
    with open(path, "w") as f:
        for v in V:
            f.write("v %.17g %.17g %.17g\n" % tuple(v))
        for t in F:
            f.write("f %d %d %d\n" % tuple(int(i) + 1 for i in t))


def run(model, run_dir, attacks):
    """Marks, attacks and reads one model; returns (name and PSNR, {attack:
    report, None where the attack library refused the model})."""
    tag = os.path.splitext(os.path.basename(model))[0]
    d = os.path.join(run_dir, tag)
    os.makedirs(d, exist_ok=True)
    marked, record, suspect = (os.path.join(d, x) for x in ("m.obj", "r.json", "a.obj"))
    if model.endswith((".glb", ".gltf")):  # the asset's meshes as one OBJ, so that every attack reads it
        V, F = load(model)
        model = os.path.join(d, "original.obj")
        write_obj(model, V, F)
    r = subprocess.run([CLI, "embed", model, marked, "--record", record, "--seed", "7", "--bits", BITS, "--force"]
                       + EMBED_FLAGS, capture_output=True, text=True)
    print(tag, r.stdout.strip(), r.stderr.strip()[:200], flush=True)
    psnr = re.search(r"PSNR ([0-9.]+) dB", r.stdout)
    tag = "%s (%s dB)" % (tag, psnr.group(1) if psnr else "?")
    reports = {}
    if r.returncode != 0:
        return tag, reports
    V, F = load(marked)
    for name, attack in attacks:
        try:
            V2, F2 = attack(V, F)[:2]
        except Exception as e:  # an attack library refusing a model is reported, not fatal
            print("  %-11s attack failed: %s" % (name, e))
            reports[name] = None
            continue
        write_obj(suspect, np.asarray(V2), np.asarray(F2))
        out = subprocess.run([CLI, "detect", suspect, "--record", record, "--json"], capture_output=True, text=True)
        j = json.loads(out.stdout)
        g = j.get("global", {})
        print("  %-11s det %d ber %.3f p %.2e local_p %.2e | local %d/%d | global %s/%s p %.2e" % (
            name, j["detected"], j["ber"], j["p_value"], j.get("local_p_value", j["p_value"]), j["carriers_correct"],
            j["carriers_read"], g.get("carriers_correct"), g.get("carriers_read"), g.get("p_value", 1)), flush=True)
        reports[name] = j
    return tag, reports


def _carriers(j):
    """A report's agreeing global carriers, '-' where no global layer was read."""
    return str(j["global"]["carriers_correct"]) if j and "global" in j else "-"


def _spread(cells):
    """'fewest–most (median m)' of the numbers among cells (one number if all agree), with how many read none."""
    xs = sorted(int(c) for c in cells if c != "-")
    if not xs:
        return "-"
    text = "%d" % xs[0] if xs[0] == xs[-1] else "%d–%d (median %g)" % (xs[0], xs[-1], float(np.median(xs)))
    return text + ("; %d not read" % (len(cells) - len(xs)) if len(xs) < len(cells) else "")


def summary(results, attacks):
    """The markdown table over the models: BER 0, detected, the patches' own
    p-value at most 1e-3, the spread of the models' agreeing global carriers."""
    n = len(results)
    lines = ["| attack | BER 0 | detected | p_local <= 1e-3 | global carriers agreeing |",
             "|---|---|---|---|---|"]
    for name, _ in attacks:
        got = [reports.get(name) for _, reports in results]
        ber0 = sum(1 for j in got if j and j["ber"] == 0)
        det = sum(1 for j in got if j and j["detected"])
        local = sum(1 for j in got if j and j.get("local_p_value", j["p_value"]) <= 1e-3)
        lines.append("| %s | %d / %d | %d / %d | %d / %d | %s |" % (
            name, ber0, n, det, n, local, n, _spread([_carriers(j) for j in got])))
    return "\n".join(lines)


def write_carriers(path, results, attacks):
    """Rows attack, columns the models: each model's agreeing global carriers."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["attack"] + [tag for tag, _ in results])
        w.writerows([name] + [_carriers(reports.get(name)) for _, reports in results] for name, _ in attacks)


def main():
    only = os.environ.get("GLOBAL_ATTACKS")
    attacks = [a for a in ATTACKS if not only or a[0] in only.split(",")]
    run_dir = os.environ.get("GLOBAL_RUN_DIR") or tempfile.mkdtemp(prefix="meshmark-global-")
    results = [run(model, run_dir, attacks) for model in sys.argv[1:]]
    print("models: " + ", ".join(tag for tag, _ in results))
    print(summary(results, attacks))
    if os.environ.get("GLOBAL_CSV"):
        write_carriers(os.environ["GLOBAL_CSV"], results, attacks)


if __name__ == "__main__":
    main()
