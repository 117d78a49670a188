"""The report's fields have one list, libmeshmark/schema/report.schema.json
(issue 22): the reports every reader writes validate against it, and the C++
struct, the C accessors, the Python stub and the TypeScript declarations name
exactly its fields."""
import json
import os
import re

import pytest

jsonschema = pytest.importorskip("jsonschema", reason="jsonschema is in scripts/requirements-dev.txt")

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SCHEMA_PATH = os.path.join(ROOT, "libmeshmark", "schema", "report.schema.json")


def read(*parts):
    with open(os.path.join(ROOT, *parts), encoding="utf-8") as f:
        return f.read()


@pytest.fixture(scope="module")
def schema():
    s = json.loads(read("libmeshmark", "schema", "report.schema.json"))
    jsonschema.Draft202012Validator.check_schema(s)
    return s


def validate(schema, definition, report):
    sub = dict(schema, **{"$ref": f"#/$defs/{definition}"})
    sub.pop("oneOf")
    jsonschema.Draft202012Validator(sub).validate(report)


def struct_fields(header, name):
    """The data members of `struct [API] name { ... };` in a header."""
    m = re.search(r"struct (?:\w+ )?" + name + r" \{(.*?)\n\};", header, re.S)
    assert m, f"struct {name} not found"
    fields = []
    for line in m.group(1).splitlines():
        line = line.split("//")[0].strip()
        d = re.match(r"^[\w:<>, ]+?\s+(\w+)\s*(=.*)?;$", line)
        if d and "(" not in line:
            fields.append(d.group(1))
    return set(fields)


def schema_fields(schema, definition, prefix_map=None):
    """The meshmark::Report-side names of a definition's properties (x-field, else the name)."""
    out = set()
    for key, prop in schema["$defs"][definition]["properties"].items():
        field = prop.get("x-field", key)
        if field is not None:
            out.add(field)
    return out


def report_fields(schema):
    return schema_fields(schema, "DetectReport") | schema_fields(schema, "GlobalLayerReport")


def ts_interface(text, name):
    m = re.search(r"export interface " + name + r" \{(.*?)\n\}", text, re.S)
    assert m, f"interface {name} not found in index.d.ts"
    body = re.sub(r"/\*\*.*?\*/", "", m.group(1), flags=re.S)
    while re.search(r"\{[^{}]*\}", body):  # members of nested object types are not the interface's
        body = re.sub(r"\{[^{}]*\}", "object", body)
    return set(re.findall(r"^\s+(\w+)\??:", body, re.M))


def test_the_cpp_report_struct_has_the_schema_fields(schema):
    header = read("libmeshmark", "include", "meshmark", "meshmark.hpp")
    assert struct_fields(header, "Report") == report_fields(schema)
    assert struct_fields(header, "PatchReport") == schema_fields(schema, "PatchReport")


def test_every_c_accessor_names_a_schema_field(schema):
    header = read("libmeshmark", "include", "meshmark", "meshmark.h")
    accessors = set(re.findall(r"\bmeshmark_report_(\w+)\(", header)) - {"json", "destroy"}
    assert accessors, "no meshmark_report_* accessors found"
    assert accessors <= report_fields(schema), accessors - report_fields(schema)


def test_the_python_stub_has_the_schema_fields(schema):
    stub = read("bindings", "python", "meshmark", "_core.pyi")
    body = stub.split("class Report:", 1)[1].split("\nclass ", 1)[0]
    props = set(re.findall(r"@property\n\s+def (\w+)\(", body))
    assert props == report_fields(schema)


def test_the_typescript_declarations_have_the_schema_fields(schema):
    dts = read("bindings", "wasm", "index.d.ts")
    for definition in ("DetectReport", "GlobalLayerReport", "PatchReport", "AssetEntryReport", "AssetReport"):
        assert ts_interface(dts, definition) == set(schema["$defs"][definition]["properties"]), definition


def test_mesh_reports_validate(mm, schema, marked_model):
    m = marked_model("classic/alecjacobson/spot.obj")
    marked = mm.detect(m.marked, m.mesh.faces, m.record)
    unmarked = mm.detect(m.mesh.vertices, m.mesh.faces, m.record)
    for report in (marked, unmarked):
        validate(schema, "DetectReport", json.loads(report.to_json()))
    assert marked.detected and not unmarked.detected


def test_cli_and_asset_reports_validate(mm, schema, native_cli, corpus, tmp_path):
    import subprocess
    src = os.path.join(corpus, "classic", "threedscans", "tennyson_10k.glb")
    out, rec = tmp_path / "m.glb", tmp_path / "m.json"
    mm.gltf.embed_file(src, out, bits="101100111000", seed=7, record=rec)
    asset = json.loads(mm.gltf.detect_file(out, rec.read_text()).to_json())
    validate(schema, "AssetReport", asset)
    cli = subprocess.run([native_cli, "detect", str(out), "--record", str(rec), "--json"],
                         capture_output=True, text=True, timeout=300)
    assert cli.returncode == 0, cli.stderr
    validate(schema, "AssetReport", json.loads(cli.stdout))
