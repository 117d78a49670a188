"""glTF 2.0 assets (.glb / .gltf, Draco, quantized): whole-asset marking with
asset records, over the core's glTF path (libmeshmark gltf.hpp).

An asset may hold several meshes; each usable one is marked with the same
payload, and the asset record (JSON, ``"kind": "meshmark-asset-record"``)
carries one record per marked mesh. These are the functions the CLI runs for
.glb/.gltf files; the ``*_bytes`` forms work on bytes in memory.

For one mesh of an asset as numpy arrays, use ``meshmark.load(path, mesh=k)``.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Optional, Tuple

import numpy as np

from . import _core
from ._api import DEFAULT_NBITS, make_params, target_value
from ._convert import bits_string, fspath, mesh_arrays, seed_value
from ._errors import InvalidInputError

__all__ = [
    "available",
    "read_asset",
    "embed_file",
    "embed_bytes",
    "detect_file",
    "detect_bytes",
    "detect_mesh",
    "recover_file",
    "recover_bytes",
    "info_file",
    "info_bytes",
    "is_asset_record",
]


def available() -> bool:
    """True if this build has the glTF path."""
    return bool(getattr(_core, "HAVE_GLTF", False))


def _need() -> None:
    if not available():
        raise InvalidInputError("this build of meshmark has no glTF support")


def _payload(bits: Any, nbits: Optional[int]) -> Tuple[str, int]:
    b = bits_string(bits)
    n = nbits if nbits is not None else (len(b) if b else DEFAULT_NBITS)
    if isinstance(n, bool) or not isinstance(n, int) or n <= 0:
        raise InvalidInputError(f"nbits must be a positive integer, got {nbits!r}")
    if b and len(b) != n:
        raise InvalidInputError(f"bits has {len(b)} bits but nbits is {n}")
    return b, n


def _record_text(record: Any) -> str:
    """An asset record as JSON text, from the text itself, bytes or a path."""
    if isinstance(record, bytes):
        return record.decode("utf-8", errors="replace")
    if isinstance(record, str) and record.lstrip().startswith("{"):
        return record
    if isinstance(record, (str, os.PathLike)):
        return _core.read_file(fspath(record)).decode("utf-8", errors="replace")
    if isinstance(record, dict):
        return json.dumps(record)
    raise InvalidInputError(
        f"record must be the asset record's JSON text, bytes or a path, got {type(record).__name__}"
    )


def is_asset_record(record: Any) -> bool:
    """True if the JSON text (or file) is an asset record rather than a mesh record."""
    _need()
    return bool(_core.gltf_is_asset_record(_record_text(record)))


def read_asset(source: Any) -> Any:
    """A GltfAsset from a path or from .glb/.gltf bytes: .meshes lists each mesh
    (welded vertices, faces, primitives, Draco/quantized/skinned flags, why unusable)."""
    _need()
    if isinstance(source, (bytes, bytearray, memoryview)):
        return _core.GltfAsset.read_memory(source)
    return _core.GltfAsset.read_file(fspath(source))


def embed_file(
    src: Any,
    dst: Any,
    bits: Any = None,
    seed: Optional[int] = None,
    *,
    nbits: Optional[int] = None,
    record: Any = None,
    draco_qp: int = 0,
    no_draco: bool = False,
    verify: bool = True,
    target_psnr: Optional[float] = None,
    whole_asset: bool = False,
    overwrite: bool = False,
    **params: Any,
) -> Dict[str, Any]:
    """Marks every usable mesh of the asset src into dst (format by extension).

    Returns a dict: record_json (the asset record), summary_json, meshes
    (per-mesh outcome: marked, reason, psnr, verify_ber, ...), stats, and
    whole_asset / psnr / capacity. With ``record=PATH`` the asset record is
    also written there, published with the output and before it (the marked
    asset never exists without it). An existing output or record is an error
    unless ``overwrite=True`` (as the CLI's --force); the input's own files
    are never replaced. Where no mesh alone holds the payload the meshes are
    marked together as one surface (``whole_asset=True`` always does).
    target_psnr: each mesh's distortion budget in dB, as for meshmark.embed
    (the re-quantization check of Draco output may strengthen a mark beyond it).
    No output is written on failure."""
    _need()
    b, n = _payload(bits, nbits)
    return _core.gltf_embed_file(
        fspath(src), fspath(dst), b, n, seed_value(seed), make_params(**params), int(draco_qp), bool(no_draco),
        bool(verify), target_value(target_psnr), fspath(record) if record is not None else "",
        bool(overwrite), bool(whole_asset),
    )


def embed_bytes(
    data: Any,
    format: str = "glb",
    bits: Any = None,
    seed: Optional[int] = None,
    *,
    nbits: Optional[int] = None,
    draco_qp: int = 0,
    no_draco: bool = False,
    verify: bool = True,
    target_psnr: Optional[float] = None,
    whole_asset: bool = False,
    **params: Any,
) -> Dict[str, Any]:
    """embed_file on bytes: the result dict has 'output' (the marked asset's bytes)."""
    _need()
    b, n = _payload(bits, nbits)
    return _core.gltf_embed_memory(
        data, format, b, n, seed_value(seed), make_params(**params), int(draco_qp), bool(no_draco), bool(verify),
        target_value(target_psnr), bool(whole_asset),
    )


def detect_file(path: Any, record: Any, *, alpha: float = 1e-3) -> Any:
    """AssetReport: .detected, .overall (a Report), .meshes (per record entry).
    ``alpha``: the detector's threshold on the asset's p-value."""
    _need()
    return _core.gltf_detect_file(fspath(path), _record_text(record), float(alpha))


def detect_bytes(data: Any, record: Any, *, alpha: float = 1e-3) -> Any:
    _need()
    return _core.gltf_detect_memory(data, _record_text(record), float(alpha))


def detect_mesh(vertices: Any, faces: Any = None, record: Any = None, *, alpha: float = 1e-3) -> Any:
    """AssetReport of an asset record read on one mesh: (vertices, faces), a
    trimesh.Trimesh, a meshmark.Mesh or a trimesh.Scene (its meshes placed and
    merged), e.g. an OBJ export of the asset. ``detect_mesh(mesh, record)``
    works too."""
    _need()
    if record is None and faces is not None and not isinstance(faces, (np.ndarray, list, tuple)):
        faces, record = None, faces
    v, f = mesh_arrays(vertices, faces)
    return _core.gltf_detect_surface(v, f, _record_text(record), float(alpha))


def recover_file(src: Any, dst: Any, record: Any) -> Any:
    """Restores the meshes whose mark is detected into dst; returns the AssetReport.
    Raises NotDetectedError if none is."""
    _need()
    return _core.gltf_recover_file(fspath(src), fspath(dst), _record_text(record))


def recover_bytes(data: Any, record: Any, format: str = "glb") -> Tuple[bytes, Any]:
    _need()
    return _core.gltf_recover_memory(data, _record_text(record), format)


def info_file(path: Any, **params: Any) -> Dict[str, Any]:
    """Per mesh: primitives, vertices, faces, Draco/quantized/skinned, patches, capacity, why unusable."""
    _need()
    return _core.gltf_info_file(fspath(path), make_params(**params))


def info_bytes(data: Any, **params: Any) -> Dict[str, Any]:
    _need()
    return _core.gltf_info_memory(data, make_params(**params))
