"""The Cho-style baseline of the side-by-side benchmark (tools/meshmark_eval/cho.py,
bench/cho_baseline.py) reads its own mark: BER 0 unattacked, after a similarity
and reordering, and at the PSNR the calibration was asked for."""
import os
import sys

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "tools"))
trimesh = pytest.importorskip("trimesh")

from meshmark_eval import attacks as A  # noqa: E402
from meshmark_eval import cho  # noqa: E402
from meshmark_eval.metrics import psnr  # noqa: E402

BITS = [1, 0, 1, 1, 0, 0, 1, 1, 1, 0, 0, 0]


@pytest.fixture(scope="module")
def ellipsoid():
    """A bumpy ellipsoid: its vertex norms spread over a range, as a model's do."""
    m = trimesh.creation.icosphere(subdivisions=5)
    V = np.asarray(m.vertices) * [1.0, 0.7, 0.45]
    V *= (1.0 + 0.05 * np.sin(7 * V[:, :1]) * np.cos(5 * V[:, 1:2]))
    return V, np.asarray(m.faces)


@pytest.mark.parametrize("method", cho.METHODS)
def test_it_reads_its_own_mark_with_ber_0(ellipsoid, method):
    V, F = ellipsoid
    assert list(cho.detect(V, 12, method)) != BITS  # the unmarked mesh does not already carry it
    W = cho.embed(V, BITS, 0.05, method)
    assert list(cho.detect(W, 12, method)) == BITS
    V2, _ = A.reorder(*A.similarity(W, F, 1.3, 1), 1, 2)
    assert list(cho.detect(V2, 12, method)) == BITS
    assert psnr(V, W) < 80.0  # the mark moved the vertices


@pytest.mark.parametrize("method", cho.METHODS)
def test_the_calibration_reaches_the_psnr_asked_for(ellipsoid, method):
    V, _ = ellipsoid
    alpha, W, db = cho.calibrate(V, BITS, 56.0, method)
    assert 0.0 < alpha < cho.alpha_range(method)[1]
    assert 56.0 <= db < 56.05 and db == pytest.approx(psnr(V, W))
    assert list(cho.detect(W, 12, method)) == BITS
    weaker = cho.calibrate(V, BITS, 61.0, method)[0]
    assert weaker < alpha


def test_the_binomial_p_value_is_the_chance_reading():
    assert cho.binomial_p(12, 12) == 1 / 4096
    assert cho.binomial_p(11, 12) == 13 / 4096  # > 1e-3: 12 bits are detected only at BER 0
    assert cho.binomial_p(0, 12) == 1.0


def test_the_bench_tables_count_only_the_models_a_column_reached(tmp_path):
    sys.path.insert(0, os.path.join(HERE, "..", "..", "bench"))
    import cho_baseline as C

    names = [n for n, _ in C.G.ATTACKS]
    hit = {n: (True, True) for n in names}
    results = {
        "a.obj": {c: (60.0, 0.1, dict(hit)) for c in C.columns()},
        "b.obj": {c: (58.0, 0.0, None) for c in C.columns()},  # no Cho mark reached on b
    }
    results["a.obj"]["meshmark"] = (71.0, None, dict(hit, crop20=(False, True)))
    results["b.obj"]["meshmark"] = (70.5, None, dict(hit, loop=None))
    assert C.counts(results, "meshmark", "crop20") == (1, 2, 2)
    assert C.counts(results, "meshmark", "loop") == (1, 1, 2)  # a refused attack is not read
    assert C.counts(results, "Cho II =", "loop") == (1, 1, 1)
    assert C.counts(results, "meshmark", "loop", among="Cho II =") == (1, 1, 1)
    C.write_csv(tmp_path / "t.csv", results)
    back = C.read_csv(tmp_path / "t.csv")
    assert back["b.obj"]["Cho I 51"][2] is None and back["b.obj"]["meshmark"][2]["loop"] is None
    assert C.table(back) == C.table(results)
    assert "(meshmark 1 / 1)" in C.table(results) and "- (floor 58.0)" in C.psnr_table(results)
