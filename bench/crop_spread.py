#!/usr/bin/env python3
"""How crops erase carriers and payload bits, and how a mark's carriers are spread.

For each model: the evaluation's mark (its embed seed), then its plane crops
(the evaluation's seeds and strengths) read back. Per trial it prints the
carriers lost (not located, or located and unread), those read wrong, the
payload bits left undecided (`?`) and the verdict; per model, how the carriers
sit on the surface:

- spread: the mean distance between two carriers' window centres over the
  mean distance between two points drawn on the surface by area (1 = as far
  apart as random points, below 1 = clustered);
- bit spread: for each payload bit, the mean distance between the centres of
  the carriers that hold it (its own carrier and those of the parity checks
  over it), over the same surface mean; averaged over the bits;
- loss: carriers lost per crop over the crop's share of the surface (1 where
  the carriers lose what the surface loses).

`--json FILE` keeps every trial's erasures and the records' carriers for
offline study. Development models by default (tools/meshmark_eval/
splits.py): tune on these only.

    python bench/crop_spread.py [--split development|validation] [--model REL ...]
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from meshmark_eval import attacks as A
from meshmark_eval import run as R
from meshmark_eval import splits as S

CROPS = (0.10, 0.20)
REPS = 4


def surface_mean_distance(V, F, samples=4000, seed=1):
    """Mean distance between two points drawn uniformly by area on the surface."""
    rng = np.random.default_rng(seed)
    area = A.face_areas(V, F)
    faces = rng.choice(len(F), size=2 * samples, p=area / area.sum())
    u, v = rng.random((2, 2 * samples))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    tri = V[F[faces]]
    pts = tri[:, 0] + u[:, None] * (tri[:, 1] - tri[:, 0]) + v[:, None] * (tri[:, 2] - tri[:, 0])
    return float(np.linalg.norm(pts[:samples] - pts[samples:], axis=1).mean())


def mean_pair_distance(points):
    if len(points) < 2:
        return float("nan")
    d = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)
    return float(d[np.triu_indices(len(points), 1)].mean())


def carriers_of_bits(record):
    """For each payload bit, the carriers (record indices) whose code bit involves it."""
    nb = len(record.bits)
    rows = list(record.parity)
    holders = [[] for _ in range(nb)]
    for i, p in enumerate(record.patches):
        cb = int(p["payload_bit"])
        if cb < nb:
            holders[cb].append(i)
        else:
            for b, c in enumerate(rows[cb - nb]):
                if c == "1":
                    holders[b].append(i)
    return holders


def study_model(rel, root, master):
    name = R.short(rel)
    V, F = R.load_mesh(os.path.join(root, rel))
    seed = R.derive_seed(master, name, "embed")
    marked, record = R._embed(V, F, seed)
    centres = np.array([p["centre"] for p in record.patches], dtype=np.float64)
    unit = surface_mean_distance(V, F)
    spread = mean_pair_distance(centres) / unit
    bit_spread = float(np.nanmean([mean_pair_distance(centres[h]) for h in carriers_of_bits(record)])) / unit
    model = {"model": name, "rel": rel, "carriers": len(record.patches), "bits": len(record.bits),
             "psnr": float(record.psnr), "spread": spread, "bit_spread": bit_spread,
             "payload_bit": [int(p["payload_bit"]) for p in record.patches], "parity": list(record.parity),
             "centres": centres.tolist(), "radii": [float(p["radius"]) for p in record.patches], "trials": []}
    for s in CROPS:
        for rep in range(REPS):
            seed_a = R.derive_seed(master, name, "crop", s, rep)
            Va, Fa, _ = A.crop_plane_map(marked, F, s, seed_a)
            rep_ = R._detect(Va, Fa, record)
            pp = list(rep_.per_patch)
            lost = [p["index"] for p in pp if not p["located"] or p["bit"] == "?"]
            wrong = [p["index"] for p in pp if p["located"] and p["bit"] not in ("?", p["expected"])]
            model["trials"].append({"crop": s, "rep": rep, "lost": sorted(lost), "wrong": sorted(wrong),
                                    "bits": rep_.bits, "expected": rep_.expected_bits, "ber": float(rep_.ber),
                                    "detected": bool(rep_.detected), "p_value": float(rep_.p_value)})
    return model


def print_model(m):
    n = m["carriers"]
    print(f"{m['model']}: {n} carriers for {m['bits']} bits, PSNR {m['psnr']:.2f} dB, "
          f"spread {m['spread']:.2f}, bit spread {m['bit_spread']:.2f}")
    for t in m["trials"]:
        erased = t["bits"].count("?")
        print(f"  crop {t['crop']:.0%} #{t['rep']}: lost {len(t['lost']):2d} ({','.join(map(str, t['lost']))}), "
              f"wrong {len(t['wrong'])}, bits erased {erased:2d}, BER {t['ber']:.2f}, "
              f"{'detected' if t['detected'] else 'not detected'} (p {t['p_value']:.1e}), "
              f"loss {len(t['lost']) / n / t['crop']:.2f}")


def summary(models):
    rows = [t for m in models for t in m["trials"]]
    for s in CROPS:
        ts = [t for t in rows if t["crop"] == s]
        ber0 = sum(t["ber"] == 0 for t in ts)
        det = sum(t["detected"] for t in ts)
        erased = np.mean([t["bits"].count("?") for t in ts])
        loss = np.mean([len(t["lost"]) / m["carriers"] / s for m in models for t in m["trials"] if t["crop"] == s])
        print(f"crop {s:.0%}: BER 0 {ber0}/{len(ts)}, detected {det}/{len(ts)}, "
              f"mean bits erased {erased:.2f}, mean loss {loss:.2f}")
    print(f"mean spread {np.mean([m['spread'] for m in models]):.2f}, "
          f"mean bit spread {np.mean([m['bit_spread'] for m in models]):.2f}")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--split", choices=("development", "validation"), default="development")
    p.add_argument("--model", action="append", help="corpus-relative model (repeatable)")
    p.add_argument("--corpus", help="the corpus (default $MESHMARK_CORPUS or ../shared/corpus)")
    p.add_argument("--seed", type=int, default=2026, help="the evaluation's master seed")
    p.add_argument("--json", help="write every trial and the records' carriers here")
    a = p.parse_args(argv)
    root = R.corpus_root(a.corpus)
    models = a.model or (R.FULL_MODELS if a.split == "development" else S.VALIDATION_MODELS)
    if a.split == "development" and not a.model:
        assert all(S.split_of(m) == "development" for m in models)
    out = []
    for rel in models:
        m = study_model(rel, root, a.seed)
        print_model(m)
        sys.stdout.flush()
        out.append(m)
    summary(out)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
