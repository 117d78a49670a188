#!/usr/bin/env python3
"""The glTF sweep's skinned assets re-posed: each marked asset of a sweep
(tests/gltf/corpus-check.sh BUILD OUT) that has skins and animations is posed
at 0.25, 0.5 and 0.75 of its first animation by linear blend skinning (the
evaluation's skinning code), written back into a .glb beside it, and read by
`meshmark detect --json` with the asset's record. Prints a line per pose:
asset, fraction of the animation, detected, BER, and each entry's BER: the
"Re-posed" sentence under G-table 1 of docs/robustness/gltf-measurements.md.

    python3 bench/gltf_repose.py out/sweep build/bin/meshmark

Needs pygltflib and numpy (scripts/requirements-eval.txt).
"""
import argparse
import json
import os
import subprocess
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.join(ROOT, "tools"))  # meshmark_eval, a tool of the repository

FRACTIONS = (0.25, 0.5, 0.75)


def marked_assets(sweep):
    """(asset, marked file, record) of every asset the sweep marked."""
    with open(os.path.join(sweep, "sweep.jsonl")) as f:
        for line in f:
            j = json.loads(line)
            if "embed_error" in j:
                continue
            stem = j["asset"].replace("/", "_").rsplit(".", 1)[0]
            ext = ".gltf" if j["asset"].endswith(".gltf") else ".glb"
            yield j["asset"], os.path.join(sweep, stem + ".marked" + ext), os.path.join(sweep, stem + ".record.json")


def repose(asset, marked, record, cli, out_dir):
    """Pose one marked asset at each fraction of its first animation and detect."""
    import pygltflib
    from meshmark_eval import attacks

    g = pygltflib.GLTF2().load(marked)
    if not g.skins or not g.animations:
        return
    g.convert_buffers(pygltflib.BufferFormat.BINARYBLOB)  # a .gltf's buffers into one .glb blob
    skin = attacks.load_skinned(b"".join(g.save_to_bytes()), name=asset)
    stem = os.path.basename(marked).split(".marked")[0]
    for frac in FRACTIONS:
        out = os.path.join(out_dir, f"{stem}.posed{frac:g}.glb")
        with open(out, "wb") as f:
            f.write(skin.to_glb(skin.posed(None, 0, frac * skin.durations[0])))
        r = subprocess.run([cli, "detect", out, "--record", record, "--json"], capture_output=True, text=True)
        d = json.loads(r.stdout)
        print(asset, frac, d["overall"]["detected"], d["overall"]["ber"],
              [(m["record_mesh"], m["report"]["ber"]) for m in d["meshes"]])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sweep", help="the sweep's output folder (holds sweep.jsonl)")
    ap.add_argument("cli", help="the meshmark program")
    a = ap.parse_args()
    for asset, marked, record in marked_assets(a.sweep):
        repose(asset, marked, record, a.cli, a.sweep)


if __name__ == "__main__":
    main()
