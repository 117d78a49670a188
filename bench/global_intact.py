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


def shifts(reports):
    """{attack: area shift} of one model's readings that have a global layer."""
    return {name: j["global"]["area_shift"] for name, j in reports.items() if j and "global" in j}


def main():
    run_dir = os.environ.get("GLOBAL_RUN_DIR") or tempfile.mkdtemp(prefix="meshmark-intact-")
    kept_worst, crop_least = [], {}
    for model in sys.argv[1:]:
        tag, reports = run(model, run_dir, KEPT + CROPS)
        s = shifts(reports)
        if not s:
            print("%s: no global layer" % tag)
            continue
        kept = {k: v for k, v in s.items() if not k.startswith("crop")}
        worst = max(kept, key=kept.get)
        kept_worst.append((kept[worst], tag, worst))
        for k, v in s.items():
            if k.startswith("crop"):
                size = k.split(".")[0]
                crop_least.setdefault(size, []).append((v, tag, k))
        print("%s: largest kept shift %.4f (%s); crops %s" % (
            tag, kept[worst], worst, ", ".join("%s %.4f" % (k, v) for k, v in s.items() if k.startswith("crop"))))
    print("\n| | area shift | where |\n|---|---|---|")
    if kept_worst:
        v, tag, k = max(kept_worst)
        print("| largest, attacks a mark reads through | %.4f | %s, %s |" % (v, tag, k))
    for size in sorted(crop_least):
        v, tag, k = min(crop_least[size])
        print("| smallest, %s | %.4f | %s, %s |" % (size, v, tag, k))


if __name__ == "__main__":
    main()
