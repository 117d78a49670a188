"""The pipeline gauntlet: a marked corpus asset through the tools web and game
pipelines run (glTF-Transform's CLI and gltfpack from npm, trimesh), then
detected, natively (the CLI) and in Python.

The tools are the real ones, pinned in tests/pipeline/package-lock.json and
installed by tests/pipeline/setup.sh. The asset is tennyson_10k, a development
model (tools/meshmark_eval/splits.py), marked once with a fixed seed.
"""
import json
import os
import subprocess

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
PIPELINE = os.path.abspath(os.path.join(HERE, "..", "pipeline"))
ASSET = "classic/threedscans/tennyson_10k.glb"
SEED = 20261222

# name -> (tool, arguments): {i} is the marked input, {o} the output.
TRANSFORMS = {
    "gltf-transform optimize": ("gltf-transform", ["optimize", "{i}", "{o}"]),
    "gltf-transform meshopt": ("gltf-transform", ["meshopt", "{i}", "{o}"]),
    "gltf-transform draco": ("gltf-transform", ["draco", "{i}", "{o}"]),
    "gltf-transform quantize": ("gltf-transform", ["quantize", "{i}", "{o}"]),
    "gltf-transform weld": ("gltf-transform", ["weld", "{i}", "{o}"]),
    "gltf-transform simplify 0.75": ("gltf-transform", ["simplify", "--ratio", "0.75", "{i}", "{o}"]),
    "gltfpack": ("gltfpack", ["-i", "{i}", "-o", "{o}"]),
    "gltfpack -cc": ("gltfpack", ["-i", "{i}", "-o", "{o}", "-cc"]),
    "gltfpack -si 0.8": ("gltfpack", ["-i", "{i}", "-o", "{o}", "-si", "0.8"]),
}
# The outputs these tools write with EXT_meshopt_compression (by default).
MESHOPT = {"gltf-transform optimize", "gltf-transform meshopt", "gltfpack -cc"}


def run(cmd, **kw):
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300, **kw)
    assert p.returncode == 0, f"{' '.join(cmd)} exited {p.returncode}:\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}"
    return p


@pytest.fixture(scope="module")
def tools():
    run(["bash", os.path.join(PIPELINE, "setup.sh")])
    return os.path.join(PIPELINE, "node_modules", ".bin")


@pytest.fixture(scope="module")
def marked(mm, corpus, tmp_path_factory):
    d = tmp_path_factory.mktemp("gauntlet")
    out, rec = d / "marked.glb", d / "marked.record.json"
    r = mm.gltf.embed_file(os.path.join(corpus, ASSET), out, seed=SEED, record=rec)
    assert r["meshes"][0]["marked"], r["meshes"][0]["reason"]
    return d, out, rec


def required_extensions(path):
    with open(path, "rb") as f:
        data = f.read()
    n = int.from_bytes(data[12:16], "little")
    return json.loads(data[20 : 20 + n]).get("extensionsRequired", [])


def assert_detected(report, what):
    assert report.detected, f"{what}: not detected (BER {report.overall.ber}, p {report.overall.p_value})"
    assert report.overall.ber == 0.0, f"{what}: BER {report.overall.ber}"


@pytest.mark.parametrize("name", list(TRANSFORMS))
def test_tool_output_is_detected(mm, tools, marked, native_cli, name):
    d, src, rec = marked
    tool, args = TRANSFORMS[name]
    out = d / (name.replace(" ", "_").replace(".", "") + ".glb")
    run([os.path.join(tools, tool)] + [a.format(i=src, o=out) for a in args])
    assert ("EXT_meshopt_compression" in required_extensions(out)) == (name in MESHOPT), required_extensions(out)
    assert_detected(mm.gltf.detect_file(out, rec), f"{name} (Python)")
    cli = subprocess.run([native_cli, "detect", str(out), "--record", str(rec), "--json"], capture_output=True, text=True)
    assert cli.returncode == 0, f"{name} (CLI): exit {cli.returncode}: {cli.stderr or cli.stdout[-500:]}"
    assert json.loads(cli.stdout)["detected"] is True


def test_marked_meshopt_asset_reads_in_an_independent_decoder(mm, tools, marked):
    """A meshopt asset marked by meshmark: glTF-Transform (meshoptimizer's
    JavaScript decoder) reads it back, and the copy it writes is detected."""
    d, src, rec = marked
    packed, remarked, rec2, copy = d / "packed.glb", d / "packed-marked.glb", d / "packed.record.json", d / "copy.glb"
    run([os.path.join(tools, "gltfpack"), "-i", str(src), "-o", str(packed), "-cc"])
    r = mm.gltf.embed_file(packed, remarked, seed=SEED + 1, record=rec2)
    assert r["meshes"][0]["marked"], r["meshes"][0]["reason"]
    assert "EXT_meshopt_compression" in required_extensions(remarked)
    assert os.path.getsize(remarked) < 1.1 * os.path.getsize(packed)
    run([os.path.join(tools, "gltf-transform"), "copy", str(remarked), str(copy)])
    assert "EXT_meshopt_compression" not in required_extensions(copy)
    assert_detected(mm.gltf.detect_file(copy, rec2), "gltf-transform copy of a marked meshopt asset")


def test_trimesh_glb_round_trip(mm, marked):
    trimesh = pytest.importorskip("trimesh")
    d, src, rec = marked
    out = d / "trimesh.glb"
    trimesh.load(str(src)).export(str(out))
    assert_detected(mm.gltf.detect_file(out, rec), "trimesh .glb export")


def test_trimesh_obj_round_trip(mm, marked, native_cli):
    """An OBJ export of the one-mesh asset: the CLI reads it with the asset
    record, and Python with the record of the asset's mesh (its entry)."""
    trimesh = pytest.importorskip("trimesh")
    d, src, rec = marked
    out = d / "trimesh.obj"
    trimesh.load(str(src), force="mesh").export(str(out))
    cli = subprocess.run([native_cli, "detect", str(out), "--record", str(rec), "--json"], capture_output=True, text=True)
    assert cli.returncode == 0, f"OBJ export (CLI, asset record): exit {cli.returncode}: {cli.stderr or cli.stdout[-500:]}"
    report = json.loads(cli.stdout)
    assert report["detected"] is True and report["overall"]["ber"] == 0.0, report["overall"]
    entry = json.loads(rec.read_text())["entries"][0]["record"]
    suspect = mm.load(str(out))
    r = mm.detect(suspect.vertices, suspect.faces, json.dumps(entry))
    assert r.detected and r.ber == 0.0, f"OBJ export (Python, mesh record): BER {r.ber}, p {r.p_value}"


# A game asset of many small meshes (19 meshes, skinned; none holds 12 bits
# alone), marked as one surface (docs/gltf.md, "One payload per asset").
MULTI_ASSET = "game/RobotExpressive.glb"
MULTI_TRANSFORMS = dict(TRANSFORMS, **{"gltf-transform join": ("gltf-transform", ["join", "{i}", "{o}"])})


@pytest.fixture(scope="module")
def marked_multi(mm, corpus, tmp_path_factory):
    d = tmp_path_factory.mktemp("gauntlet-multi")
    out, rec = d / "marked.glb", d / "marked.record.json"
    r = mm.gltf.embed_file(os.path.join(corpus, MULTI_ASSET), out, seed=SEED, record=rec)
    assert r["whole_asset"] and r["psnr"] >= 70.0, r["summary_json"]
    entries = json.loads(rec.read_text())["entries"]
    assert len(entries) == 1 and entries[0]["whole_asset"] and len(entries[0]["meshes"]) == 19
    return d, out, rec


@pytest.mark.parametrize("name", list(MULTI_TRANSFORMS))
def test_multi_mesh_asset_through_the_tools(mm, tools, marked_multi, native_cli, name):
    d, src, rec = marked_multi
    tool, args = MULTI_TRANSFORMS[name]
    out = d / (name.replace(" ", "_").replace(".", "") + ".glb")
    run([os.path.join(tools, tool)] + [a.format(i=src, o=out) for a in args])
    assert_detected(mm.gltf.detect_file(out, rec), f"{name} (Python)")
    cli = subprocess.run([native_cli, "detect", str(out), "--record", str(rec), "--json"], capture_output=True, text=True)
    assert cli.returncode == 0, f"{name} (CLI): exit {cli.returncode}: {cli.stderr or cli.stdout[-500:]}"
    assert json.loads(cli.stdout)["meshes"][0]["whole_asset"] is True


def test_multi_mesh_asset_as_one_obj(mm, marked_multi, native_cli):
    """trimesh's OBJ export of the whole scene (its meshes placed and merged)."""
    trimesh = pytest.importorskip("trimesh")
    d, src, rec = marked_multi
    out = d / "scene.obj"
    trimesh.load(str(src)).to_geometry().export(str(out))
    cli = subprocess.run([native_cli, "detect", str(out), "--record", str(rec), "--json"], capture_output=True, text=True)
    assert cli.returncode == 0, f"OBJ export of the scene: exit {cli.returncode}: {cli.stderr or cli.stdout[-500:]}"
    assert json.loads(cli.stdout)["overall"]["ber"] == 0.0


# A mesh of five primitives (the Stag's body) marked on its own: trimesh's
# .glb export writes each primitive as a mesh of its own.
SPLIT_ASSET = "game/quaternius_Stag.gltf"


def test_trimesh_glb_that_splits_a_mesh_into_its_primitives(mm, corpus, native_cli, tmp_path):
    """The record's mesh 0 is read on the run of the export's meshes whose
    summed counts are its own (one test, chosen before any bit is read)."""
    import trimesh

    out, rec = tmp_path / "stag.glb", tmp_path / "stag.record.json"
    r = mm.gltf.embed_file(os.path.join(corpus, SPLIT_ASSET), out, seed=SEED, record=rec)
    assert not r["whole_asset"] and r["meshes"][0]["marked"], r["summary_json"]
    split = tmp_path / "stag-trimesh.glb"
    trimesh.load(str(out)).export(str(split))
    n = int.from_bytes(split.read_bytes()[12:16], "little")
    meshes = json.loads(split.read_bytes()[20 : 20 + n])["meshes"]
    assert len(meshes) == 6 and all(len(m["primitives"]) == 1 for m in meshes), [m.get("name") for m in meshes]
    report = mm.gltf.detect_file(split, rec)
    e0 = next(m for m in report.meshes if m["record_mesh"] == 0)
    assert e0["meshes_read"] == 5 and e0["matched_mesh"] == 0 and e0["tests"] == 1, e0["chosen_by"]
    assert e0["report"].ber == 0.0, e0["report"].bits
    assert_detected(report, "trimesh .glb export of the Stag")
    cli = subprocess.run([native_cli, "detect", str(split), "--record", str(rec), "--json"], capture_output=True, text=True)
    assert cli.returncode == 0, cli.stdout[-500:] + cli.stderr
    assert json.loads(cli.stdout)["meshes"][0]["meshes_read"] == 5
