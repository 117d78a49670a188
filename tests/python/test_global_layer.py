"""The global layer (docs/method.md §8): what resampling leaves readable.

A development model (the correspondence kitten) marked with both layers,
then Loop-subdivided (MeshLab) and QEM-simplified by half (fast-simplification):
the patches alone read no mark on either copy, the global layer does, and the
decision (Bonferroni over both layers) detects it with the payload exact.
"""
import json
import os

import numpy as np
import pytest

for _lib in ("trimesh", "pymeshlab", "fast_simplification"):
    pytest.importorskip(_lib, reason=f"{_lib} is needed by the attacks (scripts/requirements-eval.txt)")

from meshmark_eval import attacks  # noqa: E402

KITTEN = "classic/correspondence/kitten.obj"
BITS = "101100111000"


@pytest.fixture(scope="module")
def kitten(mm, corpus):
    m = mm.load(os.path.join(corpus, KITTEN))
    marked, rec = mm.embed(m.vertices, m.faces, bits=BITS, seed=7)
    return m, marked, rec


@pytest.mark.parametrize("attack", ["loop", "qem50"])
def test_resampled_copy_reads_through_the_global_layer(mm, kitten, attack):
    m, marked, rec = kitten
    if attack == "loop":
        V, F = attacks.subdivide_loop(marked, m.faces, 1)
    else:
        V, F = attacks.simplify_qem(marked, m.faces, 0.5)
    r = mm.detect(np.asarray(V), np.asarray(F), rec)
    assert r.global_layer
    assert r.local_p_value > rec.params.alpha_detect  # the patches alone do not find it
    assert r.global_carriers_correct >= r.global_carriers_read - 1
    assert r.detected and r.bits == BITS and r.ber == 0
    assert r.global_intact and r.global_area_shift <= 0.02
    assert r.p_value == pytest.approx(min(1.0, 2 * min(r.local_p_value, r.global_p_value)), rel=1e-12)


# The crops' directions are drawn from these seeds: two whose patches read
# the payload exact at a local p-value between alpha / 2 and alpha, where
# Bonferroni's doubling alone would lose the mark (format 6's keyed patterns;
# the format-5 seeds 3 and 4 now read 1.1e-3 and 1.2e-3 locally, above alpha).
@pytest.mark.parametrize("direction", [28, 29])
def test_a_crop_is_decided_by_the_patches_alone(mm, kitten, direction):
    """A 10 % crop moves the area centroid: the global pairs read noise, and
    the key-blind intact test must say so, or Bonferroni doubles the patches'
    p-value past alpha (these two crops: local 5.02e-4 each)."""
    m, marked, rec = kitten
    V, F = attacks.crop_plane(marked, m.faces, 0.1, direction)
    r = mm.detect(np.asarray(V), np.asarray(F), rec)
    assert r.global_layer and not r.global_intact
    assert r.global_area_shift > 0.02
    assert r.p_value == r.local_p_value
    assert 2 * r.local_p_value > rec.params.alpha_detect  # doubled, it would not be detected
    assert r.detected and r.ber_read == 0


def test_report_and_record_carry_the_layer(mm, kitten):
    m, marked, rec = kitten
    r = mm.detect(marked, m.faces, rec)
    d = r.to_dict()
    assert d == json.loads(r.to_json())  # one shape: the CLI's --json and WASM's
    assert d["local_p_value"] == r.local_p_value and d["global"]["p_value"] == r.global_p_value
    assert d["global"]["carriers_correct"] == len(d["global"]["carrier_bits"]) == 24
    assert '"global"' in rec.to_json()
    unmarked = mm.detect(m.vertices, m.faces, rec)
    assert not unmarked.detected and unmarked.global_carriers_read == 0
