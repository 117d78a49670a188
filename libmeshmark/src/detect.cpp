// Stage 6: extraction (paper eq. 6) with salient-value alignment (eq. 7,
// generalised) and the detection decision. docs/method.md §5-§6.
#include <algorithm>
#include <limits>
#include <cmath>

#include <Eigen/Dense>

#include "global_layer.hpp"
#include "commitment.hpp"
#include "internal.hpp"
#include "similarity.hpp"
#include "tuning.hpp"

namespace meshmark {
namespace detail {

double reference_length_for(const Metrics& m, const Record& rec) {
    return rec.diag_over_sqrt_area * std::sqrt(m.area);
}

namespace {

using namespace tuning;  // the measured thresholds (tuning.hpp)

// Alignment: the offset o (log scale) that best explains the log ratios l_i as
// o + bit * D, D = log(1 + h). The paper aligns by the mean difference when
// every suspect value fell (smoothing); we fit o over all candidates, which
// also covers attacks that raise curvature (noise). Ties and near-ties go to
// the smaller |o| and to a ones-fraction near the record's (balanced) pattern.
// Windows outside both bands at an offset (unread there: a window across a
// bent joint, +19 % on nefertiti) neither pull its refinement nor count in
// the ones-fraction; with every window inside, the arithmetic is the plain
// mean's, so a marked mesh reads as the embedder verified it.
double fit_offset(const std::vector<double>& l, double D, double ones_fraction) {
    if (l.empty()) return 0.0;
    auto inside = [D](double r) { return r > -0.5 * D && r < 1.5 * D; };
    std::vector<double> cand = {0.0};
    for (double x : l) { cand.push_back(x); cand.push_back(x - D); }
    double best_o = 0, best_cost = 1e300;
    for (double o0 : cand) {
        double o = o0;
        // Refined on the values this offset explains (within D/2 of a
        // level): one window far off (cut by a crop: four rocker-arm windows
        // at -82 % dragged o to -0.63) must not drag it.
        for (int it = 0; it < 3; ++it) {
            double sum = 0;
            std::size_t in = 0;
            for (double x : l) {
                if (!inside(x - o)) continue;
                sum += x - o >= 0.5 * D ? x - D : x;
                ++in;
            }
            if (in == 0) break;
            o = sum / static_cast<double>(in);
        }
        double cost = 0;
        int ones = 0, read = 0;
        for (double x : l) {
            double r = x - o;
            bool one = r >= 0.5 * D;
            ones += one && inside(r);
            read += inside(r);
            double res = one ? r - D : r;
            cost += std::min(res * res, 0.25 * D * D) / (D * D);
        }
        double f = read > 0 ? static_cast<double>(ones) / static_cast<double>(read) : ones_fraction;
        cost += 0.05 * (o / D) * (o / D) + 0.5 * static_cast<double>(l.size()) * (f - ones_fraction) * (f - ones_fraction);
        if (cost < best_cost - 1e-12 || (std::fabs(cost - best_cost) <= 1e-12 && std::fabs(o) < std::fabs(best_o))) {
            best_cost = cost;
            best_o = o;
        }
    }
    return best_o;
}

}  // namespace

// Umeyama's least squares (similarity.hpp).
bool fit_similarity(const std::vector<Eigen::Vector3d>& X, const std::vector<Eigen::Vector3d>& Y,
                    const std::vector<int>& use, Similarity& out) {
    const double n = static_cast<double>(use.size());
    if (use.size() < 3) return false;
    Eigen::Vector3d mx = Eigen::Vector3d::Zero(), my = Eigen::Vector3d::Zero();
    for (int i : use) { mx += X[i]; my += Y[i]; }
    mx /= n;
    my /= n;
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    double vx = 0;
    for (int i : use) {
        C += (Y[i] - my) * (X[i] - mx).transpose();
        vx += (X[i] - mx).squaredNorm();
    }
    C /= n;
    vx /= n;
    if (!(vx > 0)) return false;
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Vector3d sv = svd.singularValues();
    if (!(sv(1) > 1e-9 * sv(0))) return false;  // collinear centres fix no rotation
    Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) S(2, 2) = -1;
    out.R = svd.matrixU() * S * svd.matrixV().transpose();
    out.s = (sv.asDiagonal() * S).trace() / vx;
    out.t = my - out.s * (out.R * mx);
    return out.s > 0 && std::isfinite(out.s);
}

namespace {

Eigen::Vector3d ev(const Vec3& v) { return Eigen::Vector3d(v.x, v.y, v.z); }
Vec3 vv(const Eigen::Vector3d& v) { return Vec3(v(0), v(1), v(2)); }

// Registration (docs/method.md §5): the matched patches' centres on the
// suspect against the record's centres. Every triple of the best-matched
// pairs proposes a similarity; the one most pairs agree with (within 0.3 of a
// window radius) is refitted on them. Accepted with at least 4 agreeing pairs
// (a wrong transform that 4 pairs agree with by chance is rare).
bool register_matched(const Record& rec, const Analyzed& a, const Match& match, Similarity& T, int* inliers = nullptr) {
    const int m = static_cast<int>(rec.patches.size());
    std::vector<Eigen::Vector3d> X, Y;
    std::vector<double> tol, cost;
    for (int i = 0; i < m; ++i) {
        int j = match.found[i];
        if (j < 0) continue;
        const RecordPatch& rp = rec.patches[i];
        X.emplace_back(rp.centre[0], rp.centre[1], rp.centre[2]);
        Y.push_back(ev(patch_centre(a.surface, a.metrics, a.kappa, a.patches.patches[j].vertices, a.patches.threshold)));
        tol.push_back(kCentreTolerance * rp.radius);
        cost.push_back(match.cost[i]);
    }
    const int n = static_cast<int>(X.size());
    if (n < 4) return false;
    std::vector<int> by_cost(n);
    for (int i = 0; i < n; ++i) by_cost[i] = i;
    std::stable_sort(by_cost.begin(), by_cost.end(), [&](int x, int y) { return cost[x] < cost[y]; });
    const int c = std::min(n, 14);
    auto inliers_of = [&](const Similarity& S, double* resid) {
        std::vector<int> in;
        double r = 0;
        for (int i = 0; i < n; ++i) {
            double d = (S.apply(X[i]) - Y[i]).norm();
            if (d < tol[i] * S.s) { in.push_back(i); r += d / (tol[i] * S.s); }
        }
        if (resid) *resid = r;
        return in;
    };
    std::vector<int> best_in;
    double best_r = 0;
    for (int x = 0; x < c; ++x)
        for (int y = x + 1; y < c; ++y)
            for (int z = y + 1; z < c; ++z) {
                Similarity S;
                if (!fit_similarity(X, Y, {by_cost[x], by_cost[y], by_cost[z]}, S)) continue;
                double r;
                std::vector<int> in = inliers_of(S, &r);
                if (in.size() > best_in.size() || (in.size() == best_in.size() && !in.empty() && r < best_r)) {
                    best_in = in;
                    best_r = r;
                }
            }
    if (best_in.size() < 4) return false;
    Similarity S;
    std::vector<int> in = best_in;
    for (int round = 0; round < 3; ++round) {  // refit on the agreeing pairs until they settle
        if (!fit_similarity(X, Y, in, S)) return false;
        std::vector<int> next = inliers_of(S, nullptr);
        if (next == in) break;
        in = next;
        if (in.size() < 4) return false;
    }
    if (in.size() < 4) return false;
    T = S;
    if (inliers) *inliers = static_cast<int>(in.size());
    return true;
}

// Registration without the matching (docs/method.md §5): when noise or a
// crop changes the segmentation, the anchor matching can collapse (dragon,
// 0.02 % noise: 26 patches -> 22, 5 matched) although most patch centres are
// still where they were. Every triple of record centres is tried against
// every ordered triple of suspect patch centres whose side lengths agree at
// the scale the areas suggest (within 35 %, and 0.3 window radius per side
// between themselves); each fitted similarity is scored by the record
// centres that land within 0.3 radius of a suspect centre; the best one
// (most inliers, then smallest residual) is refitted on its inliers and
// accepted with at least 5. Bit-blind like the rest of the registration.
bool register_pattern(const Record& rec, const Analyzed& a, Similarity& T, int* inliers = nullptr) {
    const int m = static_cast<int>(rec.patches.size());
    const int k = static_cast<int>(a.patches.patches.size());
    if (m < 5 || k < 5 || !(rec.surface_area > 0)) return false;
    std::vector<Eigen::Vector3d> X(m), Y(k);
    std::vector<double> rad(m);
    for (int i = 0; i < m; ++i) {
        X[i] = Eigen::Vector3d(rec.patches[i].centre[0], rec.patches[i].centre[1], rec.patches[i].centre[2]);
        rad[i] = rec.patches[i].radius;
    }
    for (int j = 0; j < k; ++j)
        Y[j] = ev(patch_centre(a.surface, a.metrics, a.kappa, a.patches.patches[j].vertices, a.patches.threshold));
    const double s0 = std::sqrt(a.metrics.area / rec.surface_area);
    std::vector<double> DY(static_cast<std::size_t>(k) * k);
    for (int p = 0; p < k; ++p)
        for (int q = 0; q < k; ++q) DY[p * k + q] = (Y[p] - Y[q]).norm();
    auto score = [&](const Similarity& S, std::vector<int>* in_out, std::vector<int>* partner) {
        int in = 0;
        double res = 0;
        std::vector<int> used(k, 0);
        for (int i = 0; i < m; ++i) {
            Eigen::Vector3d z = S.apply(X[i]);
            int best = -1;
            double bd = kCentreTolerance * rad[i] * S.s;
            for (int j = 0; j < k; ++j) {
                double d = (Y[j] - z).norm();
                if (d < bd) { bd = d; best = j; }
            }
            if (best >= 0 && !used[best]) {
                used[best] = 1;
                ++in;
                res += bd / (kCentreTolerance * rad[i] * S.s);
                if (in_out) in_out->push_back(i);
                if (partner) partner->push_back(best);
            }
        }
        return std::make_pair(in, res);
    };
    int best_in = 0;
    double best_res = 0;
    Similarity best;
    std::vector<Eigen::Vector3d> Xs(3), Ys(3);
    // Triples are proposed from the 12 largest windows (ties: record order;
    // bit-blind) and scored against all: with 24 carriers every triple cost
    // rocker-arm 1.2 s per detection instead of 0.13.
    std::vector<int> prop(m);
    for (int i = 0; i < m; ++i) prop[i] = i;
    std::stable_sort(prop.begin(), prop.end(), [&](int x, int y) { return rad[x] > rad[y]; });
    prop.resize(std::min(m, 12));
    std::sort(prop.begin(), prop.end());
    const int mp = static_cast<int>(prop.size());
    for (int ii = 0; ii < mp; ++ii)
        for (int jj = ii + 1; jj < mp; ++jj)
            for (int ll = jj + 1; ll < mp; ++ll) {
                const int i = prop[ii], j = prop[jj], l = prop[ll];
                const double dij = (X[i] - X[j]).norm(), dil = (X[i] - X[l]).norm(), djl = (X[j] - X[l]).norm();
                for (int p = 0; p < k; ++p)
                    for (int q = 0; q < k; ++q) {
                        if (q == p) continue;
                        const double dpq = DY[p * k + q];
                        if (!(dpq > 0.65 * s0 * dij && dpq < 1.35 * s0 * dij)) continue;
                        const double sc = dpq / dij;  // this pair's scale
                        for (int r = 0; r < k; ++r) {
                            if (r == p || r == q) continue;
                            if (std::fabs(DY[p * k + r] - sc * dil) > kCentreTolerance * sc * (rad[i] + rad[l])) continue;
                            if (std::fabs(DY[q * k + r] - sc * djl) > kCentreTolerance * sc * (rad[j] + rad[l])) continue;
                            Xs = {X[i], X[j], X[l]};
                            Ys = {Y[p], Y[q], Y[r]};
                            Similarity S;
                            if (!fit_similarity(Xs, Ys, {0, 1, 2}, S)) continue;
                            auto [in, res] = score(S, nullptr, nullptr);
                            if (in > best_in || (in == best_in && in > 0 && res < best_res)) {
                                best_in = in;
                                best_res = res;
                                best = S;
                            }
                        }
                    }
            }
    if (best_in < 5) return false;
    for (int round = 0; round < 3; ++round) {  // refit on the inliers
        std::vector<int> in, partner;
        score(best, &in, &partner);
        if (in.size() < 5) return false;
        if (inliers) *inliers = static_cast<int>(in.size());
        std::vector<Eigen::Vector3d> XI, YI;
        std::vector<int> idx;
        for (std::size_t t = 0; t < in.size(); ++t) { XI.push_back(X[in[t]]); YI.push_back(Y[partner[t]]); idx.push_back(static_cast<int>(t)); }
        Similarity S;
        if (!fit_similarity(XI, YI, idx, S)) return false;
        best = S;
    }
    T = best;
    return true;
}

// The matched registration when most record centres agree with it; else the
// one of the two that more centres agree with (a symmetric part can match 4
// pairs under a wrong rotation: rocker-arm after a 10 % crop, scale 1.4 and
// 71 degrees off, where the pattern registration finds the right one).
// others: the registrations not chosen (the pattern one when the matched one
// was taken without it, or the one that lost), for the vertex lock to try.
bool register_centres(const Record& rec, const Analyzed& a, const Match& match, Similarity& T,
                      std::vector<Similarity>* others = nullptr) {
    const int m = static_cast<int>(rec.patches.size());
    int in_m = 0, in_p = 0;
    Similarity Tm, Tp;
    const bool ok_m = register_matched(rec, a, match, Tm, &in_m);
    if (ok_m && 2 * in_m >= m && !others) { T = Tm; return true; }
    const bool ok_p = register_pattern(rec, a, Tp, &in_p);
    if (ok_m && 2 * in_m >= m) {
        T = Tm;
        if (ok_p) others->push_back(Tp);
        return true;
    }
    if (ok_p && (!ok_m || in_p > in_m)) {
        T = Tp;
        if (others && ok_m) others->push_back(Tm);
        return true;
    }
    if (ok_m) {
        T = Tm;
        if (others && ok_p) others->push_back(Tp);
        return true;
    }
    return false;
}

// Nearest used vertex by position: vertices sorted by x, scanned outward
// from the query's x while the slab can still hold a nearer one. Ties go to
// the lower vertex index, as in geodesic_disc's search.
class NearestVertex {
public:
    explicit NearestVertex(const Surface& s) : s_(s) {
        for (std::uint32_t v = 0; v < s.n(); ++v)
            if (s.used[v]) order_.push_back(v);
        std::sort(order_.begin(), order_.end(), [&](std::uint32_t a, std::uint32_t b) {
            return s.P[a].x != s.P[b].x ? s.P[a].x < s.P[b].x : a < b;
        });
        xs_.reserve(order_.size());
        for (std::uint32_t v : order_) xs_.push_back(s.P[v].x);
    }
    long find(const Vec3& q, double* dist) const {
        if (order_.empty()) return -1;
        const std::size_t mid = static_cast<std::size_t>(std::lower_bound(xs_.begin(), xs_.end(), q.x) - xs_.begin());
        long best = -1;
        double bd = INFINITY;
        auto visit = [&](std::size_t k) {
            const std::uint32_t v = order_[k];
            const Vec3 d = s_.P[v] - q;
            const double dd = d.dot(d);
            if (dd < bd || (dd == bd && static_cast<long>(v) < best)) { bd = dd; best = static_cast<long>(v); }
        };
        for (std::size_t k = mid; k < order_.size(); ++k) {
            const double dx = xs_[k] - q.x;
            if (dx * dx > bd) break;
            visit(k);
        }
        for (std::size_t k = mid; k-- > 0;) {
            const double dx = q.x - xs_[k];
            if (dx * dx > bd) break;
            visit(k);
        }
        if (dist) *dist = std::sqrt(bd);
        return best;
    }

private:
    const Surface& s_;
    std::vector<std::uint32_t> order_;
    std::vector<double> xs_;
};

// Solves the symmetric positive definite system A x = b (n small) by a plain
// Cholesky factorisation: scalar loops in a fixed order, the same arithmetic
// in every build. False if A is not positive definite.
template <int N>
bool solve_spd(double (&A)[N][N], const double (&b)[N], double (&x)[N]) {
    double L[N][N] = {};
    for (int j = 0; j < N; ++j) {
        double d = A[j][j];
        for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
        if (!(d > 0)) return false;
        L[j][j] = std::sqrt(d);
        for (int i = j + 1; i < N; ++i) {
            double v = A[i][j];
            for (int k = 0; k < j; ++k) v -= L[i][k] * L[j][k];
            L[i][j] = v / L[j][j];
        }
    }
    double y[N];
    for (int i = 0; i < N; ++i) {
        double v = b[i];
        for (int k = 0; k < i; ++k) v -= L[i][k] * y[k];
        y[i] = v / L[i][i];
    }
    for (int i = N - 1; i >= 0; --i) {
        double v = y[i];
        for (int k = i + 1; k < N; ++k) v -= L[k][i] * x[k];
        x[i] = v / L[i][i];
    }
    return true;
}

// The patch-centre registration is off by up to a few edges (the centres of
// patches a crop cut into move; rocker-arm cut by 10 %: 1.7 degrees, horse.ply
// cut by 10 %: scale 0.986 and 0.4 degrees), too far for the vertex snaps
// below to lock on. Before them, the registration is refined to the surface:
// each mapped record centre against the tangent plane of its nearest suspect
// vertex (point-to-plane ICP on the similarity's 7 parameters), centres more
// than half their window radius from the surface left out (cropped away),
// until the step is below 1e-9 of the model's size or after 20 rounds. It
// uses positions only, so the decision's false-positive analysis is unchanged.
void refine_to_surface(const Record& rec, const Analyzed& a, const NearestVertex& nearest, Similarity& T) {
    const int m = static_cast<int>(rec.patches.size());
    if (m < 7) return;
    const double size = a.metrics.bbox_diag;
    std::vector<Eigen::Vector3d> X(m);
    for (int i = 0; i < m; ++i) X[i] = Eigen::Vector3d(rec.patches[i].centre[0], rec.patches[i].centre[1], rec.patches[i].centre[2]);
    // The mapped centres near the surface (within half their window radius)
    // with their nearest vertices and those vertices' normals.
    struct Pairs {
        std::vector<Eigen::Vector3d> q, p, n;
    };
    auto pairs_of = [&](const Similarity& S) {
        Pairs P;
        for (int i = 0; i < m; ++i) {
            const Eigen::Vector3d y = S.apply(X[i]);
            double d = 0;
            const long v = nearest.find(vv(y), &d);
            if (v < 0 || !(d < 0.5 * S.s * rec.patches[i].radius)) continue;
            P.q.push_back(y);
            P.p.push_back(ev(a.surface.P[v]));
            P.n.push_back(ev(a.metrics.vertex_normal[v]));
        }
        return P;
    };
    const Pairs start = pairs_of(T);
    if (static_cast<int>(start.q.size()) < 7) return;
    Similarity S = T;
    Pairs cur = start;
    for (int round = 0; round < 20; ++round) {
        const int k = static_cast<int>(cur.q.size());
        if (k < 7) return;
        Eigen::Vector3d c = Eigen::Vector3d::Zero();
        for (const auto& y : cur.q) c += y;
        c /= k;
        // Unknowns: log-scale l, rotation w (3), translation u (3), about c:
        // y -> y + l (y - c) + w x (y - c) + u.
        double A[7][7] = {}, b[7] = {}, x[7] = {};
        auto add = [&](const double (&J)[7], double e, double weight) {
            for (int r = 0; r < 7; ++r) {
                b[r] -= weight * J[r] * e;
                for (int t = 0; t < 7; ++t) A[r][t] += weight * J[r] * J[t];
            }
        };
        for (int i = 0; i < k; ++i) {
            const Eigen::Vector3d d = cur.q[i] - c, nr = cur.n[i], e3 = cur.q[i] - cur.p[i];
            const Eigen::Vector3d dxn = d.cross(nr);
            const double Jn[7] = {nr.dot(d), dxn(0), dxn(1), dxn(2), nr(0), nr(1), nr(2)};
            add(Jn, nr.dot(e3), 1.0);
        }
        for (int r = 0; r < 4; ++r) A[r][r] += 1e-9 * size * size * k;
        if (!solve_spd(A, b, x)) break;
        const Eigen::Vector3d w(x[1], x[2], x[3]), u(x[4], x[5], x[6]);
        const double angle = w.norm();
        const Eigen::Matrix3d Rw = angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
        const double g = 1 + x[0];
        if (!(g > 0.5 && g < 2)) break;
        Similarity N;
        N.s = S.s * g;
        N.R = Rw * S.R;
        N.t = g * (Rw * (S.t - c)) + c + u;
        S = N;
        cur = pairs_of(S);
        if (std::fabs(x[0]) * size + angle * size + u.norm() < 1e-9 * size) break;
    }
    // Kept only near the start: it refines, it does not search.
    const double ang = std::acos(std::max(-1.0, std::min(1.0, ((S.R * T.R.transpose()).trace() - 1) / 2)));
    if (std::fabs(S.s / T.s - 1) < 0.05 && ang < 0.1) T = S;
}

// The record's centres are vertices of the original. Where the suspect still
// has those vertices (the marked mesh, moved by the mark only, transformed,
// reordered, noised), the registration is refined to them: snap each mapped
// centre to its nearest vertex, refit on the snaps that lie within a fifth of
// an edge of their mapped centre, repeat until the snaps settle. The windows
// are then read at the original's own vertices with the exact scale, which
// recovery needs (a window moved by a vertex, or a radius off by 0.4 %, leaves
// a recovery error of -90 dB; docs/method.md §7). On a resampled suspect no
// vertex lies that close and the registration stays as it was.
// The mean length of the edges at vertex v (0 for an isolated vertex).
bool snap_registration(const Record& rec, const Analyzed& a, const NearestVertex& nearest, bool use_hint, Similarity& T) {
    const Surface& s = a.surface;
    const int m = static_cast<int>(rec.patches.size());
    std::vector<Eigen::Vector3d> X(m), Y(m);
    for (int i = 0; i < m; ++i) X[i] = Eigen::Vector3d(rec.patches[i].centre[0], rec.patches[i].centre[1], rec.patches[i].centre[2]);
    // The record's vertex indices first (recovery only): right whenever the
    // suspect kept the original's vertex order (the marked file itself,
    // transformed or not). Detection does not use them: a reordered copy must
    // read exactly as the marked file does, and the embedder verifies the
    // reading detection makes.
    if (use_hint) {
        std::vector<int> use;
        for (int i = 0; i < m; ++i) {
            long v = rec.patches[i].centre_vertex;
            if (v < 0 || v >= static_cast<long>(s.n()) || !s.used[v]) continue;
            Y[i] = ev(s.P[v]);
            use.push_back(i);
        }
        Similarity F;
        if (use.size() >= 4 && fit_similarity(X, Y, use, F)) {
            std::vector<int> close;
            for (int i : use)
                if ((F.apply(X[i]) - Y[i]).norm() < kSnapEdge * mean_edge_at(a.surface, a.metrics, rec.patches[i].centre_vertex)) close.push_back(i);
            if (close.size() >= 4 && close.size() * 4 >= use.size() * 3 && fit_similarity(X, Y, close, F)) {
                T = F;
                return true;
            }
        }
    }
    Similarity S = T;
    std::vector<int> prev;
    for (int round = 0; round < 6; ++round) {
        // Snaps and their distances, in units of the local mean edge length.
        std::vector<std::pair<double, int>> near;
        for (int i = 0; i < m; ++i) {
            double snap = 0;
            const long v = nearest.find(vv(S.apply(X[i])), &snap);  // geodesic_disc's nearest vertex, by an index
            if (v < 0) continue;
            double edge = 0;
            int deg = 0;
            for (std::uint32_t k = s.adj_start[v]; k < s.adj_start[v + 1]; ++k, ++deg) edge += a.metrics.edge_length[s.edge_of_adj[k]];
            if (deg == 0 || !(edge > 0)) continue;
            Y[i] = ev(s.P[v]);
            near.push_back({snap * deg / edge, i});
        }
        // The first round starts from the patch-centre registration, which can
        // be off by most of an edge: it keeps the closer half; later rounds
        // keep the snaps within a fifth of an edge.
        std::vector<int> use;
        if (round == 0) {
            std::stable_sort(near.begin(), near.end());
            for (std::size_t q = 0; q < near.size() && q < (near.size() + 1) / 2; ++q)
                if (near[q].first < 0.5) use.push_back(near[q].second);
            std::sort(use.begin(), use.end());
        } else {
            for (auto& [d, i] : near)
                if (d < kSnapEdge) use.push_back(i);
        }
        if (use.size() < 4) return false;
        if (round > 0 && use == prev) break;
        Similarity F;
        if (!fit_similarity(X, Y, use, F)) return false;
        S = F;
        prev = use;
    }
    // Accepted only when the strict test held at the end.
    if (prev.size() < 4) return false;
    T = S;
    return true;
}

// A registration locked on the original's vertices: at least 7 mapped record
// centres, and three quarters of those within two local edges of a suspect
// vertex, lie within a fifth of an edge of one (a suspect that kept the
// original's vertices reads ~0 there; the snaps' own test, four centres,
// can be met by chance on a dense mesh from a start several edges off).
bool locked_on_vertices(const Record& rec, const Analyzed& a, const NearestVertex& nearest, const Similarity& T) {
    int close = 0, near = 0;
    for (const RecordPatch& rp : rec.patches) {
        double d = 0;
        const long v = nearest.find(vv(T.apply(Eigen::Vector3d(rp.centre[0], rp.centre[1], rp.centre[2]))), &d);
        if (v < 0) continue;
        const double edge = mean_edge_at(a.surface, a.metrics, v);
        if (!(edge > 0)) continue;
        if (d < 2 * edge) ++near;
        if (d < kSnapEdge * edge) ++close;
    }
    return close >= 7 && 4 * close >= 3 * near;
}

// The lock search's candidates: per record centre mapped by T, the
// vertices within kLockRings rings of its nearest vertex (empty where the
// centre is cropped away or off the surface), that vertex's mean edge, and
// the centres that have candidates.
struct LockCandidates {
    std::vector<std::vector<std::uint32_t>> cand;
    std::vector<double> edge_of;
    std::vector<int> valid;
};

LockCandidates lock_candidates(const Analyzed& a, const NearestVertex& nearest, const std::vector<Eigen::Vector3d>& X,
                               const Similarity& T) {
    const Surface& s = a.surface;
    const int m = static_cast<int>(X.size());
    LockCandidates lc;
    lc.cand.resize(m);
    lc.edge_of.assign(m, 0.0);
    std::vector<std::uint32_t> mark(s.n(), 0);
    std::uint32_t stamp = 0;
    for (int i = 0; i < m; ++i) {
        double d = 0;
        const long v0 = nearest.find(vv(T.apply(X[i])), &d);
        if (v0 < 0) continue;
        const double e = mean_edge_at(a.surface, a.metrics, v0);
        if (!(e > 0) || d > 2 * e) continue;  // cropped away or off the surface
        ++stamp;
        std::vector<std::uint32_t> ring{static_cast<std::uint32_t>(v0)}, all{static_cast<std::uint32_t>(v0)};
        mark[v0] = stamp;
        for (int r = 0; r < kLockRings; ++r) {
            std::vector<std::uint32_t> next;
            for (std::uint32_t v : ring)
                for (std::uint32_t k = s.adj_start[v]; k < s.adj_start[v + 1]; ++k) {
                    const std::uint32_t u = s.adj[k];
                    if (mark[u] == stamp) continue;
                    mark[u] = stamp;
                    next.push_back(u);
                }
            all.insert(all.end(), next.begin(), next.end());
            ring.swap(next);
        }
        lc.cand[i] = std::move(all);
        lc.edge_of[i] = e;
        lc.valid.push_back(i);
    }
    return lc;
}

// Base triples: the valid centre farthest from the valid centres' mean, the
// one farthest from it, and the one farthest from both's line; then the same
// from the next starts, up to four distinct triples.
std::vector<std::array<int, 3>> lock_bases(const std::vector<Eigen::Vector3d>& X, const std::vector<int>& valid) {
    std::vector<std::array<int, 3>> bases;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int i : valid) mean += X[i];
    mean /= static_cast<double>(valid.size());
    std::vector<int> by_spread = valid;
    std::stable_sort(by_spread.begin(), by_spread.end(),
                     [&](int x, int y) { return (X[x] - mean).norm() > (X[y] - mean).norm(); });
    for (int b = 0; b < static_cast<int>(by_spread.size()) && bases.size() < 4; ++b) {
        const int i = by_spread[b];
        int j = -1, k = -1;
        double dj = -1, dk = -1;
        for (int q : valid)
            if (q != i && (X[q] - X[i]).norm() > dj) { dj = (X[q] - X[i]).norm(); j = q; }
        if (j < 0) break;
        const Eigen::Vector3d u = (X[j] - X[i]).normalized();
        for (int q : valid) {
            if (q == i || q == j) continue;
            const Eigen::Vector3d w = X[q] - X[i];
            const double h = (w - w.dot(u) * u).norm();
            if (h > dk) { dk = h; k = q; }
        }
        if (k < 0) break;
        std::array<int, 3> t{i, j, k};
        std::sort(t.begin(), t.end());
        if (std::find(bases.begin(), bases.end(), t) == bases.end()) bases.push_back(t);
    }
    return bases;
}

// Whether a point lies within a tolerance of a surface vertex, looked up in
// a hash of the vertices by cells of the mean edge (a nearest-vertex search
// per centre and hypothesis cost 1-2 s on a 200 k-vertex suspect; counting
// only among the start's candidate rings missed the vertices of a start 5 %
// off in scale).
class VertexCells {
public:
    VertexCells(const Surface& s, double cell) : s_(s), cell_(cell) {
        grid_.reserve(s.n());
        for (std::uint32_t v = 0; v < s.n(); ++v)
            if (s.used[v]) grid_.push_back({key(cell_of(s.P[v].x), cell_of(s.P[v].y), cell_of(s.P[v].z)), v});
        std::sort(grid_.begin(), grid_.end());
    }
    bool near_vertex(const Eigen::Vector3d& q, double tol) const {
        const double t2 = tol * tol;
        const long x0 = cell_of(q.x() - tol), x1 = cell_of(q.x() + tol), y0 = cell_of(q.y() - tol), y1 = cell_of(q.y() + tol),
                   z0 = cell_of(q.z() - tol), z1 = cell_of(q.z() + tol);
        for (long x = x0; x <= x1; ++x)
            for (long y = y0; y <= y1; ++y)
                for (long z = z0; z <= z1; ++z) {
                    const std::uint64_t k = key(x, y, z);
                    auto it = std::lower_bound(grid_.begin(), grid_.end(), std::make_pair(k, std::uint32_t(0)));
                    for (; it != grid_.end() && it->first == k; ++it)
                        if ((ev(s_.P[it->second]) - q).squaredNorm() < t2) return true;
                }
        return false;
    }

private:
    static std::uint64_t key(long x, long y, long z) {
        return (static_cast<std::uint64_t>(x & 0x1FFFFF) << 42) | (static_cast<std::uint64_t>(y & 0x1FFFFF) << 21) |
               static_cast<std::uint64_t>(z & 0x1FFFFF);
    }
    long cell_of(double c) const { return static_cast<long>(std::floor(c / cell_)); }
    const Surface& s_;
    double cell_;
    std::vector<std::pair<std::uint64_t, std::uint32_t>> grid_;
};

// A lock searched for where the snaps of a registration do not find one: a
// start a few edges off (a registration from the centres of patches a crop
// changed) snaps most centres to a neighbour of their vertex, and the snaps'
// refit does not walk back. Here every mapped centre takes the vertices
// within kLockRings rings of its nearest vertex as candidates; three centres
// far apart are tried with every candidate triple whose triangle has the
// record triangle's shape at the start's scale (within kLockScaleTol and
// kLockSideTol edges per side), each such triple proposes a similarity, and
// the one that brings most centres within a fifth of an edge of a vertex
// (ties: the smaller move from the start) is taken when locked_on_vertices
// accepts it. Positions only, never the bits read.
bool search_lock(const Record& rec, const Analyzed& a, const NearestVertex& nearest, Similarity& T) {
    const Surface& s = a.surface;
    const int m = static_cast<int>(rec.patches.size());
    std::vector<Eigen::Vector3d> X(m);
    for (int i = 0; i < m; ++i) X[i] = Eigen::Vector3d(rec.patches[i].centre[0], rec.patches[i].centre[1], rec.patches[i].centre[2]);
    const LockCandidates lc = lock_candidates(a, nearest, X, T);
    const std::vector<int>& valid = lc.valid;
    if (valid.size() < 7) return false;
    const std::vector<std::array<int, 3>> bases = lock_bases(X, valid);
    const double cell = mean_edge_length(a.metrics);
    if (!(cell > 0)) return false;
    const VertexCells cells(s, cell);
    auto on_vertex = [&](int w, const Similarity& F) { return cells.near_vertex(F.apply(X[w]), kSnapEdge * lc.edge_of[w]); };
    auto inliers = [&](const Similarity& F, double* moved) {
        int close = 0;
        double mv = 0;
        for (int i : valid) {
            if (on_vertex(i, F)) ++close;
            mv += (F.apply(X[i]) - T.apply(X[i])).norm();
        }
        if (moved) *moved = mv;
        return close;
    };
    int best_in = 0;
    long n_fits = 0;
    double best_moved = 0;
    Similarity best;
    std::vector<Eigen::Vector3d> Y(m);
    for (const auto& t : bases) {
        const int i = t[0], j = t[1], k = t[2];
        const double xij = (X[i] - X[j]).norm(), xik = (X[i] - X[k]).norm(), xjk = (X[j] - X[k]).norm();
        const double tol = kLockSideTol * std::max({lc.edge_of[i], lc.edge_of[j], lc.edge_of[k]});
        for (std::uint32_t vi : lc.cand[i])
            for (std::uint32_t vj : lc.cand[j]) {
                const double sij = (ev(s.P[vi]) - ev(s.P[vj])).norm() / xij;
                if (!(std::fabs(sij - T.s) < kLockScaleTol * T.s)) continue;
                for (std::uint32_t vk : lc.cand[k]) {
                    if (std::fabs((ev(s.P[vi]) - ev(s.P[vk])).norm() - sij * xik) > tol ||
                        std::fabs((ev(s.P[vj]) - ev(s.P[vk])).norm() - sij * xjk) > tol)
                        continue;
                    Y[i] = ev(s.P[vi]);
                    Y[j] = ev(s.P[vj]);
                    Y[k] = ev(s.P[vk]);
                    Similarity F;
                    ++n_fits;
                    if (!fit_similarity(X, Y, {i, j, k}, F)) continue;
                    // Two witnesses first: a hypothesis that puts neither on
                    // a vertex is not counted in full.
                    int seen = 0, hit = 0;
                    for (int w : valid) {
                        if (w == i || w == j || w == k) continue;
                        hit += on_vertex(w, F);
                        if (++seen == 2) break;
                    }
                    if (seen == 2 && hit == 0) continue;
                    double moved = 0;
                    const int in = inliers(F, &moved);
                    if (in > best_in || (in == best_in && in > 0 && moved < best_moved)) {
                        best_in = in;
                        best_moved = moved;
                        best = F;
                    }
                }
            }
    }
    log_message("lock search: %zu centres, %ld candidate triples fitted, best %d", valid.size(), n_fits, best_in);
    if (best_in < 7) return false;
    Similarity S = best;
    if (!snap_registration(rec, a, nearest, false, S) || !locked_on_vertices(rec, a, nearest, S)) return false;
    log_message("register searched: locked, %d of %zu centres within a fifth of an edge", best_in, valid.size());
    T = S;
    return true;
}

// Suspect length per record length unit (anchor-normalised), from the matched anchors.
double match_scale(const Record& rec, const Analyzed& a, const Match& match) {
    double sd = 0, sr = 0;
    for (int p = 0; p < 3; ++p)
        for (int q = p + 1; q < 3; ++q) {
            int bp = match.found[rec.anchors[p]], bq = match.found[rec.anchors[q]];
            if (bp < 0 || bq < 0 || !std::isfinite(a.G[bp][bq])) continue;
            sd += a.G[bp][bq];
            sr += rec.patches[rec.anchors[p]].dist[q];
        }
    return sd > 0 && sr > 0 ? sd / sr : 0.0;
}

}  // namespace

struct RegistrationLock {
    bool locked = false;
    Similarity T;
};

// The reading in named stages (docs/reading.md): register -> refine and
// lock -> place windows -> read -> decode, on one analysis; read_mark
// redoes the analysis at the registered scale around them.
namespace {

// Stage 1's result, refined and locked by stage 2.
struct Registration {
    bool registered = false;
    bool given = false;   // a lock handed in from an earlier analysis, used as it is
    bool locked = false;  // on the original's vertices
    Similarity T;
    std::vector<Similarity> others;  // the registrations not chosen, for the lock to try
};

void log_registration(const Registration& reg, const char* what) {
    if (!log_enabled() || !reg.registered) return;
    const double ang = std::acos(std::max(-1.0, std::min(1.0, (reg.T.R.trace() - 1) / 2))) * 180 / 3.14159265358979;
    log_message("register %s: scale %.5f, angle %.3f deg, |t| %.4g", what, reg.T.s, ang, reg.T.t.norm());
}

// Stage 1, register: the record's centres onto the suspect's patch centres
// (register_centres), or the lock of an earlier analysis of the same suspect.
Registration register_suspect(const Record& rec, const Analyzed& a, const Match& match, const RegistrationLock* lock) {
    Registration reg;
    if (lock && lock->locked) {
        reg.registered = reg.given = reg.locked = true;
        reg.T = lock->T;
    } else {
        reg.registered = register_centres(rec, a, match, reg.T, &reg.others);
    }
    log_registration(reg, "centres");
    return reg;
}

// The snaps of registration T (refined to the surface first or not) locked
// on the original's vertices.
bool snaps_lock(const Record& rec, const Analyzed& a, const NearestVertex& nearest, bool exact_windows, bool refine,
                Similarity& T) {
    if (refine) refine_to_surface(rec, a, nearest, T);
    return snap_registration(rec, a, nearest, exact_windows, T) && locked_on_vertices(rec, a, nearest, T);
}

// Stage 2, refine and lock: the snaps from the registration refined to the
// surface where they lock on (a crop: the suspect has the original's
// vertices), else from the registration itself, as before the refinement
// existed: the plane fit can slide the centres along the surface when it
// does not lock (armadillo cut by 20 %: 0.5 to 4.9 degrees), and then the
// closer start is kept. Then the registrations not chosen (dragon cut by
// 30 % from +x, armadillo by 20 % from +y), then a lock searched for around
// the chosen start and the refined one (search_lock); failing all, the
// chosen registration's snaps. Positions only, never bits.
void lock_registration(const Record& rec, const Analyzed& a, bool exact_windows, Registration& reg) {
    if (!reg.registered || reg.given) return;
    const NearestVertex nearest(a.surface);
    Similarity Ti = reg.T;
    if (snaps_lock(rec, a, nearest, exact_windows, true, Ti)) {
        reg.T = Ti;
        reg.locked = true;
        return;
    }
    // Ti: the refined registration, snapped where its snaps held, not locked.
    Similarity Ts = reg.T;
    const bool snapped = snap_registration(rec, a, nearest, exact_windows, Ts);
    bool locked = snapped && locked_on_vertices(rec, a, nearest, Ts);
    for (std::size_t q = 0; !locked && q < reg.others.size(); ++q)
        for (int refine = 1; !locked && refine >= 0; --refine) {
            Similarity To = reg.others[q];
            if (snaps_lock(rec, a, nearest, exact_windows, refine != 0, To)) {
                Ts = To;
                locked = true;
            }
        }
    for (int refine = 0; !locked && refine <= 1; ++refine) {
        Similarity Tl = refine ? Ti : reg.T;
        if (search_lock(rec, a, nearest, Tl)) {
            Ts = Tl;
            locked = true;
        }
    }
    if (locked || snapped) reg.T = Ts;
    reg.locked = locked;
}

// Stage 3's result: where each record patch's window is read (nowhere where
// placed[i] is 0) and what decided it.
struct WindowPlan {
    std::vector<char> placed;
    std::vector<Vec3> centre;
    std::vector<double> radius;
    std::vector<double> shape;  // change of shape on a copy judged re-posed (-1: not judged)
    std::size_t hinted = 0, reshaped = 0;
    double scale = 0;           // the scale the analysis is redone at (read_mark), 0 if none
    bool strict_area = false;   // the windows' area test of a locked registration
};

// A re-posed copy keeps the original's connectivity: the limit past which a
// window's change of shape reads the deformation, not the mark
// (docs/method.md §5, "a window's shape"); shape[i] receives each hinted
// window's change (-1 where none is judged).
double shape_limit_of(const Record& rec, const Analyzed& a, const OrderHints& hints, std::vector<double>& shape) {
    const int m = static_cast<int>(rec.patches.size());
    std::vector<double> seen;
    for (int i = 0; i < m; ++i) {
        const long hv = i < static_cast<int>(hints.vertex.size()) ? hints.vertex[i] : -1;
        if (hv >= 0 && rec.patches[i].shape_hops > 0) shape[i] = shape_change(a.surface, hv, rec.patches[i]);
        if (shape[i] >= 0) seen.push_back(shape[i]);
    }
    std::sort(seen.begin(), seen.end());
    if (seen.empty() || !(seen.front() < kRigidShape)) return std::numeric_limits<double>::infinity();  // no rigid part: not a pose
    const std::size_t n = seen.size();
    const double median = n % 2 ? seen[n / 2] : 0.5 * (seen[n / 2 - 1] + seen[n / 2]);
    return std::max(kMaxShapeChange, kShapeOverMedian * median);
}

// Stage 3, place windows: through the registration if it holds, else around
// the matched suspect patch's own centre (poses, heavy attacks), with the
// radius scaled by the anchors' distances. A suspect that kept the
// original's vertex order (a re-pose baked by an engine, ARAP) has the
// windows the similarity misses at the record's vertex indices: where the
// registration misplaces them (a limb moved, locate.cpp's
// misplaced_windows), or everywhere when the hints held without the
// registration. Chosen from positions only (docs/method.md §5).
WindowPlan place_windows(const Record& rec, const Analyzed& a, const Match& match, const Registration& reg,
                         bool use_order_hints) {
    const int m = static_cast<int>(rec.patches.size());
    const Similarity& T = reg.T;
    const bool registered = reg.registered;
    const OrderHints hints = use_order_hints ? order_hints(rec, a.surface, a.metrics, registered ? &T : nullptr) : OrderHints();
    const bool hints_only = hints.scale > 0 && !hints.by_registration;
    const std::vector<char> misplaced = registered && !hints_only ? misplaced_windows(rec, a.surface, a.metrics, hints, T)
                                                                  : std::vector<char>(m, 0);
    WindowPlan plan;
    // A re-posed copy (windows read at their hinted vertices because the
    // registration misplaces them) has the registration fitted to one rigid
    // part, whose scale can be off by several per cent (CesiumMan at half its
    // animation: 0.938 against the areas' 0.995), and an analysis redone at
    // it shifts every window's value; the area does not change with the
    // pose, so the analysis' own scale stays.
    bool posed = false;
    for (char c : misplaced) posed = posed || c;
    const double ref_orig = rec.diag_over_sqrt_area * std::sqrt(rec.surface_area);
    plan.scale = posed && ref_orig > 0 ? a.ref_length / ref_orig : hints_only ? hints.scale : registered ? T.s : 0.0;
    plan.strict_area = reg.locked && registered && !hints_only;
    plan.placed.assign(m, 0);
    plan.centre.assign(m, Vec3());
    plan.radius.assign(m, 0.0);
    plan.shape.assign(m, -1.0);
    const double shape_limit = posed || hints_only ? shape_limit_of(rec, a, hints, plan.shape) : kMaxShapeChange;
    const double L_rec = rec.anchor_length * std::sqrt(rec.surface_area);  // record anchor length, original units
    const double scale = match_scale(rec, a, match);
    for (int i = 0; i < m; ++i) {
        const RecordPatch& rp = rec.patches[i];
        const long hv = i < static_cast<int>(hints.vertex.size()) ? hints.vertex[i] : -1;
        Vec3& c = plan.centre[i];
        double& r = plan.radius[i];
        if (registered && !hints_only) {
            c = vv(T.apply(Eigen::Vector3d(rp.centre[0], rp.centre[1], rp.centre[2])));
            r = T.s * rp.radius;
            if (hv >= 0 && misplaced[i]) {
                c = a.surface.P[hv];
                ++plan.hinted;
            }
        } else if (hv >= 0) {
            c = a.surface.P[hv];
            r = hints.scale * rp.radius;
            ++plan.hinted;
        } else if (match.found[i] >= 0 && scale > 0 && L_rec > 0) {
            c = patch_centre(a.surface, a.metrics, a.kappa, a.patches.patches[match.found[i]].vertices, a.patches.threshold);
            r = rp.radius / L_rec * scale;
        } else {
            continue;
        }
        // A window the pose stretched or bent out of its shape is left unread.
        // Positions only, never bits (§6).
        if (plan.shape[i] > shape_limit) {
            ++plan.reshaped;
            continue;
        }
        plan.placed[i] = 1;
    }
    return plan;
}

// Stage 4's result: each read window's salient value and log ratio.
struct WindowReads {
    std::vector<double> salient;  // per record patch (0: unread)
    std::vector<double> l;        // log(read / recorded) of the read windows, in record order
    std::vector<int> l_of;        // per record patch: its index in l, or -1
};

// Stage 4, read: each placed window's salient value; a centre off the
// surface (cropped away), a window that lost part of its disc (a crop or a
// hole cut into it) or one nearer to the boundary than the original's is not
// read rather than misread. match receives where each window was read.
WindowReads read_windows(const Record& rec, const Analyzed& a, const WindowPlan& plan, Match& match) {
    const int m = static_cast<int>(rec.patches.size());
    WindowReads w;
    w.salient.assign(m, 0.0);
    w.l_of.assign(m, -1);
    match.window_vertex.assign(m, -1);
    match.window_radius.assign(m, 0.0);
    for (int i = 0; i < m; ++i) {
        if (!plan.placed[i]) continue;
        const RecordPatch& rp = rec.patches[i];
        const double r = plan.radius[i];
        double snap = 0, area = 0, clearance = 1;
        long at = -1;
        const double sv = window_salient(a.surface, a.metrics, a.kappa, plan.centre[i], r, rec.threshold, &snap, &at, &area,
                                         &clearance);
        const double area_ratio = area / (rp.window_area * (r / rp.radius) * (r / rp.radius));
        if (!(sv > 0) || snap > 0.5 * r) continue;
        if (area_ratio < (plan.strict_area ? kMinWindowAreaLocked : kMinWindowArea)) continue;
        if (rp.boundary_clearance >= 0 && clearance < kMinClearance && clearance < rp.boundary_clearance - kClearanceMargin)
            continue;
        match.window_vertex[i] = at;
        match.window_radius[i] = r;
        w.salient[i] = sv;
        w.l_of[i] = static_cast<int>(w.l.size());
        w.l.push_back(std::log(sv / rp.salient));
    }
    return w;
}

// The evidence the decoder gets. Each payload bit is the soft vote of its
// carriers (docs/method.md §6): a carrier's confidence is how far its
// aligned value sits from the midpoint between the two levels, in units of
// D, at most 1/2. With a parity code (format_version 5) the same evidence
// goes to the soft maximum-likelihood decoder instead ("a parity code").
struct Votes {
    std::vector<double> vote;  // per payload bit (no parity code)
    std::vector<int> voters;
    // A carrier above the 1-level's band (x in [3D/2, 5D/2)) gives no bit
    // and does not count in the p-value, but it is the payload bit's last
    // resort: where none of the bit's carriers gives a bit, the bit is
    // decoded as what those carriers' level 1 means. Noise and quantization
    // raise curvature, so a raised carrier overshoots more often than a held
    // one rises by 3D/2 (horse48k after Draco at 11 bits). The decision is
    // untouched; the guess can lower the BER and never raise it.
    std::vector<int> above;
    std::vector<CodeVote> votes, fallback;  // parity code
    int correct = 0, read = 0, read_ones = 0;
    explicit Votes(int nb) : vote(nb, 0.0), voters(nb, 0), above(nb, 0) {}
    void clear() {
        votes.clear();
        fallback.clear();
        std::fill(vote.begin(), vote.end(), 0.0);
        std::fill(voters.begin(), voters.end(), 0);
        std::fill(above.begin(), above.end(), 0);
    }
    void add(const Record& rec, int code_bit, int bit, double conf) {
        if (rec.parity.empty()) {
            vote[code_bit] += bit ? conf : -conf;
            ++voters[code_bit];
        } else {
            votes.push_back({code_bit, bit, vote_weight(conf)});
        }
    }
};

// Stage 5a, the carriers: each read window's aligned value x (offset o
// removed) as a bit where it is in a band, its vote, and its report.
void read_carriers(const Record& rec, const Match& match, const WindowPlan& plan, const WindowReads& w, double o, double D,
                   Votes& v, Report& rep) {
    const int m = static_cast<int>(rec.patches.size());
    const std::string code = rec.codeword();
    rep.carrier_bits.assign(m, '?');
    for (int i = 0; i < m; ++i) {
        PatchReport pr;
        pr.record_index = i;
        pr.found_patch = match.found[i];
        pr.salient_record = rec.patches[i].salient;
        pr.match_cost = match.cost[i];
        pr.payload_bit = rec.patches[i].payload_bit;
        pr.expected = code[pr.payload_bit];
        pr.shape_change = plan.shape[i];
        if (pr.found_patch >= 0) ++rep.matched;
        if (w.l_of[i] >= 0) {
            ++rep.located;
            pr.located = true;
            pr.salient_found = w.salient[i];
            const double x = w.l[w.l_of[i]] - o;
            pr.relative_change = std::expm1(x);
            int e = -1;
            if (x >= 0.5 * D && x < 1.5 * D) e = 1;
            else if (x > -0.5 * D && x < 0.5 * D) e = 0;
            const int flip = rec.mask[i] - '0';
            if (e >= 0) {
                const int bit = e ^ flip;
                pr.bit = static_cast<char>('0' + bit);
                ++v.read;
                v.read_ones += e;
                if (pr.bit == pr.expected) ++v.correct;
                v.add(rec, pr.payload_bit, bit, std::min(0.5, std::fabs(x / D - 0.5)));
            } else if (x >= 1.5 * D && x < 2.5 * D) {
                if (rec.parity.empty()) v.above[pr.payload_bit] += (1 ^ flip) ? 1 : -1;
                else v.fallback.push_back({pr.payload_bit, 1 ^ flip, 1});
            }
        }
        rep.carrier_bits[i] = pr.bit;
        rep.per_patch.push_back(pr);
    }
}

// Stage 5b, the global layer's carriers vote for their code bits alongside
// the patches (docs/method.md §8), each layer's votes where its own reading
// is significant: a crop leaves the global layer reading noise, a
// resampling the patches; where neither is, both vote. The decision (the
// p-values) does not depend on this choice.
void join_global(const Record& rec, const GlobalReading* global, double local_p, Votes& v) {
    const bool global_votes = global && global->intact && global->p_value <= rec.params.alpha_detect;
    if (global_votes && local_p > rec.params.alpha_detect) v.clear();
    if (!global || !(global_votes || local_p > rec.params.alpha_detect)) return;
    for (std::size_t j = 0; j < global->bits.size(); ++j) {
        if (global->bits[j] == '?') continue;
        v.add(rec, rec.global.code_bit[j], global->bits[j] - '0', global->confidence[j]);
    }
}

// Stage 5c, the payload from the votes.
std::string decode_votes(const Record& rec, const Votes& v) {
    const int nb = static_cast<int>(rec.bits.size());
    if (!rec.parity.empty()) return decode_payload(nb, rec.parity, v.votes, v.fallback);
    std::string bits(nb, '?');
    for (int b = 0; b < nb; ++b) {
        const bool voted = v.voters[b] && v.vote[b] != 0;
        if (!voted && v.above[b] == 0) continue;
        bits[b] = (voted ? v.vote[b] > 0 : v.above[b] > 0) ? '1' : '0';
    }
    return bits;
}

// Stage 5, decode: the alignment, the carriers' bits, the payload and the
// decision. The p-value is the chance that an unmarked mesh agrees with the
// record's carriers at least this often, given which carriers gave a bit and
// what they read: the reading does not depend on the key, and the keyed
// pattern is drawn uniformly among the nearly balanced ones (exact; with
// only exactly balanced keys, a mesh marked with another key and read in
// full would agree in all 12 of 12 with probability 1/924).
Report decode_reading(const Analyzed& a, const Record& rec, const Match& match, const WindowPlan& plan,
                      const WindowReads& w, const GlobalReading* global, bool registered) {
    const int m = static_cast<int>(rec.patches.size());
    const int nb = static_cast<int>(rec.bits.size());
    const double D = std::log1p(rec.params.h);
    int ones = 0;
    for (const RecordPatch& rp : rec.patches) ones += rp.embedded;
    const double o = fit_offset(w.l, D, static_cast<double>(ones) / m);
    Report rep;
    rep.patches = a.patches.patches.size();
    rep.registered = registered;
    rep.hinted = plan.hinted;
    rep.reshaped = plan.reshaped;
    rep.offset = o;
    rep.expected_bits = rec.bits;
    Votes v(nb);
    read_carriers(rec, match, plan, w, o, D, v, rep);
    const double local_p = pattern_tail(m, v.read, v.read_ones, v.correct);
    join_global(rec, global, local_p, v);
    rep.bits = decode_votes(rec, v);
    int bits_right = 0, bits_wrong = 0;
    for (int b = 0; b < nb; ++b) {
        if (rep.bits[b] == '?') continue;
        if (rep.bits[b] == rec.bits[b]) ++bits_right;
        else ++bits_wrong;
    }
    rep.carriers_read = static_cast<std::size_t>(v.read);
    rep.carriers_correct = static_cast<std::size_t>(v.correct);
    rep.ber = static_cast<double>(nb - bits_right) / nb;
    rep.ber_read = bits_right + bits_wrong > 0 ? static_cast<double>(bits_wrong) / (bits_right + bits_wrong) : 1.0;
    rep.p_value = local_p;
    rep.local_p_value = local_p;
    if (global) combine_decision(rep, *global);
    rep.detected = rep.p_value <= rec.params.alpha_detect;
    rep.verdict = verdict_of(rep.p_value, rec.params.alpha_detect);
    return rep;
}

// The five stages on one analysis. lock: in, a registration locked on the
// original's vertices at an earlier analysis of the same suspect (used as it
// is); out, the registration used and whether it is locked.
Reading read_analysis(const Analyzed& a, const Record& rec, const ReadingOptions& opt, const GlobalReading* global,
                      RegistrationLock& lock) {
    Reading out;
    out.match = match_patches(rec, a.patches, a.G);
    Registration reg = register_suspect(rec, a, out.match, &lock);
    lock_registration(rec, a, opt.exact_windows, reg);
    if (reg.registered && !reg.given) {
        lock.locked = reg.locked;
        lock.T = reg.T;
    }
    log_registration(reg, reg.given ? "kept (locked on the original's vertices)" : "snapped");
    const WindowPlan plan = place_windows(rec, a, out.match, reg, opt.order_hints);
    const WindowReads reads = read_windows(rec, a, plan, out.match);
    out.report = decode_reading(a, rec, out.match, plan, reads, global, reg.registered);
    out.scale = plan.scale;
    out.reference_length = a.ref_length;
    return out;
}

// The scale search (docs/method.md §5): the filter scale comes from the
// suspect's area, which a crop (or any added or removed part) changes
// everywhere, not only at the cut (a detached square of 5 % of the area
// costs the dragon its registration). The registration, computed from the
// patches' positions without looking at any bit, gives the scale directly:
// where it disagrees with the area's by more than the registration's own
// error, the analysis is redone at the registered scale, up to `rounds`
// times (accepted when two rounds agree). Where no registration holds, the
// scales of a suspect that lost 15 % or 30 % of its area are tried and the
// one the most record centres register at is kept (again bit-blind, so the
// decision's false-positive analysis is unchanged). The last lock on the
// original's vertices is read through rather than registered again: the
// redone analysis finds other patches, and its registration from their
// centres can start too far off for the snaps (correspondence/dragon.obj
// cut by 20 % from +z: 10 of 14 windows lost without the lock).
Reading search_scale(const Analyzed& a, const Record& rec, const ReadingOptions& opt, const GlobalReading* global,
                     RegistrationLock& lock, Reading first) {
    const double ref_orig = rec.diag_over_sqrt_area * std::sqrt(rec.surface_area);
    if (!(ref_orig > 0)) return first;
    auto redo = [&](double ref) {
        Analyzed b;
        b.surface = a.surface;
        b.metrics = a.metrics;
        analyze_with_metrics(b, rec.params, ref);
        RegistrationLock next = lock;
        Reading r = read_analysis(b, rec, opt, global, next);
        if (!lock.locked) lock = next;
        return r;
    };
    Reading rep = std::move(first);
    double s = rep.scale;
    if (!(s > 0)) {
        long best_located = -1;
        for (double lost : {0.15, 0.30}) {
            const Reading r = redo(a.ref_length / std::sqrt(1 - lost));
            if (r.scale > 0 && static_cast<long>(r.report.located) > best_located) {
                best_located = static_cast<long>(r.report.located);
                s = r.scale;
            }
        }
        if (!(s > 0)) return rep;
    }
    double ref_cur = a.ref_length;
    for (int round = 0; round < opt.scale_rounds; ++round) {
        const double ref_reg = s * ref_orig;
        log_message("detect: reference length %.6g of the original's by area, %.6g registered (round %d)", ref_cur / ref_orig,
                    ref_reg / ref_orig, round);
        if (std::fabs(ref_reg / ref_cur - 1) <= 0.02) return rep;
        Reading r2 = redo(ref_reg);
        if (!(r2.scale > 0)) return rep;
        rep = std::move(r2);
        s = rep.scale;
        ref_cur = ref_reg;
    }
    return rep;
}

}  // namespace

Reading read_mark(const Analyzed& a, const Record& rec, const ReadingOptions& opt) {
    // The global layer reads the whole surface once, whatever the patches do.
    GlobalReading global_reading;
    const GlobalReading* global = nullptr;
    if (opt.global_layer && rec.global.present()) {
        global_reading = read_global(a.surface, rec);
        global = &global_reading;
    }
    RegistrationLock lock;
    Reading first = read_analysis(a, rec, opt, global, lock);
    if (opt.scale_rounds <= 0) return first;
    return search_scale(a, rec, opt, global, lock, std::move(first));
}

Reading read_mesh(const MeshView& mesh, const Record& rec, const ReadingOptions& opt) {
    Analyzed a;
    a.surface = build_surface(mesh);
    a.metrics = compute_metrics(a.surface);
    if (!(a.metrics.area > 0)) throw Error(Status::invalid_mesh, "mesh has zero surface area");
    analyze_with_metrics(a, rec.params, reference_length_for(a.metrics, rec));
    return read_mark(a, rec, opt);
}

}  // namespace detail

const char* verdict_of(double p_value, double alpha) {
    if (p_value <= alpha) return "detected";
    if (p_value <= kProbableFactor * alpha) return "probable";
    return "not found";
}

// The decision's threshold is the detector's: the record's copy of the
// parameters is given the caller's alpha before anything is read. The
// record's keyed fields must be those derived from its commitment
// (commitment.hpp), however it was made.
Report detect(const MeshView& mesh, const Record& rec, const DetectOptions& options) {
    detail::check_derived_keys(rec);
    Record decided = rec;
    decided.params.alpha_detect = detail::checked_alpha(options.alpha);
    Report rep = detail::read_mesh(mesh, decided, detail::ReadingOptions::detection()).report;
    rep.signer = rec.signer();
    return rep;
}

}  // namespace meshmark
