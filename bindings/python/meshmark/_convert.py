"""Turns what users pass into the two array types the extension accepts.

vertices: C-contiguous float64 (n, 3); faces: C-contiguous uint32 (f, 3).
Every check names what is wrong and where. Inputs are never modified: the
arrays handed to the extension are either the caller's (read only) or fresh
copies, and the extension copies them again before it computes.
"""

from __future__ import annotations

import os
from typing import Any, List, Optional, Tuple

import numpy as np

from ._errors import InvalidInputError

_UINT32_MAX = np.iinfo(np.uint32).max


def is_meshlike(obj: Any) -> bool:
    """True for objects with .vertices and .faces (trimesh.Trimesh, meshmark.Mesh)
    and for a trimesh.Scene (marked as its meshes placed and merged)."""
    return is_trimesh_scene(obj) or (
        not isinstance(obj, (np.ndarray, list, tuple))
        and hasattr(obj, "vertices")
        and hasattr(obj, "faces")
    )


def is_trimesh(obj: Any) -> bool:
    """A trimesh.Trimesh, recognised without importing trimesh."""
    return any(
        c.__name__ == "Trimesh" and c.__module__.startswith("trimesh") for c in type(obj).__mro__
    )


def is_trimesh_scene(obj: Any) -> bool:
    """A trimesh.Scene (what trimesh.load returns for a .glb), recognised without importing trimesh."""
    return any(c.__name__ == "Scene" and c.__module__.startswith("trimesh") for c in type(obj).__mro__)


def scene_mesh(scene: Any) -> Any:
    """A trimesh.Scene as one Trimesh: its meshes placed by their nodes and
    concatenated, the surface a whole-asset glTF mark reads (docs/gltf.md)."""
    merge = getattr(scene, "to_geometry", None) or (lambda: scene.dump(concatenate=True))
    mesh = merge()
    if not hasattr(mesh, "faces") or len(getattr(mesh, "faces", [])) == 0:
        raise InvalidInputError(
            "the trimesh.Scene has no triangle meshes; for a glTF asset, meshmark.gltf.embed_file / detect_file "
            "keep its meshes, materials and animations"
        )
    return mesh


def _array(obj: Any, what: str) -> np.ndarray:
    if obj is None:
        raise InvalidInputError(f"{what} is missing")
    try:
        return np.asarray(obj)
    except (ValueError, TypeError) as e:  # ragged nested lists, odd objects
        raise InvalidInputError(f"{what} is not an array of numbers: {e}") from None


def _shape(a: np.ndarray) -> str:
    return "(" + ", ".join(str(s) for s in a.shape) + ("," if a.ndim == 1 else "") + ")"


def vertices_array(obj: Any, what: str = "vertices") -> np.ndarray:
    a = _array(obj, what)
    if a.dtype.kind not in "fiu":
        raise InvalidInputError(
            f"{what} must hold real numbers (float64 preferred), got dtype {a.dtype}"
        )
    if a.ndim != 2 or a.shape[1] != 3:
        raise InvalidInputError(f"{what} must have shape (n, 3), got {_shape(a)}")
    if a.shape[0] == 0:
        raise InvalidInputError(f"{what} is empty: the mesh has no vertices")
    a = np.ascontiguousarray(a, dtype=np.float64)
    finite = np.isfinite(a)
    if not finite.all():
        row = int(np.argwhere(~finite.all(axis=1))[0, 0])
        raise InvalidInputError(
            f"{what}: vertex {row} has a non-finite coordinate ({a[row].tolist()})"
        )
    return a


def faces_array(obj: Any, vertex_count: int, what: str = "faces") -> np.ndarray:
    a = _array(obj, what)
    if a.dtype.kind not in "iu":
        raise InvalidInputError(f"{what} must have an integer dtype, got dtype {a.dtype}")
    if a.ndim != 2 or a.shape[1] != 3:
        raise InvalidInputError(f"{what} must have shape (f, 3) (triangles), got {_shape(a)}")
    if a.shape[0] == 0:
        raise InvalidInputError(f"{what} is empty: the mesh has no triangles")
    low = a.min()
    high = a.max()
    if low < 0 or high >= vertex_count:
        bad = (a < 0) | (a >= vertex_count)
        row, col = (int(x) for x in np.argwhere(bad)[0])
        raise InvalidInputError(
            f"{what}: face {row} has vertex index {int(a[row, col])}, outside 0..{vertex_count - 1}"
        )
    if vertex_count - 1 > _UINT32_MAX:
        raise InvalidInputError(f"{what}: meshes of more than 2**32 vertices are not supported")
    return np.ascontiguousarray(a, dtype=np.uint32)


def vertex_indices(obj: Any, vertex_count: int, what: str) -> List[int]:
    """A 1-D sequence of vertex indices in 0..vertex_count-1 (empty allowed), or
    a clear error naming the first bad one."""
    a = _array(obj, what)
    if a.size == 0:
        return []
    if a.ndim != 1 or a.dtype.kind not in "iu":
        raise InvalidInputError(f"{what} must be a 1-D sequence of integer vertex indices, got dtype "
                                f"{a.dtype} and shape {_shape(a)}")
    bad = np.flatnonzero((a < 0) | (a >= vertex_count))
    if len(bad):
        raise InvalidInputError(f"{what}[{int(bad[0])}] = {int(a[bad[0]])} is not a vertex index "
                                f"(the mesh has {vertex_count} vertices)")
    return [int(x) for x in a]


def mesh_arrays(vertices: Any, faces: Any = None) -> Tuple[np.ndarray, np.ndarray]:
    """(vertices, faces), a mesh-like object or a trimesh.Scene (its meshes
    placed and merged) -> checked (float64, uint32) arrays."""
    if faces is None and is_trimesh_scene(vertices):
        vertices = scene_mesh(vertices)
    if faces is None and is_meshlike(vertices):
        vertices, faces = vertices.vertices, vertices.faces
    elif faces is None:
        raise InvalidInputError(
            "faces is missing: pass (vertices, faces) or a mesh with .vertices and .faces"
        )
    v = vertices_array(vertices)
    f = faces_array(faces, v.shape[0])
    return v, f


def split_mesh_and(vertices: Any, faces: Any, other: Any) -> Tuple[Any, Any, Any]:
    """f(mesh, x) or f(vertices, faces, x): returns (vertices_or_mesh, faces, x)."""
    if other is None and is_meshlike(vertices) and faces is not None and not _looks_like_faces(faces):
        return vertices, None, faces
    return vertices, faces, other


def _looks_like_faces(obj: Any) -> bool:
    return isinstance(obj, (np.ndarray, list, tuple))


def like_input(template: Any, positions: np.ndarray) -> Any:
    """The result positions in the caller's form: a new trimesh.Trimesh or
    meshmark.Mesh when one was passed (for a trimesh.Scene, the merged Trimesh),
    else the array itself."""
    if is_trimesh_scene(template):
        template = scene_mesh(template)
    if is_trimesh(template):
        out = template.copy()
        out.vertices = positions
        return out
    with_vertices = getattr(template, "with_vertices", None)
    if callable(with_vertices):
        return with_vertices(positions)
    return positions


def bits_string(bits: Any) -> str:
    """'1011', b'1011', [1, 0, 1, 1] or [True, False, ...] -> '1011'."""
    if bits is None:
        return ""
    if isinstance(bits, bytes):
        bits = bits.decode("ascii", errors="replace")
    if isinstance(bits, str):
        s = bits.strip()
        bad = next((i for i, c in enumerate(s) if c not in "01"), None)
        if bad is not None:
            raise InvalidInputError(
                f"bits must be a string of '0' and '1', got {bits!r} (character {bad} is {s[bad]!r})"
            )
    else:
        try:
            items = list(bits)
        except TypeError:
            raise InvalidInputError(
                f"bits must be a string of '0'/'1' or a sequence of 0/1, got {type(bits).__name__}"
            ) from None
        out = []
        for i, b in enumerate(items):
            if isinstance(b, (bool, np.bool_)) or (
                isinstance(b, (int, np.integer)) and int(b) in (0, 1)
            ):
                out.append("1" if int(b) else "0")
            else:
                raise InvalidInputError(f"bits[{i}] must be 0 or 1, got {b!r}")
        s = "".join(out)
    if not s:
        raise InvalidInputError("bits is empty: give at least one bit, or None for random bits")
    return s


def seed_value(seed: Optional[int]) -> int:
    """None -> 0 (the core then takes one from the clock and records it)."""
    if seed is None:
        return 0
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise InvalidInputError(f"seed must be a non-negative integer, got {seed!r}")
    seed = int(seed)
    if seed < 0 or seed >= 2**64:
        raise InvalidInputError(f"seed must be in 0 .. 2**64-1, got {seed}")
    return seed


def fspath(path: Any, what: str = "path") -> str:
    try:
        return os.fspath(path)
    except TypeError:
        raise InvalidInputError(f"{what} must be a str or os.PathLike, got {type(path).__name__}") from None
