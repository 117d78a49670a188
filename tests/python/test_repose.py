"""Re-posed copies read through the record's vertex hints, at the analysis'
own scale (docs/method.md §5): a character re-posed with a frame of its own
animation keeps its vertices in their order, and the similarity fitted to one
rigid part of it can be off in scale by several per cent; the analysis is not
redone at that scale. mannequiny_gdquest (its skinned primitives as one mesh,
12 bits, seed 1) posed at a quarter, half and three quarters of its first
animation read BER 0.33 (bits 11001?0011?0) with the analysis redone at the
registered scale."""
import os

import numpy as np
import pytest

pytest.importorskip("pygltflib")


def test_reposed_character_reads_in_full(mm, corpus):
    from meshmark.eval import attacks

    path = os.path.join(corpus, "skinned", "mannequiny_gdquest.glb")
    if not os.path.isfile(path):
        pytest.skip(f"corpus model missing: {path}")
    model = attacks.load_skinned(path)
    marked, record = mm.embed(model.V, model.F, nbits=12, seed=1)
    V = np.asarray(marked, dtype=np.float64)
    for frame in (0.25, 0.5, 0.75):
        Vp, Fp = attacks.skin_pose(V, model.F, frame, model=model)
        # the pose moves the character: this is not a rigid copy
        assert np.abs(Vp - V).max() > 0.05 * np.linalg.norm(V.max(0) - V.min(0))
        rep = mm.detect(Vp, Fp, record)
        assert rep.detected, (frame, rep.bits, rep.expected_bits)
        assert rep.ber == 0, (frame, rep.bits, rep.expected_bits)
