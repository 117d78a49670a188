"""The development and validation reports side by side.

    python -m meshmark_eval.sidebyside --development DIR --validation DIR --out FILE.md

Each DIR is an output folder of ``python tools/meshmark_eval`` run with that
``--split`` (its trials.csv, imperceptibility.csv, false_positives.csv and
settings.json); either option may be repeated to join runs of one set (the
models in one run, the characters in another). Per attack and
strength, each set's row counts the trials of its reported models that read
BER 0 (crops: of the bits read) and that were detected. FILE.md gets those
counts summed per attack, the imperceptibility range and the false-positive
counts of both sets; FILE.csv beside it one row per attack and strength.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
from typing import Dict, List, Optional, Sequence, Tuple

from .run import md_table

POSE_ATTACKS = ("pose_pair", "skin_pose", "skin_pose_asset")


class SplitReport:
    """One set's evaluation folders: their reported models' trials, PSNRs and false positives."""

    def __init__(self, folders: Sequence[str]):
        self.folders = list(folders)
        self.runs = [_read_json(os.path.join(f, "settings.json")) for f in self.folders]
        splits = {str(r.get("split", "development")) for r in self.runs}
        if len(splits) != 1:
            raise ValueError(f"{', '.join(self.folders)}: runs of different sets ({', '.join(sorted(splits))})")
        self.split = splits.pop()
        self.models, self.psnr, self.refused, self.trials, self.fp = [], {}, [], [], []
        for f in self.folders:
            self._add(f)

    def _add(self, folder: str) -> None:
        imp = _read_csv(os.path.join(folder, "imperceptibility.csv"))
        models = [r["model"] for r in imp if r.get("goal model") == "True"]
        self.models += models
        self.psnr.update({r["model"]: _num(r.get("PSNR marked (dB)")) for r in imp if r["model"] in models})
        self.refused += [r["model"] for r in imp
                         if r["model"] in models and r.get("PSNR marked (dB)", "").startswith("not marked")]
        trials = _read_csv(os.path.join(folder, "trials.csv"))
        self.trials += [t for t in trials if t["attack"] not in ("none", "fp")
                        and (t["model"] in models or t["attack"] in POSE_ATTACKS)]
        self.fp += _read_csv(os.path.join(folder, "false_positives.csv"))

    def commands(self) -> str:
        return "; ".join(f"`{r.get('command', '?')}` ({r.get('source', '?')})" for r in self.runs)

    def rows(self) -> Dict[Tuple[str, str], Tuple[int, int, int]]:
        """(attack, label) -> (trials, BER 0, detected)."""
        out: Dict[Tuple[str, str], List[int]] = {}
        for t in self.trials:
            if t["label"] == "marked .glb, unposed":
                continue
            n = out.setdefault((t["attack"], t["label"]), [0, 0, 0])
            n[0] += 1
            n[1] += int(reads_clean(t))
            n[2] += int(t["detected"] == "True")
        return {k: (v[0], v[1], v[2]) for k, v in out.items()}

    def false_positives(self) -> Tuple[int, int, float]:
        """(unmarked trials, detected, smallest p) over the trials without an error."""
        ok = [r for r in self.fp if not r.get("error") and r["mesh"] == "unmarked"]
        ps = [_num(r["p-value"]) for r in ok]
        return len(ok), sum(r["detected"] == "True" for r in ok), min(ps) if ps else math.nan


def reads_clean(t: dict) -> bool:
    """BER 0: every payload bit right; for crops, every bit read right and at least one window placed."""
    if t.get("error") or int(float(t.get("located") or 0)) == 0:
        return False
    value = t["ber_read"] if t["attack"] == "crop" else t["ber"]
    return _num(value) == 0


CSV_HEADER = ["attack", "strength", "development trials", "development BER 0", "development detected",
              "validation trials", "validation BER 0", "validation detected"]


def strength_rows(dev: SplitReport, val: SplitReport) -> List[list]:
    """One row of CSV_HEADER per attack and strength of either set, the development set's first."""
    a, b = dev.rows(), val.rows()
    keys = list(a) + [k for k in b if k not in a]
    return [[attack, label] + list(a.get((attack, label), ("", "", ""))) + list(b.get((attack, label), ("", "", "")))
            for attack, label in keys]


def _set_cell(rows: Sequence[list], at: int, summed: bool) -> str:
    """A set's cell over rows (its counts from column at): summed, or its first
    and last strength; '–' if it ran none."""
    run = [tuple(r[at:at + 3]) for r in rows if r[at] != ""]
    if not run:
        return "–"
    if summed or len(run) == 1:
        return _cell(tuple(sum(r[i] for r in run) for i in range(3)))
    return f"{_cell(run[0])} → {_cell(run[-1])}"


def attack_rows(rows: Sequence[list]) -> List[list]:
    """strength_rows per attack, in the order first met: the weakest and the
    strongest strength's counts of each set (the pose attacks' rows, one per
    character and frame, summed)."""
    out = []
    for attack in dict.fromkeys(r[0] for r in rows):
        group = [r for r in rows if r[0] == attack]
        labels = [r[1] for r in group]
        summed = attack in POSE_ATTACKS
        what = (f"{len(labels)} poses, summed" if summed and len(labels) > 1 else
                labels[0] if len(labels) == 1 else f"{labels[0]} → {labels[-1]}")
        out.append([attack, what, _set_cell(group, 2, summed), _set_cell(group, 5, summed)])
    return out


def compare(dev: SplitReport, val: SplitReport, csv_name: str = "sidebyside.csv") -> str:
    """The side-by-side page (markdown); csv_name is where strength_rows are."""
    joined = " ".join([f"--development {f}" for f in dev.folders] + [f"--validation {f}" for f in val.folders])
    md = ["# Development and validation sets side by side", "",
          f"Development: {dev.commands()}.", "", f"Validation: {val.commands()}.", "",
          f"Side by side: `python -m meshmark_eval.sidebyside {joined} --out FILE`.", "",
          "Each cell: trials reading BER 0 (crops: no wrong bit among those read) / detected / trials, over the "
          "set's reported models (development: the closed goal models of 10 k vertices or more; validation: every "
          "model) and, on the pose rows, its pose pairs and characters: at the weakest → the strongest strength "
          f"run; every strength has its row in [{csv_name}]({csv_name}).", ""]
    md += [md_table(["attack", "strengths", "development", "validation"], attack_rows(strength_rows(dev, val))), ""]
    md += ["| set | models | refused | PSNR marked (dB) | unmarked trials | false positives | smallest p |",
           "|---|---|---|---|---|---|---|"]
    for rep in (dev, val):
        n, hits, pmin = rep.false_positives()
        psnrs = [p for p in rep.psnr.values() if not math.isnan(p)]
        span = f"{min(psnrs):.1f}–{max(psnrs):.1f}" if psnrs else "–"
        md.append(f"| {rep.split} | {len(rep.models)} | {len(rep.refused)} | {span} | {n} | {hits} | {pmin:.3g} |")
    md.append("")
    return "\n".join(md)


def _cell(v: Optional[Tuple[int, int, int]]) -> str:
    return "–" if v is None else f"{v[1]} / {v[2]} / {v[0]}"


def _num(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def _read_csv(path: str) -> List[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _read_json(path: str) -> dict:
    with open(path) as fh:
        return json.load(fh)


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(prog="python -m meshmark_eval.sidebyside",
                                description="the development and validation evaluation reports side by side")
    p.add_argument("--development", action="append", required=True, metavar="DIR",
                   help="output folder of python tools/meshmark_eval --split development (repeatable)")
    p.add_argument("--validation", action="append", required=True, metavar="DIR",
                   help="output folder of python tools/meshmark_eval --split validation (repeatable)")
    p.add_argument("--out", required=True, help="the markdown file to write")
    a = p.parse_args(argv)
    try:
        dev, val = SplitReport(a.development), SplitReport(a.validation)
    except (OSError, ValueError, KeyError) as e:
        print(f"meshmark_eval.sidebyside: error: {e}", file=sys.stderr)
        return 2
    for rep, want in ((dev, "development"), (val, "validation")):
        if rep.split != want:
            print(f"meshmark_eval.sidebyside: error: {', '.join(rep.folders)}: a report of the {rep.split} set, "
                  f"expected {want}", file=sys.stderr)
            return 2
    table = os.path.splitext(a.out)[0] + ".csv"
    for path, write in ((table, lambda fh: csv.writer(fh, lineterminator="\n").writerows(
                            [CSV_HEADER] + strength_rows(dev, val))),
                        (a.out, lambda fh: fh.write(compare(dev, val, os.path.basename(table))))):
        with open(path + ".tmp", "w", newline="") as fh:
            write(fh)
        os.replace(path + ".tmp", path)
    print(f"wrote {a.out} and {table}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
