"""Bad input gets a meshmark.Error subclass with a message naming what is wrong."""
import json
import os

import numpy as np
import pytest

from conftest import ROUNDTRIP_MODELS


@pytest.fixture(scope="module")
def tet():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float64)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], dtype=np.int64)
    return v, f


def test_hierarchy(mm):
    for cls in (mm.InvalidInputError, mm.CapacityError, mm.RecordError, mm.NotDetectedError, mm.FileError):
        assert issubclass(cls, mm.Error)
    assert issubclass(mm.InvalidInputError, ValueError)
    assert issubclass(mm.FileError, OSError)


@pytest.mark.parametrize(
    "vertices, message",
    [
        (np.zeros((4, 2)), r"vertices must have shape \(n, 3\), got \(4, 2\)"),
        (np.zeros(12), r"vertices must have shape \(n, 3\), got \(12,\)"),
        (np.zeros((4, 3, 1)), r"shape \(n, 3\), got \(4, 3, 1\)"),
        (np.zeros((0, 3)), r"vertices is empty"),
        (np.array([["a", "b", "c"]] * 4), r"vertices must hold real numbers .* got dtype <U1"),
        (np.zeros((4, 3), dtype=complex), r"got dtype complex128"),
        (np.zeros((4, 3), dtype=bool), r"got dtype bool"),
        ([[0, 0, 0], [1, 0]], r"vertices is not an array of numbers|shape \(n, 3\)"),
    ],
)
def test_bad_vertices(mm, tet, vertices, message):
    with pytest.raises(mm.InvalidInputError, match=message):
        mm.embed(vertices, tet[1])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_vertex_named(mm, tet, bad):
    v = tet[0].copy()
    v[2, 1] = bad
    with pytest.raises(mm.InvalidInputError, match=r"vertex 2 has a non-finite coordinate"):
        mm.detect(v, tet[1], "{}")
    with pytest.raises(mm.InvalidInputError, match=r"vertex 2"):
        mm.info(v, tet[1])


@pytest.mark.parametrize(
    "faces, message",
    [
        (np.array([[0, 1, 4]]), r"face 0 has vertex index 4, outside 0..3"),
        (np.array([[0, 1, 2], [0, -1, 2]]), r"face 1 has vertex index -1, outside 0..3"),
        (np.array([[0, 1, 2]], dtype=np.float64), r"faces must have an integer dtype, got dtype float64"),
        (np.array([[0, 1, 2, 3]]), r"faces must have shape \(f, 3\) \(triangles\), got \(1, 4\)"),
        (np.zeros((0, 3), dtype=int), r"faces is empty"),
        (np.array([[0, 1, 2]], dtype=np.uint64) + np.uint64(2**40), r"outside 0..3"),
    ],
)
def test_bad_faces(mm, tet, faces, message):
    with pytest.raises(mm.InvalidInputError, match=message):
        mm.info(tet[0], faces)


def test_missing_faces(mm, tet):
    with pytest.raises(mm.InvalidInputError, match="faces is missing"):
        mm.info(tet[0])


def test_inputs_not_modified_on_error(mm, tet):
    v, f = tet[0].copy(), tet[1].copy()
    v[0, 0] = np.nan
    v_before, f_before = v.copy(), f.copy()
    with pytest.raises(mm.InvalidInputError):
        mm.embed(v, f)
    assert np.array_equal(v, v_before, equal_nan=True) and np.array_equal(f, f_before)


def test_too_small_mesh_is_a_capacity_or_input_error(mm, tet):
    with pytest.raises((mm.CapacityError, mm.InvalidInputError)) as e:
        mm.embed(tet[0], tet[1], bits="101100111000", seed=1)
    assert str(e.value)  # carries the core's message
    assert e.value.status in ("capacity", "invalid_mesh", "invalid_argument")


def test_bad_bits_and_params(mm, tet):
    with pytest.raises(mm.InvalidInputError, match=r"character 2 is '2'"):
        mm.embed(tet[0], tet[1], bits="012")
    with pytest.raises(mm.InvalidInputError, match=r"bits\[1\] must be 0 or 1"):
        mm.embed(tet[0], tet[1], bits=[1, 5])
    with pytest.raises(mm.InvalidInputError, match="bits has 3 bits but nbits is 4"):
        mm.embed(tet[0], tet[1], bits="101", nbits=4)
    with pytest.raises(mm.InvalidInputError, match="unknown parameter 'sigm'"):
        mm.embed(tet[0], tet[1], sigm=0.1)
    with pytest.raises(mm.InvalidInputError, match="parameter h must be a number"):
        mm.info(tet[0], tet[1], h="big")
    with pytest.raises(mm.InvalidInputError, match="seed must be"):
        mm.embed(tet[0], tet[1], seed=-3)


def test_core_rejects_bad_parameter_values(mm, marked_model):
    m = marked_model(ROUNDTRIP_MODELS[0])
    with pytest.raises(mm.InvalidInputError) as e:
        mm.embed(m.mesh.vertices, m.mesh.faces, bits="1011", sigma=-1.0)
    assert "sigma" in str(e.value)


def test_bad_records(mm, marked_model, tmp_path):
    m = marked_model(ROUNDTRIP_MODELS[0])
    v, f = m.marked, m.mesh.faces
    with pytest.raises(mm.RecordError):
        mm.detect(v, f, "{not json")
    with pytest.raises(mm.RecordError):
        mm.Record.from_json('{"format_version": 1}')
    # one salient value changed: the checksum catches it
    d = json.loads(m.record.to_json())
    text = m.record.to_json()
    tampered = text.replace(f'"{m.record.seed}"', f'"{m.record.seed + 1}"', 1)
    if tampered == text:
        tampered = text.replace(str(m.record.seed), str(m.record.seed + 1), 1)
    assert tampered != text
    with pytest.raises(mm.RecordError):
        mm.Record.from_json(tampered)
    # a truncated record file
    p = tmp_path / "cut.json"
    p.write_text(text[: len(text) // 2])
    with pytest.raises(mm.RecordError):
        mm.Record.load(p)
    with pytest.raises(mm.FileError):
        mm.Record.load(tmp_path / "missing.json")
    with pytest.raises(mm.InvalidInputError, match="record must be"):
        mm.detect(v, f, 42)
    assert isinstance(d, dict)


def test_recover_without_mark(mm, marked_model):
    m = marked_model(ROUNDTRIP_MODELS[0])
    with pytest.raises(mm.NotDetectedError) as e:
        mm.recover(m.mesh.vertices, m.mesh.faces, m.record)
    assert e.value.status == "not_detected" and str(e.value)


def test_files(mm, tmp_path, marked_model, corpus):
    with pytest.raises(mm.FileError, match="nowhere.obj"):
        mm.load(tmp_path / "nowhere.obj")
    with pytest.raises(mm.InvalidInputError, match="unsupported format .xyz"):
        mm.load(tmp_path / "a.xyz")
    empty = tmp_path / "empty.obj"
    empty.write_text("")
    with pytest.raises(mm.InvalidInputError) as e:
        mm.load(empty)
    assert "empty.obj" in str(e.value)
    src = open(os.path.join(corpus, ROUNDTRIP_MODELS[0]), "rb").read()
    cut = tmp_path / "cut.obj"
    cut.write_bytes(src[: len(src) // 3])  # vertices only, cut mid-line
    with pytest.raises(mm.InvalidInputError, match="cut.obj"):
        mm.load(cut)
    # a failed save leaves no file behind
    m = marked_model(ROUNDTRIP_MODELS[0])
    target = tmp_path / "out.obj"
    with pytest.raises(mm.InvalidInputError):
        mm.save(target, m.marked[:-1], like=m.mesh)
    assert not target.exists()
    with pytest.raises(mm.FileError):
        mm.save(tmp_path / "no" / "such" / "dir" / "x.obj", m.marked, like=m.mesh)
    assert not any(p.name.startswith("x.obj") for p in tmp_path.rglob("*"))


def test_input_limits_refuse_and_reset(mm, tmp_path):
    # a pentagon: refused under a 4-corner polygon limit, read again with the defaults
    path = tmp_path / "pentagon.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1.5 1 0\nv 0.5 1.6 0\nv -0.5 1 0\nf 1 2 3 4 5\n")
    mm.set_limits(max_polygon_vertices=4)
    try:
        with pytest.raises(mm.InvalidInputError, match="max_polygon_vertices"):
            mm.load(str(path))
    finally:
        mm.set_limits()
    assert len(mm.load(str(path)).faces) == 3
