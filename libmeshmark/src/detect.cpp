// Stage 6: extraction (paper eq. 6) with salient-value alignment (eq. 7,
// generalised) and the detection decision. docs/method.md §5-§6.
#include <algorithm>
#include <cmath>

#include "internal.hpp"

namespace meshmark {
namespace detail {

double reference_length_for(const Metrics& m, const Record& rec) {
    return rec.diag_over_sqrt_area * std::sqrt(m.area);
}

namespace {

// Alignment: the offset o (log scale) that best explains the log ratios l_i as
// o + bit * D, D = log(1 + h). The paper aligns by the mean difference when
// every suspect value fell (smoothing); we fit o over all candidates, which
// also covers attacks that raise curvature (noise). Ties and near-ties go to
// the smaller |o| and to a ones-fraction near the record's (balanced) pattern.
double fit_offset(const std::vector<double>& l, double D, double ones_fraction) {
    if (l.empty()) return 0.0;
    std::vector<double> cand = {0.0};
    for (double x : l) { cand.push_back(x); cand.push_back(x - D); }
    double best_o = 0, best_cost = 1e300;
    for (double o0 : cand) {
        double o = o0;
        for (int it = 0; it < 3; ++it) {
            double sum = 0;
            for (double x : l) sum += x - o >= 0.5 * D ? x - D : x;
            o = sum / static_cast<double>(l.size());
        }
        double cost = 0;
        int ones = 0;
        for (double x : l) {
            double r = x - o;
            bool one = r >= 0.5 * D;
            ones += one;
            double res = one ? r - D : r;
            cost += std::min(res * res, 0.25 * D * D) / (D * D);
        }
        double f = static_cast<double>(ones) / static_cast<double>(l.size());
        cost += 0.05 * (o / D) * (o / D) + 0.5 * static_cast<double>(l.size()) * (f - ones_fraction) * (f - ones_fraction);
        if (cost < best_cost - 1e-12 || (std::fabs(cost - best_cost) <= 1e-12 && std::fabs(o) < std::fabs(best_o))) {
            best_cost = cost;
            best_o = o;
        }
    }
    return best_o;
}

}  // namespace

Report detect_analyzed(const Analyzed& a, const Record& rec, Match* match_out) {
    const int m = static_cast<int>(rec.patches.size());
    Match match = match_patches(rec, a.patches, a.G);
    const double D = std::log1p(rec.params.h);
    std::vector<double> l;
    int ones = 0;
    for (int i = 0; i < m; ++i) {
        ones += rec.patches[i].embedded;
        int j = match.found[i];
        if (j >= 0) l.push_back(std::log(a.patches.patches[j].salient / rec.patches[i].salient));
    }
    double o = fit_offset(l, D, static_cast<double>(ones) / m);
    Report rep;
    rep.patches = a.patches.patches.size();
    rep.offset = o;
    rep.expected_bits = rec.bits;
    rep.bits.assign(m, '?');
    int correct = 0, read = 0, wrong = 0;
    for (int i = 0; i < m; ++i) {
        PatchReport pr;
        pr.record_index = i;
        pr.found_patch = match.found[i];
        pr.salient_record = rec.patches[i].salient;
        pr.match_cost = match.cost[i];
        pr.expected = rec.bits[i];
        if (pr.found_patch >= 0) {
            ++rep.matched;
            pr.salient_found = a.patches.patches[pr.found_patch].salient;
            double x = std::log(pr.salient_found / pr.salient_record) - o;
            pr.relative_change = std::expm1(x);
            int e = -1;
            if (x >= 0.5 * D && x < 1.5 * D) e = 1;
            else if (x > -0.5 * D && x < 0.5 * D) e = 0;
            if (e >= 0) {
                int bit = e ^ (rec.mask[i] - '0');
                pr.bit = static_cast<char>('0' + bit);
                ++read;
                if (pr.bit == pr.expected) ++correct;
                else ++wrong;
            }
        }
        rep.bits[i] = pr.bit;
        rep.per_patch.push_back(pr);
    }
    rep.ber = static_cast<double>(m - correct) / m;
    rep.ber_read = read > 0 ? static_cast<double>(wrong) / read : 1.0;
    rep.p_value = binomial_tail_half(m, correct);
    rep.detected = rep.p_value <= rec.params.alpha_detect;
    if (match_out) *match_out = match;
    return rep;
}

}  // namespace detail

Report detect(const MeshView& mesh, const Record& rec) {
    detail::Analyzed a;
    a.surface = detail::build_surface(mesh);
    a.metrics = detail::compute_metrics(a.surface);
    if (!(a.metrics.area > 0)) throw Error(Status::invalid_mesh, "mesh has zero surface area");
    detail::analyze_surface(a, rec.params, detail::reference_length_for(a.metrics, rec));
    return detail::detect_analyzed(a, rec);
}

}  // namespace meshmark
