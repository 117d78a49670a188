"""The corpus split and the side-by-side page of the two sets' reports."""
import csv
import dataclasses
import json
import os

import pytest

from meshmark_eval import run, sidebyside, splits

CORPUS = os.environ.get("MESHMARK_CORPUS", os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "corpus"))


def test_no_model_is_in_both_sets():
    listed = splits.VALIDATION_MODELS + splits.VALIDATION_QUICK + splits.VALIDATION_SKINNED
    assert not set(listed) & set(splits.DEVELOPMENT)
    assert all(splits.split_of(m) == "validation" for m in listed)


def test_every_model_the_development_runs_use_is_a_development_model():
    for quick in (True, False):
        models, pairs, skinned = run.split_lists("development", quick)
        for rel in models + [p for pr in pairs for p in pr] + skinned:
            assert splits.split_of(rel) == "development", rel


def test_split_models_exist_in_the_corpus():
    if not os.path.isfile(os.path.join(CORPUS, "manifest.json")):
        pytest.skip("no corpus here")
    with open(os.path.join(CORPUS, "manifest.json")) as fh:
        files = {m["path"] for m in json.load(fh)}
    listed = list(splits.DEVELOPMENT) + splits.VALIDATION_MODELS + splits.VALIDATION_SKINNED
    assert not [m for m in listed if m not in files]


def test_an_unknown_split_is_refused():
    with pytest.raises(ValueError, match="unknown split"):
        run.split_lists("test", True)


def _write_report(folder, split, trials, models):
    folder.mkdir()
    (folder / "settings.json").write_text(json.dumps({"split": split, "command": "eval", "source": "here"}))
    with open(folder / "imperceptibility.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["model", "goal model", "PSNR marked (dB)"])
        for name, psnr in models:
            w.writerow([name, "True", psnr])
    with open(folder / "trials.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["model", "attack", "label", "ber", "ber_read", "detected", "located", "error"])
        w.writerows(trials)
    with open(folder / "false_positives.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["model", "record of", "mesh", "seed", "detected", "p-value", "BER", "error"])
        w.writerow(["a", "a", "unmarked", 1, "False", 0.5, 0.5, ""])
        w.writerow(["a", "b", "unmarked", 2, "True", 1e-5, 0.0, ""])


def test_side_by_side_counts_each_sets_clean_readings(tmp_path):
    dev_trials = [["a", "noise_gaussian", "0.1%", 0.0, 0.0, "True", 10, ""],
                  ["a", "noise_gaussian", "0.1%", 0.25, 0.25, "False", 10, ""],
                  ["a", "crop", "10%", 0.5, 0.0, "True", 4, ""],      # crops count the bits read
                  ["a", "crop", "20%", 1.0, 0.0, "False", 0, ""]]     # nothing placed: not clean
    val_trials = [["v", "noise_gaussian", "0.1%", 0.0, 0.0, "True", 10, ""],
                  ["v", "noise_gaussian", "0.1%", 0.0, 0.0, "True", 10, "detect: boom"]]
    _write_report(tmp_path / "dev", "development", dev_trials, [("a", "75.0")])
    _write_report(tmp_path / "val", "validation", val_trials, [("v", "71.5"), ("w", "not marked: capacity")])
    dev, val = sidebyside.SplitReport([str(tmp_path / "dev")]), sidebyside.SplitReport([str(tmp_path / "val")])
    assert dev.rows()[("noise_gaussian", "0.1%")] == (2, 1, 1)
    assert dev.rows()[("crop", "10%")] == (1, 1, 1)
    assert dev.rows()[("crop", "20%")] == (1, 0, 0)
    assert val.rows()[("noise_gaussian", "0.1%")] == (2, 1, 2)
    assert val.refused == ["w"]
    assert dev.false_positives()[:2] == (2, 1)
    page = sidebyside.compare(dev, val)
    assert "| noise_gaussian | 0.1% | 1 / 1 / 2 | 1 / 2 / 2 |" in page
    # one row per attack: its weakest and strongest strength; every strength in the CSV rows
    assert "| crop | 10% → 20% | 1 / 1 / 1 → 0 / 0 / 1 | – |" in page and "| crop | 20% |" not in page
    assert sidebyside.strength_rows(dev, val)[1:] == [["crop", "10%", 1, 1, 1, "", "", ""],
                                                      ["crop", "20%", 1, 0, 0, "", "", ""]]


def test_side_by_side_refuses_reports_given_in_the_wrong_order(tmp_path, capsys):
    _write_report(tmp_path / "dev", "development", [], [("a", "75.0")])
    _write_report(tmp_path / "val", "validation", [], [("v", "71.5")])
    out = tmp_path / "page.md"
    swapped = ["--development", str(tmp_path / "val"), "--validation", str(tmp_path / "dev"), "--out", str(out)]
    assert sidebyside.main(swapped) == 2
    assert "expected development" in capsys.readouterr().err
    assert not out.exists()
    right = ["--development", str(tmp_path / "dev"), "--validation", str(tmp_path / "val"), "--out", str(out)]
    assert sidebyside.main(right) == 0
    assert out.read_text().startswith("# Development and validation sets side by side")
    assert "[page.csv](page.csv)" in out.read_text()
    with open(tmp_path / "page.csv") as fh:
        assert next(csv.reader(fh)) == sidebyside.CSV_HEADER


def test_runs_of_one_set_are_joined(tmp_path):
    _write_report(tmp_path / "models", "validation", [["v", "reorder", "V.R.", 0.0, 0.0, "True", 10, ""]], [("v", "71")])
    _write_report(tmp_path / "chars", "validation", [["c", "skin_pose", "walk @ 0.5", 0.5, 0.5, "False", 3, ""]], [])
    both = sidebyside.SplitReport([str(tmp_path / "models"), str(tmp_path / "chars")])
    assert both.rows() == {("reorder", "V.R."): (1, 1, 1), ("skin_pose", "walk @ 0.5"): (1, 0, 0)}
    assert both.false_positives()[:2] == (4, 2)
    _write_report(tmp_path / "dev", "development", [], [])
    with pytest.raises(ValueError, match="different sets"):
        sidebyside.SplitReport([str(tmp_path / "models"), str(tmp_path / "dev")])


def _crop(label, left, ber_read, ber, located=10, error=""):
    return run.Trial(model="m", attack="crop", family="cropping", strength=0.1, label=label, rep=0, seed=0,
                     ber=ber, ber_read=ber_read, detected=True, patches_left=left, located=located, error=error)


def test_the_crop_summary_counts_the_trials_of_crops_csv():
    trials = [_crop("10%", 0.8, 0.0, 0.0), _crop("10%", 0.9, 0.0, 0.25), _crop("10%", 0.7, 0.5, 0.5),
              _crop("20%", 0.5, 0.0, 0.5), _crop("20%", 0.8, 0.0, 1.0, located=0)]
    rows = run.crop_summary(trials)
    assert rows == [["10%", 3, "0.70–0.90", 2, 0, 1, "2/2"], ["20%", 2, "0.50–0.80", 1, 1, 0, "0/1"]]
    assert all(len(r) == len(run.CROP_SUMMARY_HEADER) for r in rows)


def test_a_model_not_marked_has_a_cell_per_column():
    results = [{"name": "a", "error": "", "trials": [], "info": {"embed_error": "CapacityError: 8 bits", "vertices": 9,
                                                               "faces": 14, "closed": True, "embed_seconds": 0.5}}]
    row, = run.imperceptibility_rows(results)
    assert len(row) == len(run.IMPERCEPTIBILITY_HEADER)
    assert dict(zip(run.IMPERCEPTIBILITY_HEADER, row))["embed (s)"] == "0.50"


def test_the_pose_summary_keeps_each_poses_reading_in_order():
    def pose(model, family, ber, detected, error=""):
        return run.Trial(model=model, attack="skin_pose", family=family, strength=0.5, label="p", rep=0, seed=0,
                         ber=ber, ber_read=ber, detected=detected, located=0 if error else 12, error=error)
    trials = [pose("c", "skinned", 0.5, False), pose("m", "skinned", 0.0, True), pose("c", "skinned", 0.0, True),
              pose("f", "glTF", 0.0, False, "CapacityError: 11 bits")]
    assert run.pose_summary(trials) == [["c", "skinned", 2, "50%, 0%", "1 of 2", ""],
                                        ["m", "skinned", 1, "0%", "1 of 1", ""],
                                        ["f", "glTF", 1, "E", "0 of 1", "CapacityError: 11 bits"]]


def test_the_report_summarises_crops_and_poses_and_keeps_every_trial_in_its_csv(tmp_path):
    """build_report on two made-up models: the report's crop and re-posing
    sections are summaries, the CSVs keep one row per trial, and a model not
    marked has as many imperceptibility cells as the header."""
    def trial(attack, label, ber, **kw):
        base = dict(model="a", attack=attack, family=attack, strength=0.1, label=label, rep=0, seed=1, ber=ber,
                    ber_read=ber, detected=ber == 0, p_value=2.4e-4, located=12, carriers=12)
        base.update(kw)
        return dataclasses.asdict(run.Trial(**base))
    trials = [trial("none", "–", 0.0), trial("crop", "10%", 0.25, ber_read=0.0, patches_left=0.8),
              trial("crop", "10%", 0.5, ber_read=0.0, patches_left=0.7, rep=1),
              trial("skin_pose", "walk @ 0.5", 0.5, model="c", family="pose (skinned)")]
    results = [{"kind": "model", "name": "a", "error": "", "trials": trials[:3],
                "info": {"goal_model": True, "psnr": 75.0, "h": 0.02}},
               {"kind": "model", "name": "b", "error": "", "trials": [],
                "info": {"goal_model": False, "embed_error": "CapacityError: 8 bits", "embed_seconds": 0.25}},
               {"kind": "skinned", "name": "c", "error": "", "trials": trials[3:], "info": {}}]
    settings = {"mode": "quick", "split": "development", "started": "now", "seconds": 1.0, "cpus": 1, "jobs": 1,
                "command": "test", "corpus": "-", "nbits": 12, "target_psnr": None, "seed": 1, "fp_seeds": 0,
                "big_fp_seeds": 0, "cross_records": 0, "source": "-", "versions": {}}
    run.build_report(results, [], settings, run.Output(str(tmp_path)))
    text = (tmp_path / "report.md").read_text()
    assert "| 10% | 2 | 0.70–0.80 | 2 | 0 | 0 | 1/1 |" in text and "[crops.csv](crops.csv)" in text
    assert "| c | pose (skinned) | 1 | 50% | 0 of 1 |  |" in text and "[poses.csv](poses.csv)" in text
    # imperceptibility: ranges over the marked models (c has no unattacked trial), a line for the one not
    # marked, every row in the CSV
    assert "| PSNR marked (dB) | 75.00 | 75.00 |" in text and "| BER unattacked 0 | 1 of 1 | 1 of 2 |" in text
    assert "- b: not marked: CapacityError: 8 bits" in text and "[imperceptibility.csv](imperceptibility.csv)" in text
    with open(tmp_path / "crops.csv") as fh:
        assert len(list(csv.reader(fh))) == 3
    with open(tmp_path / "imperceptibility.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["embed (s)"] for r in rows if r["model"] == "b"] == ["0.25"] and all(None not in r for r in rows)


def test_the_report_summarises_the_robustness_and_paper_tables_and_keeps_every_cell_in_csv(tmp_path):
    """build_report on two made-up goal models under Gaussian noise: the
    report has one row per attack for the robustness table and for the
    comparison with the paper, robustness.csv and paper_comparison.csv every row."""
    def trial(model, strength, label, ber, **kw):
        base = dict(model=model, attack="noise_gaussian", family="noise", strength=strength, label=label, rep=0,
                    seed=1, ber=ber, ber_read=ber, located=12)
        return dataclasses.asdict(run.Trial(**{**base, **kw}))
    a = [trial("a", 0.0002, "0.02%", 0.0), trial("a", 0.0004, "0.04%", 0.5)]
    b = [trial("b", 0.0002, "0.02%", 0.25), trial("b", 0.0004, "0.04%", 1.0, located=0)]
    results = [{"kind": "model", "name": n, "error": "", "trials": ts, "info": {"goal_model": True, "psnr": 75.0}}
               for n, ts in (("a", a), ("b", b))]
    settings = {"mode": "quick", "split": "development", "started": "now", "seconds": 1.0, "cpus": 1, "jobs": 1,
                "command": "test", "corpus": "-", "nbits": 12, "target_psnr": None, "seed": 1, "fp_seeds": 0,
                "big_fp_seeds": 0, "cross_records": 0, "source": "-", "versions": {}}
    run.build_report(results, [], settings, run.Output(str(tmp_path)))
    text = (tmp_path / "report.md").read_text()
    # 4 cells: 0 %, 25 %, 50 % and N (as 100 %): median 37.5 %, the worst b's N
    assert "| noise_gaussian | 0.02% … 0.04% (2) | 4 | 1 | 1 | 38% | N (b, 0.04%) |" in text
    assert "[robustness.csv](robustness.csv)" in text and "| 0.04% | 50% | N |" not in text
    # the paper's six noise rows, two of them run (ours 25 % and N): neither as good
    assert "| noise_gaussian | 6 | 0 of 2 | 0–100% | 25–100% |" in text and "| reorder | 1 | not run | 0% | – |" in text
    assert "[paper_comparison.csv](paper_comparison.csv)" in text
    with open(tmp_path / "robustness.csv") as fh:
        assert [r[:4] for r in csv.reader(fh)][1:] == [["noise_gaussian", "0.02%", "0%", "25%"],
                                                       ["noise_gaussian", "0.04%", "50%", "N"]]
    with open(tmp_path / "paper_comparison.csv") as fh:
        assert len(list(csv.reader(fh))) == 1 + len(run.PAPER)


def test_the_bit_loss_summary_adds_each_cause_over_the_attacks_of_bit_losses_csv():
    rows = [["noise", 10, 9, 0, 5, 4, 3, "0.5"], ["crop", 8, 7, 6, 1, 0, 9, "0.01"], ["draco", 4, 0, 0, 0, 0, 1, "0.1"]]
    assert run.loss_summary(rows) == [["window not located", 6, "crop: 6"],
                                      ["located, unread", 6, "noise: 5, crop: 1"],
                                      ["read wrong", 4, "noise: 4"],
                                      ["all", 16, "noise: 9, crop: 7"]]
