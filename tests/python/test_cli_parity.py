"""The Python API gives the same results as the command-line program on the
same input and seed (positions bitwise, the record's JSON text), and the
console script is that same program."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROUNDTRIP_MODELS

MODEL = ROUNDTRIP_MODELS[0]


def run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=300, **kw)


@pytest.fixture(scope="module")
def cli_marked(native_cli, corpus, marked_model, tmp_path_factory):
    m = marked_model(MODEL)
    d = tmp_path_factory.mktemp("cli")
    out, rec = d / "marked.obj", d / "marked.record.json"
    r = run([native_cli, "embed", m.path, out, "--record", rec, "--bits", m.bits, "--seed", m.seed])
    assert r.returncode == 0, r.stderr
    return m, out, rec, d


def test_embed_matches_cli_bitwise(mm, cli_marked, tmp_path):
    m, out, rec, _ = cli_marked
    # the record: the same JSON text
    assert rec.read_text() == m.record.to_json()
    # the positions: the file the Python helpers write from the in-memory result
    # is the CLI's, byte for byte, so both hold the same positions bit for bit
    py_out = tmp_path / "py.obj"
    mm.save(py_out, m.marked, like=m.mesh)
    assert py_out.read_bytes() == out.read_bytes()
    cli_positions = mm.load(out).vertices
    assert cli_positions.tobytes() == mm.load(py_out).vertices.tobytes()
    # and they are the in-memory result up to the writer's rounding (io.cpp
    # at present stores float32 values in fixed notation)
    diag = np.linalg.norm(m.marked.max(axis=0) - m.marked.min(axis=0))
    assert np.abs(cli_positions - m.marked).max() < 1e-6 * diag


def test_detect_matches_cli(mm, native_cli, cli_marked):
    m, out, rec, _ = cli_marked
    r = run([native_cli, "detect", out, "--record", rec, "--json"])
    assert r.returncode == 0, r.stderr
    cli = json.loads(r.stdout)
    py = mm.detect(mm.load(out), mm.Record.load(rec))
    assert json.loads(py.to_json()) == cli
    assert cli["detected"] is True and py.detected
    for key in ("bits", "expected_bits", "ber", "p_value", "patches"):
        assert cli[key] == getattr(py, key), key


def test_recover_matches_cli(mm, native_cli, cli_marked):
    m, out, rec, d = cli_marked
    rest = d / "restored.obj"
    r = run([native_cli, "recover", out, rest, "--record", rec])
    assert r.returncode == 0, r.stderr
    # the same computation on the same input (the CLI's marked file) ...
    marked_file = mm.load(out)
    py = mm.recover(marked_file, mm.Record.load(rec))
    assert isinstance(py, mm.Mesh)
    py.save(d / "py-restored.obj")
    # ... writes the same file, byte for byte
    assert (d / "py-restored.obj").read_bytes() == rest.read_bytes()
    assert np.array_equal(mm.load(rest).vertices, mm.load(d / "py-restored.obj").vertices)


def test_info_matches_cli(mm, native_cli, marked_model):
    m = marked_model(MODEL)
    r = run([native_cli, "info", m.path, "--json"])
    assert r.returncode == 0, r.stderr
    cli = json.loads(r.stdout)
    a = mm.info(m.mesh)
    assert cli["capacity"] == a.capacity
    assert cli["patches"] == len(a.patches)
    assert cli["vertices"] == a.vertex_count and cli["faces"] == a.face_count
    assert cli["patch_sizes"] == [len(p["vertices"]) for p in a.patches]


def test_console_script_is_the_same_program(mm, native_cli, console_script, cli_marked, tmp_path):
    m, out, rec, _ = cli_marked
    out2, rec2 = tmp_path / "m.obj", tmp_path / "m.json"
    r = run([console_script, "embed", m.path, out2, "--record", rec2, "--bits", m.bits, "--seed", m.seed])
    assert r.returncode == 0, r.stderr
    assert out2.read_bytes() == out.read_bytes()
    assert rec2.read_bytes() == rec.read_bytes()
    # same text output and exit codes for the other subcommands
    for args in (["detect", out, "--record", rec, "--json"], ["info", m.path], ["detect", m.path, "--record", rec]):
        a, b = run([native_cli, *args]), run([console_script, *args])
        assert (a.returncode, a.stdout) == (b.returncode, b.stdout), args
    assert run([console_script, "detect", m.path, "--record", rec]).returncode == 1  # not marked
    # errors: same exit status and message
    for args in (["info", tmp_path / "missing.obj"], ["embed", m.path], ["frobnicate"]):
        a, b = run([native_cli, *args]), run([console_script, *args])
        assert a.returncode == b.returncode != 0, args
        assert a.stderr == b.stderr and b.stderr.startswith("meshmark: error:"), args
    h = run([console_script, "--help"])
    assert h.returncode == 0 and "embed-dir" in h.stdout and "detect" in h.stdout
    v = run([sys.executable, "-m", "meshmark", "version"])
    assert v.returncode == 0 and mm.__version__ in v.stdout


def test_cli_main_in_process(mm, cli_marked, capfd):
    m, out, rec, _ = cli_marked
    if not mm._core.HAVE_CLI:
        pytest.fail("no CLI in this build")
    rc = mm._core.cli_main(["meshmark", "detect", str(out), "--record", str(rec), "--json"])
    assert rc == 0
    got = json.loads(capfd.readouterr().out)
    assert got["detected"] is True and got["bits"] == m.bits
