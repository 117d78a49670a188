"""The global layer's key-blind intact test against crops (docs/method.md §8,
tuning.hpp kGlobalIntactShift): marks each model with the native CLI (12 bits,
seed 7), applies the resampling, noise and compression attacks of
global_robustness.py and plane crops of 5, 10 and 20 % of the surface in four
directions each, and prints per attack the global reading's area shift (half
the L1 distance of its bins' area shares from the original's), then the
largest shift of the attacks a mark must read through and the smallest of the
crops. Run on the development models (tools/meshmark_eval/splits.py) to set
the threshold, on the validation models to report it.

    python bench/global_intact.py MODEL [MODEL ...]
    MESHMARK_CLI=path/to/meshmark   (default build/bin/meshmark)
    GLOBAL_RUN_DIR=dir              (default a temporary directory)
"""
import os
import sys
import tempfile

from global_robustness import ATTACKS, run
from meshmark_eval import attacks as A

CROPS = [("crop%02d.%d" % (round(100 * f), s), (lambda f, s: lambda V, F: A.crop_plane(V, F, f, s))(f, s))
         for f in (0.05, 0.1, 0.2) for s in (1, 2, 3, 4)]
KEPT = [a for a in ATTACKS if not a[0].startswith("crop")]


def readable(j):
    """The global layer reads this trial on its own (its p-value at most alpha)."""
    return j["global"]["p_value"] <= j.get("alpha", 1e-3)


def main():
    run_dir = os.environ.get("GLOBAL_RUN_DIR") or tempfile.mkdtemp(prefix="meshmark-intact-")
    kept_worst, crops, kept_n, kept_intact = [], {}, 0, 0
    for model in sys.argv[1:]:
        tag, reports = run(model, run_dir, KEPT + CROPS)
        got = {k: j for k, j in reports.items() if j and "global" in j}
        if not got:
            print("%s: no global layer" % tag)
            continue
        kept = {k: j["global"]["area_shift"] for k, j in got.items() if not k.startswith("crop") and readable(j)}
        kept_n += len(kept)
        kept_intact += sum(1 for k in kept if got[k]["global"]["intact"])
        if kept:
            worst = max(kept, key=kept.get)
            kept_worst.append((kept[worst], tag, worst))
        for k, j in got.items():
            if k.startswith("crop"):
                crops.setdefault(k.split(".")[0], []).append((j["global"]["area_shift"], tag, k, j))
        print("%s: largest shift where the global layer reads %s; crops %s" % (
            tag, "%.4f (%s)" % (kept[worst], worst) if kept else "-",
            ", ".join("%s %.4f" % (k, j["global"]["area_shift"]) for k, j in got.items() if k.startswith("crop"))))
    print("\nTrials the global layer reads (p_global <= alpha), not cropped: %d, intact %d" % (kept_n, kept_intact))
    if kept_worst:
        v, tag, k = max(kept_worst)
        print("Largest area shift among them: %.4f (%s, %s)" % (v, tag, k))
    print("\n| crop | trials | smallest area shift | intact | detected | p_local <= alpha |\n|---|---|---|---|---|---|")
    for size in sorted(crops):
        rows = crops[size]
        v, tag, k, _ = min(rows, key=lambda r: r[0])
        print("| %s | %d | %.4f (%s) | %d | %d | %d |" % (
            size, len(rows), v, tag, sum(1 for r in rows if r[3]["global"]["intact"]),
            sum(1 for r in rows if r[3]["detected"]), sum(1 for r in rows if r[3]["local_p_value"] <= 1e-3)))


if __name__ == "__main__":
    main()
