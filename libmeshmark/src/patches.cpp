// Stage 2: significant patches (paper §4.1).
// The growing area is the top `growing_fraction` of the surface by curvature
// (measured by area rather than by vertex count, so that resampling does not
// move it); seeds are local curvature maxima; each seed grows to its maximal
// connected region inside the growing area, which makes a patch a connected
// component of the growing area that holds a seed. Patches smaller than
// `min_patch` of the surface area are dropped.
#include <algorithm>
#include <numeric>

#include "internal.hpp"

namespace meshmark {
namespace detail {

// Salient value (paper: the mean curvature of the patch), weighted by the
// height of each vertex above the growing-area threshold: vertices at the rim,
// which come and go with every small change of the threshold, weigh almost
// nothing, so the value moves continuously with the surface (docs/method.md §2).
double salient_value(const std::vector<std::uint32_t>& vertices, const Metrics& m,
                     const std::vector<double>& kappa, double threshold) {
    double num = 0, den = 0;
    for (std::uint32_t v : vertices) {
        double w = m.vertex_area[v] * (std::max(kappa[v] - threshold, 0.0) + 0.02 * threshold);
        num += w * kappa[v];
        den += w;
    }
    return den > 0 ? num / den : 0.0;
}

std::vector<double> patch_weights(const std::vector<const std::vector<std::uint32_t>*>& patches, const Metrics& m,
                                  const std::vector<double>& kappa, double threshold, std::size_t n) {
    std::vector<double> w(n, 0.0);
    for (const auto* pv : patches) {
        double num = 0, den = 0;
        for (std::uint32_t v : *pv) { num += m.vertex_area[v] * std::max(kappa[v] - threshold, 0.0); den += m.vertex_area[v]; }
        double excess = den > 0 ? num / den : 0.0;
        for (std::uint32_t v : *pv)
            w[v] = excess > 0 ? std::min(1.0, std::max(kappa[v] - threshold, 0.0) / excess) : 1.0;
    }
    return w;
}

PatchSet find_patches(const Surface& s, const Metrics& m, const std::vector<double>& kappa, const Params& p) {
    const std::size_t n = s.n();
    PatchSet ps;
    ps.label.assign(n, -1);
    std::vector<std::uint32_t> order;
    order.reserve(n);
    for (std::uint32_t i = 0; i < n; ++i) if (s.used[i]) order.push_back(i);
    std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
        return kappa[a] != kappa[b] ? kappa[a] > kappa[b] : a < b;
    });
    std::vector<std::uint8_t> in_area(n, 0);
    double target = p.growing_fraction * m.area, acc = 0;
    for (std::uint32_t v : order) {
        if (acc >= target) break;
        in_area[v] = 1;
        acc += m.vertex_area[v];
        ps.threshold = kappa[v];
    }
    // Components of the growing area, visited in descending-curvature seed order.
    std::vector<int> comp(n, -1);
    std::vector<std::uint32_t> stack;
    for (std::uint32_t seed : order) {
        if (!in_area[seed]) break;
        if (comp[seed] >= 0) continue;
        // A component's first vertex in this order is its maximum, hence a
        // local maximum of the curvature: the seed.
        Patch patch;
        patch.representative = seed;
        int id = static_cast<int>(ps.patches.size());
        comp[seed] = id;
        stack.push_back(seed);
        double area = 0;
        while (!stack.empty()) {
            std::uint32_t u = stack.back();
            stack.pop_back();
            patch.vertices.push_back(u);
            area += m.vertex_area[u];
            for (std::uint32_t k = s.adj_start[u]; k < s.adj_start[u + 1]; ++k) {
                std::uint32_t w = s.adj[k];
                if (in_area[w] && comp[w] < 0) { comp[w] = id; stack.push_back(w); }
            }
        }
        std::sort(patch.vertices.begin(), patch.vertices.end());
        patch.area = m.area > 0 ? area / m.area : 0.0;
        ps.patches.push_back(std::move(patch));
    }
    // Filter small ones and renumber.
    std::vector<Patch> kept;
    for (auto& pt : ps.patches) {
        if (pt.area < p.min_patch) continue;
        pt.salient = salient_value(pt.vertices, m, kappa, ps.threshold);
        int id = static_cast<int>(kept.size());
        for (std::uint32_t v : pt.vertices) ps.label[v] = id;
        kept.push_back(std::move(pt));
    }
    ps.patches.swap(kept);
    return ps;
}

}  // namespace detail
}  // namespace meshmark
