// The constants that a measurement set, one line each: what it decides, and
// the development-set experiment that set it (docs/tuning.md has the numbers
// and the commands). Tune on the development models only
// (bindings/python/meshmark/eval/splits.py); the validation models only report.
#pragma once

namespace meshmark {
namespace detail {
namespace tuning {

// ---- detection: which windows are read (docs/method.md §5)
// Share of a window's tapered area that must remain for it to be read (evaluation crops, goal models).
constexpr double kMinWindowArea = 0.85;
// The same where the registration locked on the original's vertices (dragon and nefertiti cut by 10-20 %).
constexpr double kMinWindowAreaLocked = 0.92;
// A new boundary within this many radii of a window's centre leaves it unread (the evaluation's 128 plane crops).
constexpr double kMinClearance = 0.7;
// How much nearer an open original's own boundary may come under resampling, in radii (about an edge).
constexpr double kClearanceMargin = 0.1;
// A re-posed copy's window whose shape changed by more than this is left unread (evaluation bends and twists).
constexpr double kMaxShapeChange = 0.03;
// ... and by more than this many times the copy's median change (evaluation bends and twists).
constexpr double kShapeOverMedian = 2.0;
// The shape rule applies only where some window changed by less than this (horse48k smoothed by 35 %: 0.009).
constexpr double kRigidShape = 0.002;

// ---- detection: registration and vertex lock (docs/method.md §5)
// A mapped record centre agrees with a suspect's within this many window radii (dragon twisted by 15°).
constexpr double kCentreTolerance = 0.3;
// A mapped centre snaps to a vertex within this many edges (the marked goal models: 0.16 at most).
constexpr double kSnapEdge = 0.2;
// A copy counts as re-posed when two windows lie beyond this many edges of their hinted vertices (dragon twist).
constexpr double kPosedEdge = 0.5;
// The lock search's candidates: this many rings around each mapped centre (dragon cut by 10 %: 1/2-1 edge off).
constexpr int kLockRings = 3;
// ... triangles whose sides match the record's within this many edges (dragon cut by 10 %).
constexpr double kLockSideTol = 0.4;
// ... at a scale within this of the start's (rocker-arm cut by 40 %: registered at 0.946).
constexpr double kLockScaleTol = 0.08;

// ---- embedding: the closed loop (docs/method.md §4)
// The filter's relative residual in the loop's first phase (euclid/dragon.ply: log ratios within 2e-5 of 1e-5's).
constexpr double kLoopTolerance = 1e-4;
// ... and in the probe (at 1e-4 dragon_vrip_res4 changed its carriers and was refused).
constexpr double kProbeTolerance = 1e-5;
// Carriers beyond one per bit must reach the rise with at most this probe gain (armadillo, nefertiti: 16-18 carriers).
constexpr double kMaxExtraCarrierGain = 2.0;
// The loop's gain bounds hold up to this many mean edges across the surface (sqrt of area / mean edge), and grow as the square above (rocker-arm's Loop subdivisions).
constexpr double kGainUnitEdges = 220.0;
// Under a PSNR budget a carrier with more than this share of the displacement is left out (euclid/dragon.ply).
constexpr double kDominantShare = 0.6;

// ---- embedding: where the code bits go (docs/method.md §6)
// Shares of the area the simulated plane cuts remove (development crops: bits left undecided, docs/tuning.md).
constexpr double kPlacementCuts[] = {0.1, 0.2, 0.3};

// ---- the global layer (docs/method.md §8)
// Below this pair target the layer is left out (the noise floor of QEM 50 % and midpoint subdivision, kitten/armadillo).
constexpr double kGlobalMinTarget = 5e-5;
// The layer reads intact where the median |pair difference| lies within these multiples of the target (crops, unmarked).
constexpr double kGlobalIntactLow = 0.3;
constexpr double kGlobalIntactHigh = 3.0;
// ... and its area shares lie within this half-L1 distance of the original's (dev: reads 0.007, crops 0.020).
constexpr double kGlobalIntactShift = 0.012;
// The default mark's global displacement alone, in dB PSNR (the patches' own mark at 73-87 dB on the goal models).
constexpr double kGlobalPsnr = 72.0;
// The largest |slope| of the layer's offset along a vertex normal, so that the map stays injective and recover exact (demo model: 0.5 leaves it no layer; development models recover to 132-148 dB at 0.5-0.9).
constexpr double kGlobalMaxSlope = 0.7;
// Under a --target-psnr budget each layer first marks at the target plus this (half the squared error each).
constexpr double kLayerShareDb = 3.0;

}  // namespace tuning
}  // namespace detail
}  // namespace meshmark
