"""meshmark embed-dir / meshmark.embed_dir: parallel, resumable, one bad file never stops it."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from conftest import PAYLOADS, ROUNDTRIP_MODELS

MODEL = ROUNDTRIP_MODELS[0]
BITS = PAYLOADS[MODEL]

BROKEN_OBJ = "v 0 0 0\nv 1 0 0\nf 1 2 9\nthis is not an obj file\n"
TET_OFF = "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n"


def manifest_lines(path):
    with open(path) as fh:
        return [json.loads(line) for line in fh if line.strip()]


def tree(corpus, root, copies):
    """copies: {relative destination: corpus model or literal text}."""
    for rel, what in copies.items():
        dst = root / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        if what.startswith("corpus:"):
            shutil.copyfile(os.path.join(corpus, what[7:]), dst)
        else:
            dst.write_text(what)
    return root


def mtimes(folder):
    return {p.relative_to(folder).as_posix(): p.stat().st_mtime_ns for p in folder.rglob("*") if p.is_file()}


@pytest.fixture
def mixed_tree(corpus, tmp_path):
    src = tree(
        corpus,
        tmp_path / "src",
        {
            "a.obj": "corpus:" + MODEL,
            "nested/deeper/b.obj": "corpus:" + MODEL,
            "nested/c.obj": "corpus:" + MODEL,
            "bad/broken.obj": BROKEN_OBJ,
            "bad/tiny.off": TET_OFF,
            "notes.txt": "not a model",
        },
    )
    return src


def test_embed_dir_marks_reports_and_resumes(mm, mixed_tree, tmp_path):
    dst = tmp_path / "out"
    r = mm.embed_dir(mixed_tree, dst, jobs=2, bits=BITS, seed=11, progress=False)
    assert (r.marked, r.skipped, r.failed) == (3, 0, 2)
    lines = manifest_lines(dst / "manifest.jsonl")
    assert [e["path"] for e in lines] == sorted(
        ["a.obj", "nested/deeper/b.obj", "nested/c.obj", "bad/broken.obj", "bad/tiny.off"]
    )
    by = {e["path"]: e for e in lines}
    for p in ("a.obj", "nested/deeper/b.obj", "nested/c.obj"):
        e = by[p]
        assert e["status"] == "marked" and e["bits"] == BITS and e["psnr"] >= 70 and e["seconds"] > 0
        out = mm.load(dst / p)
        rec = mm.Record.load(dst / (p + ".record.json"))
        assert rec.bits == BITS and rec.seed == e["seed"]
        assert mm.detect(out, rec).detected
    # the same bytes as marking the model alone with the same bits and seed
    one = mm.load(mixed_tree / "a.obj")
    marked, rec = mm.embed(one, bits=BITS, seed=11)
    mm.save(tmp_path / "alone.obj", marked, like=one)
    assert (tmp_path / "alone.obj").read_bytes() == (dst / "a.obj").read_bytes()
    assert rec.to_json() == (dst / "a.obj.record.json").read_text()
    for p in ("bad/broken.obj", "bad/tiny.off"):
        assert by[p]["status"] == "failed" and by[p]["reason"]
        assert not (dst / p).exists() and not (dst / (p + ".record.json")).exists()
    assert "tiny.off" in by["bad/tiny.off"]["path"]
    assert not any(n.endswith(".tmp") for n in os.listdir(dst))

    # a rerun redoes nothing that was done, and retries what failed
    before = mtimes(dst)
    r2 = mm.embed_dir(mixed_tree, dst, jobs=2, bits=BITS, seed=11, progress=False)
    assert (r2.marked, r2.skipped, r2.failed) == (0, 3, 2)
    after = mtimes(dst)
    for p, t in before.items():
        if p != "manifest.jsonl":
            assert after[p] == t, f"{p} was rewritten"
    lines2 = manifest_lines(dst / "manifest.jsonl")
    assert len(lines2) == 5 and {e["status"] for e in lines2} == {"skipped", "failed"}

    # a changed source, a deleted output and changed settings are marked again
    src_mesh = mm.load(mixed_tree / "a.obj")
    moved = src_mesh.vertices.copy()
    moved[0] += 1e-9  # a different source file, still a good model
    mm.save(mixed_tree / "a.obj", moved, like=src_mesh)
    os.remove(dst / "nested/deeper/b.obj")
    r3 = mm.embed_dir(mixed_tree, dst, jobs=2, bits=BITS, seed=11, progress=False)
    assert (r3.marked, r3.skipped, r3.failed) == (2, 1, 2)
    r4 = mm.embed_dir(mixed_tree, dst, jobs=2, bits=BITS, seed=12, progress=False)
    assert (r4.marked, r4.skipped) == (3, 0)


def test_embed_dir_target_psnr(mm, corpus, tmp_path):
    """--target-psnr: each model's mark keeps the budget and is the mark made
    alone with it; changing the budget marks again. Both layers make the
    default mark at about min_psnr (70 dB: the global layer takes what the
    patches leave), so the budget spent here lies above it: a weaker mark,
    the patches' strength lowered to keep it."""
    # Seed 2: a key whose global layer fits its share of this budget (76.28 dB
    # allows a pair target of 5.2e-5, above the layer's floor of 5e-5) and
    # whose patches at h 0.02 cost more than theirs, so both layers mark and
    # the patches are made weaker. Under many keys (seed 11 among them) the
    # global layer does not fit a share 3 dB above the total, is left out,
    # and the patches alone spend the budget (a stronger mark).
    seed = 2
    src = tree(corpus, tmp_path / "src", {"a.obj": "corpus:" + MODEL})
    dst = tmp_path / "out"
    one = mm.load(src / "a.obj")
    plain, prec = mm.embed(one, bits=BITS, seed=seed)
    target = prec.psnr + 1
    r = mm.embed_dir(src, dst, jobs=1, bits=BITS, seed=seed, target_psnr=target, progress=False)
    assert (r.marked, r.failed) == (1, 0)
    e = manifest_lines(dst / "manifest.jsonl")[0]
    assert e["psnr"] >= target and e["h"] < prec.params.h and e["settings"]["target_psnr"] == target
    marked, rec = mm.embed(one, bits=BITS, seed=seed, target_psnr=target)
    assert '"global"' in rec.to_json()  # the budget is spent across both layers
    assert rec.to_json() == (dst / "a.obj.record.json").read_text()
    assert mm.embed_dir(src, dst, jobs=1, bits=BITS, seed=seed, target_psnr=target, progress=False).skipped == 1
    assert mm.embed_dir(src, dst, jobs=1, bits=BITS, seed=seed, progress=False).marked == 1
    with pytest.raises(mm.InvalidInputError, match="target_psnr"):
        mm.embed_dir(src, dst, bits=BITS, seed=seed, target_psnr=-1, progress=False)


def test_record_dir_manifest_and_gltf(mm, corpus, tmp_path):
    src = tree(corpus, tmp_path / "src", {"a/model.obj": "corpus:" + MODEL,
                                          "b/asset.glb": "corpus:classic/threedscans/tennyson_10k.glb"})
    r = mm.embed_dir(
        src, tmp_path / "out", record_dir=tmp_path / "recs", manifest=tmp_path / "m.jsonl", jobs=2, bits=BITS,
        seed=3, progress=False,
    )
    assert (r.marked, r.failed) == (2, 0), r.entries
    assert (tmp_path / "recs/a/model.obj.record.json").is_file()
    assert (tmp_path / "out/a/model.obj").is_file()
    obj, glb = manifest_lines(tmp_path / "m.jsonl")
    assert obj["record"] == "recs/a/model.obj.record.json" and obj["output"] == "out/a/model.obj"
    # a glTF asset is marked whole, with an asset record
    assert glb["path"] == "b/asset.glb" and glb["status"] == "marked" and glb["bits"] == BITS
    rec = tmp_path / "recs/b/asset.glb.record.json"
    assert mm.gltf.is_asset_record(rec)
    assert mm.gltf.detect_file(tmp_path / "out/b/asset.glb", rec).detected


def test_cli_exit_codes_and_progress(mm, mixed_tree, tmp_path, script):
    dst = tmp_path / "out"
    cmd = [script, "embed-dir", str(mixed_tree), str(dst), "--jobs", "2", "--bits", BITS, "--seed", "5"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert p.returncode == 1, p.stderr  # two bad files
    assert "bad/broken.obj" in p.stderr and "bad/tiny.off" in p.stderr
    assert "3 marked" in p.stdout and "2 failed" in p.stdout
    assert "5/5" in p.stderr  # the progress bar (tqdm) or the plain counter reached the end
    u = subprocess.run([script, "embed-dir", str(mixed_tree)], capture_output=True, text=True)
    assert u.returncode == 2
    u = subprocess.run([script, "embed-dir", str(tmp_path / "none"), str(dst)], capture_output=True, text=True)
    assert u.returncode == 3 and "not a folder" in u.stderr
    u = subprocess.run(
        [script, "embed-dir", str(mixed_tree), str(dst), "--param", "nope=1"], capture_output=True, text=True
    )
    assert u.returncode == 2 and "unknown parameter 'nope'" in u.stderr


def test_resume_after_kill(mm, corpus, tmp_path):
    """Kill the batch (SIGKILL to its whole process group) mid-way, rerun:
    nothing finished is redone and the manifest ends complete."""
    models = {f"m{i:02d}/model{i}.obj": "corpus:" + MODEL for i in range(5)}
    src = tree(corpus, tmp_path / "src", models)
    dst = tmp_path / "out"
    manifest = dst / "manifest.jsonl"
    cmd = [sys.executable, "-m", "meshmark", "embed-dir", str(src), str(dst), "--jobs", "1", "--bits", BITS,
           "--seed", "9", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 300
    try:
        while time.time() < deadline:
            if manifest.exists() and sum(1 for e in manifest_lines(manifest) if e["status"] == "marked") >= 2:
                break
            if proc.poll() is not None:
                pytest.fail("the batch ended before it could be interrupted")
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    done_before = {e["path"] for e in manifest_lines(manifest) if e["status"] == "marked"}
    assert 2 <= len(done_before) < len(models), "the kill did not land mid-way"
    stamps = {p: (dst / p).stat().st_mtime_ns for p in done_before}
    rec_stamps = {p: (dst / (p + ".record.json")).stat().st_mtime_ns for p in done_before}

    p = subprocess.run([c for c in cmd], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    final = manifest_lines(manifest)
    assert sorted(e["path"] for e in final) == sorted(models)  # complete: one line per model
    by = {e["path"]: e for e in final}
    for path in done_before:
        assert by[path]["status"] == "skipped", path  # not redone
        assert (dst / path).stat().st_mtime_ns == stamps[path]
        assert (dst / (path + ".record.json")).stat().st_mtime_ns == rec_stamps[path]
    for path in set(models) - done_before:
        assert by[path]["status"] == "marked", path
    for path in models:
        assert mm.detect(mm.load(dst / path), mm.Record.load(dst / (path + ".record.json"))).detected
    assert f"{len(models) - len(done_before)} marked" in p.stdout


def test_first_ctrl_c_stops_at_once_and_resume_completes(mm, corpus, tmp_path):
    """One SIGINT to the batch's process group (a terminal's Ctrl-C) while two
    large models (armadillo: seconds each) are being marked: the batch ends at once, not after them; no
    output exists without its record, no temporary file is left; a rerun
    completes without redoing what the manifest has."""
    models = {f"a{i}/model{i}.obj": "corpus:" + MODEL for i in range(2)}
    models.update({f"b{i}/armadillo.obj": "corpus:classic/libigl/armadillo.obj" for i in range(2)})
    src = tree(corpus, tmp_path / "src", models)
    dst = tmp_path / "out"
    manifest = dst / "manifest.jsonl"
    cmd = [sys.executable, "-m", "meshmark", "embed-dir", str(src), str(dst), "--jobs", "2", "--bits", BITS,
           "--seed", "9", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.time() + 300
    try:
        while time.time() < deadline:  # the small models done: the large ones are being marked
            if manifest.exists() and sum(1 for e in manifest_lines(manifest) if e["status"] == "marked") >= 2:
                break
            if proc.poll() is not None:
                pytest.fail("the batch ended before it could be interrupted")
            time.sleep(0.01)
        time.sleep(0.5)
        os.killpg(proc.pid, signal.SIGINT)
        t0 = time.time()
        proc.wait(timeout=120)
        stopped_after = time.time() - t0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    err = proc.stderr.read().decode()
    print(f"stopped {stopped_after:.2f} s after SIGINT")
    assert proc.returncode == 130, err
    assert "interrupted" in err
    assert stopped_after < 2.0, f"the batch took {stopped_after:.1f} s to stop"
    outputs = [p for p in dst.rglob("*.obj")]
    assert len(outputs) < len(models), "the interrupt did not land mid-way"
    for out in outputs:
        assert out.with_name(out.name + ".record.json").exists(), f"{out} has no record"
    assert not [p for p in dst.rglob("*") if ".tmp-meshmark-" in p.name]
    marked_before = {e["path"] for e in manifest_lines(manifest) if e["status"] == "marked"}
    assert marked_before and marked_before <= {p.relative_to(dst).as_posix() for p in outputs}

    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    by = {e["path"]: e for e in manifest_lines(manifest)}
    assert sorted(by) == sorted(models)
    for path in marked_before:
        assert by[path]["status"] == "skipped", path
    for path in models:
        assert mm.detect(mm.load(dst / path), mm.Record.load(dst / (path + ".record.json"))).detected
