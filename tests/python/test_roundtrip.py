"""Embed -> detect -> recover through the Python API on corpus models."""
import json
import os
import pickle
import threading
import time

import numpy as np
import pytest

from conftest import OTHER_MODEL, ROUNDTRIP_MODELS


@pytest.mark.parametrize("rel", ROUNDTRIP_MODELS)
def test_roundtrip(mm, marked_model, rel):
    m = marked_model(rel)
    v, f = m.mesh.vertices, m.mesh.faces
    # inputs untouched, result a new array of the same shape and order
    assert np.array_equal(v, m.vertices_before) and np.array_equal(f, m.faces_before)
    assert m.marked.shape == v.shape and m.marked.dtype == np.float64
    assert not np.shares_memory(m.marked, v)
    assert not np.array_equal(m.marked, v), "embedding moved no vertex"

    rec = m.record
    assert rec.bits == m.bits and rec.seed == m.seed
    assert rec.vertex_count == len(v) and rec.face_count == len(f)
    # one or more carriers per payload bit (up to two by default)
    assert len(m.bits) <= len(rec.patches) <= 2 * len(m.bits)
    # one carrier per code bit: the payload bits and one parity check each (format 5),
    # dealt out over the carriers (docs/method.md §6, "where the code bits go")
    assert sorted(p["payload_bit"] for p in rec.patches) == list(range(len(rec.patches)))
    assert len(rec.parity) == len(rec.patches) - len(m.bits)
    assert rec.format_version == 6
    code = rec.codeword
    assert code[: len(m.bits)] == m.bits and len(code) == len(rec.patches)
    for row, value in zip(rec.parity, code[len(m.bits):]):
        assert int(value) == sum(int(r) & int(b) for r, b in zip(row, m.bits)) % 2

    report = mm.detect(m.marked, f, rec)
    assert report.detected
    assert report.bits == m.bits and report.expected_bits == m.bits
    assert report.ber == 0.0 and report.ber_read == 0.0
    assert report.p_value < rec.params.alpha_detect
    assert report.patches >= len(m.bits) and report.located == len(rec.patches)
    assert len(report.per_patch) == len(rec.patches)
    assert report.carriers_read == report.carriers_correct == len(rec.patches)
    assert report.carrier_bits == "".join(code[p["payload_bit"]] for p in rec.patches)
    assert [p["bit"] for p in report.per_patch] == [code[p["payload_bit"]] for p in report.per_patch]
    assert all(p["located"] for p in report.per_patch)

    psnr_marked = mm.psnr(v, m.marked, f)
    assert psnr_marked == pytest.approx(rec.psnr, abs=1e-6)
    assert psnr_marked >= rec.params.min_psnr

    restored, rep2 = mm.recover(m.marked, f, rec, return_report=True)
    assert rep2.detected
    assert restored.shape == v.shape and not np.shares_memory(restored, m.marked)
    assert mm.psnr(v, restored, f) > psnr_marked, "recovery did not bring the mesh closer to the original"


def test_unmarked_is_not_detected(mm, marked_model):
    m = marked_model(ROUNDTRIP_MODELS[0])
    report = mm.detect(m.mesh.vertices, m.mesh.faces, m.record)
    assert not report.detected
    assert report.p_value >= m.record.params.alpha_detect
    with pytest.raises(mm.NotDetectedError):
        mm.recover(m.mesh.vertices, m.mesh.faces, m.record)


def test_other_models_record_is_not_detected(mm, marked_model, corpus):
    a = marked_model(ROUNDTRIP_MODELS[0])
    other = mm.load(os.path.join(corpus, OTHER_MODEL))
    try:
        report = mm.detect(other, a.record)
    except mm.RecordError:
        return  # refusing a foreign record outright is also a correct answer
    assert not report.detected


def test_same_seed_same_result(mm, marked_model):
    m = marked_model(ROUNDTRIP_MODELS[0])
    again, rec = mm.embed(m.mesh.vertices, m.mesh.faces, bits=m.bits, seed=m.seed)
    assert np.array_equal(again, m.marked)  # bitwise
    assert rec.to_json() == m.record.to_json()


def test_carriers_choose_the_patches_per_bit(mm, marked_model):
    m = marked_model(ROUNDTRIP_MODELS[0])
    marked, rec = mm.embed(m.mesh.vertices, m.mesh.faces, m.bits, seed=m.seed, carriers=len(m.bits))
    assert len(rec.patches) == len(m.bits)
    assert [p["payload_bit"] for p in rec.patches] == list(range(len(m.bits)))
    r = mm.detect(marked, m.mesh.faces, rec)
    assert r.detected and r.bits == m.bits and r.carriers_read == len(m.bits)
    with pytest.raises(mm.InvalidInputError, match="carriers"):
        mm.embed(m.mesh.vertices, m.mesh.faces, m.bits, seed=m.seed, carriers=len(m.bits) - 1)


def test_avoid_centres_leaves_those_patches_out(mm, marked_model):
    """avoid_centres: a second mark of the same mesh without one of the
    first mark's carriers carries the payload on other patches, and reads;
    indices that are not vertices are refused by name."""
    m = marked_model(ROUNDTRIP_MODELS[0])
    v, f = m.mesh.vertices, m.mesh.faces
    first = [p["centre_vertex"] for p in m.record.patches]
    avoid = first[-1:]
    marked, rec = mm.embed(v, f, m.bits, seed=m.seed, avoid_centres=np.array(avoid, dtype=np.int32))
    centres = [p["centre_vertex"] for p in rec.patches]
    assert not set(avoid) & set(centres), (avoid, centres)
    assert centres != first
    r = mm.detect(marked, f, rec)
    assert r.detected and r.bits == m.bits
    # nothing to avoid is the plain mark, byte for byte
    plain, _ = mm.embed(v, f, m.bits, seed=m.seed, avoid_centres=[])
    assert np.array_equal(plain, m.marked)
    with pytest.raises(mm.InvalidInputError, match=r"avoid_centres\[1\] = -3"):
        mm.embed(v, f, m.bits, seed=m.seed, avoid_centres=[0, -3])
    with pytest.raises(mm.InvalidInputError, match="avoid_centres.*integer"):
        mm.embed(v, f, m.bits, seed=m.seed, avoid_centres=[0.5])


def test_target_psnr_spends_the_budget(mm, marked_model):
    """A PSNR budget 4 dB below the default mark: a stronger mark within it,
    the same as the mark made directly at the strength the record names
    (the patches' own ladder, without the global layer)."""
    m = marked_model(ROUNDTRIP_MODELS[0])
    v, f = m.mesh.vertices, m.mesh.faces
    # Seed 1: a key whose mark one strength step up (h 0.03) keeps the budget
    # (75.34 dB against 73.07); the step costs about 3.5 dB but varies with
    # the keyed pattern, and under the session's seed it costs 4.3 dB, so
    # there 0.02 is the right answer and the search shows nothing.
    seed = 1
    plain, plain_rec = mm.embed(v, f, m.bits, seed=seed, global_layer=False)
    base = mm.psnr(v, plain, f)
    marked, rec = mm.embed(v, f, m.bits, seed=seed, target_psnr=base - 4, global_layer=False)
    assert rec.psnr >= base - 4 and rec.params.h > plain_rec.params.h
    direct, _ = mm.embed(v, f, m.bits, seed=seed, h=rec.params.h, global_layer=False)
    assert np.array_equal(direct, marked)
    r = mm.detect(marked, f, rec)
    assert r.detected and r.bits == m.bits
    for bad in (0, -3, "75", True, float("nan")):
        with pytest.raises(mm.InvalidInputError, match="target_psnr"):
            mm.embed(v, f, m.bits, seed=m.seed, target_psnr=bad)
    with pytest.raises(mm.InvalidInputError, match="min_psnr"):
        mm.embed(v, f, m.bits, seed=m.seed, target_psnr=60)


def test_random_bits_are_recorded(mm, marked_model):
    m = marked_model(ROUNDTRIP_MODELS[0])
    marked, rec = mm.embed(m.mesh.vertices, m.mesh.faces, nbits=len(m.bits), seed=99)
    assert len(rec.bits) == len(m.bits) and set(rec.bits) <= {"0", "1"}
    assert rec.seed == 99
    r = mm.detect(marked, m.mesh.faces, rec)
    assert r.detected and r.bits == rec.bits


def test_face_dtypes_give_identical_results(mm, marked_model):
    m = marked_model(ROUNDTRIP_MODELS[0])
    for dt in (np.int32, np.int64, np.uint32, np.uint64, np.int16 if len(m.mesh.vertices) < 32768 else np.int32):
        f = m.mesh.faces.astype(dt)
        r = mm.detect(m.marked, f, m.record)
        assert r.detected and r.bits == m.bits, dt
    # a list of lists works too, and float32 vertices are converted
    r = mm.detect(m.marked.tolist(), m.mesh.faces.tolist(), m.record)
    assert r.detected
    rec_json = m.record.to_json()
    assert mm.detect(m.marked, m.mesh.faces, rec_json).detected  # record as JSON text


def test_fortran_order_and_views_are_accepted(mm, marked_model):
    m = marked_model(ROUNDTRIP_MODELS[0])
    vf = np.asfortranarray(m.marked)
    big = np.zeros((len(m.marked), 6))
    big[:, ::2] = m.marked
    view = big[:, ::2]  # strided view
    for v in (vf, view):
        r = mm.detect(v, m.mesh.faces, m.record)
        assert r.detected and r.bits == m.bits
    assert np.array_equal(big[:, ::2], m.marked) and not big[:, 1::2].any()


def test_record_json_roundtrip(mm, marked_model, tmp_path):
    rec = marked_model(ROUNDTRIP_MODELS[0]).record
    text = rec.to_json()
    json.loads(text)  # it is JSON
    back = mm.Record.from_json(text)
    assert back == rec and back.to_json() == text
    p = tmp_path / "r.json"
    rec.save(p)
    assert p.read_text() == text
    assert mm.Record.load(p) == rec and mm.Record.load(str(p)) == rec
    assert pickle.loads(pickle.dumps(rec)) == rec
    assert back.patches == rec.patches and back.params.to_dict() == rec.params.to_dict()


def test_trimesh_in_and_out(mm, marked_model):
    trimesh = pytest.importorskip("trimesh")
    m = marked_model(ROUNDTRIP_MODELS[0])
    tm = trimesh.Trimesh(vertices=m.mesh.vertices.copy(), faces=m.mesh.faces.astype(np.int64), process=False)
    before = tm.vertices.copy()
    marked_tm, rec = mm.embed(tm, bits=m.bits, seed=m.seed)
    assert isinstance(marked_tm, trimesh.Trimesh) and marked_tm is not tm
    assert np.array_equal(np.asarray(tm.vertices), before)
    assert np.array_equal(np.asarray(marked_tm.vertices), m.marked)  # same as the numpy path, bitwise
    assert rec.to_json() == m.record.to_json()
    report = mm.detect(marked_tm, rec)
    assert report.detected
    restored = mm.recover(marked_tm, rec)
    assert isinstance(restored, trimesh.Trimesh)
    assert mm.psnr(tm, restored) > mm.psnr(tm, marked_tm)
    a = mm.info(tm)
    assert a.capacity >= len(m.bits)


def test_info_intermediate_results(mm, marked_model):
    m = marked_model(ROUNDTRIP_MODELS[0])
    a = mm.info(m.mesh.vertices, m.mesh.faces)
    n = len(m.mesh.vertices)
    assert a.vertex_count == n and a.face_count == len(m.mesh.faces)
    assert a.curvature.shape == (n,) and np.isfinite(a.curvature).all()
    assert a.patch_labels.shape == (n,) and a.patch_labels.dtype == np.int32
    assert len(a.patches) >= a.capacity >= len(m.bits)
    assert len(a.order) == len(a.patches)
    for k, p in enumerate(a.patches):
        verts = p["vertices"]
        assert len(verts) > 0
        assert (a.patch_labels[verts] == k).all()  # labels agree with the patch lists
        assert p["representative"] in set(verts.tolist())
        assert a.order[k] == p["representative"]
        # the salient value summarises the patch's curvature
        assert a.curvature[verts].min() <= p["salient"] <= a.curvature[verts].max()
    labelled = (a.patch_labels >= 0).sum()
    assert labelled == sum(len(p["vertices"]) for p in a.patches)


def test_params_are_passed_through(mm, marked_model):
    m = marked_model(ROUNDTRIP_MODELS[0])
    base = mm.info(m.mesh.vertices, m.mesh.faces)
    coarse = mm.info(m.mesh.vertices, m.mesh.faces, growing_fraction=0.05)
    assert sum(len(p["vertices"]) for p in coarse.patches) < sum(len(p["vertices"]) for p in base.patches)
    p = mm.make_params(h=0.2, max_iterations=3)
    assert p.h == 0.2 and p.max_iterations == 3


def test_gil_released_during_embed(mm, marked_model):
    """A Python thread keeps running while another thread is inside the core."""
    m = marked_model(ROUNDTRIP_MODELS[-1])
    done = threading.Event()
    spent = {}

    def work():
        t0 = time.perf_counter()
        mm.embed(m.mesh.vertices, m.mesh.faces, bits=m.bits, seed=m.seed)
        spent["s"] = time.perf_counter() - t0
        done.set()

    th = threading.Thread(target=work)
    stamps = []
    th.start()
    while not done.is_set():
        stamps.append(time.perf_counter())
        time.sleep(0.002)
    th.join()
    gaps = np.diff(stamps)
    assert spent["s"] > 0.2, "embedding too quick to tell"
    # with the GIL held for the whole call, the loop would stall for all of it:
    # one gap spanning the call and a handful of stamps at most
    assert len(stamps) >= 20, len(stamps)
    assert gaps.max() < 0.75 * spent["s"], (gaps.max(), spent["s"])


def close_to(a, b):
    """Equal up to the writers' rounding (io.cpp at present stores float32
    values in fixed notation): within 1e-6 of the bounding-box diagonal."""
    diag = np.linalg.norm(b.max(axis=0) - b.min(axis=0))
    return a.shape == b.shape and np.abs(a - b).max() < 1e-6 * diag


def test_files_roundtrip(mm, marked_model, tmp_path):
    m = marked_model(ROUNDTRIP_MODELS[0])
    out = tmp_path / "marked.obj"
    mm.save(out, m.marked, like=m.mesh)
    back = mm.load(out)
    assert close_to(back.vertices, m.marked)
    assert np.array_equal(back.faces, m.mesh.faces)
    assert mm.detect(back, m.record).detected
    # other formats, from arrays with no source document
    for ext in (".ply", ".off", ".stl"):
        p = tmp_path / f"from-arrays{ext}"
        mm.save(p, m.marked, m.mesh.faces)
        again = mm.load(p)
        assert again.faces.shape[0] == m.mesh.faces.shape[0], ext
        if ext != ".stl":  # STL stores triangles, not shared vertices
            assert again.vertices.shape == m.marked.shape, ext
            assert close_to(again.vertices, m.marked), ext
    # Mesh.with_vertices / save keep the document
    m2 = m.mesh.with_vertices(m.marked)
    m2.save(tmp_path / "again.obj")
    assert (tmp_path / "again.obj").read_bytes() == out.read_bytes()


def test_deformation_parameter(mm, marked_model):
    # every embed records how the carriers' deformations combine
    m = marked_model(ROUNDTRIP_MODELS[0])
    assert m.record.params.deformation == "superposed"
    assert json.loads(m.record.to_json())["params"]["deformation"] == "superposed"
    assert mm.make_params(deformation="joint").deformation == "joint"
    for bad in ("sideways", 1.0, None):
        with pytest.raises(mm.InvalidInputError, match="deformation"):
            mm.make_params(deformation=bad)
