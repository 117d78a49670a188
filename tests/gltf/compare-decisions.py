#!/usr/bin/env python3
"""Asset-level detection of a corpus sweep's files by two CLI builds.

    tests/gltf/compare-decisions.py SWEEP_DIR CLI_A CLI_B

For every asset GltfCorpus.Sweep marked (SWEEP_DIR/sweep.jsonl), runs
`meshmark detect --json` of both builds on the marked file and on its
draco_transcoder re-encodes at qp 14 and 11 (the files the sweep left), with
the sweep's record, and prints one Markdown row per asset: verdict, asset
p-value and BER for each file and build.
"""
import json
import os
import subprocess
import sys


def detect(cli, path, record):
    if not os.path.exists(path):
        return "-"
    r = subprocess.run([cli, "detect", path, "--record", record, "--json"], capture_output=True, text=True)
    try:
        d = json.loads(r.stdout)
    except ValueError:
        return "error"
    o = d["overall"]
    return f"{'yes' if d['detected'] else 'no'} {o['p_value']:.2g} {o['ber']:.2f}"


def main():
    sweep, a, b = sys.argv[1:4]
    print("| asset | entries | marked A | marked B | qp14 A | qp14 B | qp11 A | qp11 B |")
    print("|---|---|---|---|---|---|---|---|")
    for line in open(os.path.join(sweep, "sweep.jsonl")):
        j = json.loads(line)
        if "embed_error" in j:
            continue
        stem = j["asset"].replace("/", "_").rsplit(".", 1)[0]
        ext = ".gltf" if j["asset"].endswith(".gltf") else ".glb"
        rec = os.path.join(sweep, stem + ".record.json")
        entries = len(json.load(open(rec))["entries"])
        cells = []
        for f in (stem + ".marked" + ext, stem + ".q14.glb", stem + ".q11.glb"):
            p = os.path.join(sweep, f)
            cells += [detect(a, p, rec), detect(b, p, rec)]
        print(f"| {j['asset']} | {entries} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
