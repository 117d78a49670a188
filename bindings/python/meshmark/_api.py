"""The numpy-first API over the extension: embed, detect, recover, info, psnr."""

from __future__ import annotations

import os
import warnings
from typing import Any, Optional, Tuple

import numpy as np

from . import _core
from ._convert import (
    bits_string,
    vertex_indices,
    is_meshlike,
    like_input,
    mesh_arrays,
    seed_value,
    vertices_array,
)
from ._errors import InvalidInputError, MeshmarkWarning, RecordError

Record = _core.Record
Report = _core.Report
Analysis = _core.Analysis
Params = _core.Params

#: names accepted as **params (meshmark::Params)
PARAM_NAMES = tuple(Params().to_dict().keys())
_INT_PARAMS = {"max_iterations"}
#: parameters whose value is a name (the choices are the core's)
_STR_PARAMS = {"deformation": ("superposed", "joint")}

#: payload length when neither bits nor nbits is given (the core's default)
DEFAULT_NBITS = 12


def make_params(**params: Any) -> Params:
    """A meshmark Params from keyword arguments (the defaults for the rest)."""
    p = Params()
    for name, value in params.items():
        if name not in PARAM_NAMES:
            raise InvalidInputError(
                f"unknown parameter {name!r}; the parameters are: {', '.join(PARAM_NAMES)}"
            )
        if name in _STR_PARAMS:
            if value not in _STR_PARAMS[name]:
                raise InvalidInputError(
                    f"parameter {name} must be one of {', '.join(map(repr, _STR_PARAMS[name]))}, got {value!r}"
                )
            setattr(p, name, value)
            continue
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InvalidInputError(f"parameter {name} must be a number, got {value!r}")
        if name in _INT_PARAMS:
            if int(value) != value:
                raise InvalidInputError(f"parameter {name} must be an integer, got {value!r}")
            value = int(value)
        else:
            value = float(value)
            if not np.isfinite(value):
                raise InvalidInputError(f"parameter {name} must be finite, got {value!r}")
        setattr(p, name, value)
    return p


def as_record(record: Any) -> Record:
    """A Record from a Record, its JSON text (str or bytes) or a path to a record file."""
    if isinstance(record, Record):
        return record
    if record is None:
        raise InvalidInputError("record is missing")
    if not isinstance(record, (str, bytes, os.PathLike)):
        raise InvalidInputError(
            f"record must be a meshmark.Record, its JSON text or a path, got {type(record).__name__}"
        )
    text = record.decode("utf-8", errors="replace") if isinstance(record, bytes) else record
    try:
        if isinstance(text, str) and text.lstrip().startswith("{"):
            return Record.from_json(text)
        return Record.load(text)
    except RecordError:
        _refuse_asset_record(text)
        raise


def _refuse_asset_record(record: Any) -> None:
    """Points an asset record given where a mesh record belongs to meshmark.gltf."""
    if not getattr(_core, "HAVE_GLTF", False):
        return
    if isinstance(record, str) and record.lstrip().startswith("{"):
        text = record
    else:
        text = _core.read_file(os.fspath(record)).decode("utf-8", errors="replace")
    if _core.gltf_is_asset_record(text):
        raise RecordError(
            "this is an asset record (the marks of a glTF asset): read a mesh with "
            "meshmark.gltf.detect_mesh(mesh, record), an asset with meshmark.gltf.detect_file(path, record)"
        )


def _is_array_like(obj: Any) -> bool:
    return isinstance(obj, (np.ndarray, list, tuple))


def _warn(messages: Any) -> None:
    for w in messages:
        warnings.warn(str(w), MeshmarkWarning, stacklevel=3)


def target_value(target_psnr: Any) -> float:
    """The core's target_psnr: 0.0 for None, else a PSNR in dB above 0."""
    if target_psnr is None:
        return 0.0
    if isinstance(target_psnr, bool) or not isinstance(target_psnr, (int, float, np.integer, np.floating)) \
            or not target_psnr > 0:
        raise InvalidInputError(f"target_psnr must be a PSNR in dB above 0, got {target_psnr!r}")
    return float(target_psnr)


def embed(
    vertices: Any,
    faces: Any = None,
    bits: Any = None,
    seed: Optional[int] = None,
    *,
    nbits: Optional[int] = None,
    carriers: Optional[int] = None,
    target_psnr: Optional[float] = None,
    avoid_centres: Any = None,
    global_layer: bool = True,
    signing_key: Any = None,
    **params: Any,
) -> Tuple[Any, Record]:
    """Embeds a watermark; returns (marked, record).

    vertices: float64 (n, 3) (other real dtypes are converted); faces: any
    integer dtype, (f, 3). A trimesh.Trimesh or meshmark.Mesh may stand for
    both, as ``embed(mesh, bits=...)``; ``marked`` then comes back as a new
    object of the same kind, else as a new (n, 3) float64 array with the
    input's vertex order. Inputs are never modified.

    bits: '0'/'1' string or sequence of 0/1; None draws ``nbits`` random
    bits (default 12) from ``seed``. seed None: the core picks one and
    stores it in the record. carriers: the most patches carrying the payload
    (None: up to two per bit as capacity allows; ``len(bits)``: one per
    bit, the paper's). target_psnr: a distortion budget in dB: the
    strongest mark (h up to 11.4 x params' h) whose PSNR is at least this,
    or a weaker one where the h mark is below it; ``record.params.h`` is the
    strength chosen (None: h as given). avoid_centres: vertex indices (of
    the mesh as embed welds it, i.e. ``record.patches[i].centre_vertex`` of
    an earlier mark of the same mesh); patches whose window is centred at
    one of them carry no bit, e.g. the carriers an attack you expect broke.
    global_layer: the second, resampling-invariant layer (docs/method.md
    §8) under the patches; False: the patches alone, as before 2026-12-22
    (with target_psnr, the patches get the target + 3 dB, the layer the rest).
    signing_key: a secret key file (``meshmark keygen``; a path) that signs
    the record (docs/claims.md); None: an unsigned record.
    **params: meshmark Params fields (sigma, h, min_psnr, ...).
    """
    template = vertices
    if is_meshlike(vertices) and faces is not None and not _is_array_like(faces):
        # embed(mesh, "1011", seed) -- the second positional argument is the payload
        vertices, faces, bits, seed = vertices, None, faces, bits if seed is None else seed
    v, f = mesh_arrays(vertices, faces)
    b = bits_string(bits)
    if nbits is None:
        n = len(b) if b else DEFAULT_NBITS
    else:
        if isinstance(nbits, bool) or not isinstance(nbits, (int, np.integer)) or nbits <= 0:
            raise InvalidInputError(f"nbits must be a positive integer, got {nbits!r}")
        n = int(nbits)
        if b and len(b) != n:
            raise InvalidInputError(f"bits has {len(b)} bits but nbits is {n}")
    p = make_params(**params)
    c = 0
    if carriers is not None:
        if isinstance(carriers, bool) or not isinstance(carriers, (int, np.integer)) or carriers < n:
            raise InvalidInputError(f"carriers must be an integer of at least the {n} payload bits, got {carriers!r}")
        c = int(carriers)
    avoid = [] if avoid_centres is None else vertex_indices(avoid_centres, len(v), "avoid_centres")
    if not isinstance(global_layer, bool):
        raise InvalidInputError(f"global_layer must be True or False, got {global_layer!r}")
    key = "" if signing_key is None else _key_text(signing_key)
    positions, record, _psnr, _iterations, warns = _core.embed(v, f, b, n, seed_value(seed), p, c,
                                                               target_value(target_psnr), avoid, global_layer, key)
    _warn(warns)
    return like_input(template, positions), record


def _key_text(path: Any) -> str:
    """The text of a key file named by a path."""
    try:
        with open(os.fspath(path), encoding="ascii") as f:
            return f.read(4096)
    except (OSError, TypeError, UnicodeDecodeError) as e:
        raise InvalidInputError(f"signing_key: cannot read the key file {path!r}: {e}") from None


def keygen(secret_path: Any, public_path: Any = None) -> str:
    """Writes a fresh Ed25519 key pair (docs/claims.md): the secret key file,
    created readable by its owner only, and the public key file (default
    ``secret_path + '.pub'``); refuses to replace either. Returns the key's
    fingerprint."""
    secret_text, public_text = _core.keygen()
    secret_path = os.fspath(secret_path)
    public_path = secret_path + ".pub" if public_path is None else os.fspath(public_path)
    for p in (secret_path, public_path):
        if os.path.lexists(p):
            raise InvalidInputError(f"keygen: {p} exists: refusing to replace it")
    fd = os.open(secret_path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w", encoding="ascii") as f:
        f.write(secret_text)
    with open(public_path, "x", encoding="ascii") as f:
        f.write(public_text)
    return _core.key_fingerprint(public_text)


def detect(vertices: Any, faces: Any = None, record: Any = None, *, alpha: float = 1e-3) -> Report:
    """Reads the watermark of ``record`` on a suspect mesh; returns a Report.

    ``detect(vertices, faces, record)`` or ``detect(mesh, record)``. The
    record may be a Record, its JSON text or a path to a record file.
    ``alpha`` is the detector's threshold: detected iff the p-value is at
    most it (in (0, 1)); nothing in the record changes it.
    """
    if record is None and is_meshlike(vertices) and faces is not None and not _is_array_like(faces):
        faces, record = None, faces
    v, f = mesh_arrays(vertices, faces)
    return _core.detect(v, f, as_record(record), float(alpha))


def recover(
    vertices: Any, faces: Any = None, record: Any = None, *, alpha: float = 1e-3, return_report: bool = False
) -> Any:
    """Semi-reversal: the mesh with the watermark taken out, from the marked
    mesh and its record. Raises NotDetectedError when the record's mark is
    not on the mesh (detect's decision at ``alpha``). With
    return_report=True returns (restored, report)."""
    template = vertices
    if record is None and is_meshlike(vertices) and faces is not None and not _is_array_like(faces):
        faces, record = None, faces
    v, f = mesh_arrays(vertices, faces)
    positions, report = _core.recover(v, f, as_record(record), float(alpha))
    restored = like_input(template, positions)
    return (restored, report) if return_report else restored


def info(vertices: Any, faces: Any = None, **params: Any) -> Analysis:
    """The core's analysis: capacity (bits), patches (embedding order, each
    with its vertices, salient value, area, representative vertex), per-vertex
    curvature, per-vertex patch labels (-1 outside patches), order
    (representative vertex of each patch, in embedding order), and mesh
    statistics (welded vertices, components, boundary/non-manifold edges)."""
    v, f = mesh_arrays(vertices, faces)
    analysis = _core.analyze(v, f, make_params(**params))
    return analysis


def psnr(a: Any, b: Any, faces: Any = None) -> float:
    """PSNR of b against a, in dB (paper §4.4: 20 log10(diag(a) / RMSE)); inf when equal.

    ``psnr(a, b, faces)`` with vertex arrays, or ``psnr(mesh_a, mesh_b)`` /
    ``psnr(mesh_a, b)`` with mesh-like objects (faces taken from a)."""
    if faces is None and is_meshlike(a):
        va, f = mesh_arrays(a)
    else:
        va, f = mesh_arrays(a, faces)
    vb = vertices_array(b.vertices if is_meshlike(b) else b, "b")
    if vb.shape != va.shape:
        raise InvalidInputError(f"a and b differ in shape: {va.shape} and {vb.shape}")
    return float(_core.psnr(va, f, vb))
