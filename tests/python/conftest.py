"""Shared fixtures of the Python package's tests (meshmark over its extension).

Corpus models come from $MESHMARK_CORPUS or ../shared/corpus (never copied into
the repository). The native command-line program is $MESHMARK_CLI, else
build/bin/meshmark; the console script is the `meshmark` next to this Python.
"""
import os
import shutil
import sys

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tools"))  # the evaluation, a tool of the repository


def corpus_dir():
    for d in (os.environ.get("MESHMARK_CORPUS"), os.path.join(ROOT, "..", "shared", "corpus")):
        if d and os.path.isdir(d):
            return os.path.abspath(d)
    return None


@pytest.fixture(scope="session")
def corpus():
    d = corpus_dir()
    if d is None:
        pytest.skip("the corpus is not here (set MESHMARK_CORPUS or lay ../shared/corpus beside the repository)")
    return d


@pytest.fixture(scope="session")
def mm():
    try:
        import meshmark
    except ImportError as e:  # pragma: no cover - the runner installs the package first
        pytest.fail(f"meshmark is not installed in this Python ({sys.executable}): {e}")
    return meshmark


@pytest.fixture(scope="session")
def native_cli():
    p = os.environ.get("MESHMARK_CLI") or os.path.join(ROOT, "build", "bin", "meshmark")
    if not (os.path.isfile(p) and os.access(p, os.X_OK)):
        pytest.skip(f"the native meshmark program is not built ({p})")
    return p


@pytest.fixture(scope="session")
def script(mm):
    """The installed `meshmark` console script."""
    p = os.path.join(os.path.dirname(sys.executable), "meshmark")
    if not os.path.isfile(p):
        p = shutil.which("meshmark")
    assert p, "the meshmark console script is not installed"
    return p


@pytest.fixture(scope="session")
def console_script(mm, script):
    """The console script, which must run the C++ command-line program."""
    if not mm._core.HAVE_CLI:
        pytest.fail("this build of the package has no command-line program (meshmark_cli_lib was not linked)")
    return script


# Models the round-trip tests mark, with the payload each carries (the core
# reports a capacity per model; these are within it).
PAYLOADS = {
    "classic/alecjacobson/spot.obj": "101100111000",
    "classic/libigl/fertility.off": "101100111000",
    "classic/correspondence/dragon.obj": "011010001101",
}
ROUNDTRIP_MODELS = list(PAYLOADS)
# A model that is never marked here (for foreign-record checks).
OTHER_MODEL = "classic/correspondence/horse.obj"


class Marked:
    """One model marked once per session (embedding costs about a second)."""

    def __init__(self, mm, path, bits, seed):
        self.path = path
        self.mesh = mm.load(path)
        self.vertices_before = self.mesh.vertices.copy()
        self.faces_before = self.mesh.faces.copy()
        self.bits, self.seed = bits, seed
        self.marked, self.record = mm.embed(self.mesh.vertices, self.mesh.faces, bits=bits, seed=seed)


_cache = {}


@pytest.fixture(scope="session")
def marked_model(mm, corpus):
    """marked_model(rel, bits=..., seed=...) -> Marked, cached for the session."""

    def get(rel, bits=None, seed=20261214):
        bits = bits or PAYLOADS[rel]
        key = (rel, bits, seed)
        if key not in _cache:
            _cache[key] = Marked(mm, os.path.join(corpus, rel), bits, seed)
        return _cache[key]

    return get


def pytest_report_header(config):
    try:
        import meshmark

        info = f"meshmark {meshmark.__version__} from {os.path.dirname(meshmark.__file__)}; cli={meshmark._core.HAVE_CLI} gltf={meshmark._core.HAVE_GLTF}"
    except ImportError as e:
        info = f"meshmark not importable: {e}"
    return [info, f"corpus: {corpus_dir()}"]
