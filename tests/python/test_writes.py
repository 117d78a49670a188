"""The Python package writes through the core's output writer: the marked
asset and its record together, never over the input's own files, never
through a planted symbolic link, nothing left when a write fails. The hostile
cases come from $MESHMARK_HOSTILE or ../shared/hostile (read, never copied
into the repository)."""
import json
import os
import shutil
import subprocess
import sys

import pytest

from conftest import ROOT


@pytest.fixture(scope="session")
def hostile():
    for d in (os.environ.get("MESHMARK_HOSTILE"), os.path.join(ROOT, "..", "shared", "hostile")):
        if d and os.path.isdir(d):
            return os.path.abspath(d)
    pytest.skip("the hostile cases are not here (set MESHMARK_HOSTILE)")


@pytest.fixture()
def scene(hostile, tmp_path):
    """A .gltf with one external buffer (scene.gltf + spot.bin): the hostile
    case's asset without its buffer that leads out of the folder."""
    src = os.path.join(hostile, "gltf_uri_outside_dir", "a")
    d = tmp_path / "in"
    d.mkdir()
    shutil.copy(os.path.join(src, "spot.bin"), d / "spot.bin")
    os.chmod(d / "spot.bin", 0o644)
    doc = json.load(open(os.path.join(src, "spot.gltf")))
    doc["buffers"] = doc["buffers"][:1]
    doc["bufferViews"] = [v for v in doc["bufferViews"] if v["buffer"] == 0]
    (d / "scene.gltf").write_text(json.dumps(doc))
    return d


def snapshot(folder):
    return {p: open(os.path.join(folder, p), "rb").read() for p in sorted(os.listdir(folder))}


def test_gltf_output_and_record_together(mm, scene, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    r = mm.gltf.embed_file(scene / "scene.gltf", out / "m.gltf", seed=3, record=out / "m.json")
    assert sorted(os.listdir(out)) == ["m.bin", "m.gltf", "m.json"]
    assert json.loads((out / "m.json").read_text()) == json.loads(r["record_json"])
    assert mm.gltf.detect_file(out / "m.gltf", out / "m.json").detected


def test_gltf_record_failure_leaves_nothing(mm, scene, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(mm.FileError):
        mm.gltf.embed_file(scene / "scene.gltf", out / "m.gltf", seed=3, record=out / "no" / "m.json")
    assert os.listdir(out) == []


def test_gltf_output_never_replaces_the_inputs_buffer(mm, scene):
    before = snapshot(scene)
    # the output's side file would be spot.bin, the input's own buffer
    with pytest.raises(mm.InvalidInputError, match="input file"):
        mm.gltf.embed_file(scene / "scene.gltf", scene / "spot.gltf", seed=3, record=scene / "r.json")
    assert snapshot(scene) == before


def test_uri_outside_the_folder_is_refused(mm, hostile, tmp_path):
    with pytest.raises(mm.InvalidInputError, match="climbs out"):
        mm.gltf.embed_file(os.path.join(hostile, "gltf_uri_outside_dir", "a", "spot.gltf"), tmp_path / "o.glb")
    assert os.listdir(tmp_path) == []


def test_save_replaces_a_planted_symlink(mm, hostile, tmp_path):
    mesh = mm.load(os.path.join(hostile, "stl_spot_b.stl"))
    victim = tmp_path / "victim"
    victim.write_text("victim")
    os.symlink(victim, tmp_path / "o.obj")
    mesh.save(tmp_path / "o.obj")
    assert victim.read_text() == "victim"
    assert not os.path.islink(tmp_path / "o.obj")
    assert sorted(os.listdir(tmp_path)) == ["o.obj", "victim"]


def test_stl_marked_to_stl_and_obj(mm, hostile, tmp_path):
    mesh = mm.load(os.path.join(hostile, "stl_spot_b.stl"))
    marked, record = mm.embed(mesh.vertices, mesh.faces, seed=3)
    for ext in ("stl", "obj"):
        mm.save(tmp_path / f"m.{ext}", marked, like=mesh)
        back = mm.load(tmp_path / f"m.{ext}")
        assert mm.detect(back.vertices, back.faces, record).detected


@pytest.mark.parametrize("ext", ["obj", "ply", "off", "stl", "glb", "gltf"])
def test_size_limited_write_fails_and_leaves_nothing(mm, hostile, scene, tmp_path, ext):
    """A child process with a 64 KiB file size limit (SIGXFSZ ignored) saves
    a mesh larger than that: FileError, and the folder stays empty."""
    out = tmp_path / "out"
    out.mkdir()
    src = scene / "scene.gltf" if ext in ("glb", "gltf") else os.path.join(hostile, "stl_spot_b.stl")
    child = (
        "import resource, signal, sys, meshmark\n"
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (65536, 65536))\n"
        "m = meshmark.load(sys.argv[1])\n"
        "try:\n"
        "    m.save(sys.argv[2])\n"
        "except meshmark.FileError as e:\n"
        "    print('FileError', e)\n"
        "    sys.exit(3)\n"
    )
    p = subprocess.run([sys.executable, "-c", child, str(src), str(out / f"o.{ext}")], capture_output=True, text=True)
    assert p.returncode == 3, p.stdout + p.stderr
    assert "File too large" in p.stdout
    assert os.listdir(out) == []
