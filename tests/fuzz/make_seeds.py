#!/usr/bin/env python3
"""Small seed files for the fuzz targets, written by code (make fuzz): a
tetrahedron and an octahedron in each variant the readers take, so that every
target starts from valid inputs of its format (corpus files are mostly larger
than the 64 KB the fuzzers mutate). Usage: make_seeds.py DIR"""
import os
import struct
import sys

TETRA = ([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)],
         [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)])
OCTA = ([(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)],
        [(0, 2, 4), (2, 1, 4), (1, 3, 4), (3, 0, 4), (2, 0, 5), (1, 2, 5), (3, 1, 5), (0, 3, 5)])


def obj(V, F, extra=""):
    lines = ["# seed"] + ["v %g %g %g%s" % (x, y, z, extra) for x, y, z in V]
    lines += ["vn 0 0 1", "vt 0.5 0.5"] if extra else []
    lines += ["f %d %d %d" % (a + 1, b + 1, c + 1) for a, b, c in F]
    return "\n".join(lines) + "\n"


def obj_slashes(V, F):
    return obj(V, []) + "vt 0 0\nvn 0 0 1\n" + "".join("f %d/1/1 %d/1/1 %d/1/1\n" % (a + 1, b + 1, c + 1) for a, b, c in F)


def off(V, F, head="OFF", colour=""):
    return "%s\n%d %d 0\n" % (head, len(V), len(F)) + "".join("%g %g %g%s\n" % (x, y, z, colour) for x, y, z in V) + \
        "".join("3 %d %d %d\n" % f for f in F)


def ply_header(fmt, nv, faces_elem, nf, face_prop):
    return ("ply\nformat %s 1.0\ncomment seed\nelement vertex %d\nproperty float x\nproperty float y\n"
            "property float z\nelement %s %d\nproperty list %s\nend_header\n" % (fmt, nv, faces_elem, nf, face_prop)).encode()


def ply_ascii(V, F):
    body = "".join("%g %g %g\n" % v for v in V) + "".join("3 %d %d %d\n" % f for f in F)
    return ply_header("ascii", len(V), "face", len(F), "uchar int vertex_indices") + body.encode()


def ply_binary(V, F, order):
    fmt = "binary_little_endian" if order == "<" else "binary_big_endian"
    body = b"".join(struct.pack(order + "3f", *v) for v in V) + b"".join(struct.pack(order + "B3i", 3, *f) for f in F)
    return ply_header(fmt, len(V), "face", len(F), "uchar int vertex_indices") + body


def ply_strips(V):
    strip = list(range(len(V))) + [-1]
    return ply_header("ascii", len(V), "tristrips", 1, "int int vertex_indices") + \
        ("".join("%g %g %g\n" % v for v in V) + "%d %s\n" % (len(strip), " ".join(map(str, strip)))).encode()


def stl_ascii(V, F):
    out = ["solid seed"]
    for f in F:
        out += ["facet normal 0 0 1", "outer loop"] + ["vertex %g %g %g" % V[k] for k in f] + ["endloop", "endfacet"]
    return "\n".join(out + ["endsolid seed"]) + "\n"


def stl_binary(V, F):
    tris = b"".join(struct.pack("<12fH", 0, 0, 1, *V[f[0]], *V[f[1]], *V[f[2]], 0) for f in F)
    return b"seed".ljust(80, b" ") + struct.pack("<I", len(F)) + tris


def seeds():
    for name, (V, F) in (("tetra", TETRA), ("octa", OCTA)):
        yield name + ".obj", obj(V, F)
        yield name + "-colour.obj", obj(V, F, " 0.5 0.25 1")
        yield name + "-slashes.obj", obj_slashes(V, F)
        yield name + ".off", off(V, F)
        yield name + "-coff.off", off(V, F, "COFF", " 255 0 0 255")
        yield name + "-noff.off", off(V, F, "NOFF", " 0 0 1")
        yield name + ".ply", ply_ascii(V, F)
        yield name + "-le.ply", ply_binary(V, F, "<")
        yield name + "-be.ply", ply_binary(V, F, ">")
        yield name + "-strips.ply", ply_strips(V)
        yield name + ".stl", stl_ascii(V, F)
        yield name + "-binary.stl", stl_binary(V, F)


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    for name, data in seeds():
        with open(os.path.join(out, name), "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)


if __name__ == "__main__":
    main()
