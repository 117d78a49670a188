"""The robustness evaluation: mark, attack, detect, report (issue 4).

    python tools/meshmark_eval --quick --out DIR     # a few minutes, part of the tests
    python tools/meshmark_eval --full  --out DIR     # the benchmark (docs/robustness/)

Writes into DIR: report.md, robustness.csv (rows attack + strength, columns
models, cells BER or N), imperceptibility.csv, poses.csv, strain.csv, crops.csv,
false_positives.csv, paper_comparison.csv, trials.csv (every trial), and one
PNG per attack family (BER against strength). Files are written to a
temporary name and renamed, so a failed run leaves no half-written file.
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import math
import os
import platform
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import attacks as A
from . import metrics as M
from . import splits as S

NBITS = 12
# Attacks whose strain (Trial.window_strain) the report sets against the reading, and its bins.
STRAIN_ATTACKS = ("arap_bend", "arap_twist", "pose_pair", "skin_pose")
STRAIN_BINS = (0.0, 0.0025, 0.005, 0.01, 0.02, 0.05)

# --------------------------------------------------------------- models
# The development set's lists (splits.py says which models are which); the
# validation set's are splits.VALIDATION_*.
QUICK_MODELS = ["classic/correspondence/dragon.obj", "classic/alecjacobson/rocker-arm.obj"]
FULL_MODELS = QUICK_MODELS + [
    "classic/correspondence/horse.obj",
    "classic/correspondence/kitten.obj",
    "classic/threedscans/tennyson_10k.glb",
    "classic/libigl/armadillo.obj",
    "classic/alecjacobson/horse.ply",
    "classic/alecjacobson/nefertiti.obj",
]
QUICK_PAIRS = [("poses/llorz_cat0.off", "poses/llorz_cat1.off")]
FULL_PAIRS = QUICK_PAIRS + [("poses/tosca_cat0.off", "poses/tosca_cat6.off")]
QUICK_SKINNED = ["skinned/CesiumMan.glb"]
FULL_SKINNED = QUICK_SKINNED + ["skinned/mannequiny_gdquest.glb", "skinned/BrainStem_threejs-reexport.glb",
                                "skinned/Fox.glb"]
POSE_FRAMES = (0.25, 0.5, 0.75)   # fractions of the first animation's duration

# --------------------------------------------------------------- attack plans
# attack name -> (strengths, repetitions with different seeds)
QUICK_PLAN: Dict[str, Tuple[Sequence, int]] = {
    "similarity": ((0.1, 10.0), 1),
    "reorder": ((1,), 1),
    "noise_gaussian": ((0.0002, 0.0006, 0.0012), 1),
    "noise_uniform": ((0.001,), 1),
    "smooth_laplacian": ((0.10, 0.40), 1),
    "smooth_umbrella": ((10,), 1),
    "simplify_qem": ((0.10, 0.25), 1),
    "simplify_benchmark": ((0.30,), 1),
    "crop": ((0.10, 0.25), 2),
    "arap_bend": ((30,), 1),
    "arap_twist": ((30,), 1),
    "quantize": ((10, 12), 1),
    "draco": ((11, 14), 1),
    "subdivide_loop": ((1,), 1),
    "remesh_isotropic": ((1.0,), 1),
}
FULL_REPS = {"similarity": 3, "reorder": 3, "noise_gaussian": 3, "noise_uniform": 3, "crop": 4,
             "arap_bend": 2, "arap_twist": 2, "draco": 1}
FULL_PLAN: Dict[str, Tuple[Sequence, int]] = {
    name: (a.strengths, FULL_REPS.get(name, 1)) for name, a in A.ATTACKS.items()}

# --------------------------------------------------------------- the paper's numbers
# Table 2 (8 models) and Table 3 (6 models) of the paper; None = N (extraction
# failed), "-" = not tested. The paper's text lost the model names.
PAPER = {
    ("noise_gaussian", 0.0002): [0, 0, 0, 0, 0, 0, 0, 0],
    ("noise_gaussian", 0.0004): [0, 0, 0, 8, 16, 16, 8, 16],
    ("noise_gaussian", 0.0006): [0, 0, 8, 16, 16, 16, 16, 16],
    ("noise_gaussian", 0.0008): [0, None, 16, 16, 33, 16, 25, None],
    ("noise_gaussian", 0.0010): [8, None, 16, 25, 33, 66, 33, None],
    ("noise_gaussian", 0.0012): [25, None, 33, 25, 42, None, None, None],
    ("crop", "Crop.1"): [0] * 8,
    ("crop", "Crop.2"): [0] * 8,
    ("pose", "P.D.1"): [0, "-", "-", 0, 0, "-", "-", "-"],
    ("pose", "P.D.2"): [0, "-", "-", 0, 10, "-", "-", "-"],
    ("reorder", 1): [0] * 8,
    ("smooth_laplacian", 0.05): [0, 0, 0, 0, 0, 0],
    ("smooth_laplacian", 0.10): [0, 0, 0, 16, 0, 0],
    ("smooth_laplacian", 0.15): [0, 0, 0, 16, 0, 0],
    ("smooth_laplacian", 0.20): [8, 0, 0, 16, 0, 0],
    ("smooth_laplacian", 0.25): [8, 0, 0, 16, 0, 0],
    ("smooth_laplacian", 0.30): [16, 0, 0, 25, 0, 0],
    ("smooth_laplacian", 0.35): [16, 0, 0, 25, 0, 0],
    ("smooth_laplacian", 0.40): [16, 16, 0, None, 0, None],
    ("simplify_qem", 0.05): [0, 0, 0, 0, 0, 0],
    ("simplify_qem", 0.10): [0, 0, 16, 0, 8, 25],
    ("simplify_qem", 0.15): [0, 0, 16, 16, 8, 33],
    ("simplify_qem", 0.20): [16, 0, 16, 16, 8, None],
    ("simplify_qem", 0.25): [42, 16, None, 25, 8, None],
}
# attacks whose BER must be 0 on the goal models (issue 4, "What it must show")
ZERO_BER = {"similarity": None, "reorder": None, "arap_bend": None, "arap_twist": None,
            "draco": lambda s: s >= 11}


def _paper_stats(vals):
    """(best, worst) of a paper row in %, N counting as 100 %; None if no experiment."""
    xs = [100.0 if v is None else float(v) for v in vals if v != "-"]
    return (min(xs), max(xs)) if xs else None


def _fmt_paper(v):
    return "N" if v is None else ("–" if v == "-" else f"{v}%")


# --------------------------------------------------------------- trials
@dataclass
class Trial:
    model: str
    attack: str
    family: str
    strength: object
    label: str
    rep: int
    seed: int
    ber: float = float("nan")
    ber_read: float = float("nan")
    detected: bool = False
    p_value: float = float("nan")
    matched: int = 0
    patches_found: int = 0
    vertices_after: int = 0
    patches_left: float = float("nan")    # crops: fraction of the original's patches that survive
    unmatched: int = 0        # record patches not matched to a suspect patch (their window may still be read)
    located: int = 0          # record patches whose window was placed on the suspect (matched or registered)
    unlocated: int = 0        # record patches whose window was not placed: their bit is lost
    unread: int = 0           # located, but the salient change fell outside every bit's band
    carriers: int = 0         # record patches (carriers of the payload)
    carriers_correct: int = 0 # ... read right
    wrong: int = 0            # read as the other bit
    drift_h: float = float("nan")  # median |salient change - its value on the marked mesh| / h, located windows
    # How far the attack is from an isometry, for attacks that keep the marked mesh's faces
    # (poses, noise, smoothing, quantization): |edge length ratio / its median - 1| over all
    # edges (95th percentile), and the largest over the record's windows of its mean over the
    # edges inside the window. NaN where the connectivity changed.
    strain_p95: float = float("nan")
    window_strain: float = float("nan")
    attack_seconds: float = 0.0
    detect_seconds: float = 0.0
    error: str = ""

    @property
    def cell(self) -> str:
        """The paper's notation: BER in %, N where extraction failed (no
        record window could be placed on the suspect; a window placed by the
        registration or the vertex-order hints is read even when no patch
        matched, as on a re-posed character)."""
        if self.error:
            return "E"
        if self.located == 0:
            return "N"
        v = self.ber_read if self.attack == "crop" else self.ber
        return f"{100 * v:.0f}%"


def derive_seed(master: int, *parts) -> int:
    """A deterministic non-zero 63-bit seed from the master seed and the trial's labels."""
    text = repr((int(master),) + tuple(str(p) for p in parts)).encode()
    return (int.from_bytes(hashlib.sha256(text).digest()[:8], "little") >> 1) or 1


# --------------------------------------------------------------- corpus
def corpus_root(explicit: Optional[str] = None) -> str:
    for what, given in (("--corpus", explicit), ("MESHMARK_CORPUS", os.environ.get("MESHMARK_CORPUS"))):
        if given:
            if not os.path.isfile(os.path.join(given, "manifest.json")):
                raise FileNotFoundError(f"{what} {given}: not a test corpus (no manifest.json there)")
            return os.path.abspath(given)
    here = os.path.dirname(os.path.realpath(__file__))
    cands = [explicit, os.environ.get("MESHMARK_CORPUS"),
             os.path.join(here, *[".."] * 3, "shared", "corpus"),      # source tree: repo/../shared/corpus
             os.path.join(os.getcwd(), "..", "shared", "corpus")]
    for c in cands:
        if c and os.path.isfile(os.path.join(c, "manifest.json")):
            return os.path.abspath(c)
    raise FileNotFoundError("test corpus not found: pass --corpus DIR or set MESHMARK_CORPUS "
                            "(the folder holding manifest.json)")


def load_mesh(path: str) -> Tuple[np.ndarray, np.ndarray]:
    """Reads a mesh with trimesh (no processing) and welds seam duplicates."""
    import trimesh

    if not os.path.isfile(path):
        raise FileNotFoundError(f"{path}: no such file")
    m = trimesh.load(path, process=False, force="mesh")
    V = np.asarray(m.vertices, dtype=np.float64)
    F = np.asarray(m.faces, dtype=np.int64)
    if len(V) == 0 or len(F) == 0:
        raise ValueError(f"{path}: no triangles")
    V, F, _ = A.weld(V, F)
    return V, F


def short(rel: str) -> str:
    base = os.path.splitext(os.path.basename(rel))[0]
    if rel.startswith("classic/alecjacobson/horse"):
        return "horse48k"
    return base


# --------------------------------------------------------------- meshmark adapter
def _mm():
    import meshmark

    return meshmark


def _embed(V, F, seed, nbits=NBITS, target_psnr=None):
    mm = _mm()
    marked, record = mm.embed(V, F, nbits=int(nbits), seed=int(seed), target_psnr=target_psnr or None)
    return np.asarray(marked, dtype=np.float64).reshape(-1, 3), record


def _detect(V, F, record):
    return _mm().detect(V, F, record)


def _run_detect(trial: Trial, V, F, record):
    t = time.perf_counter()
    try:
        r = _detect(V, F, record)
        trial.ber, trial.ber_read = float(r.ber), float(r.ber_read)
        trial.detected, trial.p_value = bool(r.detected), float(r.p_value)
        trial.matched, trial.patches_found = int(r.matched), int(r.patches)
        trial.located = int(getattr(r, "located", r.matched))
    except Exception as e:  # the core's errors are data here: the cell shows E
        trial.error = f"detect: {type(e).__name__}: {e}"
        trial.detect_seconds = time.perf_counter() - t
        return
    trial.detect_seconds = time.perf_counter() - t
    _diagnose(trial, r, record)


class _Strain:
    """Edge-length change of an attacked copy that kept the marked mesh's
    faces (see Trial.strain_p95 / window_strain). A uniform scale is not
    strain: ratios are taken relative to their median."""

    def __init__(self, V, F, record):
        self.F = np.asarray(F)
        self.E = A.unique_edges(self.F)
        self.L0 = np.linalg.norm(V[self.E[:, 0]] - V[self.E[:, 1]], axis=1)
        self.windows = []
        for p in record.patches:
            c = int(p.get("centre_vertex", -1))
            if not 0 <= c < len(V):
                continue
            inside = np.linalg.norm(V - V[c], axis=1) < float(p["radius"])
            mask = inside[self.E[:, 0]] & inside[self.E[:, 1]]
            if mask.any():
                self.windows.append(mask)

    def apply(self, trial: Trial, Va, Fa) -> None:
        Fa = np.asarray(Fa)
        if Fa.shape != self.F.shape or len(Va) <= int(self.E.max()) or not np.array_equal(Fa, self.F):
            return
        ok = self.L0 > 0
        ratio = np.linalg.norm(Va[self.E[:, 0]] - Va[self.E[:, 1]], axis=1)[ok] / self.L0[ok]
        med = float(np.median(ratio))
        if not med > 0:
            return
        strain = np.zeros(len(self.E))
        strain[ok] = np.abs(ratio / med - 1)
        trial.strain_p95 = float(np.quantile(strain[ok], 0.95))
        if self.windows:
            trial.window_strain = float(max(strain[w].mean() for w in self.windows))


def _diagnose(trial: Trial, report, record) -> None:
    """Where the bits went: windows not located on the suspect, located but unread, read
    wrong; and how far the located windows' salient change moved from the marked mesh's.

    The detector reads each bit in its patch's window, placed by registering the record's
    window centres onto the suspect (or, without a registration, at the matched patch): a
    patch the matching missed is still read when its window is located (per-patch
    ``located``; cores before the windows had no such field, there a patch is located when
    matched). Counted per carrier (a record patch; a payload bit has one or more, and is
    decoded from their soft votes): unlocated + unread + wrong is the number of carriers
    that did not read right, carriers - carriers_correct, not the payload's BER x bits."""
    try:
        pp = list(report.per_patch)
        rp = list(record.patches)
        h = float(record.params.h)
    except Exception:
        return

    def is_located(p) -> bool:
        return bool(p["located"]) if "located" in p else p["found_patch"] >= 0

    found = [p for p in pp if is_located(p)]
    trial.unmatched = sum(p["found_patch"] < 0 for p in pp)
    trial.unlocated = len(pp) - len(found)
    trial.carriers = len(pp)
    trial.carriers_correct = sum(p["bit"] == p["expected"] for p in pp)
    trial.unread = sum(p["bit"] == "?" for p in found)
    trial.wrong = sum(p["bit"] not in ("?",) and p["bit"] != p["expected"] for p in found)
    drift = []
    for p in found:
        q = rp[p["index"]] if 0 <= p["index"] < len(rp) else None
        if q and q["salient"]:
            drift.append(abs(p["relative_change"] - (q["salient_marked"] / q["salient"] - 1)) / h)
    if drift and h > 0:
        trial.drift_h = float(np.median(drift))


# --------------------------------------------------------------- one model (worker)
def _patch_sets(V, F):
    """Vertex sets of the original's significant patches (meshmark.info)."""
    try:
        a = _mm().info(V, F)
        labels = np.asarray(a.patch_labels)
    except Exception:
        return []
    return [np.flatnonzero(labels == k) for k in range(int(labels.max()) + 1)] if labels.size else []


def evaluate_model(job: dict) -> dict:
    """Marks one model and runs the attack plan on it."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    rel, root, master, plan, kind = job["rel"], job["root"], job["master"], job["plan"], job["kind"]
    name = job["name"]
    out = {"name": name, "rel": rel, "kind": kind, "trials": [], "error": "", "info": {}}
    t0 = time.perf_counter()
    try:
        skin = None
        target = None
        if kind == "skinned":
            skin = A.load_skinned(os.path.join(root, rel)).welded()
            V, F = skin.V, skin.F
        else:
            V, F = load_mesh(os.path.join(root, rel))
            if kind == "pair":
                Vt, Ft = load_mesh(os.path.join(root, job["target"]))
                if Vt.shape != V.shape:
                    raise ValueError(f"{job['target']}: {len(Vt)} vertices after welding, "
                                     f"{rel} has {len(V)}: not a pose pair")
                target = Vt
        info = out["info"]
        info.update(vertices=int(len(V)), faces=int(len(F)), closed=A._is_closed(F),
                    diag=A.bbox_diagonal(V))
        # Validation models are all reported on; development goal models are the closed ones of 10 k+.
        info["goal_model"] = bool(kind == "model" and (job.get("split") == "validation"
                                                        or (info["closed"] and len(V) >= 10000)))
        if kind == "skinned":
            _skinned_asset_trials(job, out)
        seed = derive_seed(master, name, "embed")
        info["embed_seed"] = seed
        t = time.perf_counter()
        try:
            marked, record = _embed(V, F, seed, job["nbits"], job.get("target_psnr"))
        except Exception as e:  # the core refusing a model is a result, not a failure of the run
            info["embed_error"] = f"{type(e).__name__}: {e}"
            info["embed_seconds"] = time.perf_counter() - t
            out["seconds"] = time.perf_counter() - t0
            return out
        info["embed_seconds"] = time.perf_counter() - t
        info["record_psnr"] = float(getattr(record, "psnr", float("nan")))
        info["h"] = float(record.params.h)
        d = M.distortion(V, F, marked, F, seed=seed % 2**31)
        info.update(psnr=d.psnr, mrms_pct=d.mrms_pct, hausdorff_pct=d.hausdorff_pct)
        try:
            t = time.perf_counter()
            restored = np.asarray(_mm().recover(marked, F, record), dtype=np.float64).reshape(-1, 3)
            info["recover_seconds"] = time.perf_counter() - t
            d = M.distortion(V, F, restored, F, seed=seed % 2**31)
            info.update(rec_psnr=d.psnr, rec_mrms_pct=d.mrms_pct, rec_hausdorff_pct=d.hausdorff_pct)
        except Exception as e:
            info["recover_error"] = f"{type(e).__name__}: {e}"
        base = Trial(name, "none", "none", 0, "marked", 0, 0)
        _run_detect(base, marked, F, record)
        out["trials"].append(asdict(base))

        # ---- attacks
        patches = _patch_sets(V, F) if "crop" in plan else []
        strain = _Strain(marked, F, record)
        todo = []
        if kind == "model":
            for attack, (strengths, reps) in plan.items():
                for s in strengths:
                    for rep in range(reps):
                        todo.append((attack, s, rep))
        elif kind == "pair":
            todo = [("pose_pair", 1.0, 0)]
        else:
            todo = [("skin_pose", f, 0) for f in POSE_FRAMES]
        for attack, s, rep in todo:
            seed_a = derive_seed(master, name, attack, s, rep)
            if attack == "pose_pair":
                fam, label = "pose (pair)", f"{job['target'].split('/')[-1]} x{s:g}"
            elif attack == "skin_pose":
                fam, label = "pose (skinned)", f"{skin.animations[0]} @ {s:g}"
            else:
                fam, label = A.ATTACKS[attack].family, A.ATTACKS[attack].label(s)
            tr = Trial(name, attack, fam, s, label, rep, seed_a)
            t = time.perf_counter()
            try:
                if attack == "crop":
                    direction = None
                    Va, Fa, kept = A.crop_plane_map(marked, F, s, seed_a, direction)
                    if patches:
                        alive = np.zeros(len(V), bool)
                        alive[kept] = True
                        tr.patches_left = float(np.mean([alive[p].mean() >= 0.5 for p in patches]))
                elif attack == "pose_pair":
                    Va, Fa = A.pose_transfer(marked, F, s, seed_a, source=V, target=target)
                elif attack == "skin_pose":
                    Va, Fa = A.skin_pose(marked, F, s, seed_a, model=skin)
                else:
                    Va, Fa = A.ATTACKS[attack].fn(marked, F, s, seed_a)
            except Exception as e:
                tr.error = f"attack: {type(e).__name__}: {e}"
                tr.attack_seconds = time.perf_counter() - t
                out["trials"].append(asdict(tr))
                continue
            tr.attack_seconds = time.perf_counter() - t
            tr.vertices_after = int(len(Va))
            strain.apply(tr, np.asarray(Va, dtype=np.float64), Fa)
            _run_detect(tr, Va, Fa, record)
            out["trials"].append(asdict(tr))

    except Exception as e:
        out["error"] = f"{type(e).__name__}: {e}"
        out["traceback"] = traceback.format_exc()
    out["seconds"] = time.perf_counter() - t0
    return out


def fp_chunk(job: dict) -> dict:
    """False-positive trials of one model for the seeds job["seeds"]: the
    unmarked model against its would-be records (a real embed whose output is
    discarded), and the marked model (its evaluation mark, made again: embed
    is deterministic) against those records, which carry other keys."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    name, master, nbits = job["name"], job["master"], job["nbits"]
    out = {"name": name, "fp": [], "records": [], "error": ""}
    try:
        V, F = load_mesh(os.path.join(job["root"], job["rel"]))
    except Exception as e:
        out["error"] = f"{type(e).__name__}: {e}"
        return out
    try:
        marked, _ = _embed(V, F, derive_seed(master, name, "embed"), nbits, job.get("target_psnr"))
    except Exception:
        marked = None   # reported with the model; the unmarked trials still run
    for k in job["seeds"]:
        s = derive_seed(master, name, "fp", k)
        try:
            _, rec = _embed(V, F, s, nbits, job.get("target_psnr"))
        except Exception as e:
            out["fp"].append({"model": name, "record_of": name, "mesh": "unmarked", "seed": s,
                              "detected": False, "p_value": float("nan"), "ber": float("nan"),
                              "error": f"embed: {type(e).__name__}: {e}"})
            continue
        if k < job["cross_records"]:
            out["records"].append(rec.to_json())
        for mesh_kind, P in (("unmarked", V), ("marked, other key", marked)):
            if P is None:
                continue
            tr = Trial(name, "fp", "fp", 0, mesh_kind, k, s)
            _run_detect(tr, P, F, rec)
            out["fp"].append({"model": name, "record_of": name, "mesh": mesh_kind, "seed": s,
                              "detected": tr.detected, "p_value": tr.p_value, "ber": tr.ber,
                              "error": tr.error})
    return out


def _skinned_asset_trials(job: dict, out: dict) -> None:
    """The skinned character through the real glTF asset path: the .glb is
    marked by meshmark.gltf.embed_bytes, the marked file's skinned positions
    are baked at frames of its first animation (linear blend skinning) and
    written back into the .glb, which meshmark.gltf.detect_bytes reads."""
    mm = _mm()
    gl = getattr(mm, "gltf", None)
    info = out["info"]
    if gl is None or not gl.available():
        info["asset_path"] = "this meshmark build has no glTF path"
        return
    name, rel = job["name"], job["rel"]
    seed = derive_seed(job["master"], name, "embed-asset")
    data = A.glb_bytes(os.path.join(job["root"], rel))
    t = time.perf_counter()
    try:
        res = gl.embed_bytes(data, "glb", nbits=int(job["nbits"]), seed=seed, target_psnr=job.get("target_psnr") or None)
        marked_glb, record_json = bytes(res["output"]), res["record_json"]
    except Exception as e:
        info["asset_embed_error"] = f"{type(e).__name__}: {e}"
        tr = Trial(name, "skin_pose_asset", "pose (skinned, glTF path)", 0, "marked .glb", 0, seed,
                   error=f"asset embed: {type(e).__name__}: {e}")
        out["trials"].append(asdict(tr))
        return
    info["asset_embed_seconds"] = time.perf_counter() - t
    skin = A.load_skinned(marked_glb, name=rel)
    for frame in (0.0,) + POSE_FRAMES:
        label = "marked .glb, unposed" if frame == 0.0 else f"{skin.animations[0]} @ {frame:g}"
        tr = Trial(name, "skin_pose_asset", "pose (skinned, glTF path)", frame, label, 0, seed)
        t = time.perf_counter()
        try:
            glb = marked_glb if frame == 0.0 else skin.to_glb(skin.posed(None, 0, frame * skin.durations[0]))
        except Exception as e:
            tr.error = f"attack: {type(e).__name__}: {e}"
            out["trials"].append(asdict(tr))
            continue
        tr.attack_seconds = time.perf_counter() - t
        tr.vertices_after = int(len(skin.V))
        t = time.perf_counter()
        try:
            r = gl.detect_bytes(glb, record_json).overall
            tr.ber, tr.ber_read = float(r.ber), float(r.ber_read)
            tr.detected, tr.p_value = bool(r.detected), float(r.p_value)
            tr.matched, tr.patches_found = int(r.matched), int(r.patches)
            tr.located = int(getattr(r, "located", r.matched))
        except Exception as e:
            tr.error = f"detect: {type(e).__name__}: {e}"
        tr.detect_seconds = time.perf_counter() - t
        out["trials"].append(asdict(tr))


def cross_detect(job: dict) -> List[dict]:
    """Records of other models against this unmarked model."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    mm = _mm()
    rows = []
    try:
        if job["kind"] == "skinned":
            sk = A.load_skinned(os.path.join(job["root"], job["rel"])).welded()
            V, F = sk.V, sk.F
        else:
            V, F = load_mesh(os.path.join(job["root"], job["rel"]))
    except Exception as e:
        return [{"model": job["name"], "record_of": "?", "mesh": "unmarked", "seed": 0, "detected": False,
                 "p_value": float("nan"), "ber": float("nan"), "error": f"load: {e}"}]
    for owner, text in job["records"]:
        tr = Trial(job["name"], "fp", "fp", 0, "unmarked", 0, 0)
        try:
            rec = mm.Record.from_json(text)
        except Exception as e:
            tr.error = f"record: {e}"
        else:
            _run_detect(tr, V, F, rec)
        rows.append({"model": job["name"], "record_of": owner, "mesh": "unmarked",
                     "seed": int(json.loads(text).get("seed", 0)) if text.lstrip().startswith("{") else 0,
                     "detected": tr.detected, "p_value": tr.p_value, "ber": tr.ber, "error": tr.error})
    return rows


# --------------------------------------------------------------- output helpers
class Output:
    """Writes files atomically into a directory (temporary name, then rename)."""

    def __init__(self, path: str):
        self.path = path
        os.makedirs(path, exist_ok=True)
        self.written: List[str] = []

    def write(self, name: str, data) -> str:
        final = os.path.join(self.path, name)
        tmp = final + ".tmp"
        mode = "wb" if isinstance(data, bytes) else "w"
        with open(tmp, mode) as fh:
            fh.write(data)
        os.replace(tmp, final)
        self.written.append(name)
        return final

    def csv(self, name: str, header: Sequence[str], rows: Sequence[Sequence]) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)
        return self.write(name, buf.getvalue())


def md_table(header: Sequence[str], rows: Sequence[Sequence]) -> str:
    lines = ["| " + " | ".join(map(str, header)) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c).replace("|", "\\|").replace("\n", " ") for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _f(x, nd=2):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return f"{x:.{nd}f}"


def _manifest(root: str) -> Dict[str, dict]:
    """The corpus manifest by file (V, F, closed, ...); empty if unreadable."""
    try:
        with open(os.path.join(root, "manifest.json")) as fh:
            data = json.load(fh)
    except (OSError, ValueError):
        return {}
    items = data if isinstance(data, list) else data.get("files", [])
    out = {}
    for it in items:
        if isinstance(it, dict):
            key = it.get("file") or it.get("path")
            if key:
                out[key] = it
    return out


def _git_state(path: str, watch: Sequence[str] = ("libmeshmark", "bindings/python")) -> Optional[str]:
    """'git <commit>' of the repository that tracks the file ``path``, else None
    (an installed copy inside a venv inside a repository is not tracked)."""
    import subprocess

    d = os.path.dirname(path)
    try:
        top = subprocess.run(["git", "-C", d, "rev-parse", "--show-toplevel"], capture_output=True,
                             text=True, check=True).stdout.strip()
        subprocess.run(["git", "-C", top, "ls-files", "--error-unmatch", path], capture_output=True, check=True)
        head = subprocess.run(["git", "-C", top, "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", top, "status", "--porcelain", "--", *watch],
                               capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return f"git {head}" + (f" with uncommitted changes in {' or '.join(w + '/' for w in watch)}" if dirty else "")


def source_state() -> str:
    """Where the meshmark under test comes from: $MESHMARK_SOURCE if set (e.g. the commit a
    clean export was built from), else the git state of the package's folder, else unknown;
    and the git state of the evaluation code."""
    ev = _git_state(os.path.realpath(__file__), ("tools/meshmark_eval",))
    pkg = os.environ.get("MESHMARK_SOURCE")
    if not pkg:
        try:
            import meshmark

            pkg = _git_state(os.path.realpath(meshmark.__file__))
        except Exception:
            pkg = None
    return (f"package {pkg or 'installed, source not recorded'}; evaluation code "
            f"{ev or 'installed, source not recorded'}")


def library_versions() -> Dict[str, str]:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for dist in ("meshmark", "numpy", "scipy", "trimesh", "pymeshlab", "libigl", "fast-simplification",
                 "DracoPy", "pygltflib", "matplotlib"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    try:
        out["meshmark (module)"] = str(_mm().__version__)
    except Exception as e:
        out["meshmark (module)"] = f"unavailable ({type(e).__name__})"
    return out


# --------------------------------------------------------------- the report
CROP_SUMMARY_HEADER = ["removed", "trials", "patches left", "BER 0 of read bits", "nothing read (N/E)",
                       "all bits right (unread = wrong)", ">= 75 % of patches left: BER 0 of read bits"]


def crop_summary(crops: Sequence[Trial]) -> List[list]:
    """One row per area removed, in the order first met: the counts of the crop
    trials behind the per-trial rows of crops.csv."""
    rows = []
    for label in dict.fromkeys(t.label for t in crops):
        ts = [t for t in crops if t.label == label]
        left = [t.patches_left for t in ts]
        read = [t for t in ts if not t.error and t.located > 0]
        big = [t for t in read if t.patches_left >= 0.75]
        rows.append([label, len(ts), f"{_f(min(left))}–{_f(max(left))}", sum(t.ber_read == 0 for t in read),
                     len(ts) - len(read), sum(t.ber == 0 for t in read),
                     f"{sum(t.ber_read == 0 for t in big)}/{sum(t.patches_left >= 0.75 for t in ts)}"])
    return rows


POSE_ATTACKS = ("pose_pair", "skin_pose", "skin_pose_asset")
POSE_SUMMARY_HEADER = ["model", "family", "poses", "BER per pose", "detected", "error"]


def pose_summary(poses: Sequence[Trial]) -> List[list]:
    """One row per model and family of the re-posing trials of poses.csv, in
    the order first met: the poses, their BERs in order, how many were
    detected, and the first error."""
    rows = []
    for key in dict.fromkeys((t.model, t.family) for t in poses):
        ts = [t for t in poses if (t.model, t.family) == key]
        rows.append([key[0], key[1], len(ts), ", ".join(t.cell for t in ts),
                     f"{sum(bool(t.detected) for t in ts)} of {len(ts)}", next((t.error for t in ts if t.error), "")])
    return rows


IMPERCEPTIBILITY_HEADER = ["model", "vertices", "faces", "closed", "goal model", "strength h", "PSNR marked (dB)",
                           "MRMS marked (%)", "Hausdorff marked (%)", "PSNR recovered (dB)", "MRMS recovered (%)",
                           "Hausdorff recovered (%)", "BER unattacked", "embed (s)", "detect (s)"]


def imperceptibility_rows(results: List[dict]) -> List[list]:
    """One row of IMPERCEPTIBILITY_HEADER per model; a model not marked says why."""
    imp_rows = []
    for r in results:
        i = r["info"]
        base = next((Trial(**t) for t in r["trials"] if t["attack"] == "none"), None)
        if "embed_error" in i or r["error"]:
            why = i.get("embed_error") or r["error"]
            imp_rows.append([r["name"], i.get("vertices", "–"), i.get("faces", "–"), i.get("closed", "–"),
                             i.get("goal_model", False), "–", "not marked: " + why.replace("|", "/")]
                            + ["–"] * 6 + [_f(i.get("embed_seconds")), "–"])
            continue
        imp_rows.append([r["name"], i.get("vertices", "–"), i.get("faces", "–"), i.get("closed", "–"),
                         i.get("goal_model", False), _f(i.get("h"), 4), _f(i.get("psnr")), _f(i.get("mrms_pct"), 5),
                         _f(i.get("hausdorff_pct"), 4), _f(i.get("rec_psnr")), _f(i.get("rec_mrms_pct"), 5),
                         _f(i.get("rec_hausdorff_pct"), 4), base.cell if base else "E: " + r["error"],
                         _f(i.get("embed_seconds")), _f(base.detect_seconds if base else None)])
    return imp_rows


def _value(t: Trial) -> float:
    """A trial's BER in % for plots and comparisons; N and E count as 100 %."""
    if t.error or t.located == 0:
        return 100.0
    return 100.0 * (t.ber_read if t.attack == "crop" else t.ber)


def _worst(ts: Sequence[Trial]) -> Trial:
    """The worst of a cell's repetitions: N or E above any BER, the first of equals."""
    return max(ts, key=lambda t: 2.0 if t.error or t.located == 0 else (t.ber_read if t.attack == "crop" else t.ber))


def robustness_table(trials: Sequence[Trial], names: Sequence[str]) -> Tuple[list, List[list]]:
    """Rows attack + strength in the order run, columns the models: the worst
    cell over the repetitions, and the paper's best–worst at that row."""
    cell: Dict[Tuple[str, object, str], List[Trial]] = {}
    for t in trials:
        if t.model in names:
            cell.setdefault((t.attack, t.strength, t.model), []).append(t)
    rows_key = list(dict.fromkeys((a, s) for a, s, _ in cell))
    header = ["attack", "strength"] + list(names) + ["paper (best–worst)"]
    rows = []
    for attack, s in rows_key:
        label = next(t.label for t in trials if t.attack == attack and t.strength == s)
        row = [attack, label]
        for n in names:
            ts = cell.get((attack, s, n))
            row.append(_worst(ts).cell if ts else "–")
        ps = PAPER.get((attack, s))
        st = _paper_stats(ps) if ps else None
        row.append(f"{st[0]:.0f}–{st[1]:.0f}%" if st else "")
        rows.append(row)
    return header, rows


def _ours_for_paper_row(trials: Sequence[Trial], goal_names: Sequence[str], attack: str, s) -> List[float]:
    """Our goal-model trials that answer one row of the paper's tables, in %."""
    if attack == "crop":
        return [_value(t) for t in trials if t.attack == "crop" and t.model in goal_names and t.patches_left >= 0.75]
    if attack == "pose":
        return [_value(t) for t in trials if t.attack in ("arap_bend", "arap_twist") and t.model in goal_names]
    return [_value(t) for t in trials if t.attack == attack and t.strength == s and t.model in goal_names]


PAPER_HEADER = (["attack", "strength"] + [f"paper {i + 1}" for i in range(8)]
                + ["ours (worst)", "as good, better where paper > 0"])


def paper_comparison(trials: Sequence[Trial], goal_names: Sequence[str]) -> Tuple[List[list], List[bool]]:
    """One row per row of the paper's Tables 2-3: its cells, our worst goal
    model, and whether ours is as good; and the verdicts of the rows run."""
    rows, verdicts = [], []
    for (attack, s), vals in PAPER.items():
        ours = _ours_for_paper_row(trials, goal_names, attack, s)
        best, wst = _paper_stats(vals)
        label = s if isinstance(s, str) else A.ATTACKS[attack].label(s)
        if ours:
            our_worst = max(ours)
            ok = our_worst <= best and (wst == 0 or our_worst < wst)
            verdicts.append(ok)
            verdict = "yes" if ok else "NO"
        else:
            our_worst, verdict = float("nan"), "not run"
        rows.append([attack, label] + [_fmt_paper(v) for v in vals] + [""] * (8 - len(vals))
                    + [_f(our_worst, 0) + ("%" if ours else ""), verdict])
    return rows, verdicts


def _cell_pct(cell: str) -> Optional[float]:
    """A table cell in %: '17%' is 17, N and E count as 100, anything else None."""
    if cell in ("N", "E"):
        return 100.0
    return float(cell[:-1]) if cell.endswith("%") and cell[:-1].replace(".", "").isdigit() else None


ROBUSTNESS_SUMMARY_HEADER = ["attack", "strengths", "cells", "BER 0", "N or E", "median", "worst (model, strength)"]


def robustness_summary(header: Sequence[str], rows: Sequence[list]) -> List[list]:
    """One row per attack of robustness.csv's rows, in the order run: its
    strengths, how many cells (model x strength) read BER 0 or nothing, the
    median cell (N and E as 100 %) and the worst."""
    models = header[2:-1]
    out = []
    for attack in dict.fromkeys(r[0] for r in rows):
        group = [r for r in rows if r[0] == attack]
        labels = [r[1] for r in group]
        cells = [(c, m, r[1]) for r in group for m, c in zip(models, r[2:-1]) if _cell_pct(c) is not None]
        if not cells:
            continue
        pct = [_cell_pct(c) for c, _, _ in cells]
        worst = cells[int(np.argmax(pct))]
        out.append([attack, labels[0] if len(labels) == 1 else f"{labels[0]} … {labels[-1]} ({len(labels)})",
                    len(cells), sum(c == "0%" for c, _, _ in cells), sum(c in ("N", "E") for c, _, _ in cells),
                    f"{float(np.median(pct)):.0f}%", f"{worst[0]} ({worst[1]}, {worst[2]})"])
    return out


def _pct_range(vals: Sequence[float]) -> str:
    return f"{min(vals):.0f}%" if min(vals) == max(vals) else f"{min(vals):.0f}–{max(vals):.0f}%"


PAPER_SUMMARY_HEADER = ["attack", "rows", "as good", "paper (best–worst cell)", "ours (worst goal model)"]


def paper_summary(rows: Sequence[list]) -> List[list]:
    """One row per attack of paper_comparison.csv's rows: how many rows ours
    is as good at, and the range of the paper's cells and of ours."""
    out = []
    for attack in dict.fromkeys(r[0] for r in rows):
        group = [r for r in rows if r[0] == attack]
        paper = [v for r in group for v in map(_cell_pct, r[2:10]) if v is not None]
        ours = [v for v in (_cell_pct(r[-2]) for r in group) if v is not None]
        run_rows = [r for r in group if r[-1] != "not run"]
        out.append([attack, len(group), f"{sum(r[-1] == 'yes' for r in run_rows)} of {len(run_rows)}"
                    if run_rows else "not run", _pct_range(paper) if paper else "–", _pct_range(ours) if ours else "–"])
    return out


POSES_HEADER = ["model", "family", "pose", "BER", "p-value", "detected", "error"]
STRAIN_HEADER = ["model", "attack", "strength", "rep", "edge strain p95 (%)", "window strain max (%)", "BER", "detected"]
STRAIN_BINS_HEADER = ["window strain", "trials", "BER 0", "detected", "mean BER"]
CROPS_HEADER = ["model", "removed", "direction seed #", "patches left", "BER of read bits", "BER (unread = wrong)",
                "matched"]


def pose_rows(trials: Sequence[Trial]) -> List[list]:
    return [[t.model, t.family, t.label, t.cell, _f(t.p_value, 6), t.detected, t.error]
            for t in trials if t.attack in POSE_ATTACKS]


def strain_tables(trials: Sequence[Trial]) -> Tuple[List[list], List[list]]:
    """The pose attacks' strain against their reading: one row per trial, and
    the trials binned by window strain."""
    ts_all = [t for t in trials if t.attack in STRAIN_ATTACKS and not math.isnan(t.window_strain)]
    rows = [[t.model, t.attack, t.label, t.rep, _f(100 * t.strain_p95, 3), _f(100 * t.window_strain, 3),
             t.cell, t.detected] for t in ts_all]
    bins = []
    edges = STRAIN_BINS + (math.inf,)
    for lo, hi in zip(edges[:-1], edges[1:]):
        ts = [t for t in ts_all if lo <= t.window_strain < hi and not t.error]
        if not ts:
            continue
        name = f">= {100 * lo:g} %" if hi == math.inf else f"{100 * lo:g}-{100 * hi:g} %"
        bins.append([name, len(ts), sum(t.ber == 0 for t in ts), sum(t.detected for t in ts),
                     _f(float(np.mean([t.ber for t in ts])), 3)])
    return rows, bins


def crop_rows(trials: Sequence[Trial]) -> List[list]:
    return [[t.model, t.label, t.rep, _f(t.patches_left, 2), t.cell, f"{100 * t.ber:.0f}%", t.matched]
            for t in trials if t.attack == "crop"]


FP_HEADER = ["model", "record of", "mesh", "seed", "detected", "p-value", "BER", "error"]
FP_SUMMARY_HEADER = ["trials", "count", "errors", "detected", "rate", "min p", "1 % quantile p", "median p"]


def _fp_group(r: dict) -> str:
    if r["mesh"] == "unmarked":
        return "own record, unmarked" if r["record_of"] == r["model"] else "other model's record, unmarked"
    return "own mesh marked with another key"


def fp_summary(fp_rows: Sequence[dict]) -> Tuple[List[list], int, int]:
    """One row per kind of false-positive trial, and the unmarked trials and
    detections among them."""
    groups: Dict[str, List[dict]] = {}
    for r in fp_rows:
        groups.setdefault(_fp_group(r), []).append(r)
    rows = []
    unmarked_trials = unmarked_hits = 0
    for g, rs in groups.items():
        ok = [r for r in rs if not r["error"]]
        hits = sum(bool(r["detected"]) for r in ok)
        ps = np.array([r["p_value"] for r in ok], dtype=float)
        rows.append([g, len(ok), len(rs) - len(ok), hits, _f(hits / len(ok), 4) if ok else "–",
                     _f(float(ps.min()), 6) if ok else "–",
                     _f(float(np.quantile(ps, 0.01)), 6) if ok else "–",
                     _f(float(np.median(ps)), 4) if ok else "–"])
        if g.endswith("unmarked"):
            unmarked_trials += len(ok)
            unmarked_hits += hits
    return rows, unmarked_trials, unmarked_hits


def _goal(text: str, ok, detail: str) -> dict:
    return {"goal": text, "pass": bool(ok), "detail": detail}


def _zero_ber_goal(text: str, ts: Sequence[Trial], bad: Sequence[Trial], describe) -> dict:
    """A goal that every trial of ts reads BER 0; bad are the ones that do not."""
    return _goal(text, not bad, f"{len(ts) - len(bad)}/{len(ts)} trials at 0"
                 + ("; failing: " + ", ".join(describe(t) for t in bad[:3]) + (", ..." if len(bad) > 3 else "")
                    if bad else ""))


def marking_goals(models: Sequence[dict], goal_names: Sequence[str], nbits: int) -> List[dict]:
    """Issue 4's goals on marking: every goal model marked at >= 70 dB, and read at BER 0 unattacked."""
    infos = {r["name"]: r["info"] for r in models}
    psnrs = {n: infos[n].get("psnr", float("nan")) for n in goal_names}
    unmarked = {n: infos[n]["embed_error"] for n in goal_names if "embed_error" in infos[n]}
    goals = [_goal(f"every goal model marked with {nbits} bits at PSNR >= 70 dB",
                   bool(goal_names) and not unmarked and all(p >= 70 for p in psnrs.values()),
                   ", ".join(f"{n} {_f(p)} dB" if n not in unmarked else f"{n} not marked ({unmarked[n]})"
                             for n, p in psnrs.items()) or "no goal model")]
    base = [(r["name"], next((Trial(**t) for t in r["trials"] if t["attack"] == "none"), None)) for r in models]
    base = [(n, b) for n, b in base if n in goal_names]
    goals.append(_goal("BER 0 on the unattacked marked goal models",
                       all(b is not None and not b.error and b.ber == 0 for _, b in base) and goal_names,
                       ", ".join(f"{n} {b.cell if b else 'E'}" for n, b in base)))
    return goals


def attack_goals(trials: Sequence[Trial], goal_names: Sequence[str]) -> List[dict]:
    """Issue 4's goals of BER 0 under the attacks of ZERO_BER, crops leaving
    >= 75 % of the patches and re-posing, for those run."""
    goals = []
    for attack, cond in ZERO_BER.items():
        ts = [t for t in trials if t.attack == attack and t.model in goal_names and (cond is None or cond(t.strength))]
        if ts:
            goals.append(_zero_ber_goal(f"BER 0 under {attack}" + (" at >= 11 bits" if attack == "draco" else ""), ts,
                                        [t for t in ts if t.error or t.ber != 0],
                                        lambda t: f"{t.model} {t.label} {t.cell}"))
    ts = [t for t in trials if t.attack == "crop" and t.model in goal_names and t.patches_left >= 0.75]
    if ts:
        goals.append(_zero_ber_goal("BER 0 (of read bits) under crops leaving >= 75 % of the patches", ts,
                                    [t for t in ts if t.error or t.located == 0 or t.ber_read != 0],
                                    lambda t: f"{t.model} {t.label} {t.cell} (left {t.patches_left:.2f})"))
    ts = [t for t in trials if t.attack in POSE_ATTACKS]
    if ts:
        goals.append(_zero_ber_goal("BER 0 under re-posing (pose pairs, skinned characters)", ts,
                                    [t for t in ts if t.error or t.ber != 0],
                                    lambda t: f"{t.model} {t.label} {t.cell}"))
    return goals


def comparison_goals(cmp_rows: Sequence[list], verdicts: Sequence[bool], unmarked_trials: int,
                     unmarked_hits: int) -> List[dict]:
    """Issue 4's goals against the paper's tables and on false positives."""
    goals = []
    if verdicts:
        goals.append(_goal("at least as good as the paper's best model at each strength of Tables 2-3 it reports, "
                           "better where it shows N or BER > 0", all(verdicts),
                           f"{sum(verdicts)}/{len(verdicts)} rows (per attack below, per row in paper_comparison.csv)"))
    if unmarked_trials:
        rate = unmarked_hits / unmarked_trials
        goals.append(_goal("false-positive rate below 1/1000 on unmarked models", rate < 1e-3,
                           f"{unmarked_hits} detections in {unmarked_trials} trials"
                           + ("" if unmarked_trials >= 1000 else
                              f" (fewer than 1000 trials: the bound is only {1 / unmarked_trials:.3g})")))
    return goals


def weakest_attacks(trials: Sequence[Trial], goal_names: Sequence[str]) -> List[Tuple[float, Tuple[str, object]]]:
    """The five attack + strength rows of highest mean BER over the goal models."""
    by_key: Dict[Tuple[str, object], List[float]] = {}
    for t in trials:
        if t.model in goal_names and t.attack not in ("none", "fp"):
            by_key.setdefault((t.attack, t.strength), []).append(_value(t))
    return sorted(((np.mean(v), k) for k, v in by_key.items()), key=lambda x: -x[0])[:5]


LOSS_HEADER = ["attack", "trials", "carrier readings lost", "window not located", "located, unread", "read wrong",
               "patch not matched (window still read if located)", "median salient drift (h)"]


def bit_losses(trials: Sequence[Trial], goal_names: Sequence[str]) -> List[list]:
    """Per attack over the goal models: where the carrier readings were lost."""
    loss: Dict[str, List[Trial]] = {}
    for t in trials:
        if t.model in goal_names and t.attack not in ("none", "fp") and not t.error:
            loss.setdefault(t.attack, []).append(t)
    rows = []
    for attack, ts in loss.items():
        d = [t.drift_h for t in ts if not math.isnan(t.drift_h)]
        rows.append([attack, len(ts), sum(t.unlocated + t.unread + t.wrong for t in ts), sum(t.unlocated for t in ts),
                     sum(t.unread for t in ts), sum(t.wrong for t in ts), sum(t.unmatched for t in ts),
                     _f(float(np.median(d)) if d else float("nan"), 2)])
    return rows


def md_run(settings: dict, goals: Sequence[dict], goal_names: Sequence[str]) -> List[str]:
    """The report's title, how it was run, and the goals."""
    nbits, split = settings["nbits"], settings.get("split", "development")
    params = (f"defaults (`meshmark.embed(V, F, nbits={nbits}, seed=...)`)" if not settings.get("target_psnr") else
              f"defaults with a PSNR budget (`meshmark.embed(V, F, nbits={nbits}, seed=..., "
              f"target_psnr={settings['target_psnr']:g})`: the strongest h = 0.02 x 1.5^k keeping it, or a weaker one)")
    md = [f"# meshmark robustness report ({settings['mode']} mode, {split} set)", ""]
    md += ["## Run", ""]
    md += [f"- started {settings['started']}, took {settings['seconds']:.0f} s on {settings['cpus']} CPU(s), "
           f"{settings['jobs']} worker process(es)"]
    md += [f"- command: `{settings['command']}`", f"- corpus: `{settings['corpus']}`",
           f"- payload: {nbits} bits, random per model from its embed seed; core parameters: the " + params
           + ("" if nbits == NBITS else f" — **not the paper's {NBITS} bits: the goals do not apply as stated**"),
           f"- master seed {settings['seed']}; every other seed is derived from it and the trial's labels "
           "(listed in trials.csv and false_positives.csv)",
           f"- false-positive trials: {settings['fp_seeds']} would-be records per model "
           f"({settings['big_fp_seeds']} for models above 20 000 vertices), the first "
           f"{settings['cross_records']} of each model's tried on every other model",
           f"- meshmark source: {settings['source']}",
           "- library versions: " + ", ".join(f"{k} {v}" for k, v in settings["versions"].items()), ""]
    md += ["## Goals (issue 4)", "", md_table(["goal", "met", "numbers"],
                                             [[g["goal"], "yes" if g["pass"] else "**NO**", g["detail"]] for g in goals]), ""]
    md += [(f"Models of the {split} set (tools/meshmark_eval/splits.py); "
            + ("the goals are judged on every one of them: " if split == "validation" else
               "goal models are the closed ones of 10 k vertices or more: ")
            + (", ".join(goal_names) or "none") + "."), ""]
    return md


def md_tables(imp_rows: Sequence[list], rob_header: Sequence[str], rob_rows: Sequence[list],
              cmp_rows: Sequence[list]) -> List[str]:
    """The imperceptibility, robustness and paper-comparison sections."""
    summary, unmarked = imperceptibility_summary(imp_rows)
    md = ["## Imperceptibility", "",
          "PSNR as in the paper (§4.4): 20 log10(bbox diagonal / RMSE over vertices); MRMS: the benchmark's "
          "maximum of the two one-sided RMS surface distances; Hausdorff: maximum of the two one-sided "
          "maximum distances; both in % of the bbox diagonal, from the vertices plus 20 000 surface samples. "
          "'Recovered' is `meshmark.recover` applied to the marked model. Ranges over the models; every "
          "model's row is in [imperceptibility.csv](imperceptibility.csv).", "",
          md_table(IMPERCEPTIBILITY_SUMMARY_HEADER, summary), ""] + unmarked + ([""] if unmarked else [])
    md += ["## Robustness (layout of the paper's Tables 2-3)", "",
           "Cells: BER (wrong or unread bits / 12), the worst over the repetitions (different seeds; crops: "
           "different plane directions); N: no record window could be placed (extraction failed); E: the attack or the "
           "detector raised an error (trials.csv says which). Crop rows give the BER of the bits read, as the "
           "paper does (removed patches are not counted). Strengths: the attack table of "
           "docs/robustness/README.md. "
           "One row per attack over all models and strengths; every cell is in [robustness.csv](robustness.csv).", "",
           md_table(ROBUSTNESS_SUMMARY_HEADER, robustness_summary(rob_header, rob_rows)), ""]
    md += ["## Against the paper's published numbers", "",
           "The paper's Tables 2-3 list 8 and 6 models whose names its text lost; ours are the goal models. "
           "'as good' means our worst goal model is no worse than the paper's best model at that row, and "
           "strictly better where the paper's worst is N or above 0 % (N counted as 100 %). Crop rows: all our "
           "crops that leave >= 75 % of the patches; P.D. rows: our ARAP bends and twists. One row per attack; "
           "every row with the paper's cells is in [paper_comparison.csv](paper_comparison.csv).", "",
           md_table(PAPER_SUMMARY_HEADER, paper_summary(cmp_rows)), ""]
    return md


def md_poses_and_crops(trials: Sequence[Trial], strain_bins: Sequence[list]) -> List[str]:
    """The re-posing, strain and crop sections, for the attacks run."""
    md = []
    poses = [t for t in trials if t.attack in POSE_ATTACKS]
    if poses:
        md += ["## Re-posing", "",
               "Pose pairs: the marked first pose carried into the second (displacements rotated by each vertex's "
               "one-ring rotation). Skinned: the marked bind pose skinned with a frame of "
               "the character's first animation (linear blend skinning, baked positions; the fraction is of "
               "the animation's duration). 'glTF path': the same through the asset path: the .glb marked by "
               "meshmark.gltf.embed_bytes, posed, written back as a .glb and read by meshmark.gltf.detect_bytes "
               "(its first row is the marked file unposed). One row per model and family, the poses in the "
               "order run; every trial with its p-value is in [poses.csv](poses.csv).", "",
               md_table(POSE_SUMMARY_HEADER, pose_summary(poses)), ""]
    if strain_bins:
        md += ["## Strain of the pose deformations", "",
               "A pose that bends a limb at a joint keeps the rest of the surface's edge lengths; the salient "
               "values ride on curvature, which a stretched or compressed surface changes by the same order as "
               "the strain. Per trial (ARAP bends and twists, pose pairs, skinned poses; all models): the mean "
               "|edge length ratio / its median - 1| over the edges inside each of the record's windows, its "
               "largest over the windows ('window strain'), binned; per-trial values in strain.csv.", "",
               md_table(STRAIN_BINS_HEADER, strain_bins), ""]
    crops = [t for t in trials if t.attack == "crop"]
    if crops:
        md += ["## Crops", "", "Patches left: fraction of the original's significant patches (meshmark.info) "
               "with at least half their vertices kept. All models, by the area removed; every trial "
               "(model, plane direction, BER, patches matched) is in [crops.csv](crops.csv).", "",
               md_table(CROP_SUMMARY_HEADER, crop_summary(crops)), ""]
    return md


LOSS_SUMMARY_HEADER = ["where lost", "carrier readings", "most under (attack: readings)"]


def loss_summary(loss_rows: Sequence[list]) -> List[list]:
    """bit_losses.csv's rows by cause: the readings lost to each over every
    attack, and the three attacks that lost most to it."""
    out = []
    for i, cause in ((3, "window not located"), (4, "located, unread"), (5, "read wrong"), (2, "all")):
        top = sorted(loss_rows, key=lambda r: -int(r[i]))[:3]
        out.append([cause, sum(int(r[i]) for r in loss_rows),
                    ", ".join(f"{r[0]}: {r[i]}" for r in top if int(r[i]) > 0) or "–"])
    return out


def md_losses(fp_sum: Sequence[list], loss_rows: Sequence[list], plots: Sequence[str]) -> List[str]:
    """The false-positive, bit-loss and plot sections."""
    md = ["## False positives", "",
          "Unmarked models against their own would-be records (a real embed with another seed, not applied) "
          "and against other models' records, and marked models against records made with another key, at "
          "the default decision threshold.", "", md_table(FP_SUMMARY_HEADER, fp_sum), ""]
    if loss_rows:
        md += ["## Where the bits go", "",
               "Per attack over the goal models (all strengths and repetitions), the carrier readings lost "
               "(record patches; each bit is decoded from its carriers' votes): windows not placed on the suspect "
               "(by registration or at a matched patch), placed but outside every bit's band, or read as the other "
               "bit; and, for reference, the patches the matching missed and the median drift of the located "
               "windows' salient change from the marked mesh's, in units of h: per attack in "
               "[bit_losses.csv](bit_losses.csv); by cause:", "", md_table(LOSS_SUMMARY_HEADER, loss_summary(loss_rows)), ""]
    if plots:
        md += ["## Plots", ""] + [f"![{p}]({p})" for p in plots] + [""]
    return md


def _attack_label(k: Tuple[str, object]) -> str:
    return A.ATTACKS[k[0]].label(k[1]) if k[0] in A.ATTACKS else str(k[1])


def md_weakest_cause(trials: Sequence[Trial], goal_names: Sequence[str], k: Tuple[str, object]) -> List[str]:
    """Where the weakest attack's bits went and what limits it; nothing if it lost none."""
    ts = [t for t in trials if (t.attack, t.strength) == k and t.model in goal_names and not t.error]
    lost = sum(t.unlocated + t.unread + t.wrong for t in ts)
    if not lost:
        return []
    d = [t.drift_h for t in ts if not math.isnan(t.drift_h)]
    um, ur, wr = (sum(t.unlocated for t in ts), sum(t.unread for t in ts), sum(t.wrong for t in ts))
    med = float(np.median(d)) if d else float("nan")
    cause = ("the marked windows are not located on the suspect (no registration and no matched patch)"
             if um >= max(ur, wr) else
             "the windows read are misplaced or the attack changes their curvature wholesale: their "
             "salient values moved by more than h" if med >= 1 else
             "the salient values move out of the bit bands: the attack changes curvature by more than "
             "the mark's margin")
    return ["", f"The weakest, {k[0]} at {_attack_label(k)}, loses "
            f"{lost} bits over {len(ts)} trial(s): {um} windows not located, {ur} located but unread, {wr} "
            f"read wrong; median salient drift {_f(med)} h. What limits it: {cause}."]


def md_closing(goals: Sequence[dict], weakest: Sequence, trials: Sequence[Trial], goal_names: Sequence[str],
               note: str) -> List[str]:
    """The closing note: the goals not met, the weakest attacks and what limits the weakest."""
    failed = [g for g in goals if not g["pass"]]
    md = ["## Closing note", ""]
    md += ["Goals not met (their numbers under Goals): " + ("; ".join(g["goal"] for g in failed) if failed else "none")
           + ".", ""]
    if weakest:
        md += ["Weakest attacks (mean BER over the goal models, N/E as 100 %): "
               + ", ".join(f"{k[0]} {_attack_label(k)}: {v:.0f}%" for v, k in weakest) + "."]
        md += md_weakest_cause(trials, goal_names, weakest[0][1])
    if note:
        md += ["", note]
    return md + [""]


IMPERCEPTIBILITY_SUMMARY_HEADER = ["measure", "goal models", "every model marked"]


def _span(vals: Sequence[str]) -> str:
    """The range of a column's cells that are numbers, as written; '–' if none."""
    xs = sorted((float(v), v) for v in map(str, vals) if v.replace(".", "", 1).isdigit())
    return "–" if not xs else xs[0][1] if xs[0][0] == xs[-1][0] else f"{xs[0][1]}–{xs[-1][1]}"


def imperceptibility_summary(imp_rows: Sequence[list]) -> Tuple[List[list], List[str]]:
    """The range of each measure of imperceptibility.csv over the goal models
    and over every model marked; and a line per model not marked, with why."""
    marked = [r for r in imp_rows if not str(r[6]).startswith("not marked")]
    goal = [r for r in marked if r[4] is True or r[4] == "True"]
    rows = [["models", str(len(goal)), str(len(marked))]]
    for i in [1] + list(range(5, 12)) + [13, 14]:
        rows.append([IMPERCEPTIBILITY_HEADER[i], _span([r[i] for r in goal]), _span([r[i] for r in marked])])
    rows.append(["BER unattacked 0", f"{sum(r[12] == '0%' for r in goal)} of {len(goal)}",
                 f"{sum(r[12] == '0%' for r in marked)} of {len(marked)}"])
    return rows, [f"- {r[0]}: {r[6]}" for r in imp_rows if str(r[6]).startswith("not marked")]


def build_report(results: List[dict], fp_rows: List[dict], settings: dict, out: Output) -> dict:
    """Writes every CSV, the plots and report.md of a run into out; returns the
    goals, the trials, the models' infos, the false-positive summary and the files."""
    trials = [Trial(**t) for r in results for t in r["trials"]]
    models = [r for r in results if r["kind"] == "model"]
    names = [r["name"] for r in models]
    goal_names = [r["name"] for r in models if r["info"].get("goal_model")]

    fields = list(Trial.__dataclass_fields__)
    out.csv("trials.csv", fields, [[getattr(t, f) for f in fields] for t in trials])
    rob_header, rob_rows = robustness_table(trials, names)
    out.csv("robustness.csv", rob_header, rob_rows)
    cmp_rows, verdicts = paper_comparison(trials, goal_names)
    out.csv("paper_comparison.csv", PAPER_HEADER, cmp_rows)
    imp_rows = imperceptibility_rows(results)
    out.csv("imperceptibility.csv", IMPERCEPTIBILITY_HEADER, imp_rows)
    out.csv("poses.csv", POSES_HEADER, pose_rows(trials))
    strain_rows, strain_bins = strain_tables(trials)
    out.csv("strain.csv", STRAIN_HEADER, strain_rows)
    out.csv("crops.csv", CROPS_HEADER, crop_rows(trials))
    out.csv("false_positives.csv", FP_HEADER, [[r[k] for k in ("model", "record_of", "mesh", "seed", "detected",
                                                                "p_value", "ber", "error")] for r in fp_rows])
    fp_sum, unmarked_trials, unmarked_hits = fp_summary(fp_rows)
    loss_rows = bit_losses(trials, goal_names)
    out.csv("bit_losses.csv", LOSS_HEADER, loss_rows)
    plots = make_plots(trials, names, out)

    goals = (marking_goals(models, goal_names, settings["nbits"]) + attack_goals(trials, goal_names)
             + comparison_goals(cmp_rows, verdicts, unmarked_trials, unmarked_hits))
    md = (md_run(settings, goals, goal_names) + md_tables(imp_rows, rob_header, rob_rows, cmp_rows)
          + md_poses_and_crops(trials, strain_bins) + md_losses(fp_sum, loss_rows, plots)
          + md_closing(goals, weakest_attacks(trials, goal_names), trials, goal_names, settings.get("note")))
    out.write("report.md", "\n".join(md))
    return {"goals": goals, "trials": trials, "infos": {r["name"]: r["info"] for r in results},
            "fp_summary": fp_sum, "files": out.written}


def make_plots(trials: List[Trial], names: List[str], out: Output) -> List[str]:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    fams: Dict[str, List[Trial]] = {}
    for t in trials:
        if t.model in names and t.attack in A.ATTACKS:
            fams.setdefault(A.ATTACKS[t.attack].family, []).append(t)
    files = []
    for fam, ts in fams.items():
        strengths = sorted({t.strength for t in ts})
        if len(strengths) < 2:
            continue
        fig, ax = plt.subplots(figsize=(5.5, 3.6), dpi=100)
        pct = all(A.ATTACKS[t.attack].label is A._pct for t in ts)
        k = 100.0 if pct else 1.0
        for attack in sorted({t.attack for t in ts}):
            for n in names:
                pts = {}
                for t in ts:
                    if t.attack == attack and t.model == n:
                        v = 100.0 if (t.error or t.located == 0) else 100 * (t.ber_read if attack == "crop" else t.ber)
                        pts[t.strength] = max(pts.get(t.strength, 0.0), v)
                if pts:
                    xs = sorted(pts)
                    ax.plot([k * x for x in xs], [pts[x] for x in xs], marker="o", label=f"{n}" + (f" ({attack})" if len({t.attack for t in ts}) > 1 else ""))
            paper = [(s, v) for (a, s), v in PAPER.items() if a == attack and not isinstance(s, str)]
            if paper:
                xs = [s for s, _ in paper]
                lo = [_paper_stats(v)[0] for _, v in paper]
                hi = [_paper_stats(v)[1] for _, v in paper]
                ax.fill_between([k * x for x in xs], lo, hi, color="grey", alpha=0.25, label="paper (best–worst)")
        ax.set_xlabel(f"{fam} strength" + (" (%)" if pct else ""))
        ax.set_ylabel("BER (%)  [N = 100]")
        ax.set_ylim(-3, 103)
        ax.set_title(f"BER vs strength: {fam}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=2)
        buf = io.BytesIO()
        fig.tight_layout()
        fig.savefig(buf, format="png")
        plt.close(fig)
        name = "ber_" + "".join(c if c.isalnum() else "_" for c in fam).strip("_") + ".png"
        out.write(name, buf.getvalue())
        files.append(name)
    return files


# --------------------------------------------------------------- main
def split_lists(split: str, quick: bool) -> Tuple[List[str], List[Tuple[str, str]], List[str]]:
    """(models, pose pairs, skinned characters) a mode runs on a split by default."""
    if split == "development":
        if quick:
            return QUICK_MODELS, QUICK_PAIRS, QUICK_SKINNED
        return FULL_MODELS, FULL_PAIRS, FULL_SKINNED
    if split == "validation":
        if quick:
            return S.VALIDATION_QUICK, [], []
        return S.VALIDATION_MODELS, S.VALIDATION_PAIRS, S.VALIDATION_SKINNED
    raise ValueError(f"unknown split {split!r} (development or validation)")


def run(mode: str, out_dir: str, corpus: Optional[str] = None, seed: int = 2026, jobs: int = 2, nbits: int = NBITS,
        fp_seeds: Optional[int] = None, cross_records: Optional[int] = None, models: Optional[List[str]] = None,
        note: str = "", command: str = "", plan: Optional[Dict[str, Tuple[Sequence, int]]] = None,
        max_reps: Optional[int] = None, pairs: Optional[List[Tuple[str, str]]] = None,
        skinned: Optional[List[str]] = None, target_psnr: Optional[float] = None,
        split: str = "development") -> dict:
    t0 = time.perf_counter()
    started = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
    root = corpus_root(corpus)
    quick = mode == "quick"
    defaults = split_lists(split, quick)
    model_list = defaults[0] if models is None else models
    if models is not None:   # an explicit model list: pose pairs and characters only when named
        pairs, skinned = pairs or [], skinned or []
    pair_list = defaults[1] if pairs is None else pairs
    skinned_list = defaults[2] if skinned is None else skinned
    for rel in model_list + [p for pr in pair_list for p in pr] + skinned_list:
        if not os.path.isfile(os.path.join(root, rel)):
            raise FileNotFoundError(f"model {rel}: not found under {root}")
    plan = plan or (QUICK_PLAN if quick else FULL_PLAN)
    if max_reps is not None:
        plan = {k: (st, min(r, max_reps)) for k, (st, r) in plan.items()}
    unknown = sorted(set(plan) - set(A.ATTACKS))
    if unknown:
        raise ValueError(f"unknown attack(s) in the plan: {', '.join(unknown)}")
    fp_seeds = (10 if quick else 60) if fp_seeds is None else fp_seeds
    # embedding a 50 k-vertex model takes 10-25 s: the big models get fewer would-be
    # records; the cross-model trials (detection only) make up the count
    big_fp_seeds = min(fp_seeds, 10)
    cross_records = (3 if quick else 15) if cross_records is None else cross_records
    _mm()  # fail early, with the import error, when meshmark is not built
    jobs_list = []
    for rel in model_list:
        jobs_list.append({"rel": rel, "name": short(rel), "kind": "model"})
    for src, dst in pair_list:
        jobs_list.append({"rel": src, "target": dst, "name": short(src) + "→" + short(dst), "kind": "pair"})
    for rel in skinned_list:
        jobs_list.append({"rel": rel, "name": short(rel), "kind": "skinned"})
    for j in jobs_list:
        j.update(root=root, master=seed, nbits=nbits, plan=plan if j["kind"] == "model" else {}, target_psnr=target_psnr,
                 split=split)
    chunk = 10
    manifest = _manifest(root)
    fp_jobs = []
    for j in jobs_list:
        if j["kind"] != "model":
            continue
        n = fp_seeds if manifest.get(j["rel"], {}).get("V", 0) <= 20000 else big_fp_seeds
        j["fp_seeds"] = n
        fp_jobs += [{"rel": j["rel"], "name": j["name"], "root": root, "master": seed, "nbits": nbits,
                     "target_psnr": target_psnr, "cross_records": cross_records, "seeds": list(range(k, min(k + chunk, n)))}
                    for k in range(0, n, chunk)]
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            futures = [ex.submit(evaluate_model, j) for j in jobs_list]
            fp_futures = [ex.submit(fp_chunk, j) for j in fp_jobs]
            results = [f.result() for f in futures]
            fp_results = [f.result() for f in fp_futures]
    else:
        results = [evaluate_model(j) for j in jobs_list]
        fp_results = [fp_chunk(j) for j in fp_jobs]
    failed = [r for r in results if r["error"]]
    for r in failed:
        print(f"meshmark_eval: {r['rel']}: {r['error']}", file=sys.stderr)

    fp_rows = [row for r in fp_results for row in r["fp"]]
    records: Dict[str, List[str]] = {}
    for r in fp_results:
        records.setdefault(r["name"], []).extend(r["records"])
    cross_jobs = []
    for r in results:
        if r["kind"] != "model" or r["error"]:
            continue
        recs = [(o, text) for o, texts in records.items() if o != r["name"] for text in texts]
        cross_jobs.append({"rel": r["rel"], "name": r["name"], "kind": r["kind"], "root": root, "records": recs})
    if jobs > 1 and len(cross_jobs) > 1:
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            for rows in ex.map(cross_detect, cross_jobs):
                fp_rows += rows
    else:
        for j in cross_jobs:
            fp_rows += cross_detect(j)

    settings = {"mode": mode, "split": split, "started": started, "seconds": time.perf_counter() - t0, "cpus": os.cpu_count(),
                "jobs": jobs, "nbits": nbits, "target_psnr": target_psnr, "corpus": root, "seed": seed, "fp_seeds": fp_seeds, "cross_records": cross_records,
                "big_fp_seeds": big_fp_seeds, "max_reps": max_reps, "versions": library_versions(), "note": note,
                "source": source_state(),
                "command": command or f"python tools/meshmark_eval --{mode} --split {split} --out {out_dir}"}
    out = Output(out_dir)
    summary = build_report(results, fp_rows, settings, out)
    settings["seconds"] = time.perf_counter() - t0
    out.write("settings.json", json.dumps(settings, indent=2, default=str) + "\n")
    summary["settings"] = settings
    summary["failed_models"] = [(r["rel"], r["error"]) for r in failed]
    summary["results"] = results
    return summary


def main(argv: Optional[List[str]] = None) -> int:
    p = argparse.ArgumentParser(prog="python tools/meshmark_eval",
                                description="meshmark robustness evaluation: mark, attack, detect, report.")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--quick", action="store_true", help="a fixed small subset, a few minutes on 2 cores")
    g.add_argument("--full", action="store_true", help="every model and strength (a benchmark)")
    p.add_argument("--out", required=True, help="output directory (created)")
    p.add_argument("--split", choices=("development", "validation"), default="development",
                   help="which corpus models (tools/meshmark_eval/splits.py): development, the models constants were "
                        "set on (default), or validation, the models that only report")
    p.add_argument("--corpus", help="corpus folder (default: $MESHMARK_CORPUS or ../shared/corpus)")
    p.add_argument("--seed", type=int, default=2026, help="master seed (default 2026)")
    p.add_argument("--nbits", type=int, default=NBITS, help=f"payload bits (default {NBITS}, the paper's)")
    p.add_argument("--target-psnr", type=float, metavar="DB",
                   help="mark every model with this PSNR budget (meshmark.embed's target_psnr; default: h as given)")
    p.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    p.add_argument("--fp-seeds", type=int, help="would-be records per model for the false-positive trials")
    p.add_argument("--cross-records", type=int, help="records per model tried on the other models")
    p.add_argument("--max-reps", type=int, help="at most this many repetitions (seeds) per attack and strength")
    p.add_argument("--pair", action="append", metavar="SRC:DST",
                   help="a pose pair (corpus-relative, same vertices), repeatable; with --model, none unless named")
    p.add_argument("--skinned", action="append", metavar="REL",
                   help="a skinned .glb character, repeatable; with --model, none unless named")
    p.add_argument("--model", action="append", help="corpus-relative model path (repeatable; replaces the list)")
    p.add_argument("--characters-only", action="store_true",
                   help="only the split's skinned characters (or those named by --skinned): no models, no pairs")
    p.add_argument("--attack", action="append", metavar="NAME",
                   help="only this attack of the mode's plan on the models (repeatable; e.g. arap_twist); "
                        "pose pairs and characters still run unless --model leaves them out")
    p.add_argument("--note", help="a file whose text is appended to the report's closing note")
    p.add_argument("--check", action="store_true", help="exit 1 when a goal is not met")
    a = p.parse_args(argv)
    if a.jobs < 1:
        p.error(f"--jobs must be >= 1, got {a.jobs}")
    if not 3 <= a.nbits <= 256:
        p.error(f"--nbits must be in 3..256, got {a.nbits}")
    if a.seed < 0:
        p.error(f"--seed must be >= 0, got {a.seed}")
    if a.target_psnr is not None and not a.target_psnr >= 70:
        p.error(f"--target-psnr must be a PSNR in dB of at least 70 (the core's min_psnr), got {a.target_psnr}")
    if a.characters_only and a.model:
        p.error("--characters-only runs no models: drop --model")
    if a.characters_only and a.skinned is None:
        a.skinned = split_lists(a.split, a.quick)[2]
    pairs = None
    if a.pair:
        pairs = []
        for item in a.pair:
            src, sep, dst = item.partition(":")
            if not sep or not src or not dst:
                p.error(f"--pair {item}: expected SRC:DST")
            pairs.append((src, dst))
    plan = None
    if a.attack:
        base = QUICK_PLAN if a.quick else FULL_PLAN
        unknown = [x for x in a.attack if x not in A.ATTACKS]
        if unknown:
            p.error(f"--attack {', '.join(unknown)}: unknown (known: {', '.join(sorted(A.ATTACKS))})")
        plan = {k: v for k, v in base.items() if k in a.attack}
        if not plan:
            p.error(f"--attack {', '.join(a.attack)}: not in the {'quick' if a.quick else 'full'} plan")
    if a.max_reps is not None and a.max_reps < 1:
        p.error(f"--max-reps must be >= 1, got {a.max_reps}")
    for opt in ("fp_seeds", "cross_records"):
        v = getattr(a, opt)
        if v is not None and v < 0:
            p.error(f"--{opt.replace('_', '-')} must be >= 0, got {v}")
    if os.path.exists(a.out) and not os.path.isdir(a.out):
        p.error(f"--out {a.out}: exists and is not a directory")
    note = ""
    if a.note:
        try:
            with open(a.note) as fh:
                note = fh.read().strip()
        except OSError as e:
            p.error(f"--note {a.note}: {e.strerror}")
    try:
        summary = run("quick" if a.quick else "full", a.out, corpus=a.corpus, seed=a.seed, jobs=a.jobs, nbits=a.nbits,
                      fp_seeds=a.fp_seeds, cross_records=a.cross_records, note=note,
                      models=[] if a.characters_only else a.model,
                      max_reps=a.max_reps, pairs=pairs, skinned=a.skinned, plan=plan, target_psnr=a.target_psnr,
                      split=a.split,
                      command="python tools/meshmark_eval " + " ".join(argv if argv is not None else sys.argv[1:]))
    except (FileNotFoundError, ValueError, ImportError) as e:
        print(f"meshmark_eval: error: {e}", file=sys.stderr)
        return 2
    for gl in summary["goals"]:
        print(f"{'PASS' if gl['pass'] else 'FAIL'}  {gl['goal']}: {gl['detail']}")
    print(f"report: {os.path.join(a.out, 'report.md')} ({summary['settings']['seconds']:.0f} s)")
    if summary["failed_models"]:
        return 1
    if a.check and not all(gl["pass"] for gl in summary["goals"]):
        return 1
    return 0
