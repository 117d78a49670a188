// Window placement that survives a change of pose (docs/method.md §5).
//
// The registration places every record window through one similarity
// transform; under a re-pose it fits one rigid part (the torso, the fixed end
// of a bend) and puts the windows on the moved parts where the limb used to
// be. A copy re-posed in an engine and baked, an ARAP deformation or a second
// pose of one scan keeps the original's vertices in their order, so the
// record's centre_vertex indices name those windows' centres wherever their
// limb went. Whether the suspect kept the order is decided from positions
// only, never from the bits read (the p-value of §6 stays valid). With a
// registration, at least kMinCore hinted vertices must lie where it puts
// their record centres (within 0.3 of a window radius): on a reordered copy
// (a permutation, Draco) each hint lands there with the chance of hitting a
// disc of about 0.2 of a patch's area, so four of them together almost never
// do. Otherwise (no registration, or one the hints disagree with), every
// triple of hints proposes a similarity (at the scale the surface areas give,
// within 25 %) and the largest set of hints one of them explains must reach
// kMinCoreAlone: a triple alone fits by chance often (3 of 12 on 13 of 18
// reordered copies, docs/method.md §5).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <utility>

#include "internal.hpp"
#include "similarity.hpp"
#include "tuning.hpp"

namespace meshmark {
namespace detail {

namespace {
constexpr int kMinCore = 4;        // hinted centres the registration must explain
constexpr int kMinCoreAlone = 6;   // hinted centres one of their own similarities must explain
constexpr double kCoreTol = tuning::kCentreTolerance;  // in window radii
constexpr double kScaleTol = 1.25; // the core's scale against the areas' scale
}  // namespace

OrderHints order_hints(const Record& rec, const Surface& s, const Metrics& met, const Similarity* registered) {
    const int m = static_cast<int>(rec.patches.size());
    OrderHints h;
    h.vertex.assign(m, -1);
    if (s.input_vertex_count != rec.vertex_count || !(rec.surface_area > 0) || !(met.area > 0)) return h;
    // The indices are the original's welded surface's. A suspect welded to
    // another count (a quantized copy whose coinciding vertices merged, a
    // re-encode that split or merged seams) has every index after the first
    // difference shifted, a few edges away in a scan's order, which the
    // geometric tests below can take for a re-pose (horse.ply, seed 7,
    // quantized to 11 bits: 8-11 windows read at shifted vertices, BER
    // 0.83-0.92). Where the original welded nothing, its indices are input
    // indices, and the suspect's own weld maps them; where it did, and the
    // suspect's weld differs, they cannot be mapped. (Records made before the
    // welded count was recorded are read as before.)
    const bool as_input = rec.welded_vertex_count > 0 && rec.welded_vertex_count == rec.vertex_count;
    if (rec.welded_vertex_count > 0 && !as_input && s.n() != rec.welded_vertex_count) return h;
    auto hint_vertex = [&](long v) -> long {
        if (v < 0) return -1;
        if (as_input) return v < static_cast<long>(s.welded_of_input.size()) ? static_cast<long>(s.welded_of_input[v]) : -1;
        return v;
    };
    std::vector<Eigen::Vector3d> X(m), Y(m);
    std::vector<int> have;
    for (int i = 0; i < m; ++i) {
        const RecordPatch& rp = rec.patches[i];
        const long v = hint_vertex(rp.centre_vertex);
        if (v < 0 || v >= static_cast<long>(s.n()) || !s.used[v] || !(rp.radius > 0)) continue;
        X[i] = Eigen::Vector3d(rp.centre[0], rp.centre[1], rp.centre[2]);
        Y[i] = Eigen::Vector3d(s.P[v].x, s.P[v].y, s.P[v].z);
        have.push_back(i);
    }
    const int n = static_cast<int>(have.size());
    if (n < kMinCore) return h;
    const double s0 = std::sqrt(met.area / rec.surface_area);
    auto scale_ok = [&](const Similarity& F) { return F.s > s0 / kScaleTol && F.s < s0 * kScaleTol; };
    // The hints one similarity explains, and the sum of their misfits (radii / kCoreTol).
    auto core_of = [&](const Similarity& F, double* misfit) {
        std::vector<int> in;
        double sum = 0;
        for (int i : have) {
            const double d = (F.apply(X[i]) - Y[i]).norm() / (kCoreTol * F.s * rec.patches[i].radius);
            if (d < 1) {
                in.push_back(i);
                sum += d;
            }
        }
        if (misfit) *misfit = sum;
        return in;
    };
    const bool debug = log_enabled();
    if (registered) {
        const std::vector<int> in = core_of(*registered, nullptr);
        if (debug) log_message("order hints: %d of %d hinted centres where the registration puts them\n",
                                static_cast<int>(in.size()), n);
        if (static_cast<int>(in.size()) >= kMinCore) {
            h.scale = registered->s;
            h.core = static_cast<int>(in.size());
            h.by_registration = true;
            for (int i : have) h.vertex[i] = hint_vertex(rec.patches[i].centre_vertex);
            return h;
        }
        // A registration can fit the wrong part, or a mirror image on a
        // symmetric character (CesiumMan posed: 0-3 of 12); the hints' own test follows.
    }
    if (n < kMinCoreAlone) return h;
    // Every triple proposes a similarity; the largest core wins, then the
    // smallest misfit, then the first triple in index order.
    std::vector<int> best;
    double best_misfit = 0;
    for (int x = 0; x < n; ++x)
        for (int y = x + 1; y < n; ++y)
            for (int z = y + 1; z < n; ++z) {
                Similarity F;
                if (!fit_similarity(X, Y, {have[x], have[y], have[z]}, F) || !scale_ok(F)) continue;
                double misfit = 0;
                std::vector<int> in = core_of(F, &misfit);
                if (in.size() > best.size() || (in.size() == best.size() && !in.empty() && misfit < best_misfit)) {
                    best = in;
                    best_misfit = misfit;
                }
            }
    if (debug) log_message("order hints: %d of %d hinted centres in the best rigid core\n",
                            static_cast<int>(best.size()), n);
    if (static_cast<int>(best.size()) < kMinCoreAlone) return h;
    Similarity F;
    std::vector<int> in = best;
    for (int round = 0; round < 4; ++round) {  // refit on the core until it settles
        if (!fit_similarity(X, Y, in, F) || !scale_ok(F)) return h;
        std::vector<int> next = core_of(F, nullptr);
        if (next == in) break;
        in = next;
        if (static_cast<int>(in.size()) < kMinCoreAlone) return h;
    }
    h.scale = F.s;
    h.core = static_cast<int>(in.size());
    for (int i : have) h.vertex[i] = hint_vertex(rec.patches[i].centre_vertex);
    if (debug) log_message("order hints: kept (core %d, scale %.6f, areas' scale %.6f)\n", h.core, h.scale, s0);
    return h;
}

// Which windows a registration that the hints agree with (by_registration)
// misplaces. On the marked file, transformed or not, the registration (snapped
// to the original's vertices) puts every centre within 0.16 of an edge of its
// hinted vertex (the mark's own displacement; six goal models measured), and
// the embedder verifies that placement, so nothing may move there. A re-posed
// copy has windows the pose carried away from the part the similarity fits,
// and the salient value is steep in the centre: ARAP twist 15 deg on dragon,
// a window 0.3 edge (0.04 r) from its vertex read +1.0 % off, one at 0.14 r
// +4.7 % (h is 2 %), while the old test moved only those beyond 0.3 r. So:
// the copy counts as re-posed when a window lies beyond 0.3 r, or two beyond
// kPosedEdge edges, of their hinted vertices; then every window farther than
// the snap tolerance (kSnapEdge edges) is read at its vertex.
std::vector<char> misplaced_windows(const Record& rec, const Surface& s, const Metrics& met, const OrderHints& h,
                                    const Similarity& T) {
    using tuning::kPosedEdge;
    using tuning::kSnapEdge;
    const int m = static_cast<int>(rec.patches.size());
    std::vector<char> out(m, 0);
    if (!h.by_registration || static_cast<int>(h.vertex.size()) != m) return out;
    std::vector<double> off(m, 0.0);
    int far = 0;
    bool posed = false;
    for (int i = 0; i < m; ++i) {
        const long v = h.vertex[i];
        if (v < 0) continue;
        const RecordPatch& rp = rec.patches[i];
        const double d = (T.apply(Eigen::Vector3d(rp.centre[0], rp.centre[1], rp.centre[2])) -
                          Eigen::Vector3d(s.P[v].x, s.P[v].y, s.P[v].z)).norm();
        const double e = mean_edge_at(s, met, v);
        off[i] = e > 0 ? d / e : 0.0;
        if (d > kCoreTol * T.s * rp.radius) posed = true;
        if (off[i] > kPosedEdge) ++far;
    }
    if (far >= 2) posed = true;
    if (log_enabled())
        log_message("order hints: %d windows beyond %.1f edge of their vertex, %s\n", far, kPosedEdge,
                     posed ? "re-posed" : "as registered");
    if (!posed) return out;
    for (int i = 0; i < m; ++i) out[i] = h.vertex[i] >= 0 && off[i] > kSnapEdge;
    return out;
}

// ---------------------------------------------------------------- a window's shape
namespace {
constexpr int kMaxShapeHops = 64;

// The vertices within `hops` edges of c (breadth first), sorted by index, c
// left out; with stop_beyond > 0 the search also ends at the first ring
// with no vertex nearer than stop_beyond to c (the window's disc is behind).
std::vector<std::uint32_t> hop_ball(const Surface& s, long c, int hops, double stop_beyond,
                                    std::vector<int>* hop_of = nullptr) {
    std::vector<char> seen(s.n(), 0);
    seen[c] = 1;
    std::vector<std::pair<std::uint32_t, int>> ball;  // (vertex, hop count)
    std::vector<std::uint32_t> ring{static_cast<std::uint32_t>(c)};
    for (int k = 1; k <= hops && !ring.empty(); ++k) {
        std::vector<std::uint32_t> next;
        bool near = false;
        for (std::uint32_t u : ring)
            for (std::uint32_t a = s.adj_start[u]; a < s.adj_start[u + 1]; ++a) {
                const std::uint32_t v = s.adj[a];
                if (seen[v]) continue;
                seen[v] = 1;
                next.push_back(v);
                ball.emplace_back(v, k);
                near = near || (s.P[v] - s.P[c]).norm() < stop_beyond;
            }
        ring.swap(next);
        if (stop_beyond > 0 && !near) break;
    }
    std::sort(ball.begin(), ball.end());
    std::vector<std::uint32_t> out(ball.size());
    if (hop_of) hop_of->resize(ball.size());
    for (std::size_t i = 0; i < ball.size(); ++i) {
        out[i] = ball[i].first;
        if (hop_of) (*hop_of)[i] = ball[i].second;
    }
    return out;
}

// The keyed weight of vertex v in sum k: +1 or -1, the same in every build.
int shape_sign(std::uint32_t v, int k) {
    std::uint64_t st = (static_cast<std::uint64_t>(v) << 3 | static_cast<std::uint64_t>(k)) ^ 0x6d6573686d61726bULL;
    return splitmix64(st) >> 63 ? 1 : -1;
}

// The sums over the ball and their weights' squared norms; false where a
// distance to the centre is zero.
bool shape_sums(const Surface& s, long c, const std::vector<std::uint32_t>& ball, double sums[], double norms[]) {
    const int K = RecordPatch::kShapeSums;
    const double n = static_cast<double>(ball.size());
    for (int k = 0; k < K; ++k) {
        double sg = 0, sgl = 0, sl = 0;
        for (std::uint32_t v : ball) {
            const double d = (s.P[v] - s.P[c]).norm();
            if (!(d > 0) || !std::isfinite(d)) return false;
            const double l = std::log(d);
            const int g = shape_sign(v, k);
            sg += g;
            sgl += g * l;
            sl += l;
        }
        // weights g - mean(g): a constant added to every log distance (a scale) cancels
        sums[k] = sgl - (sg / n) * sl;
        norms[k] = n - sg * sg / n;
    }
    return true;
}
}  // namespace

bool record_shape(const Surface& s, long c, double radius, RecordPatch& rp) {
    rp.shape_hops = 0;
    if (c < 0 || c >= static_cast<long>(s.n()) || !(radius > 0)) return false;
    // The hop count whose ball reaches the window's rim: the median hop count
    // of the vertices between 0.8 and 1.0 of the radius from the centre.
    std::vector<int> hop_of;
    const std::vector<std::uint32_t> wide = hop_ball(s, c, kMaxShapeHops, radius, &hop_of);
    std::vector<int> rim;
    for (std::size_t i = 0; i < wide.size(); ++i) {
        const double d = (s.P[wide[i]] - s.P[c]).norm();
        if (d >= 0.8 * radius && d < radius) rim.push_back(hop_of[i]);
    }
    if (rim.empty()) return false;
    std::sort(rim.begin(), rim.end());
    const int hops = rim[(rim.size() - 1) / 2];
    const std::vector<std::uint32_t> ball = hop_ball(s, c, hops, 0);
    if (ball.size() < 2) return false;
    double sums[RecordPatch::kShapeSums], norms[RecordPatch::kShapeSums];
    if (!shape_sums(s, c, ball, sums, norms)) return false;
    rp.shape_hops = hops;
    rp.shape_count = static_cast<long>(ball.size());
    for (int k = 0; k < RecordPatch::kShapeSums; ++k) rp.shape_sums[k] = sums[k];
    return true;
}

double shape_change(const Surface& s, long c, const RecordPatch& rp) {
    if (rp.shape_hops <= 0 || c < 0 || c >= static_cast<long>(s.n())) return -1;
    const std::vector<std::uint32_t> ball = hop_ball(s, c, rp.shape_hops, 0);
    if (static_cast<long>(ball.size()) != rp.shape_count) return -1;
    double sums[RecordPatch::kShapeSums], norms[RecordPatch::kShapeSums];
    if (!shape_sums(s, c, ball, sums, norms)) return -1;
    double num = 0, den = 0;
    for (int k = 0; k < RecordPatch::kShapeSums; ++k) {
        const double d = sums[k] - rp.shape_sums[k];
        num += d * d;
        den += norms[k];
    }
    return den > 0 ? std::sqrt(num / den) : -1;
}

}  // namespace detail
}  // namespace meshmark
