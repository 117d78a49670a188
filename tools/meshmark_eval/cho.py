"""A Cho-style blind baseline: our own numpy implementation, from the paper's
description, of Cho, Prost, Jung (2007), "An oblivious watermarking algorithm
for 3-D polygonal meshes using the distribution of vertex norms" (IEEE TSP
55(1)), for the side-by-side benchmark of issue 18 (bench/cho_baseline.py,
docs/robustness/cho-baseline.md). Not part of meshmark.

The scheme: the distances (norms) of the vertices to their mean are split
into N bins of equal width between the smallest and largest norm, one bit per
bin; inside each bin the norms are normalised to [0, 1].
* Method I moves the bin's mean to 1/2 + alpha (bit 1) or 1/2 - alpha (bit 0)
  with the histogram mapping u -> u**k, k found by iteration.
* Method II maps the bin to [-1, 1] and moves its second moment about 0 to
  (1 + alpha) / 3 (bit 1) or (1 - alpha) / 3 (bit 0) with v -> sign(v) |v|**k.
Each vertex moves along its direction from the centre only. Detection is
blind: a bin's mean above 1/2 (method I), or its second moment above 1/3
(method II), reads 1.
"""
from __future__ import annotations

import math
from typing import List, Tuple

import numpy as np

from .metrics import psnr

METHODS = ("mean", "variance")
_BISECTIONS = 48  # on log k and on alpha: far below any figure reported


def _norms(V):
    """The centre (vertex mean), the offsets from it and their norms."""
    V = np.asarray(V, dtype=np.float64)
    c = V.mean(axis=0)
    D = V - c
    return c, D, np.linalg.norm(D, axis=1)


def _bins(rho, nbins: int):
    """Each norm's bin, the bins' lower edges and their common width."""
    lo, hi = float(rho.min()), float(rho.max())
    width = (hi - lo) / nbins
    if not width > 0:
        raise ValueError("cho: every vertex is at the same distance from the centre")
    idx = np.minimum(((rho - lo) / width).astype(np.int64), nbins - 1)
    return idx, lo + width * np.arange(nbins), width


def _statistic(u, method: str) -> float:
    """Method I: the mean of u in [0, 1]; method II: the second moment of 2u - 1."""
    if method == "mean":
        return float(u.mean())
    return float(np.mean((2.0 * u - 1.0) ** 2))


def _mapped(u, k: float, method: str):
    """The histogram mapping with exponent k (k < 1 raises the statistic)."""
    if method == "mean":
        return u ** k
    v = 2.0 * u - 1.0
    return 0.5 * (np.sign(v) * np.abs(v) ** k + 1.0)


def _target(bit: int, alpha: float, method: str) -> float:
    if method == "mean":
        return 0.5 + alpha if bit else 0.5 - alpha
    return (1.0 + alpha) / 3.0 if bit else (1.0 - alpha) / 3.0


def _exponent(u, bit: int, alpha: float, method: str) -> float:
    """The k closest to 1 that puts the bin's statistic at its target (k = 1
    when it is already past it), by bisection on log k."""
    goal = _target(bit, alpha, method)
    s = _statistic(u, method)
    if (bit and s >= goal) or (not bit and s <= goal):
        return 1.0
    lo, hi = (-14.0, 0.0) if bit else (0.0, 14.0)  # log k
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        above = _statistic(_mapped(u, math.exp(mid), method), method) >= goal
        if above == bool(bit):
            lo, hi = (mid, hi) if bit else (lo, mid)
        else:
            lo, hi = (lo, mid) if bit else (mid, hi)
    return math.exp(lo if bit else hi)


def embed_once(V, bits: List[int], alpha: float, method: str = "mean") -> np.ndarray:
    """One pass: every bin's norms mapped to carry its bit at strength alpha."""
    if method not in METHODS:
        raise ValueError("cho: method must be one of %s" % (METHODS,))
    c, D, rho = _norms(V)
    idx, lower, width = _bins(rho, len(bits))
    new = rho.copy()
    for n, bit in enumerate(bits):
        sel = idx == n
        if not sel.any():
            continue
        u = np.clip((rho[sel] - lower[n]) / width, 0.0, 1.0)
        k = _exponent(u, int(bit), alpha, method)
        new[sel] = lower[n] + width * _mapped(u, k, method)
    scale = np.divide(new, rho, out=np.ones_like(rho), where=rho > 0)
    return c + D * scale[:, None]


def embed(V, bits: List[int], alpha: float, method: str = "mean", passes: int = 4) -> np.ndarray:
    """The mark, re-embedded (up to ``passes`` times) until the marked mesh's
    own centre and bins read every bit: moving the norms moves the centre."""
    W = embed_once(V, bits, alpha, method)
    for _ in range(passes - 1):
        if list(detect(W, len(bits), method)) == [int(b) for b in bits]:
            break
        W = embed_once(W, bits, alpha, method)
    return W


def statistics(V, nbins: int, method: str = "mean") -> np.ndarray:
    """Each bin's statistic on a suspect mesh (nan for an empty bin)."""
    _, _, rho = _norms(V)
    idx, lower, width = _bins(rho, nbins)
    out = np.full(nbins, np.nan)
    for n in range(nbins):
        sel = idx == n
        if sel.any():
            out[n] = _statistic(np.clip((rho[sel] - lower[n]) / width, 0.0, 1.0), method)
    return out


def detect(V, nbins: int, method: str = "mean") -> np.ndarray:
    """The bits read blind: a statistic above the threshold reads 1 (an empty bin reads 0)."""
    threshold = 0.5 if method == "mean" else 1.0 / 3.0
    s = statistics(V, nbins, method)
    return np.where(np.isnan(s), 0, s > threshold).astype(np.int64)


def binomial_p(correct: int, n: int) -> float:
    """P(at least ``correct`` of n fair coin flips agree): the chance reading."""
    return sum(math.comb(n, i) for i in range(correct, n + 1)) / 2.0 ** n


def alpha_range(method: str) -> Tuple[float, float]:
    """The strengths for which every target stays inside the reachable range."""
    return (0.0, 0.499) if method == "mean" else (0.0, 0.999)


def calibrate(V, bits: List[int], target_db: float, method: str = "mean"):
    """The alpha whose mark has PSNR ``target_db`` against V (bisection; PSNR
    falls as alpha grows). Returns (alpha, marked V, its PSNR). When even
    alpha = 0 costs more than the target (the bins start on the wrong side of
    the threshold), the mark at alpha = 0 is returned with its PSNR."""
    lo, hi = alpha_range(method)
    best = embed(V, bits, lo, method)
    if psnr(V, best) <= target_db:
        return lo, best, psnr(V, best)
    W = embed(V, bits, hi, method)
    if psnr(V, W) >= target_db:
        return hi, W, psnr(V, W)
    best_alpha = lo
    for _ in range(_BISECTIONS // 2):
        mid = 0.5 * (lo + hi)
        W = embed(V, bits, mid, method)
        if psnr(V, W) >= target_db:
            lo, best, best_alpha = mid, W, mid
        else:
            hi = mid
    return best_alpha, best, psnr(V, best)
