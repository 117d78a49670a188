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
    from meshmark_eval import attacks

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


def test_windows_the_pose_reshaped_are_left_unread(mm, corpus):
    """A re-posed copy keeps the original's connectivity; a window the pose
    stretched or bent out of its shape (the record's keyed sums of its log
    distances from the centre, docs/method.md §5 "a window's shape") reads the
    deformation, not the mark, and is left unread. rocker-arm with the
    evaluation's mark, twisted by 30 degrees (its first trial): 6 of 23 windows
    are left unread and the payload reads in full; read, they made BER 0.42
    (measured before the rule, 2026-12-15). The marked mesh and a rigid copy
    of it leave every window read. The rule is the patches': they mark alone
    here (over the global layer the same seed draws other windows); the same
    twist of a mark with both layers is the next test."""
    pytest.importorskip("igl")
    from meshmark_eval import attacks, run

    path = os.path.join(corpus, "classic", "alecjacobson", "rocker-arm.obj")
    if not os.path.isfile(path):
        pytest.skip(f"corpus model missing: {path}")
    V, F = run.load_mesh(path)
    marked, record = mm.embed(V, F, nbits=12, seed=run.derive_seed(2026, "rocker-arm", "embed"), global_layer=False)
    assert all(p["shape"]["count"] >= 2 for p in record.patches)
    for copy in (marked, attacks.similarity(marked, F, 2.0, 5)[0]):
        rep = mm.detect(copy, F, record)
        assert rep.reshaped == 0 and rep.ber == 0 and rep.carriers_read == len(record.patches)
    twisted, _ = attacks.arap_twist(marked, F, 30, run.derive_seed(2026, "rocker-arm", "arap_twist", 30, 0))
    rep = mm.detect(twisted, F, record)
    assert rep.hinted > 0, "not taken for a re-posed copy"
    assert rep.reshaped >= 3, rep.reshaped
    assert rep.carriers_read + rep.reshaped <= len(record.patches)
    assert rep.detected and rep.ber == 0, (rep.bits, rep.expected_bits, rep.reshaped)


def test_twisted_copy_of_both_layers_is_detected(mm, corpus):
    """The same twist of rocker-arm marked with both layers (the default):
    the patches' shape rule still leaves the windows the pose reshaped
    unread, and the decision (Bonferroni over both layers, the global layer
    intact under a pose) detects the copy."""
    pytest.importorskip("igl")
    from meshmark_eval import attacks, run

    path = os.path.join(corpus, "classic", "alecjacobson", "rocker-arm.obj")
    if not os.path.isfile(path):
        pytest.skip(f"corpus model missing: {path}")
    V, F = run.load_mesh(path)
    marked, record = mm.embed(V, F, nbits=12, seed=run.derive_seed(2026, "rocker-arm", "embed"))
    assert '"global"' in record.to_json()
    twisted, _ = attacks.arap_twist(marked, F, 30, run.derive_seed(2026, "rocker-arm", "arap_twist", 30, 0))
    rep = mm.detect(twisted, F, record)
    assert rep.hinted > 0 and rep.reshaped >= 3, (rep.hinted, rep.reshaped)
    assert rep.global_layer and rep.global_intact
    assert rep.detected, (rep.p_value, rep.local_p_value, rep.global_p_value)
    assert rep.p_value == pytest.approx(min(1.0, 2 * min(rep.local_p_value, rep.global_p_value)), rel=1e-12)
