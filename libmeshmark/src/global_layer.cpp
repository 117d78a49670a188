// The global layer (docs/method.md §8). The surface's distances to its area
// centroid, normalised by their RMS over the area, are cut into kGlobalBins
// bins of equal area; carrier j is the pair of neighbouring bins (2j, 2j+1)
// and reads the sign of how much more the first bin's mean radius moved than
// the second's, against the original's means kept in the record. A smooth,
// zero-at-the-edges radial bump per bin writes it; because the two bins of a
// pair are neighbours, what an attack does to a whole range of radii at once
// (smoothing shrinks, noise inflates) cancels in the difference.
#include "global_layer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "tuning.hpp"

namespace meshmark {
namespace detail {

namespace {

using Triangles = std::vector<std::array<std::uint32_t, 3>>;

constexpr int kMaxSplit = 8;            // a triangle is split into at most 8 x 8 quadrature cells
constexpr double kCellPerBin = 0.25;    // a quadrature cell spans at most a quarter of the narrowest bin it touches
constexpr double kSoftEdge = 0.25;      // half-width of an edge's membership ramp, in bin widths
constexpr double kRamp = 0.25;          // the bump rises over the first and last quarter of its bin
constexpr int kLoopIterations = 8;      // closed-loop corrections of the carriers' amplitudes
constexpr double kProbeTarget = 3e-4;   // the target the budget is measured at (the displacement is linear in it)
constexpr double kMaxTarget = 2e-2;
constexpr double kShareSlack = 1.0023052380778996;  // 10^0.001: a share may be missed by 0.01 dB

double triangle_area(const Vec3& a, const Vec3& b, const Vec3& c) { return 0.5 * (b - a).cross(c - a).norm(); }

// Calls visit(point, weight) for the centroids of the n x n cells a
// triangle is split into, n chosen so that a cell's side is at most `cell`.
template <class Visit>
void quadrature(const Vec3& a, const Vec3& b, const Vec3& c, double area, double cell, Visit&& visit) {
    const double longest = std::max((b - a).norm(), std::max((c - b).norm(), (a - c).norm()));
    int n = cell > 0 ? static_cast<int>(std::ceil(longest / cell)) : 1;
    n = std::max(1, std::min(kMaxSplit, n));
    const double w = area / (n * n);
    const Vec3 u = (b - a) * (1.0 / n), v = (c - a) * (1.0 / n);
    for (int i = 0; i < n; ++i)
        for (int j = 0; i + j < n; ++j) {
            visit(a + u * (i + 1.0 / 3) + v * (j + 1.0 / 3), w);
            if (i + j < n - 1) visit(a + u * (i + 2.0 / 3) + v * (j + 2.0 / 3), w);
        }
}

// The bump of a bin at relative position t in [0, 1]: 0 at the edges, 1 in
// the middle half, smoothstep ramps between (continuous with its derivative).
double bump(double t) {
    if (t <= 0 || t >= 1) return 0;
    const double x = std::min(1.0, std::min(t, 1 - t) / kRamp);
    return x * x * (3 - 2 * x);
}

// The last edge at or below rho (-1 below the first, K past the last), found
// by walking from `from`: upper_bound's answer, cheaper for nearby points.
int bin_below(const std::vector<double>& edges, double rho, int from) {
    const int K = static_cast<int>(edges.size()) - 1;
    if (std::isnan(rho)) return K;  // as upper_bound: no edge compares above NaN
    int j = std::max(-1, std::min(K, from));
    while (j < K && edges[j + 1] <= rho) ++j;
    while (j >= 0 && edges[j] > rho) --j;
    return j;
}

// The bin of normalised radius rho (-1 outside the edges).
int bin_of(const std::vector<double>& edges, double rho) {
    if (!(rho >= edges.front()) || rho >= edges.back()) return -1;
    return static_cast<int>(std::upper_bound(edges.begin(), edges.end(), rho) - edges.begin()) - 1;
}

// The bump's derivative in t (continuous: 0 at the edges and on the plateau).
double bump_slope(double t) {
    if (t <= 0 || t >= 1) return 0;
    const double x = std::min(t, 1 - t) / kRamp;
    if (x >= 1) return 0;
    return (t < 0.5 ? 1 : -1) * 6 * x * (1 - x) / kRamp;
}

// The relative radial displacement at normalised radius rho.
double radial_factor(const GlobalLayer& g, double rho) {
    const int k = bin_of(g.edges, rho);
    if (k < 0) return 0;
    return g.amplitude[k] * bump((rho - g.edges[k]) / (g.edges[k + 1] - g.edges[k]));
}

// Its derivative in rho.
double radial_factor_slope(const GlobalLayer& g, double rho) {
    const int k = bin_of(g.edges, rho);
    if (k < 0) return 0;
    const double w = g.edges[k + 1] - g.edges[k];
    return g.amplitude[k] * bump_slope((rho - g.edges[k]) / w) / w;
}

// Carrier j's pair difference: how much more bin 2j's mean moved from the
// record's than bin 2j+1's (NaN where a bin holds no area).
std::vector<double> pair_differences(const std::vector<double>& means, const std::vector<double>& original) {
    std::vector<double> d(means.size() / 2);
    for (std::size_t j = 0; j < d.size(); ++j)
        d[j] = (means[2 * j] - original[2 * j]) - (means[2 * j + 1] - original[2 * j + 1]);
    return d;
}

}  // namespace

std::vector<Vec3> surface_positions(const Surface& s, const std::vector<double>& positions) {
    std::vector<Vec3> P = s.P;
    for (std::size_t i = 0; i < s.welded_of_input.size(); ++i)
        P[s.welded_of_input[i]] = Vec3(positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]);
    return P;
}

RadialFrame radial_frame(const std::vector<Vec3>& P, const Triangles& T) {
    RadialFrame f;
    double area = 0;
    Vec3 sum;
    for (const auto& t : T) {
        const double a = triangle_area(P[t[0]], P[t[1]], P[t[2]]);
        sum += (P[t[0]] + P[t[1]] + P[t[2]]) * (a / 3);
        area += a;
    }
    if (!(area > 0)) return f;
    f.centre = sum * (1 / area);
    double second = 0;  // the integral of |x - centre|^2 over the area, exact per triangle
    for (const auto& t : T) {
        const Vec3 p = P[t[0]] - f.centre, q = P[t[1]] - f.centre, r = P[t[2]] - f.centre;
        const double a = triangle_area(P[t[0]], P[t[1]], P[t[2]]);
        second += a * (p.dot(p) + q.dot(q) + r.dot(r) + p.dot(q) + q.dot(r) + r.dot(p)) / 6;
    }
    f.radius = std::sqrt(second / area);
    return f;
}

std::vector<double> bin_means(const std::vector<Vec3>& P, const Triangles& T, const RadialFrame& f,
                              const std::vector<double>& edges, std::vector<double>* area_share) {
    const int K = static_cast<int>(edges.size()) - 1;
    // Each edge is a linear ramp of membership kSoftEdge x the narrower of its
    // bins to either side, so that the statistic moves continuously with the
    // surface (a hard edge makes it jump as quadrature points cross it).
    std::vector<double> half(K + 1);
    for (int k = 0; k <= K; ++k) {
        const double below = k > 0 ? edges[k] - edges[k - 1] : edges[1] - edges[0];
        const double above = k < K ? edges[k + 1] - edges[k] : below;
        half[k] = kSoftEdge * std::min(below, above);
    }
    auto inside = [&](int k, double rho) {  // membership above edge k, 0 to 1
        return std::min(1.0, std::max(0.0, (rho - edges[k]) / (2 * half[k]) + 0.5));
    };
    std::vector<double> w(K, 0.0), wr(K, 0.0);
    const double inv_r = 1 / f.radius;
    // Each triangle is split finely enough for the narrowest bin its
    // corners' radii span: a cell at most kCellPerBin of that bin.
    std::vector<double> corner(P.size());
    for (std::size_t v = 0; v < P.size(); ++v) corner[v] = (P[v] - f.centre).norm() * inv_r;
    auto cell_for = [&](const std::array<std::uint32_t, 3>& t) {
        const double lo = std::min(corner[t[0]], std::min(corner[t[1]], corner[t[2]]));
        const double hi = std::max(corner[t[0]], std::max(corner[t[1]], corner[t[2]]));
        const int first = std::max(0, std::min(K - 1, bin_below(edges, lo, K / 2)));
        const int last = std::max(0, std::min(K - 1, bin_below(edges, hi, first)));
        double narrow = edges[first + 1] - edges[first];
        for (int k = first + 1; k <= last; ++k) narrow = std::min(narrow, edges[k + 1] - edges[k]);
        return kCellPerBin * narrow * f.radius;
    };
    auto add = [&](int k, double m, double wt, double rho) {
        if (!(m > 0)) return;
        w[k] += wt * m;
        wr[k] += wt * m * rho;
    };
    int j = 0;  // the bin of the last point: the next one is near it
    double total = 0;
    for (const auto& t : T) {
        const Vec3 &a = P[t[0]], &b = P[t[1]], &c = P[t[2]];
        const double area = triangle_area(a, b, c);
        total += area;
        quadrature(a, b, c, area, cell_for(t), [&](const Vec3& x, double wt) {
            const double rho = (x - f.centre).norm() * inv_r;
            j = bin_below(edges, rho, j);
            // A ramp spans at most a quarter of either bin beside its edge, so
            // only edges j and j + 1 can be partial here: the membership above
            // every edge below j is exactly 1, above every edge past j + 1
            // exactly 0, and bins j - 1, j, j + 1 share the point.
            const double above_j = j >= 0 ? inside(j, rho) : 0.0;
            const double above_next = j + 1 <= K ? inside(j + 1, rho) : 0.0;
            if (j >= 1) add(j - 1, 1.0 - above_j, wt, rho);
            if (j >= 0 && j <= K - 1) add(j, above_j - above_next, wt, rho);
            if (j + 1 <= K - 1) add(j + 1, above_next, wt, rho);
        });
    }
    std::vector<double> mean(K, std::nan(""));
    for (int k = 0; k < K; ++k)
        if (w[k] > 0) mean[k] = wr[k] / w[k];
    if (area_share) {
        area_share->assign(K, 0.0);
        for (int k = 0; k < K && total > 0; ++k) (*area_share)[k] = w[k] / total;
    }
    return mean;
}

std::vector<double> radial_edges(const std::vector<Vec3>& P, const Triangles& T, const RadialFrame& f) {
    // The area's distribution of rho in a fine histogram, then its quantiles.
    constexpr int kCells = 8192;
    double top = 0;
    for (const Vec3& p : P) top = std::max(top, (p - f.centre).norm() / f.radius);
    top *= 1.000001;
    std::vector<double> hist(kCells, 0.0);
    double total = 0;
    for (const auto& t : T) {
        const Vec3 &a = P[t[0]], &b = P[t[1]], &c = P[t[2]];
        quadrature(a, b, c, triangle_area(a, b, c), 0.01 * f.radius, [&](const Vec3& x, double wt) {
            const double rho = (x - f.centre).norm() / f.radius;
            const int i = std::min(kCells - 1, static_cast<int>(rho / top * kCells));
            hist[i] += wt;
            total += wt;
        });
    }
    std::vector<double> edges(kGlobalBins + 1);
    double below = 0;
    int i = 0;
    for (int k = 0; k <= kGlobalBins; ++k) {
        const double q = (kGlobalLowQuantile + (kGlobalHighQuantile - kGlobalLowQuantile) * k / kGlobalBins) * total;
        while (i < kCells - 1 && below + hist[i] < q) below += hist[i++];
        const double within = hist[i] > 0 ? (q - below) / hist[i] : 0.0;
        edges[k] = (i + std::min(1.0, std::max(0.0, within))) * top / kCells;
    }
    return edges;
}

namespace {

// Area-weighted unit normals of the surface at positions P (0 where undefined).
std::vector<Vec3> vertex_normals(const Surface& s, const std::vector<Vec3>& P) {
    std::vector<Vec3> n(P.size());
    for (std::size_t f = 0; f < s.T.size(); ++f) {
        if (!s.unoriented.empty() && s.unoriented[f]) continue;
        const auto& t = s.T[f];
        const Vec3 c = (P[t[1]] - P[t[0]]).cross(P[t[2]] - P[t[0]]);
        for (int k = 0; k < 3; ++k) n[t[k]] += c;
    }
    for (Vec3& v : n) {
        const double l = v.norm();
        v = l > 0 ? v * (1 / l) : Vec3();
    }
    return n;
}

// The displacement of surface vertex position x with unit normal nv.
Vec3 offset_at(const GlobalLayer& g, const Vec3& c, const Vec3& x, const Vec3& nv) {
    const Vec3 d = x - c;
    const double f = radial_factor(g, d.norm() / g.radius);
    return f != 0 ? nv * (f * d.dot(nv)) : Vec3();
}

constexpr int kInverseRounds = 8;     // rounds of the inverse on the estimate's normals
constexpr int kNewtonSteps = 12;      // Newton steps per vertex and round (quadratic: 3-4 reach rounding)
constexpr double kMinDerivative = 0.05;  // a step's derivative at least this (it is 1 + slope: 0.3-1.7 within the fold bound)

// The shift t along unit normal n whose point x = y - t n the layer moves
// to y: the root of r(t) = t - f(rho(x)) (x - c).n, by Newton steps on
// r'(t) = 1 + (the offset's slope along n), each halved until |r| falls,
// from `start` (the last round's). Unique while the slope stays above -1
// (the fold bound keeps it within +-kGlobalMaxSlope).
double normal_preimage(const GlobalLayer& g, const Vec3& c, const Vec3& y, const Vec3& n, double start) {
    const Vec3 dy = y - c;
    const double q = dy.dot(n);
    auto residual = [&](double t, double& slope) {
        const Vec3 d = dy - n * t;
        const double r = d.norm(), rho = r / g.radius, h = q - t;  // h = (x - c).n
        const double f = radial_factor(g, rho);
        slope = f + (r > 0 ? radial_factor_slope(g, rho) * h * h / (r * g.radius) : 0.0);
        return t - f * h;
    };
    double t = start, slope = 0, res = residual(t, slope);
    for (int it = 0; it < kNewtonSteps && res != 0; ++it) {
        double step = res / std::max(kMinDerivative, 1 + slope), next_slope = 0;
        double next = residual(t - step, next_slope);
        for (int half = 0; half < 20 && !(std::fabs(next) < std::fabs(res)); ++half) {
            step *= 0.5;
            next = residual(t - step, next_slope);
        }
        if (!(std::fabs(next) < std::fabs(res))) break;  // at rounding
        t -= step;
        res = next;
        slope = next_slope;
    }
    return t;
}

}  // namespace

void displace(const Surface& s, std::vector<double>& positions, const GlobalLayer& g, bool invert) {
    const Vec3 c(g.centre[0], g.centre[1], g.centre[2]);
    const std::vector<Vec3> Y = surface_positions(s, positions);
    std::vector<Vec3> X = Y;
    if (!invert) {
        const std::vector<Vec3> n = vertex_normals(s, X);
        for (std::size_t v = 0; v < X.size(); ++v) X[v] = Y[v] + offset_at(g, c, Y[v], n[v]);
    } else {
        // Each vertex moved along its own normal: given the estimate's
        // normals, a 1-D root per vertex (Newton, exact where the map is
        // injective, which a fixed point is not where the slope passes 1);
        // the normals then come from the new estimate, converging to the
        // original's as it does.
        std::vector<double> shift(X.size(), 0.0);
        for (int r = 0; r < kInverseRounds; ++r) {
            const std::vector<Vec3> n = vertex_normals(s, X);
            double moved = 0;
            for (std::size_t v = 0; v < X.size(); ++v) {
                shift[v] = normal_preimage(g, c, Y[v], n[v], shift[v]);
                const Vec3 x = Y[v] - n[v] * shift[v];
                moved = std::max(moved, (x - X[v]).norm());
                X[v] = x;
            }
            if (!(moved > 1e-17 * g.radius)) break;  // at rounding: the normals no longer change
        }
    }
    for (std::size_t i = 0; i < s.welded_of_input.size(); ++i) {
        const Vec3& q = X[s.welded_of_input[i]];
        positions[3 * i] = q.x;
        positions[3 * i + 1] = q.y;
        positions[3 * i + 2] = q.z;
    }
}

double largest_fold_slope(const Surface& s, const std::vector<double>& positions, const GlobalLayer& g) {
    const Vec3 c(g.centre[0], g.centre[1], g.centre[2]);
    const std::vector<Vec3> X = surface_positions(s, positions);
    const std::vector<Vec3> n = vertex_normals(s, X);
    double largest = 0;
    for (std::size_t v = 0; v < X.size(); ++v) {
        const Vec3 d = X[v] - c;
        const double r = d.norm(), rho = r / g.radius, h = d.dot(n[v]);
        if (!(r > 0)) continue;
        const double slope = radial_factor(g, rho) + radial_factor_slope(g, rho) * h * h / (r * g.radius);
        largest = std::max(largest, std::fabs(slope));
    }
    return largest;
}

namespace {

// Half the L1 distance between the area shares of runs of kShiftRun bins
// (and of the area outside the bins) and the equal shares their quantile
// edges gave the original. The mark and resampling leave it near 0, noise
// moves area only between neighbouring bins (mostly within a run), and a
// crop (which moves the centroid and cuts the distribution) moves it far.
double area_shift(const std::vector<double>& share) {
    constexpr std::size_t kShiftRun = 8;
    if (share.empty() || share.size() % kShiftRun != 0) return 1;
    const double nominal = (kGlobalHighQuantile - kGlobalLowQuantile) / static_cast<double>(share.size());
    double sum = 0, inside = 0;
    for (std::size_t k = 0; k < share.size(); k += kShiftRun) {
        double run = 0;
        for (std::size_t i = k; i < k + kShiftRun; ++i) run += share[i];
        sum += std::fabs(run - nominal * kShiftRun);
        inside += run;
    }
    sum += std::fabs((1 - inside) - (1 - (kGlobalHighQuantile - kGlobalLowQuantile)));
    return 0.5 * sum;
}

}  // namespace

GlobalReading read_global(const Surface& s, const Record& rec) {
    const GlobalLayer& g = rec.global;
    GlobalReading out;
    const RadialFrame f = radial_frame(s.P, s.T);
    const int C = static_cast<int>(g.carriers());
    out.bits.assign(C, '?');
    out.confidence.assign(C, 0.0);
    if (!(f.radius > 0) || !g.present()) return out;
    std::vector<double> share;
    const std::vector<double> d = pair_differences(bin_means(s.P, s.T, f, g.edges, &share), g.stats);
    out.area_shift = area_shift(share);
    const std::string code = rec.codeword();
    for (int j = 0; j < C; ++j) {
        if (!(d[j] != 0) || !std::isfinite(d[j])) continue;  // no area in a bin, or exactly the original's
        const int bit = (d[j] > 0 ? 1 : 0) ^ (g.mask[j] - '0');
        out.bits[j] = static_cast<char>('0' + bit);
        out.confidence[j] = std::min(0.5, std::fabs(d[j]) / (2 * g.target));
        ++out.read;
        if (out.bits[j] == code[g.code_bit[j]]) ++out.correct;
    }
    out.p_value = binomial_tail_half(out.read, out.correct);
    std::vector<double> size;
    for (double x : d) size.push_back(std::isfinite(x) ? std::fabs(x) : std::numeric_limits<double>::infinity());
    std::sort(size.begin(), size.end());
    const double median = size.empty() ? 0.0 : 0.5 * (size[(size.size() - 1) / 2] + size[size.size() / 2]);
    out.intact = median >= tuning::kGlobalIntactLow * g.target && median <= tuning::kGlobalIntactHigh * g.target &&
                 out.area_shift <= tuning::kGlobalIntactShift;
    return out;
}

void combine_decision(Report& rep, const GlobalReading& g) {
    rep.global_layer = true;
    rep.global_p_value = g.p_value;
    rep.global_carrier_bits = g.bits;
    rep.global_carriers_read = static_cast<std::size_t>(g.read);
    rep.global_carriers_correct = static_cast<std::size_t>(g.correct);
    rep.global_intact = g.intact;
    rep.global_area_shift = g.area_shift;
    if (g.intact) rep.p_value = std::min(1.0, 2 * std::min(rep.local_p_value, g.p_value));
}

namespace {

// Carrier j's pair differences on the positions displaced by g.
std::vector<double> read_pairs(const Surface& marked, const std::vector<double>& positions, const GlobalLayer& g,
                               std::vector<double>& out) {
    out = positions;
    displace(marked, out, g, false);
    Surface probe = marked;
    probe.P = surface_positions(marked, out);
    const RadialFrame f = radial_frame(probe.P, probe.T);
    return pair_differences(bin_means(probe.P, probe.T, f, g.edges), g.stats);
}

void set_amplitudes(const std::vector<int>& sign, const std::vector<double>& alpha, GlobalLayer& g) {
    for (std::size_t j = 0; j < sign.size(); ++j) {
        g.amplitude[2 * j] = sign[j] * alpha[j];
        g.amplitude[2 * j + 1] = -sign[j] * alpha[j];
    }
}

// The carriers' response to their amplitudes, linearised: J[i][j] is how
// far carrier i's pair difference moves per unit amplitude of carrier j,
// for |i - j| <= kBand (farther carriers share no triangle unless the
// triangles are many bins wide). Measured by 2 kBand + 1 probes, each
// moving every (2 kBand + 1)-th carrier by `step`.
constexpr int kBand = 3;
using Matrix = std::vector<std::vector<double>>;

Matrix carrier_response(const Surface& marked, const std::vector<double>& positions, const std::vector<double>& base,
                        const std::vector<int>& sign, double step, GlobalLayer& g) {
    const int C = static_cast<int>(sign.size());
    Matrix J(C, std::vector<double>(C, 0.0));
    std::vector<double> out;
    const int spacing = std::min(C, 2 * kBand + 1);
    for (int phase = 0; phase < spacing; ++phase) {
        std::vector<double> alpha(C, 0.0);
        for (int j = phase; j < C; j += spacing) alpha[j] = step;
        set_amplitudes(sign, alpha, g);
        const std::vector<double> d = read_pairs(marked, positions, g, out);
        for (int j = phase; j < C; j += spacing)
            for (int i = std::max(0, j - kBand); i <= std::min(C - 1, j + kBand); ++i)
                J[i][j] = sign[i] * (d[i] - base[i]) / step;
    }
    return J;
}

// Solves J x = rhs by Gaussian elimination with partial pivoting (C is
// small); a singular column gives 0.
std::vector<double> solve_dense(Matrix J, std::vector<double> rhs) {
    const int C = static_cast<int>(rhs.size());
    for (int c = 0; c < C; ++c) {
        int p = c;
        for (int r = c + 1; r < C; ++r)
            if (std::fabs(J[r][c]) > std::fabs(J[p][c])) p = r;
        std::swap(J[c], J[p]);
        std::swap(rhs[c], rhs[p]);
        if (!(std::fabs(J[c][c]) > 1e-12)) continue;
        for (int r = c + 1; r < C; ++r) {
            const double m = J[r][c] / J[c][c];
            if (m == 0) continue;
            for (int k = c; k < C; ++k) J[r][k] -= m * J[c][k];
            rhs[r] -= m * rhs[c];
        }
    }
    std::vector<double> x(C, 0.0);
    for (int r = C - 1; r >= 0; --r) {
        double v = rhs[r];
        for (int k = r + 1; k < C; ++k) v -= J[r][k] * x[k];
        x[r] = std::fabs(J[r][r]) > 1e-12 ? v / J[r][r] : 0.0;
    }
    return x;
}

// How well the worst carrier reads, in units of the target: 1 on target,
// falling off both below and above it (NaN readings count as -10).
double worst_reading(const std::vector<double>& d, const std::vector<int>& sign, double target) {
    double worst = 10;
    for (std::size_t j = 0; j < sign.size(); ++j) {
        const double x = sign[j] * d[j] / target;
        worst = std::min(worst, std::isfinite(x) ? (x > 1 ? 2 - x : x) : -10.0);
    }
    return worst;
}

// Per carrier, the largest amplitude that keeps the offset's slope along a
// vertex normal within kGlobalMaxSlope on both of its bins: there |slope| <=
// a (1 + max|bump'| rho / w) (f plus f' (x - c).n^2 / (|x - c| R)), rho at
// most the bin's outer edge, w its width. Within it the map is injective and
// recovery's Newton inverse exact.
std::vector<double> fold_caps(const GlobalLayer& g) {
    const int C = static_cast<int>(g.edges.size() - 1) / 2;
    const double steepest = 1.5 / kRamp;  // smoothstep's largest slope over a ramp of kRamp
    std::vector<double> cap(C);
    for (int j = 0; j < C; ++j) {
        double c = std::numeric_limits<double>::infinity();
        for (int k = 2 * j; k <= 2 * j + 1; ++k) {
            const double w = g.edges[k + 1] - g.edges[k];
            c = std::min(c, tuning::kGlobalMaxSlope / (1 + steepest * g.edges[k + 1] / w));
        }
        cap[j] = c;
    }
    return cap;
}

// The amplitudes within the fold bound (each carrier's pair shares one).
void clamp_to_caps(std::vector<double>& alpha, const std::vector<double>& cap) {
    for (std::size_t j = 0; j < alpha.size(); ++j) alpha[j] = std::max(-cap[j], std::min(cap[j], alpha[j]));
}

// The median over the carriers of the pair difference each reaches at its
// cap (the linearised response's diagonal): the target the fold bound allows.
double fold_reach(const Matrix& J, const std::vector<double>& cap) {
    std::vector<double> reach(cap.size());
    for (std::size_t j = 0; j < cap.size(); ++j) reach[j] = std::fabs(J[j][j]) * cap[j];
    std::sort(reach.begin(), reach.end());
    const std::size_t n = reach.size();
    return n ? 0.5 * (reach[(n - 1) / 2] + reach[n / 2]) : 0.0;
}

// One closed loop at pair target `target`: the amplitudes solved from the
// linearised response, then corrected by what the detector's own statistic
// reads (Newton steps on the measured response, halved when a step reads
// worse) until every pair difference is within [0.8, 1.2] x target. Returns
// the best displaced positions found; g.amplitude receives their amplitudes.
std::vector<double> embed_at(const Surface& marked, const std::vector<double>& positions, const std::vector<double>& base,
                             const Matrix& J, const std::vector<int>& sign, double target, GlobalLayer& g, bool debug) {
    const int C = static_cast<int>(sign.size());
    std::vector<double> want(C);
    for (int j = 0; j < C; ++j) want[j] = target - sign[j] * base[j];
    const std::vector<double> cap = fold_caps(g);
    std::vector<double> alpha = solve_dense(J, want), best_alpha, best_out, out, step(C, 0.0);
    clamp_to_caps(alpha, cap);
    best_alpha = alpha;
    double best = -1e300, damping = 1;
    for (int it = 0; it < kLoopIterations; ++it) {
        set_amplitudes(sign, alpha, g);
        const std::vector<double> d = read_pairs(marked, positions, g, out);
        const double worst = worst_reading(d, sign, target);
        if (debug) log_message("global: target %.3g, iteration %d, worst carrier at %.3f of it\n", target, it, worst);
        if (worst > best) {
            best = worst;
            best_alpha = alpha;
            best_out = out;
        } else {
            damping *= 0.5;  // back from the best, a shorter step
            alpha = best_alpha;
            for (int j = 0; j < C; ++j) alpha[j] += damping * step[j];
            clamp_to_caps(alpha, cap);
            continue;
        }
        if (worst >= 0.8 - 1e-12) break;
        std::vector<double> miss(C);
        for (int j = 0; j < C; ++j) miss[j] = target - sign[j] * d[j];
        step = solve_dense(J, miss);
        for (int j = 0; j < C; ++j) alpha[j] += damping * step[j];
        clamp_to_caps(alpha, cap);
    }
    set_amplitudes(sign, best_alpha, g);
    return best_out;
}

// The bounding-box diagonal of a position array (psnr()'s length).
double bbox_diagonal(const std::vector<double>& x) {
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (std::size_t i = 0; i < x.size(); ++i) {
        lo[i % 3] = std::min(lo[i % 3], x[i]);
        hi[i % 3] = std::max(hi[i % 3], x[i]);
    }
    return std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) + (hi[2] - lo[2]) * (hi[2] - lo[2]));
}

// Squared distance of two position arrays.
double squared_distance(const std::vector<double>& a, const std::vector<double>& b) {
    double s = 0;
    for (std::size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
    return s;
}

}  // namespace

double squared_error_share(const MeshView& original, const std::vector<double>& positions) {
    const std::vector<double> orig(original.positions, original.positions + 3 * original.vertex_count);
    const double diag = bbox_diagonal(orig);
    return squared_distance(orig, positions) / (static_cast<double>(original.vertex_count) * diag * diag);
}

bool measure_global_layer(const Surface& os, GlobalLayer& g) {
    const RadialFrame f0 = radial_frame(os.P, os.T);
    if (!(f0.radius > 0)) return false;
    g.edges = radial_edges(os.P, os.T, f0);
    for (int k = 0; k < kGlobalBins; ++k)
        if (!(g.edges[k + 1] > g.edges[k])) return false;  // a degenerate distribution (too few triangles)
    g.stats = bin_means(os.P, os.T, f0, g.edges);
    for (double m : g.stats)
        if (!std::isfinite(m)) return false;
    g.centre[0] = f0.centre.x;
    g.centre[1] = f0.centre.y;
    g.centre[2] = f0.centre.z;
    g.radius = f0.radius;
    return true;
}

bool add_global_layer(const MeshView& original, const Surface& os, double share, std::uint64_t key,
                      std::vector<double>& positions, Record& rec, bool debug) {
    GlobalLayer g = rec.global;
    if (!g.present()) return false;
    const int C = kGlobalBins / 2;
    // The global carriers carry payload bits (the parity checks depend on how
    // many patches the local layer finds room for, decided after it).
    key_carriers(key, C, static_cast<int>(rec.bits.size()), g);
    std::vector<int> sign(C);
    for (int j = 0; j < C; ++j) sign[j] = ((rec.bits[g.code_bit[j]] - '0') ^ (g.mask[j] - '0')) ? 1 : -1;

    Surface marked = os;
    marked.P = surface_positions(os, positions);
    g.amplitude.assign(kGlobalBins, 0.0);
    std::vector<double> unused;
    const std::vector<double> base = read_pairs(marked, positions, g, unused);  // what the mesh reads before the layer
    const Matrix J = carrier_response(marked, positions, base, sign, kProbeTarget, g);

    // The budget: the squared error the share allows, against the
    // original's bounding-box diagonal (psnr()'s definition).
    const std::vector<double> orig(original.positions, original.positions + 3 * original.vertex_count);
    const double n = static_cast<double>(original.vertex_count);
    const double diag = bbox_diagonal(orig);
    const double local_se = squared_distance(orig, positions);
    const double budget = n * diag * diag * share;
    auto db = [&](double se) { return -10 * std::log10(se / budget * share); };  // for the debug lines only
    // The layer's displacement is linear in the amplitudes, and the
    // linearised amplitudes in the target: at the probe's target, the
    // target that fills the budget solves |L + t G|^2 = budget.
    std::vector<double> want(C), probe = positions;
    for (int j = 0; j < C; ++j) want[j] = kProbeTarget - sign[j] * base[j];
    set_amplitudes(sign, solve_dense(J, want), g);
    displace(marked, probe, g, false);
    double gg = 0, lg = 0;
    for (std::size_t i = 0; i < probe.size(); ++i) {
        const double gi = probe[i] - positions[i], li = positions[i] - orig[i];
        gg += gi * gi;
        lg += li * gi;
    }
    if (!(gg > 0) || !(budget > local_se)) return false;
    const double t = (-lg + std::sqrt(lg * lg + gg * (budget - local_se))) / gg;
    double target = std::min(kMaxTarget, t * kProbeTarget);
    if (debug) log_message("global: the budget of %.2f dB allows a target of %.3g\n", db(budget), target);
    const double foldable = fold_reach(J, fold_caps(g));
    if (debug) log_message("global: the fold bound allows a target of %.3g\n", foldable);
    target = std::min(target, foldable);
    // Up to three rounds towards the share; where none reaches it (the
    // closed loop's PSNR is not monotonic in the target), the round that
    // came nearest is kept: the caller checks the total against its floor.
    std::vector<double> best;
    GlobalLayer best_g;
    double best_se = std::numeric_limits<double>::infinity();
    for (int round = 0; round < 3; ++round) {
        if (target < tuning::kGlobalMinTarget) break;  // under the noise floor: not worth its distortion
        g.target = target;
        std::vector<double> out = embed_at(marked, positions, base, J, sign, target, g, debug);
        const double se = squared_distance(orig, out);
        if (debug) log_message("global: target %.4g gives %.2f dB in total (before it %.2f)\n", target, db(se), db(local_se));
        if (!(se > 0)) return false;
        if (se < best_se) {
            best_se = se;
            best = std::move(out);
            best_g = g;
        }
        if (se <= budget * kShareSlack) break;
        target *= 0.99 * std::sqrt(budget / se);  // the displacement is about linear in the target
    }
    if (best.empty()) return false;
    positions = std::move(best);
    rec.global = std::move(best_g);
    return true;
}

GlobalLayer correction_stage(const GlobalLayer& g) {
    GlobalLayer c = g;
    c.amplitude = g.correction.empty() ? std::vector<double>(g.amplitude.size(), 0.0) : g.correction;
    c.correction.clear();
    return c;
}

bool correct_global_layer(const Surface& os, std::vector<double>& positions, GlobalLayer& g, const std::string& bits,
                          bool debug) {
    const int C = static_cast<int>(g.carriers());
    std::vector<int> sign(C);
    for (int j = 0; j < C; ++j) sign[j] = ((bits[g.code_bit[j]] - '0') ^ (g.mask[j] - '0')) ? 1 : -1;
    Surface marked = os;
    marked.P = surface_positions(os, positions);
    GlobalLayer c = g;
    c.amplitude.assign(g.amplitude.size(), 0.0);
    c.correction.clear();
    std::vector<double> unused;
    const std::vector<double> base = read_pairs(marked, positions, c, unused);
    const Matrix J = carrier_response(marked, positions, base, sign, kProbeTarget, c);
    std::vector<double> out = embed_at(marked, positions, base, J, sign, g.target, c, debug);  // c: the best amplitudes
    if (out.empty()) return false;
    Surface probe = marked;
    probe.P = surface_positions(marked, out);
    const RadialFrame f = radial_frame(probe.P, probe.T);
    if (!(worst_reading(pair_differences(bin_means(probe.P, probe.T, f, g.edges), g.stats), sign, g.target) > 0)) return false;
    g.correction = c.amplitude;
    positions = std::move(out);
    return true;
}

}  // namespace detail
}  // namespace meshmark
