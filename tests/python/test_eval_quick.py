"""The evaluation's quick mode (issue 4): marks a fixed small subset of the corpus,
attacks it, detects, writes the report, and asserts the issue's goals on it.

Skipped (cleanly) until the meshmark extension is built; runs for real once it is.
A few minutes on 2 cores."""
import csv
import math

import pytest

pytest.importorskip("meshmark._core", reason="the meshmark extension is not built (pip install .)")
for _lib in ("scipy", "trimesh", "pymeshlab", "igl", "fast_simplification", "pygltflib", "DracoPy"):
    pytest.importorskip(_lib, reason=f"{_lib} is needed by the evaluation (scripts/requirements-eval.txt)")

from meshmark_eval import run  # noqa: E402


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("robustness-quick")
    return out, run.run("quick", str(out), jobs=2)


def test_quick_report_is_complete(quick):
    out, summary = quick
    for name in ("report.md", "robustness.csv", "imperceptibility.csv", "false_positives.csv",
                 "paper_comparison.csv", "poses.csv", "crops.csv", "trials.csv", "settings.json"):
        assert (out / name).is_file(), name
        assert not (out / (name + ".tmp")).exists()
    text = (out / "report.md").read_text()
    for section in ("## Goals", "## Imperceptibility", "## Robustness", "## Against the paper",
                    "## False positives", "## Closing note", "library versions"):
        assert section in text, section
    with open(out / "robustness.csv") as fh:
        rows = list(csv.reader(fh))
    models = [run.short(m) for m in run.QUICK_MODELS]
    assert rows[0][2:2 + len(models)] == models
    # every planned attack and strength has its row, unless no model could be marked
    marked = [r for r in summary["results"] if r["kind"] == "model" and "embed_error" not in r["info"]]
    if marked:
        planned = sum(len(s) for s, _ in run.QUICK_PLAN.values()) + 1   # + the unattacked row
        assert len(rows) - 1 == planned


def test_quick_mode_marks_and_keeps_the_met_goals(quick):
    # What the core does meet today, asserted: every quick model is marked, and
    # the unattacked, similarity and reordering rows read BER 0 with no false
    # positive. (Asserted through the report's own goal rows.)
    _, summary = quick
    assert not summary["failed_models"], summary["failed_models"]
    met = {g["goal"]: g for g in summary["goals"]}
    for name, g in met.items():
        low = name.lower()
        if any(k in low for k in ("similarity", "reorder", "false")):
            assert g["pass"], f"{name}: {g['detail']}"


def test_quick_carrier_accounting_adds_up(quick):
    """Every trial's lost carrier readings (windows not located, located but unread, read
    wrong) add up to its carriers minus those read right: the report's "where the bits go"."""
    _, summary = quick
    checked = 0
    for t in summary["trials"]:
        if t.error or t.attack in ("fp", "skin_pose_asset") or math.isnan(t.ber):
            continue   # (the glTF-path trials read through meshmark.gltf, without the per-patch split)
        assert t.unlocated + t.unread + t.wrong == t.carriers - t.carriers_correct, (t.model, t.attack, t.label)
        assert t.ber * run.NBITS <= t.carriers - t.carriers_correct + 1e-9, (t.model, t.attack, t.label)
        checked += 1
    assert checked > 0


@pytest.mark.xfail(reason="issue 4 is open: the robustness goals are not met yet (docs/robustness/report.md)", strict=False)
def test_quick_mode_meets_the_goals(quick):
    _, summary = quick
    assert not summary["failed_models"], summary["failed_models"]
    failing = [f"{g['goal']}: {g['detail']}" for g in summary["goals"] if not g["pass"]]
    assert summary["goals"] and not failing, "goals not met:\n" + "\n".join(failing)


def test_quick_mode_is_deterministic_for_its_seed(quick, tmp_path):
    """The same seeds give the same BER on a rerun of one model (attacks and core are deterministic)."""
    _, summary = quick
    first = [t for t in summary["trials"] if t.model == "dragon"]
    if not first or "embed_error" in summary["infos"]["dragon"]:
        pytest.skip("dragon could not be marked; the goals test reports why")
    subset = {k: run.QUICK_PLAN[k] for k in ("noise_gaussian", "simplify_qem", "crop", "draco")}
    again = run.run("quick", str(tmp_path), jobs=1, fp_seeds=0, cross_records=0,
                    models=["classic/correspondence/dragon.obj"], plan=subset)
    key = lambda t: (t.attack, str(t.strength), t.rep)
    a = {key(t): (t.ber, t.ber_read, t.matched) for t in first if t.attack in subset or t.attack == "none"}
    b = {key(t): (t.ber, t.ber_read, t.matched) for t in again["trials"]}
    assert a == b
