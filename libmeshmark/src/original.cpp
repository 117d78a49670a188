// A dispute's check (meshmark.hpp verify_original, docs/claims.md): the
// original's welded geometry against the record's digest of it, and the
// global layer's measurements of it against the record's.
#include <cstring>
#include <string>
#include <utility>

#include "commitment.hpp"
#include "global_layer.hpp"

namespace meshmark {
namespace {

// The first of n values where a and b differ exactly, or -1.
long first_difference(const double* a, const double* b, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i)
        if (std::memcmp(&a[i], &b[i], sizeof(double)) != 0) return static_cast<long>(i);
    return -1;
}

}  // namespace

std::string verify_original(const MeshView& original, const Record& rec) {
    using namespace detail;
    const Surface s = build_surface(original);
    const std::string digest = original_digest(s);
    if (digest != rec.original)
        return "the mesh's welded geometry hashes to sha512 " + digest.substr(0, 16) + "..., the record's original is " +
               rec.original.substr(0, 16) + "...: not the original of this record";
    if (!rec.global.present()) return std::string();
    GlobalLayer g;
    if (!measure_global_layer(s, g)) return "the global layer cannot be measured on this mesh";
    const GlobalLayer& r = rec.global;
    if (g.edges.size() != r.edges.size() || g.stats.size() != r.stats.size())
        return "global: the mesh gives another number of bins than the record";
    const std::pair<const char*, long> diffs[] = {
        {"edges", first_difference(g.edges.data(), r.edges.data(), g.edges.size())},
        {"stats", first_difference(g.stats.data(), r.stats.data(), g.stats.size())},
        {"centre", first_difference(g.centre, r.centre, 3)},
        {"radius", first_difference(&g.radius, &r.radius, 1)}};
    for (const auto& d : diffs)
        if (d.second >= 0)
            return std::string("global.") + d.first + "[" + std::to_string(d.second) +
                   "] measured on the mesh differs from the record's";
    return std::string();
}

}  // namespace meshmark
