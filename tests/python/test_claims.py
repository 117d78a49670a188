"""Claims a stranger cannot make (docs/claims.md) through the Python API."""
import json
import zlib

import pytest


def test_the_detectors_alpha_decides(mm, marked_model):
    m = marked_model("classic/alecjacobson/spot.obj")
    f = m.mesh.faces
    hit = mm.detect(m.marked, f, m.record)
    assert hit.detected
    assert not mm.detect(m.marked, f, m.record, alpha=hit.p_value / 2).detected
    with pytest.raises(ValueError):
        mm.detect(m.marked, f, m.record, alpha=1.5)


def test_signed_record_names_its_signer(mm, marked_model, tmp_path):
    m = marked_model("classic/alecjacobson/spot.obj")
    key = tmp_path / "owner.key"
    fingerprint = mm.keygen(key)
    assert fingerprint.startswith("ed25519:") and len(fingerprint) == 24
    assert (key.stat().st_mode & 0o777) == 0o600
    with pytest.raises(ValueError):
        mm.keygen(key)  # never replaces a key
    marked, rec = mm.embed(m.mesh.vertices, m.mesh.faces, m.bits, seed=5, signing_key=key)
    assert rec.signer == fingerprint
    back = mm.Record.from_json(rec.to_json())
    assert back.signer == fingerprint
    report = mm.detect(marked, m.mesh.faces, back)
    assert report.detected and report.signer == fingerprint
    assert m.record.signer == "unsigned"
    edited = rec.to_json().replace('"bits": "' + m.bits, '"bits": "' + ("0" if m.bits[0] == "1" else "1") + m.bits[1:], 1)
    assert edited != rec.to_json()
    with pytest.raises(ValueError):
        mm.Record.from_json(edited)


def _rechecksum(rec):
    """The record's checksum made anew, as the library makes it (and as a forger can)."""
    body = {k: v for k, v in rec.items() if k != "checksum"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    rec["checksum"] = "crc32:%08x" % zlib.crc32(text.encode("utf-8"))
    return json.dumps(rec)


def test_a_record_fitted_to_the_original_is_refused(mm, marked_model):
    # The forgeries 2 and 3 on the unmarked original: the keyed
    # pattern derives from the record's measured values (format 6), so both
    # are refused, naming the field.
    m = marked_model("classic/alecjacobson/spot.obj")
    assert m.record.format_version == 6 and len(m.record.original) == 128
    rec = json.loads(m.record.to_json())
    assert json.loads(_rechecksum(dict(rec)))["checksum"] == rec["checksum"]  # the recipe is the library's
    for p in rec["patches"]:
        if p["embedded"] == 1:
            p["salient"] /= 1 + rec["params"]["h"]
    with pytest.raises(ValueError, match="disagrees with the key derived"):
        mm.Record.from_json(_rechecksum(rec))
    rec = json.loads(m.record.to_json())
    code = m.record.codeword
    rec["mask"] = "".join(code[p["payload_bit"]] for p in rec["patches"])
    for p in rec["patches"]:
        p["embedded"] = 0
    with pytest.raises(ValueError, match="disagrees with the key derived"):
        mm.Record.from_json(_rechecksum(rec))
    assert not mm.detect(m.mesh.vertices, m.mesh.faces, m.record).detected


def test_recover_takes_the_detectors_alpha(mm, marked_model):
    m = marked_model("classic/alecjacobson/spot.obj")
    restored = mm.recover(m.marked, m.mesh.faces, m.record, alpha=0.01)
    assert restored.shape == m.marked.shape
    with pytest.raises(ValueError):
        mm.recover(m.marked, m.mesh.faces, m.record, alpha=1.5)
