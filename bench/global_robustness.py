"""Both layers' readings under the issue-18 attacks (docs/method.md §8,
docs/robustness/global-layer.md): marks each model with the native CLI
(12 bits, seed 7), attacks it with meshmark.eval.attacks (trimesh,
fast-simplification, pymeshlab, DracoPy: not meshmark's code), detects with
the CLI and prints one line per attack with each layer's reading.

    python bench/global_robustness.py MODEL [MODEL ...]
    MESHMARK_CLI=path/to/meshmark   (default build/bin/meshmark)
    GLOBAL_RUN_DIR=dir              (default a temporary directory)
    GLOBAL_ATTACKS=name,name        (default every attack below)
"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
import trimesh

from meshmark.eval import attacks as A

CLI = os.environ.get("MESHMARK_CLI", "build/bin/meshmark")
BITS = "101100111000"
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
    tag = os.path.splitext(os.path.basename(model))[0]
    d = os.path.join(run_dir, tag)
    os.makedirs(d, exist_ok=True)
    marked, record, suspect = (os.path.join(d, x) for x in ("m.obj", "r.json", "a.obj"))
    r = subprocess.run([CLI, "embed", model, marked, "--record", record, "--seed", "7", "--bits", BITS, "--force"],
                       capture_output=True, text=True)
    print(tag, r.stdout.strip(), r.stderr.strip()[:200], flush=True)
    if r.returncode != 0:
        return
    V, F = load(marked)
    for name, attack in attacks:
        try:
            V2, F2 = attack(V, F)[:2]
        except Exception as e:  # an attack library refusing a model is reported, not fatal
            print("  %-11s attack failed: %s" % (name, e))
            continue
        write_obj(suspect, np.asarray(V2), np.asarray(F2))
        out = subprocess.run([CLI, "detect", suspect, "--record", record, "--json"], capture_output=True, text=True)
        j = json.loads(out.stdout)
        g = j.get("global", {})
        print("  %-11s det %d ber %.3f p %.2e local_p %.2e | local %d/%d | global %s/%s p %.2e" % (
            name, j["detected"], j["ber"], j["p_value"], j.get("local_p_value", j["p_value"]), j["carriers_correct"],
            j["carriers_read"], g.get("carriers_correct"), g.get("carriers_read"), g.get("p_value", 1)), flush=True)


def main():
    only = os.environ.get("GLOBAL_ATTACKS")
    attacks = [a for a in ATTACKS if not only or a[0] in only.split(",")]
    run_dir = os.environ.get("GLOBAL_RUN_DIR") or tempfile.mkdtemp(prefix="meshmark-global-")
    for model in sys.argv[1:]:
        run(model, run_dir, attacks)


if __name__ == "__main__":
    main()
