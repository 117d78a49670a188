"""False positives of the whole decision (both layers, docs/method.md §8) on
the validation models (tools/meshmark_eval/splits.py): each model
is marked once (seed 7) and K more times with other keys (seeds 101...; the
records only), then every record is read on

  - the unmarked original (its own records: the would-be marks),
  - the marked model (the other keys' records),
  - every other model, unmarked and marked (the other models' records).

Prints the trials, the detections and the smallest p-value of each kind, and
of the whole decision, the patches' and the global layer's own.

    python bench/global_false_positives.py [K]        (default K = 7: 2 292 trials)
    MESHMARK_CORPUS=dir                                (default ../shared/corpus)
"""
import os
import sys
import warnings

import numpy as np
import trimesh

import meshmark as mm
from meshmark_eval.splits import VALIDATION_MODELS

BITS = "101100111000"


def load(path):
    m = trimesh.load(path, force="mesh", process=False)
    return np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)


def main():
    k_other = int(sys.argv[1]) if len(sys.argv) > 1 else 7
    corpus = os.environ.get("MESHMARK_CORPUS") or os.path.join(os.path.dirname(__file__), "..", "..", "shared", "corpus")
    warnings.simplefilter("ignore", mm.MeshmarkWarning)
    models = {}
    for rel in VALIDATION_MODELS:
        V, F = load(os.path.join(corpus, rel))
        marked, own = mm.embed(V, F, bits=BITS, seed=7)
        others = [mm.embed(V, F, bits=BITS, seed=100 + k)[1] for k in range(1, k_other + 1)]
        models[rel] = (V, F, np.asarray(marked), own, others)
        layer = "yes" if '"global"' in own.to_json() else "no"
        print(f"{rel}: {len(V)} vertices, global layer {layer}", flush=True)

    kinds = {}

    def trial(kind, V, F, rec):
        r = mm.detect(V, F, rec)
        k = kinds.setdefault(kind, {"trials": 0, "detected": 0, "p": 1.0, "local_p": 1.0, "global_p": 1.0})
        k["trials"] += 1
        k["detected"] += int(r.detected)
        k["p"] = min(k["p"], r.p_value)
        k["local_p"] = min(k["local_p"], r.local_p_value)
        k["global_p"] = min(k["global_p"], r.global_p_value)

    for rel, (V, F, marked, own, others) in models.items():
        for rec in [own] + others:
            trial("unmarked original, its would-be records", V, F, rec)
        for rec in others:
            trial("marked model, other keys", marked, F, rec)
        for other, (V2, F2, marked2, _, _) in models.items():
            if other == rel:
                continue
            for rec in [own] + others:
                trial("other models (unmarked), this model's records", V2, F2, rec)
                trial("other models (marked), this model's records", marked2, F2, rec)
        print(f"  {rel}: done", flush=True)

    print("| trials | kind | detected | smallest p | smallest p, patches | smallest p, global layer |")
    print("|---|---|---|---|---|---|")
    total = {"trials": 0, "detected": 0, "p": 1.0, "local_p": 1.0, "global_p": 1.0}
    for kind, k in kinds.items():
        print(f"| {k['trials']} | {kind} | {k['detected']} | {k['p']:.3g} | {k['local_p']:.3g} | {k['global_p']:.3g} |")
        total["trials"] += k["trials"]
        total["detected"] += k["detected"]
        for f in ("p", "local_p", "global_p"):
            total[f] = min(total[f], k[f])
    print(f"| {total['trials']} | all | {total['detected']} | {total['p']:.3g} | {total['local_p']:.3g} | "
          f"{total['global_p']:.3g} |")


if __name__ == "__main__":
    main()
