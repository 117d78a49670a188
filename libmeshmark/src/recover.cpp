// Stage 7: semi-reversal (paper eq. 8), made exact for a known system.
//
// The embedding solved K d = L^T G L V for the displacement d (deform.cpp).
// Given the marked positions Y and the gains in the record, the original
// satisfies (K + L^T G L) X = K Y (restricted to the region), one sparse solve.
// The operators (cotangent weights, patch sets) must be those of the original,
// which recovery does not have: it starts from the marked mesh's and repeats
// with the operators of its own estimate, which converge to the original's.
#include <cmath>
#include <memory>
#include <cstdio>
#include <cstdlib>

#include "deform.hpp"
#include "internal.hpp"

namespace meshmark {

RecoverResult recover(const MeshView& mesh, const Record& rec) {
    using namespace detail;
    Analyzed a;
    a.surface = build_surface(mesh);
    a.metrics = compute_metrics(a.surface);
    if (!(a.metrics.area > 0)) throw Error(Status::invalid_mesh, "mesh has zero surface area");
    analyze_surface(a, rec.params, reference_length_for(a.metrics, rec));
    Match match;
    RecoverResult res;
    res.report = detect_analyzed(a, rec, &match);
    // Recovery needs the mark located; a short payload can read perfectly and
    // still not reach the detection threshold, so a perfect read also counts.
    if (!res.report.detected && res.report.ber > 0)
        throw Error(Status::not_detected,
                    "the record's watermark is not on this mesh (p-value " + std::to_string(res.report.p_value) +
                        "): refusing to recover");
    const std::vector<Vec3> Y = a.surface.P;
    const int m = static_cast<int>(rec.patches.size());
    const bool debug = std::getenv("MESHMARK_DEBUG") != nullptr;
    // The system of the current estimate (patches matched on it, its weights).
    struct Ops {
        std::vector<int> gain_patch;
        std::vector<double> gains;
        std::unique_ptr<LaplaceSystem> sys;
    };
    auto build = [&](const Analyzed& est, const Match& mt) {
        Ops o;
        o.gain_patch.assign(est.surface.n(), -1);
        std::vector<const std::vector<std::uint32_t>*> pl;
        for (int i = 0; i < m; ++i) {
            if (mt.found[i] < 0) continue;  // every bit patch was steered (embed.cpp)
            for (std::uint32_t v : est.patches.patches[mt.found[i]].vertices)
                o.gain_patch[v] = static_cast<int>(o.gains.size());
            o.gains.push_back(rec.patches[i].gain);
            pl.push_back(&est.patches.patches[mt.found[i]].vertices);
        }
        if (!o.gains.empty())
            o.sys.reset(new LaplaceSystem(est.surface, est.metrics, o.gain_patch,
                                          patch_weights(est.surface, pl, est.metrics, est.kappa, est.patches.threshold),
                                          static_cast<int>(o.gains.size()), rec.params, region_rings()));
        return o;
    };
    // Round 0: invert with the marked mesh's operators.
    Ops ops = build(a, match);
    std::vector<Vec3> X = Y;
    if (ops.sys) X = ops.sys->invert(Y, ops.gains);
    // Then correct the residual of the forward embedding with the estimate's
    // own operators: X <- X + (Y - embed(X)). The forward map depends on the
    // operators only through the (small) displacement, so this contracts fast,
    // where re-inverting with the estimate's cotangent weights does not
    // (measured in docs/method.md §7).
    for (int it = 0; it < 4 && ops.sys; ++it) {
        Analyzed est;
        est.surface = a.surface;
        est.surface.P = X;
        est.metrics = compute_metrics(est.surface);
        analyze_surface(est, rec.params, reference_length_for(est.metrics, rec));
        Match me = match_patches(rec, est.patches, est.G);
        Ops eo = build(est, me);
        if (!eo.sys) break;
        std::vector<Vec3> E = X;
        for (std::size_t g = 0; g < eo.gains.size(); ++g) {
            std::vector<Vec3> u = eo.sys->response(static_cast<int>(g), X);
            for (std::size_t v = 0; v < E.size(); ++v) E[v] += u[v] * eo.gains[g];
        }
        double se = 0;
        for (std::size_t v = 0; v < X.size(); ++v) {
            Vec3 r = Y[v] - E[v];
            X[v] += r;
            se += r.dot(r);
        }
        if (debug)
            std::fprintf(stderr, "recover round %d: residual %.1f dB\n", it,
                         20 * std::log10(a.metrics.bbox_diag / std::sqrt(se / X.size() + 1e-300)));
    }
    res.positions = input_positions(a.surface, X);
    return res;
}

}  // namespace meshmark
