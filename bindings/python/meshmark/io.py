"""Reading and writing model files through the core's readers and writers.

``meshmark.load(path)`` returns a :class:`Mesh`: numpy ``vertices`` and
``faces`` plus the document the file was read into, so that saving marked
positions with it writes back everything else the file had (normals,
colours, texture coordinates) and changes only the positions -- the same
files the ``meshmark`` command-line program writes.

Formats: OBJ, PLY, OFF, STL (io.hpp); glTF/GLB when the core was built with
glTF support (``meshmark.io.FORMATS`` lists what this build handles).
"""

from __future__ import annotations

import os
from typing import Any, Optional

import numpy as np

from . import _core
from ._convert import fspath, is_meshlike, mesh_arrays, vertices_array
from ._errors import InvalidInputError

__all__ = ["Mesh", "load", "save", "handles", "FORMATS"]

_BASE_FORMATS = (".obj", ".ply", ".off", ".stl")
_GLTF_FORMATS = (".gltf", ".glb")


def _gltf_available() -> bool:
    return bool(getattr(_core, "HAVE_GLTF", False))


class _GltfDocument:
    """One mesh of a glTF asset: writing replaces that mesh's positions and
    keeps the rest of the asset (the core patches the asset, see gltf.hpp)."""

    def __init__(self, asset: Any, index: int) -> None:
        self.asset = asset
        self.index = index

    def encode_files(self, path: str, vertices: np.ndarray) -> list:
        positions: list = [None] * self.index + [vertices]
        return list(self.asset.encode_files(path, positions))

    def sources(self) -> list:
        return list(self.asset.source_files)


FORMATS = _BASE_FORMATS + (_GLTF_FORMATS if _gltf_available() else ())


def handles(path: Any) -> bool:
    """True if this build reads and writes the file's format (by extension)."""
    p = fspath(path)
    ext = os.path.splitext(p)[1].lower()
    if ext in _GLTF_FORMATS:
        return _gltf_available()
    return bool(_core.Document.handles(p))


class Mesh:
    """A model read from a file: ``vertices`` (n, 3) float64, ``faces`` (f, 3)
    uint32, in the file's vertex order, and the document to write it back.

    Accepted wherever (vertices, faces) is. The arrays are this object's own
    copies; the functions of meshmark never modify them.
    """

    __slots__ = ("vertices", "faces", "path", "_doc")

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, path: Optional[str] = None, doc: Any = None):
        self.vertices = vertices
        self.faces = faces
        self.path = path
        self._doc = doc

    def __repr__(self) -> str:
        return f"<meshmark.Mesh {len(self.vertices)} vertices, {len(self.faces)} faces from {self.path!r}>"

    def with_vertices(self, vertices: Any) -> "Mesh":
        """A new Mesh with other positions (same faces, same document)."""
        v = vertices_array(vertices)
        if v.shape != self.vertices.shape:
            raise InvalidInputError(f"vertices must have shape {self.vertices.shape}, got {v.shape}")
        return Mesh(v, self.faces, self.path, self._doc)

    def save(self, path: Any) -> None:
        """Writes the mesh with its current vertices (atomically: no partial file)."""
        save(path, self)

    def copy(self) -> "Mesh":
        return Mesh(self.vertices.copy(), self.faces.copy(), self.path, self._doc)

    def to_trimesh(self) -> Any:
        """A trimesh.Trimesh of the same arrays (process=False keeps the vertex order)."""
        import trimesh  # optional dependency

        return trimesh.Trimesh(vertices=self.vertices.copy(), faces=self.faces.astype(np.int64), process=False)


def _check_format(p: str) -> None:
    if not handles(p):
        ext = os.path.splitext(p)[1] or "(none)"
        raise InvalidInputError(
            f"{p}: unsupported format {ext}; this build reads {', '.join(FORMATS)}"
        )


def load(path: Any, mesh: Optional[int] = None) -> Mesh:
    """Reads a model file (see FORMATS) into a Mesh.

    glTF/GLB: an asset may hold several meshes; ``mesh`` picks one by index
    (default: the usable mesh with the most vertices). Its vertices are the
    mesh's welded surface (all its triangle primitives, in local space), and
    saving writes the whole asset back with that mesh's new positions. For
    whole-asset marking with an asset record use meshmark.gltf.
    """
    p = fspath(path)
    _check_format(p)
    if not _is_gltf(p):
        if mesh not in (None, 0):
            raise InvalidInputError(f"{p}: mesh={mesh}: this format holds one mesh")
        doc = _core.Document.read(p)
        return Mesh(doc.vertices, doc.faces, p, doc)
    asset = _core.GltfAsset.read_file(p)
    parts = asset.meshes
    if not parts:
        raise InvalidInputError(f"{p}: the asset has no triangle mesh")
    if mesh is None:
        usable = [k for k, q in enumerate(parts) if not q["unusable"]] or list(range(len(parts)))
        mesh = max(usable, key=lambda k: (len(parts[k]["vertices"]), -k))
    if isinstance(mesh, bool) or not isinstance(mesh, int) or not 0 <= mesh < len(parts):
        raise InvalidInputError(f"{p}: mesh must be an index in 0..{len(parts) - 1}, got {mesh!r}")
    q = parts[mesh]
    return Mesh(q["vertices"], q["faces"], p, _GltfDocument(asset, mesh))


def _obj_text(vertices: np.ndarray, faces: np.ndarray) -> bytes:
    """The arrays as the lines of an OBJ file (positions at full precision)."""
    lines = ["# meshmark: connectivity for a writer\n"]
    lines.extend("v %.17g %.17g %.17g\n" % (x, y, z) for x, y, z in vertices.tolist())
    lines.extend("f %d %d %d\n" % (a, b, c) for a, b, c in (faces.astype(np.int64) + 1).tolist())
    return "".join(lines).encode("ascii")


def _document_for(path: str, vertices: np.ndarray, faces: np.ndarray) -> Any:
    """A core document holding this connectivity, for arrays that came from
    no file: the core's writers start from a document, so the mesh is handed
    to the core's OBJ reader as bytes (positions at full precision, though the
    written file takes its positions from `vertices` directly)."""
    if _is_gltf(path):
        raise InvalidInputError(
            f"{path}: glTF is written by patching an asset that was read: load the asset with "
            "meshmark.load and save with like=that mesh (or use meshmark.gltf)"
        )
    doc = _core.Document.read_memory(_obj_text(vertices, faces), "obj", "the mesh's arrays")
    if doc.vertex_count != len(vertices) or not np.array_equal(doc.faces, faces):
        raise InvalidInputError(
            "cannot write this mesh: the core's mesh structure does not keep its faces as given "
            f"({len(vertices)} vertices, {len(faces)} faces in; {doc.vertex_count}, {doc.face_count} kept); "
            "load the model from its file with meshmark.load and save with like=that mesh"
        )
    return doc


def save(path: Any, mesh: Any, faces: Any = None, *, like: Optional[Mesh] = None) -> None:
    """Writes a model file; the format follows the extension (see FORMATS).

    ``save(path, mesh)`` with a meshmark.Mesh (or any mesh-like object),
    ``save(path, vertices, faces)`` with arrays, or ``save(path, vertices,
    like=loaded)`` to write new positions into the document of a loaded file
    (keeping its other data). Written through a temporary file and a rename.
    """
    p = fspath(path)
    _check_format(p)
    files, _ = _encoded(p, mesh, faces, like)
    _core.publish(files, True)  # saving over the file a mesh came from is allowed: its bytes were read


def _save_with_record(path: Any, mesh: Any, like: Mesh, record: Any, record_path: Any, overwrite: bool = True) -> None:
    """save(path, mesh, like=like) and the record written to record_path, by
    the core's output writer: both complete before either appears, the record
    first, so the marked file never exists without its record."""
    p = fspath(path)
    _check_format(p)
    files, sources = _encoded(p, mesh, None, like)
    _core.publish([(fspath(record_path), record.to_json().encode("utf-8"))] + files, bool(overwrite), sources)


def _encoded(p: str, mesh: Any, faces: Any, like: Optional[Mesh]) -> tuple:
    """The files save writes, as [(path, bytes)], and the files it must not
    write over (the ones the document was read from)."""
    if like is None and isinstance(mesh, Mesh) and faces is None:
        like = mesh
    if like is not None:
        if not isinstance(like, Mesh) or like._doc is None:
            raise InvalidInputError("like must be a meshmark.Mesh returned by meshmark.load")
        v = vertices_array(mesh.vertices if is_meshlike(mesh) else mesh)
        if v.shape != like.vertices.shape:
            raise InvalidInputError(
                f"vertices must have shape {like.vertices.shape} to be written like {like.path}, got {v.shape}"
            )
        if _is_gltf(p) == _is_gltf_document(like._doc):
            doc = like._doc
        else:  # a document writes its own family of formats; across families, go through arrays
            doc = _document_for(p, v, like.faces)
    else:
        v, f = mesh_arrays(mesh, faces)
        doc = _document_for(p, v, f)
    if _is_gltf_document(doc):
        return doc.encode_files(p, v), doc.sources()
    return [(p, doc.encode(p, v))], [doc.source_path] if doc.source_path else []


def _is_gltf(path: str) -> bool:
    return os.path.splitext(path)[1].lower() in _GLTF_FORMATS


def _is_gltf_document(doc: Any) -> bool:
    return isinstance(doc, _GltfDocument)
