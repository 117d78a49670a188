"""The corpus split: which models may set a constant, and which only report.

Development models are those whose trials set a detector threshold, an
embedder rule or a test's expectation, and the other resolutions or scans of
the same surfaces (a constant tuned on one decimation of the Stanford dragon
has seen every decimation of it). Every other corpus model is a validation
model: no constant may be chosen by looking at its results, and the figures
the README quotes are its figures (docs/robustness/README.md, "The split").

The embedder's capacity rules were checked on a sweep of most of the corpus
(docs/corpus-results.md); capacity and PSNR figures are therefore not
validation figures, the robustness figures are.
"""
from __future__ import annotations

from typing import Dict, List

# Models whose trials tuned something, by what they tuned.
DEVELOPMENT: Dict[str, str] = {
    "classic/correspondence/dragon.obj": "goal model: crop clearance, shape rule, lock search",
    "classic/alecjacobson/rocker-arm.obj": "goal model: lock-scale tolerance (a crop of it)",
    "classic/threedscans/tennyson_10k.glb": "goal model; glTF decision tests",
    "classic/libigl/armadillo.obj": "goal model",
    "classic/alecjacobson/horse.ply": "goal model (horse48k)",
    "classic/alecjacobson/nefertiti.obj": "goal model",
    "classic/correspondence/kitten.obj": "evaluation model; re-posed copies in the CLI tests",
    "classic/correspondence/horse.obj": "evaluation model",
    "poses/llorz_cat0.off": "pose pair: the shape rule",
    "poses/llorz_cat1.off": "pose pair: the shape rule",
    "poses/tosca_cat0.off": "pose pair: the shape rule",
    "poses/tosca_cat6.off": "pose pair: the shape rule",
    "skinned/CesiumMan.glb": "skinned character: the shape rule, carrier avoidance",
    "skinned/mannequiny_gdquest.glb": "skinned character: the shape rule",
    "skinned/BrainStem_threejs-reexport.glb": "skinned character: the shape rule",
    "skinned/Fox.glb": "skinned character in the evaluation",
    "draco/threedscans_einstein.glb": "the glTF re-quantization check",
    "draco/threedscans_rhino.glb": "the glTF re-quantization rounds",
    # The same surfaces at other resolutions or in other files.
    "classic/euclid/dragon.ply": "same surface as the correspondence dragon",
    "classic/stanford_lab2/dragon_vrip_res4.ply": "same surface as the correspondence dragon",
    "classic/euclid/kitten.off": "same surface as the correspondence kitten",
    "draco/BrainStem_Draco.glb": "same asset as the BrainStem re-export",
}

# Validation models the robustness evaluation marks and attacks (static meshes
# of 2.9 k-50 k vertices, closed and open, scanned, sculpted and CAD).
VALIDATION_MODELS: List[str] = [
    "classic/alecjacobson/homer.obj",
    "classic/alecjacobson/cheburashka.obj",
    "classic/alecjacobson/fandisk.obj",
    "classic/alecjacobson/spot.obj",
    "classic/libigl/bunny.off",
    "classic/libigl/fertility.off",
    "classic/libigl/decimated-max.obj",
    "classic/libigl/camelhead.off",
    "classic/threedscans/beethoven_13k.glb",
    "classic/libigl/face.obj",
    "classic/alecjacobson/beast.obj",
    "draco/threedscans_Hundepaar.glb",
]
# Quick runs (the tests) use two small validation models.
VALIDATION_QUICK: List[str] = ["classic/alecjacobson/homer.obj", "classic/libigl/fertility.off"]

# Validation skinned characters (posed by their own animations, baked).
VALIDATION_SKINNED: List[str] = [
    "game/quaternius_Stag.gltf",
    "game/quaternius_Wolf.gltf",
    "game/quaternius_Fox.gltf",
    "skinned/RiggedFigure.glb",
]
# No pose pair is left for validation: both pairs in the corpus are development.
VALIDATION_PAIRS: List[tuple] = []


def split_of(rel: str) -> str:
    """'development' or 'validation' for a corpus-relative path."""
    return "development" if rel in DEVELOPMENT else "validation"
