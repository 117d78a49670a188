"""The global layer's noise floor (docs/method.md §8): how far unmarked
models' radial-bin statistics move under attacks, with the statistic taken
as an area integral (a 3 x 3 midpoint quadrature per triangle) or as a sum
over vertices weighted by a third of their triangles' areas.

A numpy re-statement of libmeshmark/src/global_layer.cpp's statistic
(48 equal-area bins of the normalised distance to the area centroid between
the 2 % and 98 % quantiles, soft edges of a quarter bin), for measuring only.
Attacks from meshmark_eval.attacks. Development models only (the constants
were set on these figures):

    python bench/global_noise_floor.py [corpus dir]
"""
import os
import sys

import numpy as np
import trimesh

from meshmark_eval import attacks as A

BINS = 48
MODELS = ["classic/correspondence/kitten.obj", "classic/correspondence/horse.obj", "classic/libigl/armadillo.obj"]
ATTACKS = [
    ("noise 0.05 %", lambda V, F: A.noise_gaussian(V, F, 0.0005, 1)),
    ("noise 0.1 %", lambda V, F: A.noise_gaussian(V, F, 0.001, 1)),
    ("smoothing 30 %", lambda V, F: A.smooth_laplacian(V, F, 0.3)),
    ("lambda 0.03 x 10", lambda V, F: A.smooth_umbrella(V, F, 10)),
    ("QEM 50 %", lambda V, F: A.simplify_qem(V, F, 0.5)),
    ("Loop x 1", lambda V, F: A.subdivide_loop(V, F, 1)),
    ("midpoint x 1", lambda V, F: A.subdivide_midpoint(V, F, 1)),
    ("isotropic remeshing", lambda V, F: A.remesh_isotropic(V, F, 1.0)),
    ("quantization 9 bits", lambda V, F: A.quantize(V, F, 9)),
]


def areas(V, F):
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def frame(V, F):
    """Area centroid and RMS distance over the area (exact per triangle)."""
    w = areas(V, F)
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    centre = (w[:, None] * (a + b + c) / 3).sum(0) / w.sum()
    p, q, r = a - centre, b - centre, c - centre
    second = ((p * p).sum(1) + (q * q).sum(1) + (r * r).sum(1) + (p * q).sum(1) + (q * r).sum(1) + (r * p).sum(1)) / 6
    return centre, np.sqrt((w * second).sum() / w.sum())


def samples(V, F, mode, n=3):
    """Points and weights: the area quadrature, or the vertices with lumped areas."""
    w = areas(V, F)
    if mode == "vertex":
        lumped = np.zeros(len(V))
        for k in range(3):
            np.add.at(lumped, F[:, k], w / 3)
        return V, lumped
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    pts, wts = [], []
    for i in range(n):
        for j in range(n - i):
            for u, v in ((i + 1 / 3, j + 1 / 3), (i + 2 / 3, j + 2 / 3)) if i + j < n - 1 else ((i + 1 / 3, j + 1 / 3),):
                pts.append(a + (b - a) * (u / n) + (c - a) * (v / n))
                wts.append(w / (n * n))
    return np.concatenate(pts), np.concatenate(wts)


def bin_means(V, F, edges, mode):
    centre, radius = frame(V, F)
    P, w = samples(V, F, mode)
    rho = np.linalg.norm(P - centre, axis=1) / radius
    widths = np.diff(edges)
    half = 0.25 * np.minimum(np.r_[widths[0], widths], np.r_[widths, widths[-1]])
    inside = [np.clip((rho - edges[k]) / (2 * half[k]) + 0.5, 0, 1) for k in range(len(edges))]
    m = [inside[k] - inside[k + 1] for k in range(len(edges) - 1)]
    return np.array([(w * mk * rho).sum() / (w * mk).sum() for mk in m])


def equal_area_edges(V, F):
    centre, radius = frame(V, F)
    P, w = samples(V, F, "area")
    rho = np.linalg.norm(P - centre, axis=1) / radius
    order = np.argsort(rho)
    cum = np.cumsum(w[order]) / w.sum()
    return np.interp(np.linspace(0.02, 0.98, BINS + 1), cum, rho[order])


def main():
    corpus = sys.argv[1] if len(sys.argv) > 1 else os.environ.get("MESHMARK_CORPUS", "../shared/corpus")
    print("| model | attack | area: pair RMS | area: pair max | vertices: pair RMS | vertices: pair max |")
    print("|---|---|---|---|---|---|")
    for rel in MODELS:
        m = trimesh.load(os.path.join(corpus, rel), force="mesh", process=False)
        V, F, _ = A.weld(np.asarray(m.vertices, float), np.asarray(m.faces))
        edges = equal_area_edges(V, F)
        base = {mode: bin_means(V, F, edges, mode) for mode in ("area", "vertex")}
        for name, attack in ATTACKS:
            V2, F2 = (np.asarray(x) for x in attack(V, F)[:2])
            cells = []
            for mode in ("area", "vertex"):
                d = bin_means(V2, F2, edges, mode) - base[mode]
                pair = d[0::2] - d[1::2]
                cells += ["%.1e" % np.sqrt((pair ** 2).mean()), "%.1e" % np.abs(pair).max()]
            print("| %s | %s | %s |" % (os.path.basename(rel), name, " | ".join(cells)), flush=True)


if __name__ == "__main__":
    main()
