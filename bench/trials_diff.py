#!/usr/bin/env python3
"""Two evaluation runs of the same marks, row by row: trials reading every
payload bit right (BER 0), trials reading no bit wrong among those decided
(BER of read bits 0, the crops' measure), detected, and how many trials kept
their p-value exactly (the same windows read alike).

    python bench/trials_diff.py BEFORE/trials.csv AFTER/trials.csv [--attack NAME ...]

Prints a Markdown table; a row per attack and strength present in both runs.
"""
from __future__ import annotations

import argparse
import csv
import sys
from collections import OrderedDict


def load(path):
    with open(path, newline="") as f:
        return {(r["model"], r["attack"], r["strength"], r["rep"]): r for r in csv.DictReader(f)}


def ber_zero(r, column="ber"):
    return r["error"] == "" and float(r[column]) == 0.0


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("before")
    p.add_argument("after")
    p.add_argument("--attack", action="append", help="only these attacks (repeatable)")
    a = p.parse_args(argv)
    before, after = load(a.before), load(a.after)
    rows = OrderedDict()
    for key, r in after.items():
        if key not in before or r["attack"] == "none" or (a.attack and r["attack"] not in a.attack):
            continue
        rows.setdefault((r["attack"], r["label"]), []).append((before[key], r))
    print("| attack | strength | BER 0 before → after | BER of read bits 0 | detected | same p-value | trials |")
    print("|---|---|---|---|---|---|---|")
    for (attack, label), pairs in rows.items():
        n = len(pairs)
        b0 = sum(ber_zero(b) for b, _ in pairs)
        a0 = sum(ber_zero(x) for _, x in pairs)
        br = sum(ber_zero(b, "ber_read") for b, _ in pairs)
        ar = sum(ber_zero(x, "ber_read") for _, x in pairs)
        bd = sum(b["detected"] == "True" for b, _ in pairs)
        ad = sum(x["detected"] == "True" for _, x in pairs)
        same = sum(b["p_value"] == x["p_value"] for b, x in pairs)
        print(f"| {attack} | {label} | {b0} → {a0} | {br} → {ar} | {bd} → {ad} | {same} | {n} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
