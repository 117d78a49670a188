"""Attacks on triangle meshes for the robustness evaluation (issue 4).

Every attack is a function ``attack(V, F, strength, seed) -> (V2, F2)``:

* ``V`` is an (n, 3) float array of positions, ``F`` an (m, 3) integer array
  of vertex indices; neither is modified.
* ``strength`` is in the unit named in the function's docstring (fractions,
  not percent: 0.0002 is the paper's "0.02 %").
* ``seed`` fixes every random choice: the same inputs and seed give the same
  output, bit for bit, on the same machine and library versions.

Where an established library does the job it is used: trimesh (Laplacian
filter, midpoint subdivision), pymeshlab (quadric edge collapse, Loop
subdivision, isotropic remeshing), fast-simplification (the benchmark's
edge-collapse simplification), libigl (ARAP), DracoPy or Debian's
draco_encoder/draco_decoder (Draco), scipy (random rotations, graph
distances), numpy for the rest (noise, quantization, similarity, reordering,
plane crops, linear blend skinning).

The benchmark definitions follow Wang, Lavoue, Denis, Baskurt, "A benchmark
for 3D mesh watermarking" (SMI 2010), as stated in issue 4.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

Mesh = Tuple[np.ndarray, np.ndarray]


# --------------------------------------------------------------- helpers
def as_mesh(V, F, where: str = "mesh") -> Mesh:
    """Checks and converts (V, F); raises ValueError naming what is wrong."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    if V.ndim != 2 or V.shape[1] != 3:
        raise ValueError(f"{where}: vertices must be an (n, 3) array, got shape {V.shape}")
    if F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"{where}: faces must be an (m, 3) array, got shape {F.shape}")
    if len(V) == 0 or len(F) == 0:
        raise ValueError(f"{where}: empty mesh ({len(V)} vertices, {len(F)} faces)")
    if not np.issubdtype(F.dtype, np.integer):
        raise ValueError(f"{where}: faces must be integers, got {F.dtype}")
    if not np.all(np.isfinite(V)):
        bad = int(np.argwhere(~np.isfinite(V))[0][0])
        raise ValueError(f"{where}: vertex {bad} has a non-finite coordinate")
    if F.min() < 0 or F.max() >= len(V):
        raise ValueError(f"{where}: face index out of range [0, {len(V)}): min {F.min()}, max {F.max()}")
    return V, F.astype(np.int64)


def rng_of(seed) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(seed)


def bbox_diagonal(V) -> float:
    V = np.asarray(V, dtype=np.float64)
    return float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))


def mean_centroid_distance(V) -> float:
    """The benchmark's d-bar: mean distance of the vertices to their centre."""
    V = np.asarray(V, dtype=np.float64)
    return float(np.linalg.norm(V - V.mean(axis=0), axis=1).mean())


def face_areas(V, F) -> np.ndarray:
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def unique_edges(F) -> np.ndarray:
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    e.sort(axis=1)
    return np.unique(e, axis=0)


def mean_edge_length(V, F) -> float:
    e = unique_edges(F)
    return float(np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1).mean())


def compact(V, F, keep_faces) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Keeps the faces selected by the mask and the vertices they use.

    Returns (V2, F2, old_index) with old_index[i] the input index of V2[i]."""
    F2 = F[keep_faces]
    used = np.unique(F2)
    remap = np.full(len(V), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return V[used].copy(), remap[F2], used


def weld(V, F) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merges vertices of identical position (UV/normal seams) and drops the
    faces that become degenerate. Returns (V2, F2, first) with first[i] the
    input index V2[i] was taken from."""
    V, F = as_mesh(V, F)
    _, first, inv = np.unique(V, axis=0, return_index=True, return_inverse=True)
    inv = inv.reshape(-1)
    order = np.argsort(first, kind="stable")      # keep the input's vertex order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    F2 = rank[inv[F]]
    ok = (F2[:, 0] != F2[:, 1]) & (F2[:, 1] != F2[:, 2]) & (F2[:, 2] != F2[:, 0])
    return V[first[order]].copy(), F2[ok], first[order]


def _trimesh(V, F):
    import trimesh

    return trimesh.Trimesh(vertices=V, faces=F, process=False, validate=False)


def _meshset(V, F):
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.ascontiguousarray(V, dtype=np.float64),
                               face_matrix=np.ascontiguousarray(F, dtype=np.int32)))
    return ms


def _from_meshset(ms) -> Mesh:
    m = ms.current_mesh()
    return (np.asarray(m.vertex_matrix(), dtype=np.float64).copy(),
            np.asarray(m.face_matrix(), dtype=np.int64).copy())


def _rotation(axis, angle_rad) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    return Rotation.from_rotvec(axis * angle_rad).as_matrix()


def _random_unit(rng) -> np.ndarray:
    while True:
        d = rng.normal(size=3)
        n = np.linalg.norm(d)
        if n > 1e-9:
            return d / n


# --------------------------------------------------------------- similarity, reordering
def similarity(V, F, strength: float = 1.0, seed=0) -> Mesh:
    """Random rotation (uniform on SO(3)), uniform scale ``strength``
    (the benchmark uses 0.1-10), translation uniform in +-5 d-bar per axis."""
    from scipy.spatial.transform import Rotation

    V, F = as_mesh(V, F)
    if not strength > 0:
        raise ValueError(f"similarity: scale must be > 0, got {strength}")
    rng = rng_of(seed)
    R = Rotation.random(random_state=np.random.RandomState(rng.integers(2**31))).as_matrix()
    t = rng.uniform(-5.0, 5.0, size=3) * mean_centroid_distance(V)
    return (float(strength) * V) @ R.T + t, F.copy()


def reorder(V, F, strength: float = 1.0, seed=0) -> Mesh:
    """Random permutation of the vertices and of the faces, and a random
    cyclic rotation of each face's corners (orientation is kept)."""
    V, F = as_mesh(V, F)
    rng = rng_of(seed)
    perm = rng.permutation(len(V))            # new vertex i is old vertex perm[i]
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(V))
    F2 = inv[F][rng.permutation(len(F))]
    shift = rng.integers(0, 3, size=len(F2))
    idx = (np.arange(3)[None, :] + shift[:, None]) % 3
    F2 = np.take_along_axis(F2, idx, axis=1)
    return V[perm].copy(), F2


# --------------------------------------------------------------- noise
def noise_gaussian(V, F, strength: float, seed=0) -> Mesh:
    """The paper's noise: i.i.d. Gaussian per coordinate with standard
    deviation ``strength`` x bounding-box diagonal (paper: 0.0002-0.0012)."""
    V, F = as_mesh(V, F)
    rng = rng_of(seed)
    sigma = float(strength) * bbox_diagonal(V)
    return V + rng.normal(0.0, sigma, size=V.shape), F.copy()


def noise_uniform(V, F, strength: float, seed=0) -> Mesh:
    """The benchmark's noise: uniform in +-A d-bar per coordinate, A =
    ``strength`` (benchmark: 0.0005-0.005), d-bar the mean vertex distance
    to the centre."""
    V, F = as_mesh(V, F)
    rng = rng_of(seed)
    amp = float(strength) * mean_centroid_distance(V)
    return V + rng.uniform(-amp, amp, size=V.shape), F.copy()


# --------------------------------------------------------------- smoothing
def _laplacian_filter(V, F, lam: float, iterations: int) -> np.ndarray:
    import trimesh.smoothing

    m = _trimesh(V, F)
    L = trimesh.smoothing.laplacian_calculation(m, equal_weight=True)
    trimesh.smoothing.filter_laplacian(m, lamb=float(lam), iterations=int(iterations),
                                       implicit_time_integration=False,
                                       volume_constraint=False, laplacian_operator=L)
    return np.asarray(m.vertices, dtype=np.float64).copy()


def smooth_laplacian(V, F, strength: float, seed=0) -> Mesh:
    """The paper's smoothing (Table 3): one umbrella-Laplacian step that
    removes ``strength`` of each vertex's differential coordinate,
    v' = v - strength * (v - mean of neighbours) (paper: 0.05-0.40)."""
    V, F = as_mesh(V, F)
    if not 0 <= strength <= 1:
        raise ValueError(f"smooth_laplacian: strength must be in [0, 1], got {strength}")
    return _laplacian_filter(V, F, strength, 1), F.copy()


def smooth_umbrella(V, F, strength: int, seed=0, lam: float = 0.03) -> Mesh:
    """The benchmark's smoothing: ``strength`` iterations (5-50) of the
    umbrella Laplacian with deformation factor lambda = 0.03."""
    V, F = as_mesh(V, F)
    n = int(strength)
    if n < 0 or n != strength:
        raise ValueError(f"smooth_umbrella: iterations must be a non-negative integer, got {strength}")
    return _laplacian_filter(V, F, lam, n), F.copy()


# --------------------------------------------------------------- simplification
def _is_closed(F) -> bool:
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    e.sort(axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return bool(np.all(counts == 2))


def simplify_qem(V, F, strength: float, seed=0) -> Mesh:
    """The paper's simplification (QSlim-style quadric edge collapse, here
    MeshLab's): removes ``strength`` of the vertices (paper: 0.05-0.25).

    MeshLab targets a face count; on a closed mesh each collapse removes one
    vertex and two faces, so the target is F - 2 r V; one corrective pass
    brings the vertex count within 0.5 % of the request on open meshes too."""
    V, F = as_mesh(V, F)
    r = float(strength)
    if not 0 <= r < 1:
        raise ValueError(f"simplify_qem: fraction of vertices removed must be in [0, 1), got {r}")
    if r == 0:
        return V.copy(), F.copy()
    nv = len(np.unique(F))
    want = round(nv * (1 - r))
    boundary = not _is_closed(F)

    def run(target_faces):
        ms = _meshset(V, F)
        ms.meshing_decimation_quadric_edge_collapse(
            targetfacenum=int(max(4, target_faces)), preserveboundary=boundary,
            preservenormal=True, optimalplacement=True, planarquadric=True,
            qualitythr=0.3, autoclean=True)
        return _from_meshset(ms)

    target = len(F) - 2 * (nv - want)
    out = run(target)
    got = len(out[0])
    if abs(got - want) > 0.005 * nv:
        # faces per removed vertex, as measured on the first pass
        per = (len(F) - len(out[1])) / max(1, nv - got)
        out = run(len(F) - per * (nv - want))
    return out


def simplify_benchmark(V, F, strength: float, seed=0) -> Mesh:
    """The benchmark's simplification: edge collapse removing ``strength``
    of the edges (benchmark: 0.10-0.70), with fast-simplification (a
    quadric-error edge collapser; the benchmark used Lindstrom-Turk's
    cost, not available in Python). On a closed mesh the edge count is 3F/2,
    so the ratio of edges removed equals the ratio of faces removed."""
    import fast_simplification

    V, F = as_mesh(V, F)
    r = float(strength)
    if not 0 <= r < 1:
        raise ValueError(f"simplify_benchmark: ratio of edges removed must be in [0, 1), got {r}")
    if r == 0:
        return V.copy(), F.copy()
    V2, F2 = fast_simplification.simplify(np.ascontiguousarray(V, dtype=np.float32),
                                          np.ascontiguousarray(F, dtype=np.int32),
                                          target_reduction=r)
    return np.asarray(V2, dtype=np.float64), np.asarray(F2, dtype=np.int64)


# --------------------------------------------------------------- cropping
def crop_plane_map(V, F, strength: float, seed=0, direction=None):
    """Plane cut removing ``strength`` of the surface area (0.1-0.4) on the
    side the unit ``direction`` points to (random from ``seed`` if None).
    Whole faces are removed, in order of their centroid's height along the
    direction, until the removed area reaches the request (so the removed
    fraction is exact to one face). Returns (V2, F2, old_index)."""
    V, F = as_mesh(V, F)
    r = float(strength)
    if not 0 <= r < 1:
        raise ValueError(f"crop: fraction of surface removed must be in [0, 1), got {r}")
    d = _random_unit(rng_of(seed)) if direction is None else np.asarray(direction, dtype=np.float64)
    if d.shape != (3,) or not np.linalg.norm(d) > 0:
        raise ValueError(f"crop: direction must be a non-zero 3-vector, got {direction}")
    d = d / np.linalg.norm(d)
    area = face_areas(V, F)
    height = V[F].mean(axis=1) @ d
    order = np.argsort(-height, kind="stable")
    cum = np.cumsum(area[order])
    n_remove = int(np.searchsorted(cum, r * cum[-1], side="left")) + (1 if r > 0 else 0)
    n_remove = min(n_remove, len(F) - 1)
    keep = np.ones(len(F), dtype=bool)
    keep[order[:n_remove]] = False
    return compact(V, F, keep)


def crop_plane(V, F, strength: float, seed=0, direction=None) -> Mesh:
    V2, F2, _ = crop_plane_map(V, F, strength, seed, direction)
    return V2, F2


AXIS_DIRECTIONS = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0),
                   "-y": (0, -1, 0), "+z": (0, 0, 1), "-z": (0, 0, -1)}


# --------------------------------------------------------------- quantization, Draco
def quantize(V, F, strength: int, seed=0) -> Mesh:
    """The benchmark's quantization: each coordinate rounded to one of
    2^R evenly spaced levels spanning the bounding box on its axis,
    R = ``strength`` bits (7-14)."""
    V, F = as_mesh(V, F)
    R = int(strength)
    if R != strength or not 1 <= R <= 30:
        raise ValueError(f"quantize: bits must be an integer in [1, 30], got {strength}")
    lo, hi = V.min(axis=0), V.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    levels = (1 << R) - 1
    q = np.rint((V - lo) / span * levels)
    return lo + q * (span / levels), F.copy()


def draco(V, F, strength: int, seed=0, compression_level: int = 7) -> Mesh:
    """Draco compression round trip at position quantization ``strength``
    bits (8-14), through DracoPy, or Debian's draco_encoder/draco_decoder
    when DracoPy is missing. Draco reorders (and may merge) vertices."""
    V, F = as_mesh(V, F)
    q = int(strength)
    if q != strength or not 1 <= q <= 30:
        raise ValueError(f"draco: quantization bits must be an integer in [1, 30], got {strength}")
    try:
        import DracoPy
    except ImportError:
        return draco_cli(V, F, q, compression_level=compression_level)
    blob = DracoPy.encode(np.ascontiguousarray(V, dtype=np.float32),
                          np.ascontiguousarray(F, dtype=np.uint32),
                          quantization_bits=q, compression_level=compression_level,
                          preserve_order=False)
    m = DracoPy.decode(blob)
    V2 = np.asarray(m.points, dtype=np.float64).reshape(-1, 3)
    F2 = np.asarray(m.faces, dtype=np.int64).reshape(-1, 3)
    return V2, F2


def draco_cli(V, F, strength: int, seed=0, compression_level: int = 7) -> Mesh:
    """Draco round trip through Debian's draco_encoder / draco_decoder (OBJ in, OBJ out)."""
    V, F = as_mesh(V, F)
    enc, dec = shutil.which("draco_encoder"), shutil.which("draco_decoder")
    if not enc or not dec:
        raise RuntimeError("draco_cli: draco_encoder/draco_decoder not on PATH (Debian package 'draco')")
    with tempfile.TemporaryDirectory(prefix="meshmark-draco-") as tmp:
        src, drc, out = (os.path.join(tmp, n) for n in ("in.obj", "m.drc", "out.obj"))
        with open(src, "w") as fh:
            np.savetxt(fh, V, fmt="v %.17g %.17g %.17g")
            np.savetxt(fh, F + 1, fmt="f %d %d %d")
        subprocess.run([enc, "-i", src, "-o", drc, "-qp", str(int(strength)),
                        "-cl", str(int(compression_level))], check=True, capture_output=True)
        subprocess.run([dec, "-i", drc, "-o", out], check=True, capture_output=True)
        return read_obj(out)


def read_obj(path) -> Mesh:
    vs, fs = [], []
    with open(path) as fh:
        for line in fh:
            if line.startswith("v "):
                vs.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("f "):
                idx = [int(t.split("/")[0]) for t in line.split()[1:]]
                for k in range(1, len(idx) - 1):   # fan-triangulate polygons
                    fs.append([idx[0], idx[k], idx[k + 1]])
    F = np.asarray(fs, dtype=np.int64)
    return np.asarray(vs, dtype=np.float64), np.where(F > 0, F - 1, F + len(vs))


# --------------------------------------------------------------- subdivision, remeshing
def subdivide_midpoint(V, F, strength: int = 1, seed=0) -> Mesh:
    """``strength`` rounds of 1-to-4 midpoint subdivision (trimesh); the
    surface does not move, only its sampling changes."""
    import trimesh.remesh

    V, F = as_mesh(V, F)
    for _ in range(int(strength)):
        V, F = trimesh.remesh.subdivide(V, F)
    return np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)


def subdivide_loop(V, F, strength: int = 1, seed=0) -> Mesh:
    """``strength`` rounds of Loop subdivision (MeshLab), every edge split."""
    import pymeshlab

    V, F = as_mesh(V, F)
    ms = _meshset(V, F)
    ms.meshing_surface_subdivision_loop(iterations=int(strength), loopweight="Loop",
                                        threshold=pymeshlab.PureValue(0.0))
    return _from_meshset(ms)


def remesh_isotropic(V, F, strength: float = 1.0, seed=0, iterations: int = 5,
                     feature_deg: float = 90.0) -> Mesh:
    """MeshLab's isotropic explicit remeshing to a target edge length of
    ``strength`` x the input's mean edge length (1.0 keeps the resolution;
    > 1 coarsens), reprojected on the input surface. Only creases sharper
    than ``feature_deg`` are kept in place: with MeshLab's default of 30
    degrees most vertices of a 10 k scan count as creases and do not move
    (dragon: 22 % of the vertices resampled at 1.5 x); at 90 degrees 88 %
    are, and the mean edge lands at 0.96-1.0 x the target."""
    import pymeshlab

    V, F = as_mesh(V, F)
    if not strength > 0:
        raise ValueError(f"remesh_isotropic: relative edge length must be > 0, got {strength}")
    L = float(strength) * mean_edge_length(V, F)
    ms = _meshset(V, F)
    ms.meshing_isotropic_explicit_remeshing(iterations=int(iterations),
                                            targetlen=pymeshlab.PureValue(L),
                                            featuredeg=float(feature_deg), reprojectflag=True,
                                            checksurfdist=True,
                                            maxsurfdist=pymeshlab.PureValue(L))
    return _from_meshset(ms)


# --------------------------------------------------------------- ARAP pose deformation
def _edge_graph(V, F):
    from scipy.sparse import coo_matrix

    e = unique_edges(F)
    w = np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1)
    n = len(V)
    return coo_matrix((np.r_[w, w], (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])),
                      shape=(n, n)).tocsr()


def arap_deform(V, F, handles, handle_positions, iterations: int = 10) -> np.ndarray:
    """libigl ARAP (spokes-and-rims energy): deforms (V, F) so that the
    vertices ``handles`` land exactly on ``handle_positions``."""
    import igl

    V, F = as_mesh(V, F)
    b = np.asarray(handles, dtype=np.int32)
    bc = np.asarray(handle_positions, dtype=np.float64).reshape(-1, 3)
    if len(b) != len(bc) or len(b) == 0:
        raise ValueError(f"arap: {len(b)} handles but {len(bc)} handle positions")
    data = igl.ARAPData()
    data.max_iter = int(iterations)
    igl.arap_precomputation(V, F, 3, b, data)
    U0 = V.copy()
    U0[b] = bc
    U = np.asarray(igl.arap_solve(bc, data, U0), dtype=np.float64)
    U[b] = bc  # the constraints are hard; write them exactly
    return U


@dataclass
class PoseSetup:
    handles: np.ndarray     # vertex indices constrained by the deformation
    moved: np.ndarray       # subset of handles that move (the rest stay fixed)
    targets: np.ndarray     # positions of all handles after the deformation


def bend_setup(V, F, angle_deg: float, seed=0) -> PoseSetup:
    """Bending a limb: a tip is drawn (by ``seed``) among the 20 vertices
    farthest from the centre; with g the geodesic (edge-graph) distance from
    it and G its maximum, vertices with g < 0.08 G rotate by ``angle_deg``
    about a pivot on the ring g = 0.2 G (a joint), around an axis
    perpendicular to the limb; vertices with g > 0.3 G stay fixed."""
    from scipy.sparse.csgraph import dijkstra

    V, F = as_mesh(V, F)
    rng = rng_of(seed)
    dist_c = np.linalg.norm(V - V.mean(axis=0), axis=1)
    tips = np.argsort(-dist_c, kind="stable")[:20]
    tip = int(tips[rng.integers(len(tips))])
    g = dijkstra(_edge_graph(V, F), indices=tip)
    reach = np.isfinite(g)
    G = g[reach].max()
    moved = np.flatnonzero(g < 0.08 * G)
    fixed = np.flatnonzero(reach & (g > 0.3 * G))
    ring = np.flatnonzero(np.abs(g - 0.2 * G) < 0.02 * G)
    pivot = V[ring].mean(axis=0) if len(ring) else V[tip]
    limb = V[tip] - pivot
    axis = np.cross(limb, _random_unit(rng))
    R = _rotation(axis, np.radians(angle_deg))
    handles = np.r_[moved, fixed]
    targets = np.r_[(V[moved] - pivot) @ R.T + pivot, V[fixed]]
    return PoseSetup(handles, moved, targets)


def twist_setup(V, F, angle_deg: float, seed=0) -> PoseSetup:
    """Twisting: along the principal axis of the vertices, the top 15 %
    rotate by ``angle_deg`` about the axis, the bottom 15 % stay fixed
    (which end is the top is drawn by ``seed``)."""
    V, F = as_mesh(V, F)
    rng = rng_of(seed)
    c = V.mean(axis=0)
    _, _, vt = np.linalg.svd(V - c, full_matrices=False)
    a = vt[0] * (1 if rng.integers(2) else -1)
    t = (V - c) @ a
    hi, lo = np.quantile(t, 0.85), np.quantile(t, 0.15)
    moved = np.flatnonzero(t > hi)
    fixed = np.flatnonzero(t < lo)
    R = _rotation(a, np.radians(angle_deg))
    cm = V[moved].mean(axis=0)
    handles = np.r_[moved, fixed]
    targets = np.r_[(V[moved] - cm) @ R.T + cm, V[fixed]]
    return PoseSetup(handles, moved, targets)


def arap_bend(V, F, strength: float, seed=0) -> Mesh:
    """ARAP pose deformation bending a limb by ``strength`` degrees (see bend_setup)."""
    V, F = as_mesh(V, F)
    s = bend_setup(V, F, strength, seed)
    return arap_deform(V, F, s.handles, s.targets), F.copy()


def arap_twist(V, F, strength: float, seed=0) -> Mesh:
    """ARAP pose deformation twisting the model by ``strength`` degrees (see twist_setup)."""
    V, F = as_mesh(V, F)
    s = twist_setup(V, F, strength, seed)
    return arap_deform(V, F, s.handles, s.targets), F.copy()


# --------------------------------------------------------------- pose from a pose pair
def _one_ring_rotations(V0, V1, F) -> np.ndarray:
    """Per-vertex rotation best mapping the one-ring edge vectors of V0 onto
    those of V1 (Kabsch, batched)."""
    e = unique_edges(F)
    i = np.r_[e[:, 0], e[:, 1]]
    j = np.r_[e[:, 1], e[:, 0]]
    a = V0[j] - V0[i]
    b = V1[j] - V1[i]
    C = np.zeros((len(V0), 3, 3))
    np.add.at(C, i, a[:, :, None] * b[:, None, :])   # sum a b^T per vertex
    U, _, Vt = np.linalg.svd(C)
    D = np.ones((len(V0), 3))
    D[:, 2] = np.sign(np.linalg.det(np.einsum("nij,njk->nik", U, Vt)))
    D[D[:, 2] == 0, 2] = 1
    # R = V diag(D) U^T maps a onto b
    return np.einsum("nji,nj,nkj->nik", Vt, D, U)


def pose_transfer(V, F, strength: float = 1.0, seed=0, *, source, target) -> Mesh:
    """Re-poses a marked copy (V, F) of ``source`` into the pose of
    ``target`` (same vertex count and order, e.g. poses/ pairs): the
    displacement V - source of each vertex is rotated by its one-ring's
    rotation from source to target and added to target. ``strength`` in
    [0, 1] interpolates the pose (1: the full target pose)."""
    V, F = as_mesh(V, F)
    S = np.asarray(source, dtype=np.float64)
    T = np.asarray(target, dtype=np.float64)
    if S.shape != V.shape or T.shape != V.shape:
        raise ValueError(f"pose_transfer: source {S.shape}, target {T.shape} and mesh {V.shape} must match")
    T = S + float(strength) * (T - S)
    R = _one_ring_rotations(S, T, F)
    return T + np.einsum("nij,nj->ni", R, V - S), F.copy()


# --------------------------------------------------------------- skinned glTF characters
_COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16,
              5125: np.uint32, 5126: np.float32}
_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


def _read_accessor(gltf, blob, index) -> np.ndarray:
    acc = gltf.accessors[index]
    if acc.sparse is not None:
        raise ValueError(f"glTF accessor {index}: sparse accessors are not supported")
    if acc.bufferView is None:
        raise ValueError(f"glTF accessor {index}: no bufferView")
    bv = gltf.bufferViews[acc.bufferView]
    if bv.buffer != 0 or blob is None:
        raise ValueError(f"glTF accessor {index}: only the GLB binary buffer is supported")
    dt = np.dtype(_COMPONENT[acc.componentType])
    n = _NCOMP[acc.type]
    start = (bv.byteOffset or 0) + (acc.byteOffset or 0)
    stride = bv.byteStride or dt.itemsize * n
    raw = np.frombuffer(blob, dtype=np.uint8, count=bv.byteLength, offset=bv.byteOffset or 0)
    if stride == dt.itemsize * n:
        out = np.frombuffer(blob, dtype=dt, count=acc.count * n, offset=start).reshape(acc.count, n)
    else:
        off = start - (bv.byteOffset or 0)
        rows = np.lib.stride_tricks.as_strided(raw[off:], shape=(acc.count, dt.itemsize * n),
                                               strides=(stride, 1))
        out = rows.copy().view(dt).reshape(acc.count, n)
    out = out.astype(np.float64)
    if acc.normalized and dt != np.float32:
        out = out / float(np.iinfo(dt).max)
    return out


def _quat_matrix(q) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    q = np.asarray(q, dtype=np.float64)
    return Rotation.from_quat(q / np.linalg.norm(q)).as_matrix()  # glTF and scipy: x, y, z, w


def _slerp(q0, q1, t):
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    d = float(np.dot(q0, q1))
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9995:
        q = q0 + t * (q1 - q0)
    else:
        w = np.arccos(d)
        q = (np.sin((1 - t) * w) * q0 + np.sin(t * w) * q1) / np.sin(w)
    return q / np.linalg.norm(q)


@dataclass
class SkinnedModel:
    """The triangle geometry of a glTF file's skinned meshes, with what
    linear blend skinning needs. ``V`` are the stored (bind-pose) positions."""
    path: str
    V: np.ndarray
    F: np.ndarray
    joints: np.ndarray         # (n, 4) indices into the global joint list
    weights: np.ndarray        # (n, 4), rows sum to 1
    joint_nodes: List[int]     # node index of each global joint
    inverse_bind: np.ndarray   # (J, 4, 4)
    animations: List[str] = field(default_factory=list)
    durations: List[float] = field(default_factory=list)
    _gltf: object = None
    # (POSITION accessor, first row in V, row count) of each primitive; None once welded
    prims: Optional[List[Tuple[int, int, int]]] = None

    def welded(self) -> "SkinnedModel":
        """The same character with seam duplicates merged (weld); each merged
        vertex keeps the skin weights of its first copy."""
        V, F, first = weld(self.V, self.F)
        return SkinnedModel(path=self.path, V=V, F=F, joints=self.joints[first],
                            weights=self.weights[first], joint_nodes=self.joint_nodes,
                            inverse_bind=self.inverse_bind, animations=self.animations,
                            durations=self.durations, _gltf=self._gltf, prims=None)

    def to_glb(self, positions) -> bytes:
        """The asset as .glb bytes with the skinned primitives' stored
        positions replaced by ``positions`` (rows as in ``V``; float32, as
        glTF stores them; accessor min/max updated). Everything else (skin,
        animations, materials) is kept. Not for a welded model."""
        import copy

        if self.prims is None:
            raise ValueError(f"{self.path}: to_glb needs the unwelded model")
        P = np.asarray(positions, dtype=np.float64)
        if P.shape != self.V.shape:
            raise ValueError(f"{self.path}: {P.shape[0]} positions for {self.V.shape[0]} vertices")
        g = copy.deepcopy(self._gltf)
        buf = bytearray(g.binary_blob())
        for acc_i, first, count in self.prims:
            acc = g.accessors[acc_i]
            if acc.componentType != 5126 or acc.type != "VEC3":
                raise ValueError(f"{self.path}: accessor {acc_i}: positions are not float32 VEC3")
            bv = g.bufferViews[acc.bufferView]
            start = (bv.byteOffset or 0) + (acc.byteOffset or 0)
            view = np.ndarray(shape=(count, 3), dtype="<f4", buffer=buf, offset=start,
                              strides=(bv.byteStride or 12, 4))
            view[:] = P[first:first + count]
            acc.min = [float(x) for x in view.min(axis=0)]
            acc.max = [float(x) for x in view.max(axis=0)]
        g.set_binary_blob(bytes(buf))
        return b"".join(g.save_to_bytes())

    # ---- animation
    def _local_matrices(self, animation: int, time: float) -> List[np.ndarray]:
        g = self._gltf
        blob = g.binary_blob()
        trs = []
        for n in g.nodes:
            trs.append({"t": np.array(n.translation or [0, 0, 0], float),
                        "r": np.array(n.rotation or [0, 0, 0, 1], float),
                        "s": np.array(n.scale or [1, 1, 1], float),
                        "m": None if n.matrix is None else np.array(n.matrix, float).reshape(4, 4).T})
        if animation is not None:
            anim = g.animations[animation]
            for ch in anim.channels:
                path = ch.target.path
                if ch.target.node is None or path not in ("translation", "rotation", "scale"):
                    continue   # morph weights and pointers are not applied
                smp = anim.samplers[ch.sampler]
                times = _read_accessor(g, blob, smp.input)[:, 0]
                vals = _read_accessor(g, blob, smp.output)
                cubic = smp.interpolation == "CUBICSPLINE"
                if cubic:
                    vals = vals.reshape(len(times), 3, -1)
                tt = float(np.clip(time, times[0], times[-1]))
                k = int(np.clip(np.searchsorted(times, tt, side="right") - 1, 0, len(times) - 1))
                k1 = min(k + 1, len(times) - 1)
                dt = times[k1] - times[k]
                u = 0.0 if dt <= 0 else (tt - times[k]) / dt
                if cubic:
                    p0, m0 = vals[k, 1], vals[k, 2] * dt
                    p1, m1 = vals[k1, 1], vals[k1, 0] * dt
                    u2, u3 = u * u, u * u * u
                    v = ((2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * m0
                         + (-2 * u3 + 3 * u2) * p1 + (u3 - u2) * m1)
                elif smp.interpolation == "STEP" or k1 == k:
                    v = vals[k]
                elif path == "rotation":
                    v = _slerp(vals[k], vals[k1], u)
                else:
                    v = (1 - u) * vals[k] + u * vals[k1]
                key = {"translation": "t", "rotation": "r", "scale": "s"}[path]
                trs[ch.target.node][key] = np.asarray(v, float)
                trs[ch.target.node]["m"] = None
        mats = []
        for d in trs:
            if d["m"] is not None:
                mats.append(d["m"])
                continue
            M = np.eye(4)
            M[:3, :3] = _quat_matrix(d["r"]) * d["s"][None, :]
            M[:3, 3] = d["t"]
            mats.append(M)
        return mats

    def _global_matrices(self, animation, time) -> List[np.ndarray]:
        g = self._gltf
        local = self._local_matrices(animation, time)
        parent = {}
        for i, n in enumerate(g.nodes):
            for c in n.children or []:
                parent[c] = i
        glob: Dict[int, np.ndarray] = {}

        def world(i):
            if i not in glob:
                glob[i] = local[i] if i not in parent else world(parent[i]) @ local[i]
            return glob[i]

        return [world(i) for i in range(len(g.nodes))]

    def posed(self, positions=None, animation: Optional[int] = 0, time: float = 0.0) -> np.ndarray:
        """Linear blend skinning of ``positions`` (default: the stored bind
        pose; a marked copy of it in the attack) at ``time`` seconds of
        animation ``animation`` (None: the nodes' rest transforms)."""
        P = self.V if positions is None else np.asarray(positions, dtype=np.float64)
        if P.shape != self.V.shape:
            raise ValueError(f"{self.path}: {P.shape[0]} positions for {self.V.shape[0]} skinned vertices")
        G = self._global_matrices(animation, time)
        J = np.stack([G[n] for n in self.joint_nodes]) @ self.inverse_bind   # (J, 4, 4)
        M = np.einsum("nk,nkij->nij", self.weights, J[self.joints])
        return np.einsum("nij,nj->ni", M[:, :3, :3], P) + M[:, :3, 3]


def glb_bytes(path: str) -> bytes:
    """The asset at ``path`` as .glb bytes: a .glb as it is, a .gltf with its
    buffers (external files or data URIs) gathered into the binary chunk."""
    import pygltflib

    if not path.lower().endswith(".gltf"):
        with open(path, "rb") as fh:
            return fh.read()
    g = pygltflib.GLTF2().load(path)
    g.convert_buffers(pygltflib.BufferFormat.BINARYBLOB)
    data = g.save_to_bytes()
    return b"".join(data) if isinstance(data, list) else bytes(data)


def load_skinned(source, name: str = "") -> SkinnedModel:
    """Reads the skinned triangle primitives of a .glb or .gltf (a path, or
    .glb bytes) with pygltflib, all of them, in node order. Raises
    ValueError naming the file when it has no skinned triangles."""
    import pygltflib

    if isinstance(source, (bytes, bytearray)):
        path = name or "<glb bytes>"
    else:
        path = os.fspath(source)
        source = glb_bytes(path)
    g = pygltflib.GLTF2.load_from_bytes(bytes(source))
    blob = g.binary_blob()
    prims: List[Tuple[int, int, int]] = []
    Vs, Fs, Js, Ws = [], [], [], []
    joint_nodes: List[int] = []
    ibms: List[np.ndarray] = []
    skin_base: Dict[int, int] = {}
    offset = 0
    for n in g.nodes:
        if n.mesh is None or n.skin is None:
            continue
        if n.skin not in skin_base:
            skin = g.skins[n.skin]
            skin_base[n.skin] = len(joint_nodes)
            joint_nodes.extend(skin.joints)
            if skin.inverseBindMatrices is not None:
                m = _read_accessor(g, blob, skin.inverseBindMatrices).reshape(-1, 4, 4)
                ibms.extend(np.transpose(m, (0, 2, 1)))   # glTF stores column-major
            else:
                ibms.extend([np.eye(4)] * len(skin.joints))
        base = skin_base[n.skin]
        for prim in g.meshes[n.mesh].primitives:
            if prim.mode not in (None, 4):
                continue
            a = prim.attributes
            if a.POSITION is None or a.JOINTS_0 is None or a.WEIGHTS_0 is None:
                continue
            if prim.extensions and "KHR_draco_mesh_compression" in prim.extensions:
                raise ValueError(f"{path}: Draco-compressed skinned primitives are not supported")
            P = _read_accessor(g, blob, a.POSITION)
            Jn = _read_accessor(g, blob, a.JOINTS_0).astype(np.int64) + base
            W = _read_accessor(g, blob, a.WEIGHTS_0)
            idx = (_read_accessor(g, blob, prim.indices)[:, 0].astype(np.int64)
                   if prim.indices is not None else np.arange(len(P)))
            Vs.append(P); Js.append(Jn); Ws.append(W)
            Fs.append(idx.reshape(-1, 3) + offset)
            prims.append((a.POSITION, offset, len(P)))
            offset += len(P)
    if not Vs:
        raise ValueError(f"{path}: no skinned triangle primitives")
    W = np.concatenate(Ws)
    s = W.sum(axis=1, keepdims=True)
    W = np.where(s > 0, W / np.where(s > 0, s, 1), np.r_[1.0, 0, 0, 0][None, :])
    names = [a.name or f"animation {i}" for i, a in enumerate(g.animations)]
    durations = []
    for a in g.animations:
        durations.append(max(float(g.accessors[s_.input].max[0]) for s_ in a.samplers))
    return SkinnedModel(path=path, V=np.concatenate(Vs), F=np.concatenate(Fs), joints=np.concatenate(Js),
                        weights=W, joint_nodes=joint_nodes, inverse_bind=np.stack(ibms),
                        animations=names, durations=durations, _gltf=g, prims=prims)


def skin_pose(V, F, strength: float = 0.5, seed=0, *, model: SkinnedModel, animation: int = 0) -> Mesh:
    """Re-poses a marked copy (V, F) of ``model``'s bind pose with a frame of
    the model's own animation: linear blend skinning at ``strength`` x the
    animation's duration (0..1). The result is the baked skinned positions."""
    V, F = as_mesh(V, F)
    if not model.durations:
        raise ValueError(f"{model.path}: no animation to take a pose from")
    t = float(strength) * model.durations[animation]
    return model.posed(V, animation, t), F.copy()


# --------------------------------------------------------------- registry
@dataclass(frozen=True)
class Attack:
    name: str            # e.g. "noise_gaussian"
    family: str          # plot grouping
    fn: Callable
    strengths: Sequence  # in the function's unit
    label: Callable      # strength -> table label
    source: str          # "paper" / "benchmark" / "issue"


def _pct(x):
    return f"{100 * x:.3g}%"


ATTACKS: Dict[str, Attack] = {a.name: a for a in [
    Attack("similarity", "similarity", similarity, (0.1, 0.5, 2.0, 10.0), lambda s: f"scale {s:g}", "benchmark"),
    Attack("reorder", "reordering", reorder, (1,), lambda s: "V.R.", "paper"),
    Attack("noise_gaussian", "noise", noise_gaussian,
           (0.0002, 0.0004, 0.0006, 0.0008, 0.0010, 0.0012), _pct, "paper"),
    Attack("noise_uniform", "noise (benchmark)", noise_uniform,
           (0.0005, 0.001, 0.003, 0.005), _pct, "benchmark"),
    Attack("smooth_laplacian", "smoothing", smooth_laplacian,
           (0.05, 0.10, 0.15, 0.20, 0.25, 0.30, 0.35, 0.40), _pct, "paper"),
    Attack("smooth_umbrella", "smoothing (benchmark)", smooth_umbrella,
           (5, 10, 30, 50), lambda s: f"{s} it", "benchmark"),
    Attack("simplify_qem", "simplification", simplify_qem,
           (0.05, 0.10, 0.15, 0.20, 0.25), _pct, "paper"),
    Attack("simplify_benchmark", "simplification (benchmark)", simplify_benchmark,
           (0.10, 0.30, 0.50, 0.70), _pct, "benchmark"),
    Attack("crop", "cropping", crop_plane, (0.10, 0.20, 0.30, 0.40), _pct, "issue"),
    Attack("arap_bend", "pose", arap_bend, (15, 30, 45), lambda s: f"{s} deg", "issue"),
    Attack("arap_twist", "pose", arap_twist, (15, 30, 45), lambda s: f"{s} deg", "issue"),
    Attack("quantize", "quantization", quantize, (7, 8, 9, 10, 11, 12, 14), lambda s: f"{s} bits", "benchmark"),
    Attack("draco", "draco", draco, (8, 9, 10, 11, 12, 14), lambda s: f"{s} bits", "issue"),
    Attack("subdivide_midpoint", "subdivision", subdivide_midpoint, (1,), lambda s: f"{s} it", "issue"),
    Attack("subdivide_loop", "subdivision", subdivide_loop, (1,), lambda s: f"{s} it", "issue"),
    Attack("remesh_isotropic", "remeshing", remesh_isotropic, (1.0, 1.25, 1.5), lambda s: f"x{s:g} edge", "issue"),
]}
