"""glTF assets through meshmark.gltf and meshmark.load/save, against the CLI."""
import json
import re
import os
import subprocess

import numpy as np
import pytest

ASSET = "classic/threedscans/tennyson_10k.glb"
BITS = "101100111000"
SEED = 4242


@pytest.fixture(scope="module")
def gl(mm):
    if not mm.gltf.available():
        pytest.fail("this build has no glTF support (libmeshmark was built without gltf.hpp)")
    return mm.gltf


@pytest.fixture(scope="module")
def asset_marked(gl, corpus, tmp_path_factory):
    d = tmp_path_factory.mktemp("gltf")
    src = os.path.join(corpus, ASSET)
    out, rec = d / "marked.glb", d / "marked.record.json"
    result = gl.embed_file(src, out, bits=BITS, seed=SEED, record=rec)
    return src, out, rec, result, d


def test_reports_have_the_shape_of_the_cli_json(gl, asset_marked):
    """Python's dicts are the core's JSON (what --json and WASM give), not a second field list."""
    src, out, rec, result, d = asset_marked
    report = gl.detect_file(out, rec)
    entries = json.loads(report.to_json())["meshes"]
    assert len(report.meshes) == len(entries) == 1
    assert {k: v for k, v in report.meshes[0].items() if k != "report"} == \
        {k: v for k, v in entries[0].items() if k != "report"}
    assert report.meshes[0]["report"].to_dict() == entries[0]["report"]
    info = gl.info_file(src)
    assert {k: v for k, v in info.items() if k != "json"} == json.loads(info["json"])
    assert info["kind"] == "meshmark-asset-info" and info["meshes"][0]["capacity"] > 0


def test_embed_detect_recover_asset(mm, gl, asset_marked):
    src, out, rec, result, d = asset_marked
    assert [m["marked"] for m in result["meshes"]] == [True]
    assert result["meshes"][0]["verify_ber"] == 0.0 and result["meshes"][0]["psnr"] >= 70
    assert rec.read_text() == result["record_json"]
    assert gl.is_asset_record(rec) and json.loads(result["record_json"])["kind"] == "meshmark-asset-record"
    report = gl.detect_file(out, rec)
    assert report.detected and report.overall.bits == BITS and report.overall.ber == 0
    assert len(report.meshes) == 1 and report.meshes[0]["report"].detected
    data = out.read_bytes()
    by_bytes = gl.detect_bytes(data, rec.read_text())
    assert by_bytes.to_json() == report.to_json()
    assert not gl.detect_file(src, rec).detected  # the unmarked original
    restored, rep = gl.recover_bytes(data, rec)
    assert rep.detected and restored[:4] == b"glTF"
    a0 = gl.read_asset(open(src, "rb").read())
    a1 = gl.read_asset(restored)
    am = gl.read_asset(out)
    v0, v1, vm = (a.mesh_vertices(0) for a in (a0, a1, am))
    assert mm.psnr(v0, v1, a0.mesh_faces(0)) > mm.psnr(v0, vm, a0.mesh_faces(0))
    with pytest.raises(mm.NotDetectedError):
        gl.recover_bytes(open(src, "rb").read(), rec)


def test_asset_matches_cli(mm, native_cli, asset_marked, tmp_path):
    src, out, rec, result, d = asset_marked
    cli_out, cli_rec = tmp_path / "cli.glb", tmp_path / "cli.json"
    r = subprocess.run([native_cli, "embed", src, cli_out, "--record", cli_rec, "--bits", BITS, "--seed", str(SEED)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert cli_out.read_bytes() == out.read_bytes()
    assert cli_rec.read_text() == rec.read_text()
    r = subprocess.run([native_cli, "detect", out, "--record", rec, "--json"], capture_output=True, text=True)
    assert r.returncode == 0 and json.loads(r.stdout) == json.loads(mm.gltf.detect_file(out, rec).to_json())


def test_load_one_mesh_of_an_asset(mm, gl, corpus, tmp_path):
    src = os.path.join(corpus, ASSET)
    m = mm.load(src)
    info = gl.info_file(src)
    assert len(m.vertices) == info["meshes"][0]["vertices"] and len(m.faces) == info["meshes"][0]["faces"]
    marked, rec = mm.embed(m.vertices, m.faces, bits=BITS, seed=SEED)
    mm.save(tmp_path / "one.glb", marked, like=m)
    back = mm.load(tmp_path / "one.glb")
    assert back.vertices.shape == marked.shape
    assert np.abs(back.vertices - marked).max() < 1e-5 * np.ptp(marked, axis=0).max()  # float32 accessors
    assert mm.detect(back, rec).detected
    with pytest.raises(mm.InvalidInputError, match="mesh must be an index"):
        mm.load(src, mesh=3)
    with pytest.raises(mm.InvalidInputError, match="glTF is written by patching"):
        mm.save(tmp_path / "x.glb", marked, m.faces)


def test_embed_file_refuses_an_existing_output_unless_told(mm, gl, corpus, tmp_path):
    """As the CLI without --force: the output and record already there are
    left as they were; overwrite=True replaces them."""
    src = os.path.join(corpus, ASSET)
    out, rec = tmp_path / "m.glb", tmp_path / "m.record.json"
    out.write_bytes(b"keep me")
    with pytest.raises(mm.Error) as e:
        gl.embed_file(src, out, bits=BITS, seed=SEED, record=rec)
    assert "m.glb" in str(e.value)
    assert out.read_bytes() == b"keep me" and not rec.exists()
    gl.embed_file(src, out, bits=BITS, seed=SEED, record=rec, overwrite=True)
    assert gl.detect_file(out, rec).detected


def test_a_trimesh_scene_and_an_asset_record_in_the_mesh_functions(mm, gl, asset_marked):
    """trimesh.load of a .glb gives a Scene: the mesh functions take it (its
    meshes placed and merged); an asset record where a mesh record belongs
    is refused with the function to use instead."""
    trimesh = pytest.importorskip("trimesh")
    src, out, rec, result, d = asset_marked
    scene = trimesh.load(str(out))
    assert type(scene).__name__ == "Scene"
    report = gl.detect_mesh(scene, rec)
    assert report.detected and report.overall.ber == 0
    entry = json.dumps(json.loads(rec.read_text())["entries"][0]["record"])
    assert mm.detect(scene, entry).detected
    assert mm.info(scene).capacity >= 12
    with pytest.raises(mm.RecordError) as e:
        mm.detect(scene, rec)
    assert "meshmark.gltf.detect_mesh" in str(e.value)


def test_asset_and_mesh_reports_share_their_top_fields(gl, asset_marked, native_cli):
    """report.ber / p_value / bits read the same on an asset report as on a
    mesh report, in Python and in the CLI's JSON."""
    src, out, rec, result, d = asset_marked
    report = gl.detect_file(out, rec)
    assert (report.ber, report.p_value, report.bits) == (report.overall.ber, report.overall.p_value, report.overall.bits)
    cli = json.loads(subprocess.run([native_cli, "detect", str(out), "--record", str(rec), "--json"],
                                    capture_output=True, text=True).stdout)
    for key in ("detected", "bits", "expected_bits", "ber", "p_value"):
        assert cli[key] == cli["overall"][key], key
    assert cli["p_value"] == pytest.approx(report.p_value)


def test_the_graded_verdict_in_asset_and_mesh_reports(mm, gl, asset_marked, native_cli):
    """detected at p <= alpha, probable at p <= 10 alpha (with its p-value),
    else not found; `detected` keeps meaning p <= alpha."""
    src, out, rec, result, d = asset_marked
    hit = gl.detect_file(out, rec)
    assert hit.verdict == "detected" and hit.overall.verdict == "detected"
    p = hit.p_value
    edge = gl.detect_file(out, rec, alpha=p / 2)  # the same reading just above the threshold
    assert not edge.detected and edge.verdict == "probable"
    assert json.loads(edge.to_json())["verdict"] == "probable"
    assert gl.detect_file(out, rec, alpha=p / 20).verdict == "not found"
    entry = json.loads(rec.read_text())["entries"][0]["record"]
    marked = gl.read_asset(out)
    r = mm.detect(marked.mesh_vertices(0), marked.mesh_faces(0), json.dumps(entry), alpha=mesh_p_value(mm, marked, entry) / 2)
    assert not r.detected and r.verdict == "probable"
    cli = subprocess.run([native_cli, "detect", str(out), "--record", str(rec), "--alpha", repr(p / 2)],
                         capture_output=True, text=True, timeout=300)
    assert cli.returncode == 1, cli.stdout + cli.stderr  # probable is not detected
    assert "watermark PROBABLE" in cli.stdout and "at most" in cli.stdout, cli.stdout
    js = subprocess.run([native_cli, "detect", str(out), "--record", str(rec), "--alpha", repr(p / 2), "--json"],
                        capture_output=True, text=True, timeout=300)
    assert json.loads(js.stdout)["verdict"] == "probable"


def mesh_p_value(mm, asset, entry):
    """The mesh report's p-value of the asset's mesh 0 at the default alpha."""
    r = mm.detect(asset.mesh_vertices(0), asset.mesh_faces(0), json.dumps(entry))
    assert r.detected and r.verdict == "detected"
    return r.p_value


@pytest.mark.parametrize("name", ["game/kenney_cakeBirthday.glb", "skinned/RiggedFigure.glb"])
def test_a_coarse_asset_is_refused_with_the_bits_it_holds(mm, gl, corpus, native_cli, tmp_path, name):
    """Low-poly assets the patches cannot mark at the 70 dB floor: the refusal
    says how many bits the asset holds there (the sizes tried) and what to do,
    in Python and in the CLI, and nothing is written."""
    src = os.path.join(corpus, name)
    out, rec = tmp_path / "m.glb", tmp_path / "m.json"
    with pytest.raises(mm.CapacityError) as e:
        gl.embed_file(src, out, seed=7, record=rec)
    msg = str(e.value)
    held = re.search(r"the asset holds (no payload|(\d+) bits) at 70\.0 dB", msg)
    assert held, msg
    assert "--min-psnr" in msg and "tried" in msg, msg
    assert not out.exists() and not rec.exists()
    cli = subprocess.run([native_cli, "embed", src, str(out), "--record", str(rec), "--seed", "7"],
                         capture_output=True, text=True, timeout=300)
    assert cli.returncode == 4 and held.group(0) in cli.stderr, cli.stderr
    if held.group(2):  # it holds fewer bits: asking for them marks, and reads back
        n = held.group(2)
        r = gl.embed_file(src, out, seed=7, record=rec, nbits=int(n))
        assert gl.detect_file(out, rec).detected, r["summary_json"]
