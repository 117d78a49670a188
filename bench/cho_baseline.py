"""meshmark and a Cho-style blind baseline side by side (issue 18,
docs/robustness/cho-baseline.md). For each validation model, 12 bits, seed 7:
meshmark's default mark read through bench/global_robustness.run, and our own
Cho, Prost, Jung (2007) implementation (tools/meshmark_eval/cho.py, methods I
and II) calibrated to meshmark's PSNR on that model and to 51, 56 and 61 dB,
under the same attacks (global_robustness.ATTACKS). A row counts the trials
reading BER 0 and the trials detected: meshmark's own decision; for Cho the
binomial p of the bits read at most 1e-3 (at 12 bits: every bit right).

    python bench/cho_baseline.py [--model REL ...] [--csv FILE] [--table FILE] [--plot FILE]
    python bench/cho_baseline.py --from-csv FILE [--table FILE] [--plot FILE]   (redraws, runs nothing)
    MESHMARK_CORPUS=dir  (default ../shared/corpus)   MESHMARK_CLI=path/to/meshmark
"""
import argparse
import csv
import os
import sys
import tempfile
import time

import numpy as np

import global_robustness as G
from meshmark_eval import cho, splits
from meshmark_eval.metrics import psnr

BITS = [int(c) for c in G.BITS]
LEVELS = [51.0, 56.0, 61.0]
METHOD_NAME = {"mean": "I", "variance": "II"}
P_DETECT = 1e-3


def corpus_dir():
    return os.environ.get("MESHMARK_CORPUS") or os.path.join(os.path.dirname(__file__), "..", "..", "shared", "corpus")


def meshmark_trials(path, run_dir):
    """meshmark's mark and readings from global_robustness.run: (original V,
    its PSNR, {attack: (ber 0, detected) or None where the attack failed})."""
    tag, reports = G.run(path, run_dir, G.ATTACKS)
    V0, _ = G.load(path)
    marked = os.path.join(run_dir, os.path.splitext(os.path.basename(path))[0], "m.obj")
    Vm, _ = G.load(marked) if os.path.isfile(marked) else (None, None)
    db = psnr(V0, Vm) if Vm is not None and Vm.shape == V0.shape else float("nan")
    reading = {name: None if j is None else (j["ber"] == 0, bool(j["detected"])) for name, j in reports.items()}
    return db, reading


def cho_reading(V, nbits, method):
    """(BER 0, detected) of Cho's blind reading of a suspect."""
    correct = int(np.sum(cho.detect(V, nbits, method) == np.asarray(BITS)))
    return correct == nbits, cho.binomial_p(correct, nbits) <= P_DETECT


def cho_trials(V, F, target, method):
    """Cho's mark at ``target`` dB and its readings, or (PSNR floor, alpha, None)
    when the scheme cannot be that faint on this model."""
    alpha, W, db = cho.calibrate(V, BITS, target, method)
    if db < target - 0.05 or list(cho.detect(W, len(BITS), method)) != BITS:
        return db, alpha, None
    reading = {}
    for name, attack in G.ATTACKS:
        try:
            V2 = np.asarray(attack(W, F)[0])
        except Exception as e:  # as in global_robustness: a refusing attack library is reported
            print("  cho %s %.1f dB %-11s attack failed: %s" % (method, target, name, e))
            reading[name] = None
            continue
        reading[name] = cho_reading(V2, len(BITS), method)
    return db, alpha, reading


def run_model(rel, run_dir):
    """Every column's readings on one model: {column: (PSNR, alpha, readings)}."""
    path = os.path.join(corpus_dir(), rel)
    t0 = time.time()
    db, reading = meshmark_trials(path, run_dir)
    cols = {"meshmark": (db, None, reading)}
    V, F = G.load(path)
    for method in cho.METHODS:
        for label, target in [("=", db)] + [("%g" % t, t) for t in LEVELS]:
            col = "Cho %s %s" % (METHOD_NAME[method], label)
            cols[col] = cho_trials(V, F, target, method) if np.isfinite(target) else (float("nan"), 0.0, None)
            got, alpha, r = cols[col]
            print("  %-10s %.2f dB alpha %.4f %s" % (col, got, alpha, "BER 0 on %d attacks" % sum(
                1 for x in r.values() if x and x[0]) if r else "not reachable"), flush=True)
    print("%s: %d vertices, %.0f s" % (rel, len(V), time.time() - t0), flush=True)
    return cols


def columns():
    return ["meshmark"] + ["Cho %s %s" % (METHOD_NAME[m], l) for m in cho.METHODS for l in ["="] + ["%g" % t for t in LEVELS]]


def counts(results, column, attack, among=None):
    """(BER 0, detected, trials) of a column under an attack, over the models
    where its mark exists (and, given ``among``, where that column's does too)."""
    among = among or column
    got = [res[column][2] for res in results.values() if res[column][2] is not None and res[among][2] is not None]
    b = sum(1 for r in got if r.get(attack) and r[attack][0])
    d = sum(1 for r in got if r.get(attack) and r[attack][1])
    return b, d, len(got)


def table(results):
    """Rows = attacks; cells = BER 0 / detected of the models where the
    column's mark exists; at equal PSNR also meshmark's on those models."""
    cols = columns()
    head = "| attack | " + " | ".join(cols) + " |"
    lines = [head, "|---" * (len(cols) + 1) + "|"]
    for name, _ in G.ATTACKS:
        cells = []
        for c in cols:
            cell = "%d / %d of %d" % counts(results, c, name)
            if c.endswith("="):
                cell += " (meshmark %d / %d)" % counts(results, "meshmark", name, among=c)[:2]
            cells.append(cell)
        lines.append("| %s | %s |" % (name, " | ".join(cells)))
    return "\n".join(lines)


def psnr_table(results):
    """Per model: each column's PSNR (and alpha), '-' marking a target Cho cannot reach."""
    cols = columns()
    lines = ["| model | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
    for rel, res in results.items():
        cells = []
        for c in cols:
            db, alpha, r = res[c]
            cells.append("%.1f" % db if alpha is None else ("%.1f (a %.3f)" % (db, alpha) if r else "- (floor %.1f)" % db))
        lines.append("| %s | %s |" % (os.path.basename(rel), " | ".join(cells)))
    return "\n".join(lines)


def write_csv(path, results):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["model", "column", "psnr_db", "alpha", "attack", "ber0", "detected"])
        for rel, res in results.items():
            for c, (db, alpha, r) in res.items():
                for name, _ in G.ATTACKS:
                    x = r.get(name) if r else None
                    w.writerow([rel, c, "%.3f" % db, "" if alpha is None else "%.5f" % alpha, name,
                                "" if x is None else int(x[0]), "" if x is None else int(x[1])])


def read_csv(path):
    """The results a run wrote with --csv, so that the tables and the plot can be redrawn."""
    results = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            cols = results.setdefault(row["model"], {})
            db, alpha, r = cols.get(row["column"], (float(row["psnr_db"]), None if row["alpha"] == "" else float(row["alpha"]), {}))
            r[row["attack"]] = None if row["ber0"] == "" else (row["ber0"] == "1", row["detected"] == "1")
            cols[row["column"]] = (db, alpha, r)
    for cols in results.values():  # a column with no reading at all was not reachable
        for c, (db, alpha, r) in cols.items():
            cols[c] = (db, alpha, r if any(x is not None for x in r.values()) else None)
    return results


def plot(path, results):
    """Share of the models detected against attack: one panel per Cho method,
    meshmark in both; a column whose mark exists on fewer than half of the
    models is left out of the plot (the tables give it)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [n for n, _ in G.ATTACKS]
    fig, axes = plt.subplots(2, 1, figsize=(11, 7.5), sharex=True)
    for ax, method in zip(axes, cho.METHODS):
        for c in [c for c in columns() if c == "meshmark" or c.startswith("Cho %s " % METHOD_NAME[method])]:
            n = counts(results, c, names[0])[2]
            if n < len(results) / 2:
                continue
            y = [counts(results, c, a)[1] / n for a in names]
            style = dict(lw=2.5, color="black") if c == "meshmark" else dict(lw=1.3)
            ax.plot(range(len(names)), y, marker="o", ms=3, label="%s (%d models)" % (c, n), **style)
        ax.set_ylabel("share of models detected")
        ax.set_ylim(-0.03, 1.03)
        ax.set_title("meshmark (default mark) and Cho method %s, validation set, 12 bits" % METHOD_NAME[method], fontsize=10)
        ax.legend(fontsize=8, loc="lower left")
        ax.grid(alpha=0.3)
    axes[-1].set_xticks(range(len(names)))
    axes[-1].set_xticklabels(names, rotation=60, ha="right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", action="append", help="corpus-relative model (default: the validation models)")
    ap.add_argument("--csv", help="every trial as CSV")
    ap.add_argument("--table", help="the markdown tables")
    ap.add_argument("--plot", help="the detected-count plot (PNG)")
    ap.add_argument("--from-csv", help="redraw the tables and the plot from a run's --csv instead of running")
    a = ap.parse_args()
    if a.from_csv:
        results = read_csv(a.from_csv)
    else:
        run_dir = os.environ.get("GLOBAL_RUN_DIR") or tempfile.mkdtemp(prefix="meshmark-cho-")
        results = {rel: run_model(rel, run_dir) for rel in (a.model or splits.VALIDATION_MODELS)}
    text = table(results) + "\n\n" + psnr_table(results) + "\n"
    print(text)
    if a.table:
        with open(a.table, "w") as f:
            f.write(text)
    if a.csv:
        write_csv(a.csv, results)
    if a.plot:
        plot(a.plot, results)


if __name__ == "__main__":
    sys.exit(main())
