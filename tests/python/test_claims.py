"""Claims a stranger cannot make (docs/claims.md) through the Python API."""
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
