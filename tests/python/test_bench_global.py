"""bench/global_robustness.py's table: per attack the trials at BER 0 and
detected, and the spread of the models' agreeing global carriers, each
model's in the CSV (docs/robustness/global-layer.md, global-carriers.csv)."""
import csv
import os
import sys

import pytest

pytest.importorskip("trimesh", reason="the bench reads meshes with trimesh (scripts/requirements-eval.txt)")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "bench"))
import global_robustness as G  # noqa: E402


def _report(ber, carriers):
    j = {"ber": ber, "detected": ber == 0, "p_value": 1e-4, "local_p_value": 0.5}
    if carriers is not None:
        j["global"] = {"carriers_correct": carriers}
    return j


def test_the_table_gives_the_carriers_spread_and_the_csv_every_model(tmp_path):
    attacks = [("qem10", None), ("loop", None)]
    results = [("a (70 dB)", {"qem10": _report(0.0, 24), "loop": _report(0.25, 20)}),
               ("b (71 dB)", {"qem10": _report(0.0, 24), "loop": None}),
               ("c (72 dB)", {"qem10": _report(0.0, 24), "loop": _report(0.0, 23)})]
    table = G.summary(results, attacks)
    assert "| qem10 | 3 / 3 | 3 / 3 | 0 / 3 | 24 |" in table
    assert "| loop | 1 / 3 | 1 / 3 | 0 / 3 | 20–23 (median 21.5); 1 not read |" in table
    G.write_carriers(tmp_path / "c.csv", results, attacks)
    with open(tmp_path / "c.csv") as fh:
        assert list(csv.reader(fh)) == [["attack", "a (70 dB)", "b (71 dB)", "c (72 dB)"],
                                        ["qem10", "24", "24", "24"], ["loop", "20", "-", "23"]]
