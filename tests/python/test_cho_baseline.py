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
