// A textbook Dijkstra (binary heap, one search per patch) giving the patch
// distances G of ordering.cpp by their definition: the reference the fast
// paths are checked against, bit for bit (tests/cpp/test_core_paths.cpp and
// bench/stage_bench.cpp). Kept plain on purpose: no shared code with the library.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <queue>
#include <utility>
#include <vector>

#include "internal.hpp"

namespace meshmark {
namespace testref {

inline std::vector<std::vector<double>> textbook_distances(const detail::Surface& s, const detail::Metrics& m,
                                                           const detail::PatchSet& ps) {
    const double inf = std::numeric_limits<double>::infinity();
    const std::size_t k = ps.patches.size();
    std::vector<std::vector<double>> D(k, std::vector<double>(k, 0.0)), G = D;
    for (std::size_t a = 0; a < k; ++a) {
        std::vector<double> dist(s.n(), inf);
        using Item = std::pair<double, std::uint32_t>;
        std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
        for (std::uint32_t v : ps.patches[a].vertices) { dist[v] = 0; pq.push({0.0, v}); }
        while (!pq.empty()) {
            auto [d, u] = pq.top();
            pq.pop();
            if (d > dist[u]) continue;
            for (std::uint32_t e = s.adj_start[u]; e < s.adj_start[u + 1]; ++e) {
                double nd = d + m.edge_length[s.edge_of_adj[e]];
                if (nd < dist[s.adj[e]]) { dist[s.adj[e]] = nd; pq.push({nd, s.adj[e]}); }
            }
        }
        for (std::size_t b = 0; b < k; ++b) {
            if (a == b) continue;
            double num = 0, den = 0;
            bool reach = true;
            for (std::uint32_t v : ps.patches[b].vertices) {
                if (dist[v] == inf) { reach = false; break; }
                num += m.vertex_area[v] * dist[v];
                den += m.vertex_area[v];
            }
            D[a][b] = reach && den > 0 ? num / den : inf;
        }
    }
    for (std::size_t a = 0; a < k; ++a)
        for (std::size_t b = 0; b < k; ++b) G[a][b] = a == b ? 0.0 : 0.5 * (D[a][b] + D[b][a]);
    return G;
}

}  // namespace testref
}  // namespace meshmark
