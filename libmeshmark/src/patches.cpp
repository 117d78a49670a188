// Stage 2: significant patches (paper §4.1).
// The growing area is the top `growing_fraction` of the surface by curvature
// (measured by area rather than by vertex count, so that resampling does not
// move it); seeds are local curvature maxima; each seed grows to its maximal
// connected region inside the growing area, which makes a patch a connected
// component of the growing area that holds a seed. Patches smaller than
// `min_patch` of the surface area are dropped.
#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>
#include <queue>

#include "internal.hpp"

namespace meshmark {
namespace detail {

// Salient value (paper: the mean curvature of the patch), weighted by the
// height of each vertex above the growing-area threshold: vertices at the rim,
// which come and go with every small change of the threshold, weigh almost
// nothing, so the value moves continuously with the surface (docs/method.md §2).
// Per listed vertex: (rings to the patch border + 1) / 3, capped at 1. The
// border is where a patch meets the outside or another patch (a saddle): both
// move when the surface changes a little, so vertices near them weigh less.
std::vector<double> border_taper(const Surface& s, const std::vector<std::uint32_t>& vertices) {
    const int R = 3;
    std::vector<int> mark(s.n(), -2);  // -2 outside, -1 inside unvisited, else ring
    for (std::uint32_t v : vertices) mark[v] = -1;
    std::vector<std::uint32_t> frontier;
    for (std::uint32_t v : vertices)
        for (std::uint32_t k = s.adj_start[v]; k < s.adj_start[v + 1]; ++k)
            if (mark[s.adj[k]] == -2) { mark[v] = 0; frontier.push_back(v); break; }
    for (int r = 1; r < R && !frontier.empty(); ++r) {
        std::vector<std::uint32_t> next;
        for (std::uint32_t u : frontier)
            for (std::uint32_t k = s.adj_start[u]; k < s.adj_start[u + 1]; ++k)
                if (mark[s.adj[k]] == -1) { mark[s.adj[k]] = r; next.push_back(s.adj[k]); }
        frontier.swap(next);
    }
    std::vector<double> t(vertices.size());
    for (std::size_t i = 0; i < vertices.size(); ++i) {
        int d = mark[vertices[i]];
        t[i] = d < 0 ? 1.0 : std::min(1.0, (d + 1.0) / R);
    }
    return t;
}

double salient_value(const Surface& s, const std::vector<std::uint32_t>& vertices, const Metrics& m,
                     const std::vector<double>& kappa, double threshold) {
    double num = 0, den = 0;
    std::vector<double> taper = border_taper(s, vertices);
    for (std::size_t i = 0; i < vertices.size(); ++i) {
        std::uint32_t v = vertices[i];
        double w = taper[i] * m.vertex_area[v] * (std::max(kappa[v] - threshold, 0.0) + 0.02 * threshold);
        num += w * kappa[v];
        den += w;
    }
    return den > 0 ? num / den : 0.0;
}

Vec3 patch_centre(const Surface& s, const Metrics& m, const std::vector<double>& kappa,
                  const std::vector<std::uint32_t>& vertices, double threshold, long* index) {
    // The weighted centroid can lie off the surface (a patch that rings a hole
    // or wraps a ridge); the patch vertex nearest to it is on the surface.
    Vec3 c, plain;
    double w_sum = 0, a_sum = 0;
    for (std::uint32_t v : vertices) {
        double w = m.vertex_area[v] * std::max(kappa[v] - threshold, 0.0);
        c += s.P[v] * w;
        w_sum += w;
        plain += s.P[v] * m.vertex_area[v];
        a_sum += m.vertex_area[v];
    }
    if (w_sum > 0) c = c * (1.0 / w_sum);
    else if (a_sum > 0) c = plain * (1.0 / a_sum);
    double best = -1;
    Vec3 out = c;
    for (std::uint32_t v : vertices) {  // sorted by index: ties go to the lowest
        Vec3 d = s.P[v] - c;
        double dd = d.dot(d);
        if (best < 0 || dd < best) { best = dd; out = s.P[v]; if (index) *index = v; }
    }
    return out;
}

double window_radius(double area) { return 1.5 * std::sqrt(area / 3.14159265358979323846); }

std::vector<std::pair<std::uint32_t, double>> geodesic_disc(const Surface& s, const Metrics& m, const Vec3& centre,
                                                            double radius, double* snap, long* at) {
    const std::size_t n = s.n();
    std::uint32_t v0 = 0;
    double best = -1;
    for (std::uint32_t v = 0; v < n; ++v) {
        if (!s.used[v]) continue;
        Vec3 d = s.P[v] - centre;
        double dd = d.dot(d);
        if (best < 0 || dd < best) { best = dd; v0 = v; }
    }
    if (snap) *snap = best < 0 ? INFINITY : std::sqrt(best);
    if (at) *at = best < 0 ? -1 : static_cast<long>(v0);
    std::vector<std::pair<std::uint32_t, double>> out;
    if (best < 0 || !(radius > 0) || std::sqrt(best) >= radius) return out;
    // Bounded Dijkstra; the visited set is kept so only it is reset.
    thread_local std::vector<double> dist;
    if (dist.size() < n) dist.assign(n, INFINITY);
    std::vector<std::uint32_t> visited;
    using Item = std::pair<double, std::uint32_t>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
    auto push = [&](std::uint32_t v, double d) {
        if (d < radius && d < dist[v]) {
            if (dist[v] == INFINITY) visited.push_back(v);
            dist[v] = d;
            pq.push({d, v});
        }
    };
    push(v0, std::sqrt(best));
    for (std::uint32_t k = s.adj_start[v0]; k < s.adj_start[v0 + 1]; ++k) push(s.adj[k], (s.P[s.adj[k]] - centre).norm());
    while (!pq.empty()) {
        auto [d, v] = pq.top();
        pq.pop();
        if (d > dist[v]) continue;
        out.push_back({v, d});
        for (std::uint32_t k = s.adj_start[v]; k < s.adj_start[v + 1]; ++k) push(s.adj[k], d + m.edge_length[s.edge_of_adj[k]]);
    }
    for (std::uint32_t v : visited) dist[v] = INFINITY;
    return out;
}

double window_salient(const Surface& s, const Metrics& m, const std::vector<double>& kappa, const Vec3& centre,
                      double radius, double threshold, double* snap, long* at, double* area, double* clearance) {
    double num = 0, den = 0, ar = 0, cl = 1;
    for (auto [v, d] : geodesic_disc(s, m, centre, radius, snap, at)) {
        double x = d / radius;
        if (s.on_boundary[v]) cl = std::min(cl, x);
        double a = (1 - x * x) * (1 - x * x) * m.vertex_area[v];
        double w = a * (std::max(kappa[v] - threshold, 0.0) + 0.02 * threshold);
        num += w * kappa[v];
        den += w;
        ar += a;
    }
    if (area) *area = ar;
    if (clearance) *clearance = cl;
    return den > 0 ? num / den : 0.0;
}

std::vector<std::pair<std::uint32_t, double>> window_support(const Surface& s, const Metrics& m,
                                                             const std::vector<double>& kappa, const Vec3& centre,
                                                             double radius, double threshold) {
    std::vector<std::pair<std::uint32_t, double>> disc = geodesic_disc(s, m, centre, radius, nullptr, nullptr);
    std::vector<double> taper(disc.size());
    double num = 0, den = 0;
    for (std::size_t i = 0; i < disc.size(); ++i) {
        double x = disc[i].second / radius;
        double t = std::min(1.0, std::max(0.0, 2 * (1 - x)));  // 1 inside half the radius, 0 at the rim
        taper[i] = t * t * (3 - 2 * t);
        double a = m.vertex_area[disc[i].first] * taper[i];
        num += a * std::max(kappa[disc[i].first] - threshold, 0.0);
        den += a;
    }
    const double excess = den > 0 ? num / den : 0.0;
    std::vector<std::pair<std::uint32_t, double>> out;
    if (!(excess > 0)) return out;
    for (std::size_t i = 0; i < disc.size(); ++i) {
        double h = std::min(1.0, std::max(kappa[disc[i].first] - threshold, 0.0) / excess);
        double w = h * taper[i];
        if (w > 0) out.push_back({disc[i].first, w});
    }
    std::sort(out.begin(), out.end());
    return out;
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
    // Seeds and growth. Each vertex of the growing area, in descending
    // curvature, joins the region of its highest already-placed neighbour; a
    // vertex with none is a local maximum and seeds a region. Where two regions
    // meet, the meeting vertex is their saddle. Regions are then merged in
    // descending saddle order (union-find) unless both are significant: at
    // least min_patch of the area and rising above the saddle by at least
    // `prominence` of their height above the threshold. Without the split
    // (the paper's literal reading: one patch per connected component) most
    // 10k-vertex models give fewer than 12 patches.
    const double prominence = 0.25;
    // A peak less than 10% above the threshold is discretisation, not a
    // feature (a plain sphere's icosahedral pattern reaches 1-3%).
    const double kMinContrast = 0.10;
    std::vector<int> region(n, -1);
    std::vector<std::uint32_t> peak;        // region -> seed vertex
    std::vector<double> reg_area;
    struct Saddle { double value; int a, b; };
    std::vector<Saddle> saddles;
    for (std::uint32_t v : order) {
        if (!in_area[v]) break;
        int best = -1;
        double best_k = 0;
        for (std::uint32_t k = s.adj_start[v]; k < s.adj_start[v + 1]; ++k) {
            std::uint32_t w = s.adj[k];
            if (region[w] < 0) continue;
            if (best < 0 || kappa[w] > best_k || (kappa[w] == best_k && w < static_cast<std::uint32_t>(peak[best]))) {
                best = region[w];
                best_k = kappa[w];
            }
        }
        if (best < 0) {
            best = static_cast<int>(peak.size());
            peak.push_back(v);
            reg_area.push_back(0.0);
        }
        region[v] = best;
        reg_area[best] += m.vertex_area[v];
        for (std::uint32_t k = s.adj_start[v]; k < s.adj_start[v + 1]; ++k) {
            std::uint32_t w = s.adj[k];
            if (region[w] >= 0 && region[w] != best) saddles.push_back({kappa[v], region[w], best});
        }
    }
    // Union-find merge, highest saddles first (stable: index order on ties).
    std::stable_sort(saddles.begin(), saddles.end(), [](const Saddle& x, const Saddle& y) { return x.value > y.value; });
    const int nr = static_cast<int>(peak.size());
    std::vector<int> parent(nr);
    std::iota(parent.begin(), parent.end(), 0);
    std::vector<double> area_of(reg_area);
    std::function<int(int)> find = [&](int x) { return parent[x] == x ? x : parent[x] = find(parent[x]); };
    const double min_area = p.min_patch * m.area;
    for (const Saddle& sd : saddles) {
        int ra = find(sd.a), rb = find(sd.b);
        if (ra == rb) continue;
        auto significant = [&](int r) {
            double h = kappa[peak[r]] - ps.threshold;
            return area_of[r] >= min_area && kappa[peak[r]] - sd.value >= prominence * h && h >= kMinContrast * ps.threshold;
        };
        if (significant(ra) && significant(rb)) continue;
        // The region with the higher peak absorbs the other.
        if (kappa[peak[rb]] > kappa[peak[ra]] || (kappa[peak[rb]] == kappa[peak[ra]] && peak[rb] < peak[ra])) std::swap(ra, rb);
        parent[rb] = ra;
        area_of[ra] += area_of[rb];
    }
    std::vector<int> id_of(nr, -1);
    for (std::uint32_t v : order) {
        if (!in_area[v]) break;
        int r = find(region[v]);
        if (id_of[r] < 0) {
            id_of[r] = static_cast<int>(ps.patches.size());
            Patch patch;
            patch.representative = peak[r];
            ps.patches.push_back(std::move(patch));
        }
        Patch& pt = ps.patches[id_of[r]];
        pt.vertices.push_back(v);
        pt.area += m.vertex_area[v];
    }
    for (auto& pt : ps.patches) {
        std::sort(pt.vertices.begin(), pt.vertices.end());
        pt.area = m.area > 0 ? pt.area / m.area : 0.0;
    }
    // Filter small and featureless ones and renumber.
    std::vector<Patch> kept;
    for (auto& pt : ps.patches) {
        if (pt.area < p.min_patch) continue;
        if (kappa[pt.representative] - ps.threshold < kMinContrast * ps.threshold) continue;
        pt.salient = salient_value(s, pt.vertices, m, kappa, ps.threshold);
        int id = static_cast<int>(kept.size());
        for (std::uint32_t v : pt.vertices) ps.label[v] = id;
        kept.push_back(std::move(pt));
    }
    ps.patches.swap(kept);
    return ps;
}

}  // namespace detail
}  // namespace meshmark
