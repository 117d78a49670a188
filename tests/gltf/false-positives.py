#!/usr/bin/env python3
"""Asset-level false positives on the corpus, through the CLI.

    tests/gltf/false-positives.py MESHMARK_CLI OUT_DIR [--seeds 1,2] [--records DIR]
                                  [--only SUBSTRING] [--wrong-key] [--marked DIR]

1. records: every .glb/.gltf of the corpus manifest is embedded with each
   seed (`meshmark embed ... --seed S`, output .glb into OUT_DIR/marked);
   assets the embedder refuses give no record. With --records DIR the
   records of an earlier run are reused (the embedder is not run; --marked
   names that run's marked copies).
2. checks: every corpus asset, unmarked (the corpus file itself), is detected
   against every record: its own would-be record ("own": the record of its
   marked copy) and every other asset's ("other").

With --wrong-key (two seeds or more) the checks are instead every marked
copy (OUT_DIR/marked, seed S) against the record of the same asset made with
another seed S' ("wrong-key"): the windows are found and every bit is read,
so this is where a choice among tries would show.

One JSON line per check goes to OUT_DIR/checks.jsonl; the summary (number of
`detected: true`, smallest asset-level and per-entry p-values, per kind) is
printed and written to OUT_DIR/summary.json. Exits 1 if any check reads
detected (a false positive), 2 on a detection error.
"""
import argparse
import json
import os
import subprocess
import sys
import time


def corpus_dir():
    d = os.environ.get("MESHMARK_CORPUS")
    if d:
        return d
    here = os.path.dirname(os.path.abspath(__file__))
    return os.path.normpath(os.path.join(here, "..", "..", "..", "shared", "corpus"))


def stem_of(rel):
    return rel.replace("/", "_").rsplit(".", 1)[0]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cli")
    ap.add_argument("out")
    ap.add_argument("--seeds", default="1")
    ap.add_argument("--records", default=None)
    ap.add_argument("--only", default=None)
    ap.add_argument("--wrong-key", action="store_true")
    ap.add_argument("--marked", default=None, help="marked copies of an earlier run (with --records)")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    marked_dir = a.marked or os.path.join(a.out, "marked")
    corpus = corpus_dir()
    with open(os.path.join(corpus, "manifest.json")) as f:
        assets = [e["path"] for e in json.load(f) if e["path"].endswith((".glb", ".gltf"))]
    if a.only:
        assets = [p for p in assets if a.only in p]
    seeds = [int(s) for s in a.seeds.split(",") if s]
    rec_dir = a.records or os.path.join(a.out, "records")
    os.makedirs(rec_dir, exist_ok=True)
    os.makedirs(marked_dir, exist_ok=True)

    records = []  # (asset, seed, path)
    for rel in assets:
        for s in seeds:
            rp = os.path.join(rec_dir, f"{stem_of(rel)}.s{s}.record.json")
            if not a.records:
                mp = os.path.join(marked_dir, f"{stem_of(rel)}.s{s}.glb")
                r = subprocess.run([a.cli, "embed", os.path.join(corpus, rel), mp, "--record", rp, "--seed", str(s)],
                                   capture_output=True, text=True)
                if r.returncode != 0:
                    if os.path.exists(rp):
                        os.remove(rp)
                    print(f"embed {rel} seed {s}: refused (exit {r.returncode})", file=sys.stderr)
                    continue
            if os.path.exists(rp):
                with open(rp) as f:
                    entries = len(json.load(f).get("entries", [1]))
                records.append((rel, s, rp, entries))
    print(f"{len(records)} records from {len(assets)} assets, seeds {seeds}", file=sys.stderr)

    checks = []  # (suspect path, asset, record owner, seed, record path, entries, kind)
    if a.wrong_key:
        for (owner, s, rp, entries) in records:
            for (owner2, s2, _, _) in records:
                if owner2 == owner and s2 != s:
                    suspect = os.path.join(marked_dir, f"{stem_of(owner)}.s{s2}.glb")
                    checks.append((suspect, f"{owner} marked s{s2}", owner, s, rp, entries, "wrong-key"))
    else:
        for rel in assets:
            for (owner, s, rp, entries) in records:
                checks.append((os.path.join(corpus, rel), rel, owner, s, rp, entries,
                               "own" if owner == rel else "other"))

    summary = {}
    status = 0
    with open(os.path.join(a.out, "wrong-key.jsonl" if a.wrong_key else "checks.jsonl"), "w") as log:
        for (suspect, rel, owner, s, rp, entries, kind) in checks:
            t0 = time.time()
            r = subprocess.run([a.cli, "detect", suspect, "--record", rp, "--json"],
                               capture_output=True, text=True)
            dt = time.time() - t0
            line = {"asset": rel, "record_of": owner, "seed": s, "kind": kind, "record_entries": entries,
                    "exit": r.returncode, "seconds": round(dt, 2)}
            try:
                d = json.loads(r.stdout)
                line["detected"] = d["detected"]
                line["p_value"] = d["overall"]["p_value"]
                line["entry_p_values"] = [m["p_value"] for m in d["meshes"]]
                line["entry_detected"] = [m["detected"] for m in d["meshes"]]
                # the core's test on the chosen mesh alone (before issue #5 the only per-entry verdict)
                line["entry_mesh_detected"] = [m.get("mesh_detected", m["detected"]) for m in d["meshes"]]
                line["tries"] = [m.get("tests") for m in d["meshes"]]
            except (ValueError, KeyError):
                line["error"] = (r.stdout + r.stderr)[-500:]
                status = 2
            log.write(json.dumps(line) + "\n")
            log.flush()
            k = summary.setdefault(kind, {"checks": 0, "detected": 0, "entries_detected": 0, "entries_mesh_detected": 0,
                                          "min_p": 1.0, "min_p_check": None, "min_entry_p": 1.0,
                                          "errors": 0})
            k["checks"] += 1
            if "error" in line:
                k["errors"] += 1
                continue
            if line["detected"]:
                k["detected"] += 1
                if status == 0:
                    status = 1
            k["entries_detected"] += sum(1 for x in line["entry_detected"] if x)
            k["entries_mesh_detected"] += sum(1 for x in line["entry_mesh_detected"] if x)
            if line["p_value"] < k["min_p"]:
                k["min_p"] = line["p_value"]
                k["min_p_check"] = f"{rel} vs {owner} s{s}"
            if line["entry_p_values"]:
                k["min_entry_p"] = min(k["min_entry_p"], min(line["entry_p_values"]))
    with open(os.path.join(a.out, "wrong-key-summary.json" if a.wrong_key else "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    print(json.dumps(summary, indent=1))
    return status


if __name__ == "__main__":
    sys.exit(main())
