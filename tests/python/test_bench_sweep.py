"""bench/corpus_sweep.py's output: a summary of counts and ranges with the
models not marked, and one CSV row per model (docs/corpus-results.md and .csv).
Needs numpy, not meshmark."""
import csv
import importlib.util
import os

HERE = os.path.dirname(os.path.abspath(__file__))
_spec = importlib.util.spec_from_file_location("corpus_sweep", os.path.join(HERE, "..", "..", "bench", "corpus_sweep.py"))
sweep = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sweep)


def test_the_sweep_summary_counts_and_ranges_and_the_csv_keeps_every_model(tmp_path):
    def marked(model, cap, psnr, rec, ber_sim, own):
        return {"model": model, "V": 6000, "closed": True, "capacity": cap, "status": "marked", "psnr_marked": psnr,
                "psnr_recovered": rec, "ber": 0.0, "ber_similarity": ber_sim, "unmarked_own": own,
                "unmarked_other": False, "embed_s": 0.1, "detect_s": 0.05}
    rows = [marked("a.obj", 14, 72.5, 130.0, 0.0, False), marked("b.ply", 27, 80.0, "", 0.25, True),
            {"model": "c.off", "V": 5200, "closed": False, "capacity": 20, "status": "refused (exit 4): too few",
             "embed_s": 0.3}]
    text = sweep.summary_md(rows)
    assert "| models | 3, 2 marked with 12 bits |" in text and "| capacity (bits) | 14–27 |" in text
    assert "| PSNR marked | 72.5–80 dB |" in text and "130–130 dB on the 1 models paired" in text
    assert "| BER 0 unattacked, after similarity + permutation | 2, 1 of 2 |" in text
    assert "| never marked: detected | 1 of 4 checks |" in text
    assert "| c.off | 5200 | 20 | refused (exit 4): too few |" in text and "| a.obj |" not in text
    sweep.write_csv(rows, tmp_path / "s.csv")
    with open(tmp_path / "s.csv") as fh:
        table = list(csv.reader(fh))
    assert table[0] == sweep.HEADER and [r[0] for r in table[1:]] == ["a.obj", "b.ply", "c.off"]
    assert table[3][4] == "refused (exit 4): too few" and table[3][5] == ""
