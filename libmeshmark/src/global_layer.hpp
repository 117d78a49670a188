// The global layer (docs/method.md §8): a mark in the distribution of the
// surface's distances to its area centroid, which resampling (simplification,
// subdivision, remeshing) leaves nearly unchanged because every statistic is
// an integral over the surface's area rather than a sum over its vertices.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "internal.hpp"

namespace meshmark {
namespace detail {

// Radial bins and carriers of the layer (constants set on development models,
// docs/method.md §8).
constexpr int kGlobalBins = 48;             // two bins per carrier
constexpr double kGlobalLowQuantile = 0.02;  // the bins cover the area between these quantiles of the radius
constexpr double kGlobalHighQuantile = 0.98;

// The similarity-invariant frame of a surface: its area centroid (each
// triangle's centroid weighted by its area, exact for the surface) and its
// RMS distance to it over the area (exact per triangle).
struct RadialFrame {
    Vec3 centre;
    double radius = 0;
};
RadialFrame radial_frame(const std::vector<Vec3>& P, const std::vector<std::array<std::uint32_t, 3>>& T);

// Per bin of `edges` (normalised radius): the area-weighted mean normalised
// radius over the part of the surface in the bin (a triangle is split among
// bins by a midpoint quadrature fine enough for the narrowest bin it spans).
// `area_share`, if given, receives each bin's share of the whole surface's area.
std::vector<double> bin_means(const std::vector<Vec3>& P, const std::vector<std::array<std::uint32_t, 3>>& T,
                              const RadialFrame& f, const std::vector<double>& edges,
                              std::vector<double>* area_share = nullptr);

// kGlobalBins + 1 edges at equal-area quantiles of the normalised radius.
std::vector<double> radial_edges(const std::vector<Vec3>& P, const std::vector<std::array<std::uint32_t, 3>>& T,
                                 const RadialFrame& f);

// The layer's displacement of the input positions (surface s's vertices):
// each vertex moves along its normal n by f(rho) (x - c).n, the normal part of
// the radial displacement f(rho) (x - c) (the tangential part would cost
// distortion and change no area statistic), f = sum_k amplitude[k] bump_k,
// the bumps smooth and zero at the bin edges. `invert` undoes it (same frame
// and amplitudes): per vertex a Newton root along the estimate's normal,
// the normals then taken again from the estimate.
void displace(const Surface& s, std::vector<double>& positions, const GlobalLayer& g, bool invert);

// The largest |slope| of g's offset along the vertex normals of s at
// `positions` (a vertex's 1-D map has derivative 1 + slope: injective above
// -1; embedding keeps it within tuning::kGlobalMaxSlope).
double largest_fold_slope(const Surface& s, const std::vector<double>& positions, const GlobalLayer& g);

// The keyed assignment: carrier j carries code bit code_bit[j] (every one of
// code_length in turn, shuffled) and embeds its value xor mask[j] (iid keyed
// bits, so that a reading that does not depend on the key agrees with each
// carrier with probability 1/2, independently).
void key_carriers(std::uint64_t seed, int carriers, int code_length, GlobalLayer& g);

// The surface positions of input positions (every welded copy moved alike).
std::vector<Vec3> surface_positions(const Surface& s, const std::vector<double>& positions);

// What the suspect's global layer reads.
struct GlobalReading {
    std::string bits;               // per carrier: the code bit read, '?' where the pair gives no sign
    std::vector<double> confidence; // per carrier, in [0, 1/2]: |pair difference| / (2 target), capped
    int read = 0, correct = 0;
    double p_value = 1;             // P(Bin(read, 1/2) >= correct): the reading does not depend on the key
    // Whether the pairs moved as a mark moves them: the median |pair
    // difference| within [kGlobalIntactLow, kGlobalIntactHigh] (tuning.hpp) x the record's target. A
    // crop (the centroid moves) or the unmarked original (no change) is not;
    // it is decided without the key, so the decision may depend on it.
    bool intact = false;
    // Half the L1 distance of the area shares of runs of bins from the
    // original's equal shares (0: the same distribution; a crop moves it): part of intact.
    double area_shift = 1;
};
GlobalReading read_global(const Surface& s, const Record& rec);

// The decision over both layers: report's p_value (the local layer's on
// entry) becomes Bonferroni's min(1, 2 min(local, global)), a valid p-value
// whatever the dependence between the layers, where the global layer is
// intact; elsewhere it stays the local layer's. The global fields are filled.
void combine_decision(Report& rep, const GlobalReading& g);

// A distortion as a share of the squared bounding-box diagonal per vertex
// (psnr() = -10 log10 of it): the budgets are added and compared in this
// form, by exact arithmetic, so that every build (native, WASM) spends them
// alike; a PSNR is converted only where it is given (a constant, an option).
double squared_error_share(const MeshView& original, const std::vector<double>& positions);
inline double squared_error_share_of_psnr(double db) { return std::pow(10.0, -db / 10); }

// The global layer's measurements of the original surface os, made before
// anything is embedded (record format 6 commits to them): g's edges, stats,
// centre and radius. False when the surface has no usable distribution.
bool measure_global_layer(const Surface& os, GlobalLayer& g);

// Adds the global layer to `positions` (the input vertices of surface os,
// the original's): the record's global fields are filled from its measured
// ones (rec.global, measure_global_layer; its bits must be set), the
// carriers keyed by `key`, and the positions moved so that every carrier reads with
// margin, keeping the total distortion against `original` within `share`
// (squared_error_share). Returns false (and leaves both untouched) when that
// leaves too little for the layer.
bool add_global_layer(const MeshView& original, const Surface& os, double share, std::uint64_t key,
                      std::vector<double>& positions, Record& rec, bool debug);

// After the patches: where the patches' displacement moved some carrier
// off its target, a second displacement of the same kind (the record's
// `correction`, in the same frame) brings every carrier back to it.
// Returns false (positions untouched) when the loop cannot.
bool correct_global_layer(const Surface& os, std::vector<double>& positions, GlobalLayer& g, const std::string& bits,
                          bool debug);

// The global layer's correction as a layer of its own (amplitude = correction).
GlobalLayer correction_stage(const GlobalLayer& g);

}  // namespace detail
}  // namespace meshmark
