// Stage 3: patch ordering (paper §4.2) and, for detection, patch matching.
//
// Geodesic distances are shortest paths on the edge graph, from all vertices of
// a patch at once (a bucket search, with Dijkstra as its fallback; both give
// the same distances bit for bit); the distance between two patches is the
// area-weighted mean distance of one's vertices from the other, symmetrised.
// Averages over whole patches move far less under noise and resampling than
// distances between single representative vertices.
//
// Matching (ours; docs/method.md §3): the paper sorts the suspect's patches by
// their geodesic distance from the max-salient pivot. Salient values of one
// model's patches lie within a few percent of each other and marking raises
// half of them by h, so the pivot is fragile. Instead each record patch keeps
// its geodesic distances to three anchor patches, normalised by the anchors'
// own mutual distances (pose-, similarity- and resolution-invariant, 3 floats
// per patch). Detection tries every assignment of suspect patches to the
// anchors (one anchor may be missing, for crops) and keeps the assignment under
// which the record's descriptors are best explained.
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "internal.hpp"

namespace meshmark {
namespace detail {

namespace {
const double kInf = std::numeric_limits<double>::infinity();

// Multi-source Dijkstra on the edge graph with an indexed 4-ary min-heap
// (decrease-key in place, so each vertex is in the heap at most once), and
// buffers reused across the sources of one patch_distances call. Any correct
// label-setting order gives the same distances bit for bit: a settled vertex's
// distance is the minimum over its settled neighbours of dist + edge length,
// whatever the order of equal keys.
class Dijkstra {
public:
    Dijkstra(const Surface& s, const Metrics& m)
        : start_(s.adj_start.data()), arcs_(s.adj.size()), dist_(s.n(), kInf), pos_(s.n(), kUnseen) {
        for (std::size_t k = 0; k < s.adj.size(); ++k) arcs_[k] = Arc{m.edge_length[s.edge_of_adj[k]], s.adj[k]};
        heap_.reserve(s.n());
    }

    // Distances from the source set; stops once every vertex flagged in
    // is_target is settled (the others may then be left at +inf or too large).
    const std::vector<double>& run(const std::vector<std::uint32_t>& sources, const std::vector<std::uint8_t>& is_target,
                                   std::size_t target_count) {
        for (std::uint32_t v : touched_) { dist_[v] = kInf; pos_[v] = kUnseen; }
        touched_.clear();
        heap_.clear();
        for (std::uint32_t v : sources) {
            if (pos_[v] != kUnseen) continue;
            dist_[v] = 0;
            touched_.push_back(v);
            push(Entry{0.0, v});
        }
        std::size_t settled_targets = 0;
        while (!heap_.empty()) {
            const Entry top = pop();
            const std::uint32_t u = top.v;
            const double d = top.d;
            if (is_target[u] && ++settled_targets == target_count) break;
            for (std::uint32_t k = start_[u]; k < start_[u + 1]; ++k) {
                const Arc a = arcs_[k];
                const double nd = d + a.len;
                if (nd < dist_[a.to]) {
                    dist_[a.to] = nd;
                    const std::uint32_t at = pos_[a.to];
                    if (at == kUnseen) {
                        touched_.push_back(a.to);
                        push(Entry{nd, a.to});
                    } else {
                        sift_up(at, Entry{nd, a.to});  // a settled vertex never improves
                    }
                }
            }
        }
        return dist_;
    }

private:
    static constexpr std::uint32_t kUnseen = 0xffffffffu, kSettled = 0xfffffffeu;
    struct Arc { double len; std::uint32_t to; };
    struct Entry { double d; std::uint32_t v; };
    // (distance, vertex index): a strict order, so the heap is deterministic.
    static bool less(const Entry& a, const Entry& b) { return a.d < b.d || (a.d == b.d && a.v < b.v); }

    void push(const Entry& e) {
        heap_.push_back(e);
        sift_up(static_cast<std::uint32_t>(heap_.size() - 1), e);
    }
    Entry pop() {
        const Entry top = heap_[0];
        pos_[top.v] = kSettled;
        const Entry last = heap_.back();
        heap_.pop_back();
        if (!heap_.empty()) sift_down(last);
        return top;
    }
    void sift_up(std::uint32_t i, const Entry& e) {
        while (i > 0) {
            const std::uint32_t parent = (i - 1) / 4;
            if (!less(e, heap_[parent])) break;
            heap_[i] = heap_[parent];
            pos_[heap_[i].v] = i;
            i = parent;
        }
        heap_[i] = e;
        pos_[e.v] = i;
    }
    void sift_down(const Entry& e) {  // e goes in at the root
        const std::uint32_t size = static_cast<std::uint32_t>(heap_.size());
        std::uint32_t i = 0;
        for (;;) {
            const std::uint32_t first = 4 * i + 1;
            if (first >= size) break;
            std::uint32_t best = first;
            const std::uint32_t end = std::min(first + 4, size);
            for (std::uint32_t c = first + 1; c < end; ++c)
                if (less(heap_[c], heap_[best])) best = c;
            if (!less(heap_[best], e)) break;
            heap_[i] = heap_[best];
            pos_[heap_[i].v] = i;
            i = best;
        }
        heap_[i] = e;
        pos_[e.v] = i;
    }

    const std::uint32_t* start_;
    std::vector<Arc> arcs_;               // per adjacency entry: edge length, neighbour
    std::vector<double> dist_;
    std::vector<std::uint32_t> pos_;      // heap position, kUnseen or kSettled
    std::vector<Entry> heap_;
    std::vector<std::uint32_t> touched_;  // vertices whose dist_/pos_ were set
};

// The same distances as Dijkstra, about twice as fast on meshes: a label-
// correcting search over a bucket queue (Dial's buckets of width delta, about
// an edge length; inside a bucket in FIFO order, a vertex queued again whenever
// its label drops). No heap: a queue operation is an append.
//
// Why the labels are Dijkstra's bit for bit: a label is always the
// floating-point sum fl(...fl(fl(0 + l1) + l2)... + lk) along some edge path,
// and x -> fl(x + l) is monotone and never below x (l >= 0). Under these two
// properties Dijkstra's label of a vertex is the minimum of that sum over all
// paths from the sources, and so is the label of any vertex this search has
// processed once its bucket is done (a shorter path's vertices all lie in
// buckets up to this one and are processed, with their own minimal labels,
// before it is done). Labels never move to an earlier bucket than the one being
// processed, so a finished bucket stays final; the search stops after the
// bucket in which the last target became final.
//
// It gives up (run() returns false, the caller falls back to Dijkstra) if the
// buckets would be too many (edge lengths spread over many orders of
// magnitude) or labels are corrected too often.
class BucketSearch {
public:
    BucketSearch(const Surface& s, const Metrics& m, double delta)
        : start_(s.adj_start.data()), to_(s.adj.data()), len_(s.adj.size()), dist_(s.n(), kInf),
          state_(s.n(), 0), inv_delta_(1.0 / delta) {
        for (std::size_t k = 0; k < s.adj.size(); ++k) len_[k] = m.edge_length[s.edge_of_adj[k]];
        max_buckets_ = s.n() + 1024;
        max_processed_ = 8 * s.n() + 1024;
    }

    bool run(const std::vector<std::uint32_t>& sources, const std::vector<std::uint8_t>& is_target,
             std::size_t target_count) {
        for (std::uint32_t v : touched_) { dist_[v] = kInf; state_[v] = 0; }
        touched_.clear();
        top_ = 0;
        bool ok = true;
        for (std::uint32_t v : sources) {
            if (dist_[v] == 0) continue;
            dist_[v] = 0;
            touched_.push_back(v);
            ok = ok && put(v, 0.0);
        }
        std::size_t processed = 0, final_targets = 0;
        for (std::size_t i = 0; ok && i < top_; ++i) {
            for (std::size_t q = 0; q < buckets_[i].size(); ++q) {  // the bucket grows while it is processed
                const std::uint32_t u = buckets_[i][q];
                const double d = dist_[u];
                if ((state_[u] & kProcessed) || index(d) != i) continue;  // a duplicate, or moved to another bucket
                state_[u] |= kProcessed;
                if (!(state_[u] & kCounted)) {
                    state_[u] |= kCounted;
                    if (is_target[u]) ++final_targets;
                }
                if (++processed > max_processed_) { ok = false; break; }
                for (std::uint32_t k = start_[u]; k < start_[u + 1]; ++k) {
                    const double nd = d + len_[k];
                    const std::uint32_t w = to_[k];
                    if (nd < dist_[w]) {
                        if (dist_[w] == kInf) touched_.push_back(w);
                        dist_[w] = nd;
                        state_[w] &= static_cast<std::uint8_t>(~kProcessed);
                        if (!put(w, nd)) { ok = false; break; }
                    }
                }
                if (!ok) break;
            }
            buckets_[i].clear();
            if (final_targets == target_count) break;
        }
        for (std::size_t j = 0; j < top_; ++j) buckets_[j].clear();
        return ok;
    }
    const std::vector<double>& dist() const { return dist_; }

private:
    static constexpr std::uint8_t kProcessed = 1, kCounted = 2;
    std::size_t index(double d) const { return static_cast<std::size_t>(d * inv_delta_); }
    bool put(std::uint32_t v, double d) {
        const double x = d * inv_delta_;
        if (!(x < static_cast<double>(max_buckets_))) return false;
        const std::size_t i = static_cast<std::size_t>(x);
        if (i >= buckets_.size()) buckets_.resize(i + 1);
        buckets_[i].push_back(v);
        if (i + 1 > top_) top_ = i + 1;
        return true;
    }

    const std::uint32_t* start_;
    const std::uint32_t* to_;
    std::vector<double> len_;             // per adjacency entry
    std::vector<double> dist_;
    std::vector<std::uint8_t> state_;     // kProcessed: processed at its current label; kCounted: final once
    std::vector<std::uint32_t> touched_;  // vertices whose dist_/state_ were set
    std::vector<std::vector<std::uint32_t>> buckets_;
    std::size_t top_ = 0;                 // buckets_[0, top_) may be non-empty
    double inv_delta_;
    std::size_t max_buckets_, max_processed_;
};
}  // namespace

std::vector<std::vector<double>> patch_distances(const Surface& s, const Metrics& m, const PatchSet& ps) {
    const std::size_t k = ps.patches.size();
    std::vector<std::vector<double>> D(k, std::vector<double>(k, 0.0));
    std::vector<std::uint8_t> is_target(s.n(), 0);
    std::size_t targets = 0;
    for (auto& p : ps.patches) for (std::uint32_t v : p.vertices) { is_target[v] = 1; ++targets; }
    // Bucket width: the mean edge length (measured: 1.2-1.3 label settings per
    // vertex; half or twice that width is no faster).
    const double delta = mean_edge_length(m);
    std::unique_ptr<BucketSearch> buckets;
    if (delta > 0 && std::isfinite(delta)) buckets.reset(new BucketSearch(s, m, delta));
    std::unique_ptr<Dijkstra> dijkstra;
    for (std::size_t a = 0; a < k; ++a) {
        const std::vector<double>* found = nullptr;
        if (buckets && buckets->run(ps.patches[a].vertices, is_target, targets)) {
            found = &buckets->dist();
        } else {
            if (!dijkstra) dijkstra.reset(new Dijkstra(s, m));
            found = &dijkstra->run(ps.patches[a].vertices, is_target, targets);
        }
        const std::vector<double>& dist = *found;
        for (std::size_t b = 0; b < k; ++b) {
            if (a == b) continue;
            double num = 0, den = 0;
            bool reach = true;
            for (std::uint32_t v : ps.patches[b].vertices) {
                if (dist[v] == kInf) { reach = false; break; }
                num += m.vertex_area[v] * dist[v];
                den += m.vertex_area[v];
            }
            D[a][b] = reach && den > 0 ? num / den : kInf;
        }
    }
    std::vector<std::vector<double>> G(k, std::vector<double>(k, 0.0));
    for (std::size_t a = 0; a < k; ++a)
        for (std::size_t b = 0; b < k; ++b)
            G[a][b] = a == b ? 0.0 : 0.5 * (D[a][b] + D[b][a]);
    return G;
}

std::vector<int> geodesic_order(const PatchSet& ps, const std::vector<std::vector<double>>& G) {
    const int k = static_cast<int>(ps.patches.size());
    std::vector<int> order(k);
    if (k == 0) return order;
    int pivot = 0;
    for (int i = 1; i < k; ++i)
        if (ps.patches[i].salient > ps.patches[pivot].salient) pivot = i;
    for (int i = 0; i < k; ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](int a, int b) {
        double da = G[pivot][a], db = G[pivot][b];
        return da != db ? da < db : a < b;
    });
    return order;
}

Anchors choose_anchors(const std::vector<Patch>& ordered, const std::vector<std::vector<double>>& G) {
    const int k = static_cast<int>(ordered.size());
    Anchors best;
    if (k < 3) return best;
    // Candidates: the largest patches (the most stable under attack).
    std::vector<int> cand(k);
    for (int i = 0; i < k; ++i) cand[i] = i;
    std::sort(cand.begin(), cand.end(), [&](int a, int b) {
        return ordered[a].area != ordered[b].area ? ordered[a].area > ordered[b].area : a < b;
    });
    cand.resize(std::min(k, 8));
    double best_sep = -1;
    for (std::size_t x = 0; x < cand.size(); ++x)
        for (std::size_t y = x + 1; y < cand.size(); ++y)
            for (std::size_t z = y + 1; z < cand.size(); ++z) {
                int a[3] = {cand[x], cand[y], cand[z]};
                std::sort(a, a + 3);
                double L = G[a[0]][a[1]] + G[a[0]][a[2]] + G[a[1]][a[2]];
                if (!std::isfinite(L) || L <= 0) continue;
                double sep = kInf;
                for (int i = 0; i < k && sep > best_sep; ++i)
                    for (int j = i + 1; j < k; ++j) {
                        double d = 0;
                        for (int c = 0; c < 3; ++c) {
                            double gi = G[i][a[c]], gj = G[j][a[c]];
                            if (std::isinf(gi) || std::isinf(gj)) d += std::isinf(gi) && std::isinf(gj) ? 0 : 1;
                            else d += std::fabs(gi - gj) / L;
                        }
                        sep = std::min(sep, d);
                    }
                if (sep > best_sep) {
                    best_sep = sep;
                    for (int c = 0; c < 3; ++c) best.a[c] = a[c];
                    best.length = L;
                }
            }
    return best;
}

Match match_patches(const Record& rec, const PatchSet& suspect, const std::vector<std::vector<double>>& G) {
    const int m = static_cast<int>(rec.patches.size());
    const int k = static_cast<int>(suspect.patches.size());
    const double tau = 0.06;  // descriptor residual above which a patch is "not found"
    Match best;
    best.found.assign(m, -1);
    best.cost.assign(m, tau);
    best.score = kInf;
    if (m == 0 || k == 0) return best;
    const int* A = rec.anchors;
    // Record anchor-pair distances (normalised): descriptor of anchor p w.r.t. anchor q.
    double rpair[3][3];
    for (int p = 0; p < 3; ++p)
        for (int q = 0; q < 3; ++q) rpair[p][q] = rec.patches[A[p]].dist[q];
    // Candidate suspect patches for each anchor: similar area.
    std::vector<int> cand[3];
    for (int p = 0; p < 3; ++p) {
        double ra = rec.patches[A[p]].area;
        for (int j = 0; j < k; ++j) {
            double r = suspect.patches[j].area / ra;
            if (r > 0.25 && r < 4.0) cand[p].push_back(j);
        }
        cand[p].push_back(-1);  // missing
    }
    std::vector<double> cost(static_cast<std::size_t>(m) * k);
    std::vector<int> idx(static_cast<std::size_t>(m) * k);
    std::vector<int> found(m), taken(k);
    std::vector<double> fcost(m);
    for (int b0 : cand[0])
        for (int b1 : cand[1])
            for (int b2 : cand[2]) {
                int b[3] = {b0, b1, b2};
                int missing = (b0 < 0) + (b1 < 0) + (b2 < 0);
                if (missing > 1) continue;
                if ((b0 >= 0 && (b0 == b1 || b0 == b2)) || (b1 >= 0 && b1 == b2)) continue;
                double sr = 0, sd = 0;
                bool ok = true;
                for (int p = 0; p < 3; ++p)
                    for (int q = p + 1; q < 3; ++q) {
                        if (b[p] < 0 || b[q] < 0) continue;
                        double g = G[b[p]][b[q]];
                        if (!std::isfinite(g)) { ok = false; break; }
                        sd += g;
                        sr += rpair[p][q];
                    }
                if (!ok || sd <= 0 || sr <= 0) continue;
                double scale = sd / sr;  // suspect length per record unit
                int present = 3 - missing;
                // Every record patch adds at least min(its row's least cost,
                // tau) to this triple's score, in the same order as the score
                // is summed below (floating-point addition is monotone), so a
                // triple is left as soon as that bound reaches the best score:
                // it could not replace it. The result is the same as without.
                double bound = 0;
                bool beaten = false;
                for (int i = 0; i < m && !beaten; ++i) {
                    double row_min = tau;
                    for (int j = 0; j < k; ++j) {
                        double c = 0;
                        for (int p = 0; p < 3; ++p) {
                            if (b[p] < 0) continue;
                            double g = G[j][b[p]];
                            double r = rec.patches[i].dist[p];
                            if (std::isinf(g) || std::isinf(r)) c += (std::isinf(g) && std::isinf(r)) ? 0 : 1;
                            else c += std::fabs(g / scale - r);
                        }
                        cost[static_cast<std::size_t>(i) * k + j] = c / present;
                        row_min = std::min(row_min, c / present);
                    }
                    bound += row_min;
                    if (bound >= best.score) beaten = true;
                }
                if (beaten) continue;
                // Anchors are assigned first, the rest greedily by cost.
                std::fill(found.begin(), found.end(), -1);
                std::fill(taken.begin(), taken.end(), 0);
                std::fill(fcost.begin(), fcost.end(), tau);
                for (int p = 0; p < 3; ++p)
                    if (b[p] >= 0) {
                        found[A[p]] = b[p];
                        taken[b[p]] = 1;
                        fcost[A[p]] = cost[static_cast<std::size_t>(A[p]) * k + b[p]];
                    }
                int nidx = 0;
                for (int i = 0; i < m; ++i)
                    for (int j = 0; j < k; ++j)
                        if (found[i] < 0 && !taken[j] && cost[static_cast<std::size_t>(i) * k + j] < tau)
                            idx[nidx++] = i * k + j;
                std::sort(idx.begin(), idx.begin() + nidx, [&](int x, int y) {
                    return cost[x] != cost[y] ? cost[x] < cost[y] : x < y;
                });
                for (int t = 0; t < nidx; ++t) {
                    int i = idx[t] / k, j = idx[t] % k;
                    if (found[i] >= 0 || taken[j]) continue;
                    found[i] = j;
                    taken[j] = 1;
                    fcost[i] = cost[idx[t]];
                }
                double score = 0;
                for (int i = 0; i < m; ++i) score += found[i] >= 0 ? std::min(fcost[i], tau) : tau;
                if (score < best.score) {
                    best.score = score;
                    best.found = found;
                    best.cost = fcost;
                }
            }
    // A patch matched with a residual beyond tau (possible for anchors) is not found.
    for (int i = 0; i < m; ++i)
        if (best.found[i] >= 0 && best.cost[i] >= tau) best.found[i] = -1;
    return best;
}

}  // namespace detail
}  // namespace meshmark
