// Stage 4: embedding (paper eq. 2-5) with a closed loop (docs/method.md §4).
//
// The paper multiplies the differential coordinates of a 1-patch by (1 + h)
// and expects its salient value to rise by h. Measured, it rises by about a
// tenth of that. Here the gain g_k of each 1-patch is a free variable: the
// deformation is linear in the gains, so one factorisation gives a response
// field per patch and the loop only recombines them. The loop measures the
// salient values with the detector's own curvature, moves each gain by a
// secant step toward the target rise h, and finally runs the whole detector
// (patch extraction, matching, alignment) on the result; the mark is written
// only if every bit reads back with margin.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <cstdio>
#include <cstdlib>

#include "deform.hpp"
#include "internal.hpp"

namespace meshmark {

void validate_params(const Params& p);

namespace detail {
namespace {

[[noreturn]] void capacity_error(const std::string& what) { throw Error(Status::capacity, what); }

std::string make_bits(std::uint64_t seed, int n) {
    std::uint64_t st = seed ^ 0x6d6573686d61726bull;  // "meshmark"
    std::string b(n, '0');
    for (int i = 0; i < n; ++i) b[i] = (splitmix64(st) >> 63) ? '1' : '0';
    return b;
}

// A balanced pattern (half ones) chosen by the seed, independent of the payload.
std::string balanced_pattern(std::uint64_t seed, int n) {
    std::uint64_t st = seed ^ 0x62616c616e636564ull;  // "balanced"
    std::vector<int> idx(n);
    std::iota(idx.begin(), idx.end(), 0);
    for (int i = n - 1; i > 0; --i) {
        int j = static_cast<int>(splitmix64(st) % static_cast<std::uint64_t>(i + 1));
        std::swap(idx[i], idx[j]);
    }
    int ones = n / 2 + ((n % 2) && (splitmix64(st) & 1) ? 1 : 0);
    std::string e(n, '0');
    for (int i = 0; i < ones; ++i) e[idx[i]] = '1';
    return e;
}

}  // namespace
}  // namespace detail

EmbedResult embed(const MeshView& mesh, const EmbedOptions& opt) {
    using namespace detail;
    const Params& p = opt.params;
    validate_params(p);
    std::string bits = opt.bits;
    int m = bits.empty() ? opt.nbits : static_cast<int>(bits.size());
    for (char c : bits)
        if (c != '0' && c != '1') throw Error(Status::invalid_argument, "bits must be a string of '0' and '1'");
    if (m < 3 || m > 256) throw Error(Status::invalid_argument, "the payload must have 3 to 256 bits");
    std::uint64_t seed = opt.seed;
    if (seed == 0) {
        seed = static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()) ^
               static_cast<std::uint64_t>(std::chrono::system_clock::now().time_since_epoch().count());
        if (seed == 0) seed = 1;
    }
    if (bits.empty()) bits = make_bits(seed, m);

    Analyzed a;
    a.surface = build_surface(mesh);
    analyze_surface(a, p, 0);
    const Surface& s = a.surface;
    const int k = static_cast<int>(a.patches.patches.size());
    if (k < m)
        capacity_error("the mesh carries " + std::to_string(k) + " bits at these parameters (" + std::to_string(k) +
                       " significant patches), " + std::to_string(m) + " requested");

    // The m largest patches carry the bits, in geodesic order from the pivot.
    std::vector<int> chosen(k);
    std::iota(chosen.begin(), chosen.end(), 0);
    std::sort(chosen.begin(), chosen.end(), [&](int x, int y) {
        double ax = a.patches.patches[x].area, ay = a.patches.patches[y].area;
        return ax != ay ? ax > ay : x < y;
    });
    chosen.resize(m);
    std::sort(chosen.begin(), chosen.end());
    PatchSet sub;
    for (int c : chosen) sub.patches.push_back(a.patches.patches[c]);
    std::vector<std::vector<double>> Gs(m, std::vector<double>(m));
    for (int x = 0; x < m; ++x)
        for (int y = 0; y < m; ++y) Gs[x][y] = a.G[chosen[x]][chosen[y]];
    std::vector<int> order = geodesic_order(sub, Gs);
    std::vector<int> patch_id(m);  // embedding position -> index into a.patches
    std::vector<Patch> ordered;
    std::vector<std::vector<double>> Go(m, std::vector<double>(m));
    for (int i = 0; i < m; ++i) { patch_id[i] = chosen[order[i]]; ordered.push_back(sub.patches[order[i]]); }
    for (int x = 0; x < m; ++x)
        for (int y = 0; y < m; ++y) Go[x][y] = a.G[patch_id[x]][patch_id[y]];
    Anchors anc = choose_anchors(ordered, Go);

    Record rec;
    rec.params = p;
    rec.bits = bits;
    rec.seed = seed;
    std::string E = balanced_pattern(seed, m);
    rec.mask.resize(m);
    for (int i = 0; i < m; ++i) rec.mask[i] = static_cast<char>('0' + ((bits[i] - '0') ^ (E[i] - '0')));
    for (int c = 0; c < 3; ++c) rec.anchors[c] = anc.a[c];
    const double sqrtA = std::sqrt(a.metrics.area);
    rec.diag_over_sqrt_area = a.metrics.bbox_diag / sqrtA;
    rec.anchor_length = anc.length / sqrtA;
    rec.vertex_count = s.input_vertex_count;
    rec.face_count = s.input_face_count;
    rec.patches.resize(m);
    for (int i = 0; i < m; ++i) {
        RecordPatch& rp = rec.patches[i];
        rp.salient = ordered[i].salient;
        rp.area = ordered[i].area;
        for (int c = 0; c < 3; ++c) rp.dist[c] = Go[i][anc.a[c]] / anc.length;
        rp.embedded = E[i] - '0';
    }

    // Deformation system over the 1-patches.
    std::vector<int> gained;  // embedding positions of 1-patches
    std::vector<int> gain_patch(s.n(), -1);
    for (int i = 0; i < m; ++i)
        if (E[i] == '1') {
            for (std::uint32_t v : ordered[i].vertices) gain_patch[v] = static_cast<int>(gained.size());
            gained.push_back(i);
        }
    const int ng = static_cast<int>(gained.size());
    LaplaceSystem sys(s, a.metrics, gain_patch, ng, p, 3);
    std::vector<std::vector<Vec3>> U(ng);
    // The differential coordinates that are magnified are those of the surface
    // filtered at the detector's scale: the detector only sees that scale, and
    // magnifying the fine detail (the paper's delta) costs PSNR for little rise.
    const double sig_abs = p.sigma * a.ref_length;
    std::vector<Vec3> Ps = diffuse(s, a.metrics, sig_abs * sig_abs / 4.0, s.P);
    for (int g = 0; g < ng; ++g) U[g] = sys.response(g, Ps);

    if (std::getenv("MESHMARK_DEBUG_RESP")) {
        std::vector<std::vector<Vec3>> U0(ng);
        for (int g = 0; g < ng; ++g) U0[g] = sys.response(g, s.P);
        for (int variant = 0; variant < 2; ++variant)
            for (int g = 0; g < ng; ++g)
                for (double gg : {0.05, 0.2, 1.0}) {
                    std::vector<Vec3> P = s.P;
                    const auto& UU = variant ? U[g] : U0[g];
                    double se = 0;
                    for (std::size_t v = 0; v < P.size(); ++v) { P[v] += UU[v] * gg; se += UU[v].dot(UU[v]) * gg * gg; }
                    Surface t = s; t.P = P;
                    Metrics mm = compute_metrics(t);
                    std::vector<double> kap = curvature(t, mm, p.sigma * a.ref_length, a.ref_length);
                    double r = std::log(salient_value(ordered[gained[g]].vertices, mm, kap) / rec.patches[gained[g]].salient);
                    double ps = 20 * std::log10(a.metrics.bbox_diag / std::sqrt(se / P.size()));
                    std::fprintf(stderr, "%s patch %d (n=%zu) gain %.2f logratio %.5f psnr %.1f\n", variant ? "smooth" : "plain ",
                                 gained[g], ordered[gained[g]].vertices.size(), gg, r, ps);
                }
    }
    const double D = std::log1p(p.h);
    std::vector<double> gains(ng, 1.0);
    Analyzed marked;
    marked.surface = s;
    auto positions_for = [&](const std::vector<double>& gv) {
        std::vector<Vec3> P = s.P;
        for (int g = 0; g < ng; ++g)
            if (gv[g] != 0)
                for (std::size_t v = 0; v < P.size(); ++v) P[v] += U[g][v] * gv[g];
        return P;
    };
    const bool debug = std::getenv("MESHMARK_DEBUG") != nullptr;
    // Phase 1: gains from the salient values on the original patch sets.
    std::vector<double> last_ratio(ng, 0), last_gain(ng, 0);
    int iterations = 0;
    for (int it = 0; it < p.max_iterations; ++it) {
        ++iterations;
        marked.surface.P = positions_for(gains);
        Metrics mm = compute_metrics(marked.surface);
        double ref = rec.diag_over_sqrt_area * std::sqrt(mm.area);
        std::vector<double> kap = curvature(marked.surface, mm, p.sigma * ref, ref);
        bool ok = true;
        for (int g = 0; g < ng; ++g) {
            const int i = gained[g];
            double r = std::log(salient_value(ordered[i].vertices, mm, kap) / rec.patches[i].salient);
            if (std::fabs(r - D) > 0.05 * D) ok = false;
            if (debug) std::fprintf(stderr, "it %d patch %d gain %.4f logratio %.5f\n", it, i, gains[g], r);
            // secant step on (gain, log ratio), through the origin the first time
            double ng_;
            if (it == 0 || std::fabs(r - last_ratio[g]) < 1e-12) ng_ = r > 1e-9 ? gains[g] * D / r : gains[g] * 4;
            else ng_ = gains[g] + (D - r) * (gains[g] - last_gain[g]) / (r - last_ratio[g]);
            last_ratio[g] = r;
            last_gain[g] = gains[g];
            gains[g] = std::min(std::max(ng_, 0.25 * gains[g]), 4.0 * gains[g] + 1e-3);
            gains[g] = std::min(gains[g], 200.0);
        }
        if (ok) { gains = last_gain; break; }
    }
    // Phase 2: the detector's verdict on the whole result.
    Report rep;
    std::vector<Vec3> P;
    bool readback = false;
    std::string why;
    for (int it = 0; it < 4; ++it) {
        P = positions_for(gains);
        marked.surface.P = P;
        marked.metrics = compute_metrics(marked.surface);
        analyze_surface(marked, p, reference_length_for(marked.metrics, rec));
        rep = detect_analyzed(marked, rec);
        if (debug) std::fprintf(stderr, "phase2 %d: %s\n", it, rep.to_json().c_str());
        readback = true;
        why.clear();
        for (int i = 0; i < m; ++i) {
            const PatchReport& pr = rep.per_patch[i];
            if (pr.found_patch < 0) { readback = false; why = "patch " + std::to_string(i) + " is not found again"; break; }
            double x = std::log1p(pr.relative_change);
            double target = E[i] == '1' ? D : 0.0;
            if (pr.bit != bits[i] || std::fabs(x - target) > 0.3 * D) {
                readback = false;
                why = "patch " + std::to_string(i) + " reads a relative change of " + std::to_string(pr.relative_change) +
                      " (target " + std::to_string(std::expm1(target)) + ")";
            }
        }
        if (readback) break;
        // Correct the 1-patches with the detector's own measurement.
        for (int g = 0; g < ng; ++g) {
            const PatchReport& pr = rep.per_patch[gained[g]];
            if (pr.found_patch < 0) continue;
            double x = std::log(pr.salient_found / pr.salient_record);
            if (x > 1e-9) gains[g] = std::min(gains[g] * D / x, 200.0);
            else gains[g] = std::min(gains[g] * 2, 200.0);
        }
        ++iterations;
    }
    if (!readback) capacity_error("the mark does not read back on this mesh: " + why);

    EmbedResult res;
    res.positions.resize(s.input_vertex_count * 3);
    for (std::size_t v = 0; v < s.input_vertex_count; ++v) {
        const Vec3& q = P[s.welded_of_input[v]];
        res.positions[3 * v] = q.x;
        res.positions[3 * v + 1] = q.y;
        res.positions[3 * v + 2] = q.z;
    }
    res.psnr = psnr(mesh, res.positions.data());
    if (res.psnr < p.min_psnr)
        capacity_error("marking this mesh needs a distortion of PSNR " + std::to_string(res.psnr) +
                       " dB, below the limit of " + std::to_string(p.min_psnr) + " dB");
    for (int i = 0; i < m; ++i) rec.patches[i].salient_marked = rep.per_patch[i].salient_found;
    for (int g = 0; g < ng; ++g) rec.patches[gained[g]].gain = gains[g];
    rec.psnr = res.psnr;
    res.record = rec;
    res.iterations = iterations;
    return res;
}

}  // namespace meshmark
