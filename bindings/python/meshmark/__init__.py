"""meshmark: robust invisible watermarks for triangle meshes (Python package).

numpy first::

    import meshmark
    marked, record = meshmark.embed(vertices, faces, bits="101100111000", seed=7)
    report = meshmark.detect(marked, faces, record)     # report.detected, .ber, .p_value, ...
    restored = meshmark.recover(marked, faces, record)
    record.save("model.record.json")

vertices: float64 (n, 3); faces: any integer dtype (f, 3). A trimesh.Trimesh
(or a meshmark.Mesh from meshmark.load) is accepted wherever (vertices,
faces) is. Errors are meshmark.Error subclasses carrying the core's message.
"""

from . import _errors
from ._errors import (
    CapacityError,
    Error,
    FileError,
    InvalidInputError,
    MeshmarkWarning,
    NotDetectedError,
    RecordError,
)
from . import _core
from ._core import set_limits
from ._log import logger, set_log_callback
from ._api import (
    PARAM_NAMES,
    Analysis,
    Params,
    Record,
    Report,
    as_record,
    detect,
    embed,
    info,
    keygen,
    make_params,
    psnr,
    recover,
)
from .io import FORMATS, Mesh, load, save
from . import batch, gltf, io
from .batch import embed_dir

__version__ = _core.__version__

__all__ = [
    "set_limits",
    "set_log_callback",
    "logger",
    "embed",
    "detect",
    "recover",
    "keygen",
    "info",
    "psnr",
    "load",
    "save",
    "embed_dir",
    "Mesh",
    "Record",
    "Report",
    "Analysis",
    "Params",
    "PARAM_NAMES",
    "FORMATS",
    "make_params",
    "as_record",
    "Error",
    "InvalidInputError",
    "CapacityError",
    "RecordError",
    "NotDetectedError",
    "FileError",
    "MeshmarkWarning",
    "batch",
    "gltf",
    "io",
    "__version__",
]
