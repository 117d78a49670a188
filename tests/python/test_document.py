"""The core's document layer from Python: a file's bytes read in memory give
the document the file gives, and arrays are written without a temporary file."""
import os
import tempfile

import numpy as np
import pytest

from meshmark import _core

OCTA_V = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64)
OCTA_F = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]],
                  dtype=np.uint32)


def test_bytes_read_as_their_file(mm, tmp_path):
    path = tmp_path / "octa.off"
    mm.save(path, OCTA_V, OCTA_F)
    from_file = _core.Document.read(str(path))
    from_bytes = _core.Document.read_memory(path.read_bytes())  # format sniffed
    assert from_bytes.format == "off" and from_bytes.source_path == ""
    assert np.array_equal(from_bytes.vertices, from_file.vertices)
    assert np.array_equal(from_bytes.faces, from_file.faces)
    assert from_bytes.encode("x.ply", OCTA_V * 2) == from_file.encode("x.ply", OCTA_V * 2)


def test_nan_vertex_refused_from_bytes(mm):
    text = b"v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n"
    with pytest.raises(mm.InvalidInputError, match="non-finite"):
        _core.Document.read_memory(text, "obj", "nan.obj")


def test_arrays_are_written_without_a_temporary_file(mm, tmp_path, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a temporary file was made")

    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    monkeypatch.setattr(tempfile, "NamedTemporaryFile", refuse)
    before = set(os.listdir(tempfile.gettempdir()))
    for ext in (".obj", ".ply", ".off", ".stl"):
        out = tmp_path / f"octa{ext}"
        mm.save(out, OCTA_V, OCTA_F)
        back = mm.load(out)
        assert back.faces.shape == OCTA_F.shape, ext
    assert set(os.listdir(tempfile.gettempdir())) - before == set()
    # the OBJ is the arrays at full precision, the core's comment line first
    text = (tmp_path / "octa.obj").read_text()
    assert text.splitlines()[0] == "# meshmark: connectivity for a writer"
    assert "v 1 0 0" in text.splitlines()
