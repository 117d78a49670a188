#!/usr/bin/env python3
"""Every file in the hostile-input cases (../shared/hostile, or $MESHMARK_HOSTILE) and the fuzz regressions (tests/fuzz/regressions)
through the meshmark CLI: each gives the exit code the table says, a refusal
is one 'meshmark: error:' line naming the file, and no case takes more than
10 s or 1 GB. Usage: run_hostile.py path/to/meshmark [wrapper...]

A wrapper (e.g. a sanitizer build's environment) is prepended to every
command; a sanitizer report on stderr fails the case."""
import json
import os
import subprocess
import sys
import tempfile
import time
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
HOSTILE = os.environ.get("MESHMARK_HOSTILE") or os.path.join(HERE, "..", "..", "..", "shared", "hostile")
REGRESSIONS = os.path.join(HERE, "..", "fuzz", "regressions")
CORPUS = os.environ.get("MESHMARK_CORPUS") or os.path.join(HERE, "..", "..", "..", "shared", "corpus")
SECONDS = 10
MAX_RSS_KB = 1 << 20  # 1 GB

# (file under HOSTILE, command, extra arguments, wanted exit code, what the error must say)
# Exit 3: refused; 0/1: read and answered (the valid files, the fan that reads as not detected).
HORSE = os.path.join(CORPUS, "classic", "correspondence", "horse.obj")
CASES = [
    ("accessor_count_overflow.glb", "info", [], 3, "count x components"),
    ("stride_overflow.glb", "info", [], 3, "overflows"),
    ("sparse_count_overflow_read.glb", "info", [], 3, "sparse: count"),
    ("bufferview_offset_signed_overflow.glb", "info", [], 3, "out of range of buffer"),
    ("gltf_deep_nesting.gltf", "info", [], 3, "max_json_depth"),
    ("record_deep_nesting.json", "detect-record", [], 3, "max_json_depth"),
    ("record_missing_params_exit5.json", "detect-record", [], 3, "missing field 'params'"),
    ("gltf_mesh_name_newline.glb", "info", [], 3, "evil\\nmeshmark"),
    ("ply_ascii_list_count_4294967295.ply", "info", [], 3, "invalid list length 4294967295"),
    ("ply_face_before_vertex.ply", "info", [], 3, "is not an integer"),
    ("obj_mtllib_dev_zero.obj", "info", [], 0, None),
    ("obj_5000gon_decimated-max.obj", "embed", [], 3, "max_polygon_vertices"),
    ("coff_tet.off", "info", [], 0, None),
    ("ply_250_comments.ply", "info", [], 0, None),
    ("obj_5000gon_decimated-max.obj", "detect", ["obj_5000gon_decimated-max.rec.json"], 3, "max_polygon_vertices"),
    ("gltf_fan_mode6/spot.gltf", "detect-fresh", ["classic/alecjacobson/spot.obj"], 1, None),
    ("record_4800_patches.json", "detect-record", [], 3, "max_record_patches"),
    ("record_missing_params_exit5.json", "detect-record-as-is", [], 3, "made before format 6: embed again"),
    ("stl_spot_b.stl", "info", [], 0, None),
    # what `make fuzz` found (tests/fuzz/regressions, also run under the sanitizers)
    ("fuzz:obj/vertex_colour_out_of_range.obj", "info", [], 3, "no faces"),
    ("fuzz:ply/format_line_without_version.ply", "info", [], 3, "the format line must be"),
    ("fuzz:obj/indented_vertex_colour.obj", "info", [], 3, "no faces"),
    ("fuzz:ply/strip_index_beyond_int64.ply", "info", [], 3, "out of range (4 vertices)"),
    ("fuzz:obj/colour_after_carriage_return.obj", "info", [], 0, None),
    ("fuzz:ply/list_length_beyond_int64.ply", "info", [], 3, "invalid list length"),
    ("fuzz:obj/coordinate_beyond_float.obj", "info", [], 3, "outside [-3.40282e+38, 3.40282e+38]"),
    ("fuzz:obj/vc_line_colour_out_of_range.obj", "info", [], 3, "no faces"),
    ("fuzz:obj/line_starting_with_vertical_tab.obj", "info", [], 3, "only 4 vertices precede it"),
    ("fuzz:record/number_beyond_double.json", "detect-record", [], 3, "number overflow"),
]
# Not here: gltf_uri_outside_dir (external URIs are issue 24's), forged-records
# (claims: tests/cpp/test_claims.cpp, tests/cli/run-claims-tests.sh),
# stl_spot_b.stl's write failure (the writers, issue 24).
#
# The hostile records were written before record format 6, which every reader
# now refuses first ("detect-record-as-is" shows it): "detect-record" reads a
# copy relabelled format 6 (checksum made anew), so that the check the case is
# about is the one that answers; "detect-fresh" detects the file with a fresh
# record of the corpus model it was made from (the shared spot.rec.json is
# format 5; the fan itself cannot be marked: a vertex of 1 025 triangles).


def command(mm, case, tmp):
    name, cmd, extra, _, _ = case
    path = os.path.join(REGRESSIONS, name[5:]) if name.startswith("fuzz:") else os.path.join(HOSTILE, name)
    if cmd == "info":
        return [mm, "info", path]
    if cmd == "embed":
        return [mm, "embed", path, os.path.join(tmp, "out.obj"), "--record", os.path.join(tmp, "r.json"), "--force"]
    if cmd == "detect":
        return [mm, "detect", path, "--record", os.path.join(HOSTILE, extra[0])]
    if cmd == "detect-fresh":
        return [mm, "detect", path, "--record", fresh_record(mm, os.path.join(CORPUS, extra[0]), tmp)]
    if cmd == "detect-record":
        path = as_format_6(path, tmp)
    return [mm, "detect", HORSE, "--record", path]  # detect-record: the record is the hostile file


def as_format_6(path, tmp):
    """A copy of the record at path (same file name) relabelled format 6, its
    checksum made anew as the library makes it; the file itself if it is not
    a JSON object (the parser's own limits answer first)."""
    try:
        with open(path, encoding="utf-8") as f:
            rec = json.load(f)
    except (ValueError, RecursionError):
        return path
    if not isinstance(rec, dict):
        return path
    rec["format_version"] = 6
    body = {k: v for k, v in rec.items() if k != "checksum"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    rec["checksum"] = "crc32:%08x" % zlib.crc32(text.encode("utf-8"))
    out = os.path.join(tmp, "v6")
    os.makedirs(out, exist_ok=True)
    out = os.path.join(out, os.path.basename(path))
    with open(out, "w", encoding="utf-8") as f:
        json.dump(rec, f)
    return out


def fresh_record(mm, path, tmp):
    """The record of a marked copy of the model at path (the copy discarded)."""
    rec = os.path.join(tmp, "fresh.rec.json")
    out = os.path.join(tmp, "fresh" + os.path.splitext(path)[1])
    subprocess.run([mm, "embed", path, out, "--record", rec, "--seed", "7", "--force"], check=True,
                   stdout=subprocess.DEVNULL)
    return rec


def run(argv):
    """(exit code or "timeout", stderr, seconds, peak resident KB of the command)."""
    with tempfile.TemporaryFile() as err:
        start = time.monotonic()
        p = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=err)
        while True:  # wait4 gives this child's own resource use
            pid, status, usage = os.wait4(p.pid, os.WNOHANG)
            if pid:
                break
            if time.monotonic() - start > SECONDS:
                p.kill()
                pid, status, usage = os.wait4(p.pid, 0)
                status = None
                break
            time.sleep(0.01)
        seconds = time.monotonic() - start
        p.returncode = 0  # reaped above; keep Popen from waiting again
        err.seek(0)
        text = err.read().decode("utf-8", "replace")
    code = "timeout" if status is None else os.waitstatus_to_exitcode(status)
    return code, text, seconds, usage.ru_maxrss


def check(mm, wrapper, case, tmp):
    name, cmd, _, want, says = case
    code, err, seconds, rss = run(wrapper + command(mm, case, tmp))
    problems = []
    if code != want:
        problems.append(f"exit {code}, wanted {want}")
    if "Sanitizer" in err or "runtime error:" in err:
        problems.append("sanitizer report: " + err[:400])
    lines = err.splitlines()
    if want == 3:
        if len(lines) != 1 or not lines[0].startswith("meshmark: error: "):
            problems.append(f"stderr is not one 'meshmark: error:' line: {err[:300]!r}")
        elif os.path.basename(name) not in lines[0]:
            problems.append(f"the error does not name the file: {lines[0][:300]!r}")
        elif says and says not in lines[0]:
            problems.append(f"the error does not say {says!r}: {lines[0][:300]!r}")
    if seconds > SECONDS:
        problems.append(f"{seconds:.1f} s")
    if rss > MAX_RSS_KB:
        problems.append(f"{rss} KB resident")
    label = f"{cmd} {name}"
    if problems:
        print(f"FAIL: {label}: " + "; ".join(problems))
        return False
    print(f"ok: {label} (exit {code}, {seconds:.2f} s, {rss // 1024} MB)")
    return True


def main():
    if len(sys.argv) < 2:
        sys.exit("usage: run_hostile.py path/to/meshmark [wrapper...]")
    mm, wrapper = sys.argv[1], sys.argv[2:]
    if not os.path.isdir(HOSTILE) or not os.path.isfile(HORSE):
        print(f"FAIL: hostile cases or corpus not found ({HOSTILE}, {HORSE}; set MESHMARK_HOSTILE, MESHMARK_CORPUS)")
        return 1
    with tempfile.TemporaryDirectory() as tmp:
        results = [check(mm, wrapper, case, tmp) for case in CASES]
    print(f"{sum(results)} passed, {len(results) - sum(results)} failed")
    return 0 if all(results) else 1


if __name__ == "__main__":
    sys.exit(main())
