"""Distortion metrics for the robustness evaluation.

* ``psnr``: the paper's §4.4 definition, 20 log10(D / RMSE), D the bounding-box
  diagonal of the original and RMSE over corresponding vertices.
* ``mrms``: the benchmark's maximum root-mean-square error: the larger of the
  two one-sided RMS surface distances, as a percentage of the original's
  bounding-box diagonal.
* ``hausdorff``: the larger of the two one-sided maximum surface distances,
  also as a percentage of the diagonal.

Surface distances are point-to-triangle distances (libigl's AABB tree, exact
for each query point) from the vertices of one mesh plus area-weighted random
surface samples (fixed seed) to the other mesh.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .attacks import as_mesh, bbox_diagonal, face_areas


def rmse(original_V, other_V) -> float:
    A = np.asarray(original_V, dtype=np.float64)
    B = np.asarray(other_V, dtype=np.float64)
    if A.shape != B.shape:
        raise ValueError(f"rmse: vertex arrays differ in shape: {A.shape} vs {B.shape}")
    return float(np.sqrt(np.mean(np.sum((A - B) ** 2, axis=1))))


def psnr(original_V, other_V) -> float:
    """20 log10(bbox diagonal of the original / RMSE) in dB; +inf when equal."""
    e = rmse(original_V, other_V)
    d = bbox_diagonal(original_V)
    return float("inf") if e == 0 else float(20.0 * np.log10(d / e))


def sample_surface(V, F, n: int, seed=0) -> np.ndarray:
    """The vertices plus ``n`` area-weighted uniform samples of the surface."""
    V, F = as_mesh(V, F)
    rng = np.random.default_rng(seed)
    a = face_areas(V, F)
    if n <= 0 or a.sum() <= 0:
        return V.copy()
    f = rng.choice(len(F), size=n, p=a / a.sum())
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    u, v, w = 1 - s, s * (1 - r2), s * r2
    P = u[:, None] * V[F[f, 0]] + v[:, None] * V[F[f, 1]] + w[:, None] * V[F[f, 2]]
    return np.vstack([V, P])


def one_sided(VA, FA, VB, FB, n_samples: int = 20000, seed=0) -> np.ndarray:
    """Distances from samples of surface A to surface B."""
    import igl

    P = sample_surface(VA, FA, n_samples, seed)
    VB, FB = as_mesh(VB, FB, "target mesh")
    d2, _, _ = igl.point_mesh_squared_distance(P, VB, FB)
    return np.sqrt(np.maximum(np.asarray(d2, dtype=np.float64), 0.0))


@dataclass
class Distortion:
    psnr: float          # dB; nan when the vertex counts differ
    mrms_pct: float      # % of the original's bbox diagonal
    hausdorff_pct: float  # % of the original's bbox diagonal


def distortion(VA, FA, VB, FB, n_samples: int = 20000, seed=0) -> Distortion:
    """PSNR (if the vertices correspond), MRMS and Hausdorff of B against the original A."""
    VA, FA = as_mesh(VA, FA, "original mesh")
    VB, FB = as_mesh(VB, FB, "compared mesh")
    diag = bbox_diagonal(VA)
    ab = one_sided(VA, FA, VB, FB, n_samples, seed)
    ba = one_sided(VB, FB, VA, FA, n_samples, seed + 1)
    rms = max(float(np.sqrt(np.mean(ab ** 2))), float(np.sqrt(np.mean(ba ** 2))))
    hd = max(float(ab.max()), float(ba.max()))
    p = psnr(VA, VB) if VA.shape == VB.shape else float("nan")
    return Distortion(psnr=p, mrms_pct=100.0 * rms / diag, hausdorff_pct=100.0 * hd / diag)


def mrms(VA, FA, VB, FB, n_samples: int = 20000, seed=0) -> float:
    return distortion(VA, FA, VB, FB, n_samples, seed).mrms_pct


def hausdorff(VA, FA, VB, FB, n_samples: int = 20000, seed=0) -> float:
    return distortion(VA, FA, VB, FB, n_samples, seed).hausdorff_pct
