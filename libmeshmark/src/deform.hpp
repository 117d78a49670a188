// The Laplacian deformation of the paper's eq. (2)-(5), restricted to the
// region around the gained patches (docs/method.md §4). Shared by embedding
// and recovery.
#pragma once

#include <memory>
#include <vector>

#include "internal.hpp"

namespace meshmark {
namespace detail {

// Rings of held vertices around the gained patches that are solved for; beyond
// them the displacement of the paper's global solve is negligible.
int region_rings();

// Per gained patch k: the vertices its gain acts on, each with its share in
// (0, 1] (window_support). Supports may overlap; a vertex in several takes the
// sum of their gains times its shares.
using Support = std::vector<std::vector<std::pair<std::uint32_t, double>>>;

// Per vertex, how many edges it is from the nearest seed, up to `rings`
// (-1 farther).
std::vector<int> ring_depth(const Surface& s, const std::vector<std::uint32_t>& seeds, int rings);

// The vertices a system over `support` with `rings` has Laplacian rows at:
// those within rings + 1 edges of a supported vertex, in increasing order.
// Systems whose row sets are disjoint do not touch each other: the system over
// their supports together is block-diagonal, each block the system of one.
std::vector<std::uint32_t> system_rows(const Surface& s, const std::vector<std::pair<std::uint32_t, double>>& support,
                                       int rings);

class LaplaceSystem {
public:
    // Vertices take the vertex constraint with weight beta * (1 - share), the
    // share summed over supports and capped at 1. Vertices farther than
    // `rings` edges from every supported vertex are fixed.
    LaplaceSystem(const Surface& s, const Metrics& m, const Support& support, const Params& p, int rings);
    ~LaplaceSystem();

    // Displacement field of surface vertices caused by gain 1 on patch k (the
    // deformation is linear in the gains): u_k = K^-1 L^T G_k delta.
    std::vector<Vec3> response(int k, const std::vector<Vec3>& P) const;
    // The responses of all patches, in patch order: the same values as
    // response(k) for each k, solved a few patches per pass over the factor.
    std::vector<std::vector<Vec3>> responses(const std::vector<Vec3>& P) const;
    // Inverse of the embedding for the given gains: from marked positions Y to
    // the positions X whose embedding gives Y (exact for this system's weights).
    std::vector<Vec3> invert(const std::vector<Vec3>& Y, const std::vector<double>& gains) const;

    std::size_t unknowns() const;
    // The surface vertices solved for (unknown order); responses are zero elsewhere.
    const std::vector<std::uint32_t>& vertices() const;

    struct Impl;

private:
    std::unique_ptr<Impl> impl_;
};

}  // namespace detail
}  // namespace meshmark
