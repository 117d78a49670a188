"""Type stubs of meshmark._core, the pybind11 extension (src/module.cpp,
src/gltf_bindings.cpp). Use the meshmark package rather than this module: it
checks and converts arguments that the extension only accepts in one form."""

from __future__ import annotations

import os
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, "os.PathLike[str]"]
_Positions = npt.NDArray[np.float64]  # (n, 3), C-contiguous
_Faces = npt.NDArray[np.uint32]  # (f, 3), C-contiguous
_Bytes = Union[bytes, bytearray, memoryview]

__version__: str
version_info: Tuple[int, int, int]
HAVE_CLI: bool
HAVE_GLTF: bool

def status_name(code: int) -> str: ...
def set_log_callback(callback: Optional[Callable[[str], None]]) -> None: ...
def set_limits(
    max_file_bytes: int = 0,
    max_vertices: int = 0,
    max_faces: int = 0,
    max_polygon_vertices: int = 0,
    max_vertex_faces: int = 0,
    max_json_depth: int = 0,
    max_record_bytes: int = 0,
    max_record_patches: int = 0,
) -> None: ...

class Params:
    sigma: float
    growing_fraction: float
    min_patch: float
    h: float
    alpha: float
    beta: float
    max_iterations: int
    min_psnr: float
    alpha_detect: float
    deformation: str  # 'superposed' (default) or 'joint'
    def __init__(self) -> None: ...
    def to_dict(self) -> Dict[str, Union[float, str]]: ...

class Record:
    """meshmark::Record: what detection and recovery need (the JSON text is the interchange format)."""

    def __init__(self) -> None: ...
    @staticmethod
    def from_json(text: str) -> Record: ...
    def to_json(self) -> str: ...
    @staticmethod
    def load(path: _Path) -> Record: ...
    def save(self, path: _Path) -> None: ...
    @property
    def format_version(self) -> int: ...
    @property
    def signer(self) -> str:
        """The signer's key fingerprint ('ed25519:' + 16 hex digits), or 'unsigned'."""
    @property
    def signer_key(self) -> str: ...
    @property
    def original(self) -> str:
        """SHA-512 (hex) of the original's welded geometry, which the keys are bound to."""
    @property
    def key_proof(self) -> str:
        """The signer's signature of the commitment the keys come from (signed embeds), or ''."""
    @property
    def params(self) -> Params: ...
    @property
    def bits(self) -> str: ...
    @property
    def mask(self) -> str: ...
    @property
    def parity(self) -> List[str]:
        """Parity checks carried by the carriers beyond one per payload bit (row k: '1' at the payload
        bits check k adds up); empty in format 4 records."""
    @property
    def codeword(self) -> str:
        """The payload followed by each parity check's value; a carrier's payload_bit indexes it."""
    @property
    def seed(self) -> int: ...
    @property
    def anchors(self) -> Tuple[int, int, int]: ...
    @property
    def diag_over_sqrt_area(self) -> float: ...
    @property
    def anchor_length(self) -> float: ...
    @property
    def vertex_count(self) -> int: ...
    @property
    def face_count(self) -> int: ...
    @property
    def psnr(self) -> float: ...
    @property
    def patches(self) -> List[Dict[str, Any]]:
        """Per carrier, as in the record's JSON (docs/record-format.md): salient, salient_marked, gain, area,
        dist, centre, radius, window_area, boundary_clearance, centre_vertex, payload_bit, embedded and
        shape ({hops, count, sums}); the optional fields are absent where the record has none."""
    def __eq__(self, other: object) -> bool: ...

class Report:
    """meshmark::Report: the detector's verdict (the same fields as `meshmark detect --json`)."""

    @property
    def detected(self) -> bool:
        """p_value <= the detector's alpha (verdict "detected")."""
    @property
    def verdict(self) -> str:
        """"detected" (p <= alpha), "probable" (p <= 10 alpha: at most 10 alpha for an unmarked mesh) or "not found"."""
    @property
    def signer(self) -> str:
        """The record's signer (Record.signer), whose signature verified."""
    @property
    def bits(self) -> str:
        """Payload bits decoded from the carriers' votes, '?' where none read."""
    @property
    def expected_bits(self) -> str: ...
    @property
    def ber(self) -> float:
        """(wrong + unread) payload bits / payload bits."""
    @property
    def ber_read(self) -> float:
        """wrong / read bits."""
    @property
    def p_value(self) -> float:
        """The decision's p-value: local_p_value, or with a global layer min(1, 2 min(local, global))."""
    @property
    def local_p_value(self) -> float:
        """P(an unmarked mesh agrees with at least carriers_correct of carriers_read carriers)."""
    @property
    def global_layer(self) -> bool:
        """The record has a global layer (docs/method.md §8); the global_* fields are its reading."""
    @property
    def global_intact(self) -> bool:
        """Its pairs moved as a mark moves them (decided without the key); if not, p_value is local_p_value."""
    @property
    def global_area_shift(self) -> float:
        """Half the L1 distance of its bins' area shares from the original's equal shares (a crop moves it)."""
    @property
    def global_p_value(self) -> float:
        """P(Bin(global_carriers_read, 1/2) >= global_carriers_correct)."""
    @property
    def global_carrier_bits(self) -> str:
        """Each global carrier's reading, '?' where it gives no sign."""
    @property
    def global_carriers_read(self) -> int: ...
    @property
    def global_carriers_correct(self) -> int: ...
    @property
    def carrier_bits(self) -> str:
        """Each record patch's (carrier's) own reading, '?' where unread."""
    @property
    def carriers_read(self) -> int: ...
    @property
    def carriers_correct(self) -> int: ...
    @property
    def hinted(self) -> int:
        """Windows read at the record's vertex indices (re-posed copy that kept the vertex order)."""
    @property
    def reshaped(self) -> int:
        """Of a re-posed copy's windows, those left unread because the pose changed their shape."""
    @property
    def patches(self) -> int:
        """Significant patches found on the suspect."""
    @property
    def matched(self) -> int: ...
    @property
    def located(self) -> int: ...
    @property
    def registered(self) -> bool: ...
    @property
    def offset(self) -> float: ...
    @property
    def per_patch(self) -> List[Dict[str, Any]]:
        """Per record patch (carrier): index, found_patch, salient_record, salient_found,
        relative_change, match_cost, located, payload_bit, bit, expected (as in to_json)."""
    def to_json(self) -> str: ...
    def to_dict(self) -> Dict[str, Any]:
        """The report as the CLI's --json and WASM give it (the global layer under "global")."""

class Analysis:
    """meshmark::Analysis: intermediate results for info, plots and debugging."""

    @property
    def vertex_count(self) -> int: ...
    @property
    def face_count(self) -> int: ...
    @property
    def welded_vertex_count(self) -> int: ...
    @property
    def used_face_count(self) -> int: ...
    @property
    def components(self) -> int: ...
    @property
    def boundary_edges(self) -> int: ...
    @property
    def nonmanifold_edges(self) -> int: ...
    @property
    def capacity(self) -> int: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def curvature(self) -> npt.NDArray[np.float64]:
        """Per input vertex."""
    @property
    def patch_labels(self) -> npt.NDArray[np.int32]:
        """Per input vertex: -1, or the index of its patch (embedding order)."""
    @property
    def patches(self) -> List[Dict[str, Any]]:
        """Significant patches in embedding order: vertices (uint32 array), salient, area, representative."""
    @property
    def order(self) -> npt.NDArray[np.uint32]:
        """Representative vertex of each patch, in embedding order."""

def embed(
    positions: _Positions, faces: _Faces, bits: str, nbits: int, seed: int, params: Params, carriers: int = 0,
    target_psnr: float = 0.0, avoid_centres: Sequence[int] = ..., global_layer: bool = True, signing_key: str = "",
) -> Tuple[_Positions, Record, float, int, List[str]]: ...
def keygen() -> Tuple[str, str]: ...
def key_fingerprint(public_key_text: str) -> str: ...
def detect(positions: _Positions, faces: _Faces, record: Record, alpha: float = ...) -> Report: ...
def recover(positions: _Positions, faces: _Faces, record: Record, alpha: float = ...) -> Tuple[_Positions, Report]: ...
def analyze(positions: _Positions, faces: _Faces, params: Params) -> Analysis: ...
def psnr(original: _Positions, faces: _Faces, other: _Positions) -> float: ...

class Document:
    """meshmark::io::Document: a model file (OBJ/PLY/OFF/STL) read by the core."""

    @staticmethod
    def read(path: _Path) -> Document: ...
    @staticmethod
    def read_memory(data: bytes, format: str = "", name: str = "") -> Document:
        """A document from a file's bytes (format by name, or sniffed when empty)."""
    @staticmethod
    def handles(path: _Path) -> bool: ...
    @property
    def vertices(self) -> _Positions: ...
    @property
    def faces(self) -> _Faces: ...
    @property
    def vertex_count(self) -> int: ...
    @property
    def face_count(self) -> int: ...
    def write(self, path: _Path, positions: _Positions) -> None: ...
    def encode(self, path: _Path, positions: _Positions) -> bytes: ...
    @property
    def source_path(self) -> str: ...
    @property
    def format(self) -> str: ...

def read_file(path: _Path) -> bytes: ...
def write_file_atomic(path: _Path, data: bytes) -> None: ...
def remove_outputs_on_sigterm() -> None: ...
def publish(files: List[Tuple[_Path, bytes]], overwrite: bool = True, protect: List[_Path] = ...) -> None:
    """Writes the (path, bytes) pairs through the core's output writer, published together."""
def cli_main(argv: List[str]) -> int:
    """Runs the meshmark command-line program in this process (argv[0] is the program name)."""

# ---- glTF (present when HAVE_GLTF)

class GltfAsset:
    @staticmethod
    def read_file(path: _Path) -> GltfAsset: ...
    @staticmethod
    def read_memory(data: _Bytes) -> GltfAsset: ...
    @property
    def meshes(self) -> List[Dict[str, Any]]: ...
    @property
    def mesh_count(self) -> int: ...
    def mesh_vertices(self, index: int) -> _Positions: ...
    def mesh_faces(self, index: int) -> _Faces: ...
    @property
    def had_draco(self) -> bool: ...
    def encode(
        self, positions: List[Any], format: str = "glb", draco_qp: int = 0, no_draco: bool = False
    ) -> bytes: ...
    def write_file(
        self, path: _Path, positions: List[Any], draco_qp: int = 0, no_draco: bool = False
    ) -> Dict[str, int]: ...
    def encode_files(self, path: _Path, positions: List[Any]) -> List[Tuple[str, bytes]]: ...
    @property
    def source_files(self) -> List[str]: ...

class AssetReport:
    @property
    def detected(self) -> bool: ...
    @property
    def verdict(self) -> str:
        """The asset's graded verdict, as Report.verdict, on overall.p_value and alpha."""
    @property
    def signer(self) -> str: ...
    @property
    def overall(self) -> Report: ...
    @property
    def bits(self) -> str: ...
    @property
    def expected_bits(self) -> str: ...
    @property
    def ber(self) -> float: ...
    @property
    def ber_read(self) -> float: ...
    @property
    def p_value(self) -> float: ...
    @property
    def meshes(self) -> List[Dict[str, Any]]: ...
    def to_json(self) -> str: ...

def gltf_handles(path: _Path) -> bool: ...
def gltf_is_asset_record(json_text: str) -> bool: ...
def gltf_embed_file(
    input: _Path, output: _Path, bits: str, nbits: int, seed: int, params: Params,
    draco_qp: int = 0, no_draco: bool = False, verify: bool = True, target_psnr: float = 0.0,
    record_path: str = "", overwrite: bool = True, whole_asset: bool = False,
) -> Dict[str, Any]: ...
def gltf_embed_memory(
    data: _Bytes, format: str, bits: str, nbits: int, seed: int, params: Params,
    draco_qp: int = 0, no_draco: bool = False, verify: bool = True, target_psnr: float = 0.0,
    whole_asset: bool = False,
) -> Dict[str, Any]: ...
def gltf_detect_file(path: _Path, record_json: str, alpha: float = ...) -> AssetReport: ...
def gltf_detect_memory(data: _Bytes, record_json: str, alpha: float = ...) -> AssetReport: ...
def gltf_detect_surface(positions: _Positions, faces: _Faces, record_json: str, alpha: float = ...) -> AssetReport: ...
def gltf_recover_file(input: _Path, output: _Path, record_json: str) -> AssetReport: ...
def gltf_recover_memory(data: _Bytes, record_json: str, format: str = "glb") -> Tuple[bytes, AssetReport]: ...
def gltf_info_file(path: _Path, params: Params) -> Dict[str, Any]: ...
def gltf_info_memory(data: _Bytes, params: Params) -> Dict[str, Any]: ...
