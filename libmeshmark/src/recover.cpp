// Stage 7: semi-reversal (paper eq. 8), made exact for a known system.
//
// The embedding solved K d = L^T G L V for the displacement d (deform.cpp).
// Given the marked positions Y and the gains in the record, the original
// satisfies (K + L^T G L) X = K Y (restricted to the region), one sparse solve.
// The operators (cotangent weights, the windows' supports) must be those of the
// original, which recovery does not have: it starts from the marked mesh's and
// repeats with the operators of its own estimate, which converge to the
// original's. The supports depend on the surface near each window only, never
// on a segmentation (which can hand a sub-region from one patch to its
// neighbour and so break the inverse; measured in docs/method.md §7).
#include <cmath>
#include <memory>
#include <cstdio>
#include <cstdlib>

#include "deform.hpp"
#include "global_layer.hpp"
#include "internal.hpp"

namespace meshmark {

RecoverResult recover(const MeshView& mesh, const Record& rec, const DetectOptions& options) {
    using namespace detail;
    Analyzed a;
    a.surface = build_surface(mesh);
    // The global layer was embedded first: it is read on the mesh as given,
    // and undone last, from what the patches' recovery leaves.
    // Its correction, applied after the patches, is undone before them.
    GlobalReading global_reading;
    const GlobalReading* global = nullptr;
    if (rec.global.present()) {
        global_reading = read_global(a.surface, rec);
        global = &global_reading;
        if (!rec.global.correction.empty()) {
            std::vector<double> undone(mesh.positions, mesh.positions + 3 * mesh.vertex_count);
            displace(a.surface, undone, correction_stage(rec.global), true);
            set_positions(a.surface, surface_positions(a.surface, undone));
        }
    }
    a.metrics = compute_metrics(a.surface);
    if (!(a.metrics.area > 0)) throw Error(Status::invalid_mesh, "mesh has zero surface area");
    analyze_surface(a, rec.params, reference_length_for(a.metrics, rec));
    // The decision is detect's own, on the mesh as given; the windows for the
    // operators are read by the same path at the original's vertices
    // (docs/reading.md).
    RecoverResult res;
    res.report = detect(mesh, rec, options);
    // Recovery needs the mark located; a short payload can read perfectly and
    // still not reach the detection threshold, so a perfect read also counts.
    if (!res.report.detected && res.report.ber > 0)
        throw Error(Status::not_detected,
                    "the record's watermark is not on this mesh (p-value " + std::to_string(res.report.p_value) +
                        "): refusing to recover");
    const Match match = read_mark(a, rec, ReadingOptions::recovery_windows()).match;
    const std::vector<Vec3> Y = a.surface.P;
    const int m = static_cast<int>(rec.patches.size());
    const bool debug = log_enabled();
    // The system of the current estimate: every window detection read, at
    // the vertex it was read at (the record's centre is a vertex of the
    // original) with the radius it was read with.
    const bool superposed = rec.params.deformation == Deformation::superposed;
    struct Ops {
        std::vector<double> gains;
        Support sup;
        std::unique_ptr<LaplaceSystem> sys;  // over all the supports (joint records; round 0)
    };
    auto build = [&](const Analyzed& est, bool joint_system) {
        Ops o;
        for (int i = 0; i < m; ++i) {
            const long v = match.window_vertex[i];
            if (v < 0) continue;  // unread (cropped away): nothing to invert there
            o.sup.push_back(window_support(est.surface, est.metrics, est.kappa, est.surface.P[v], match.window_radius[i],
                                           rec.threshold));
            o.gains.push_back(rec.patches[i].gain);
        }
        if (debug) log_message("recover: %zu of %d windows inverted\n", o.gains.size(), m);
        if (!o.gains.empty() && joint_system)
            o.sys.reset(new LaplaceSystem(est.surface, est.metrics, o.sup, rec.params, region_rings()));
        return o;
    };
    // The forward embedding of X with the operators of `est`: X plus each
    // window's response times its gain, from one system over all the windows
    // (joint records) or from each window's own (superposed).
    auto embed_forward = [&](const Analyzed& est, const Ops& o, const std::vector<Vec3>& X) {
        std::vector<Vec3> E = X;
        if (!superposed) {
            const std::vector<std::vector<Vec3>> U = o.sys->responses(X);
            for (std::size_t g = 0; g < o.gains.size(); ++g)
                for (std::size_t v = 0; v < E.size(); ++v) E[v] += U[g][v] * o.gains[g];
            return E;
        }
        for (std::size_t g = 0; g < o.gains.size(); ++g) {
            LaplaceSystem one(est.surface, est.metrics, Support{o.sup[g]}, rec.params, region_rings());
            const std::vector<Vec3> u = one.response(0, X);
            for (std::uint32_t v : one.vertices()) E[v] += u[v] * o.gains[g];
        }
        return E;
    };
    // Round 0: invert with the marked mesh's operators, through one system
    // over all the windows (exact for a joint record; for a superposed one a
    // start the rounds below correct: the two deformations differ only where
    // windows' systems overlap).
    Ops ops = build(a, true);
    std::vector<Vec3> X = Y;
    if (ops.sys) X = ops.sys->invert(Y, ops.gains);
    // Then correct the residual of the forward embedding with the estimate's
    // own operators: X <- X + (Y - embed(X)) / 2. Undamped, the correction
    // overshoots where the gains are large or negative (horse: residual 89.6 ->
    // 93.3 -> 91.7 -> 89.5 dB); halved, it contracts by about 5.5 dB a round
    // (to 151 dB in 12), measured in docs/method.md §7. Each round needs the
    // estimate's curvature only: the supports do not depend on patches.
    //
    // Cost: the estimates differ from the marked mesh by the mark only, so
    // each round's curvature filter is solved by CG preconditioned with the
    // marked mesh's factorised filter (Diffusion::solve_nearby, as the
    // embedder's loop does), from the last round's filtered normals, to the
    // same tolerance as a fresh solve; and the responses of all windows are
    // solved a few per pass over the factor (LaplaceSystem::responses, the
    // same values as one by one). Measured on nefertiti (seed 7, 9 rounds):
    // recovered PSNR 142.98 dB before and after, the two recovered meshes
    // 296 dB apart; perf samples of one recovery 24.7 k -> 21.9 k (the
    // deformation systems' factorisations, rebuilt every round, are most of
    // what is left).
    const double diag = a.metrics.bbox_diag;
    std::unique_ptr<Diffusion> filter;
    std::vector<Vec3> filtered;
    for (int it = 0; it < 16 && ops.sys; ++it) {
        Analyzed est;
        est.surface = a.surface;
        est.surface.P = X;
        est.metrics = compute_metrics(est.surface);
        const double ref = reference_length_for(est.metrics, rec);
        const double sig = rec.params.sigma * ref;
        if (!filter) filter.reset(new Diffusion(a.surface, a.metrics, sig * sig / 4.0));
        est.kappa = curvature(est.surface, est.metrics, sig, ref, filter.get(), kFilterTolerance, &filtered);
        Ops eo = build(est, !superposed);
        if (eo.gains.empty()) break;
        const std::vector<Vec3> E = embed_forward(est, eo, X);
        double se = 0;
        for (std::size_t v = 0; v < X.size(); ++v) {
            Vec3 r = Y[v] - E[v];
            X[v] += r * 0.5;
            se += r.dot(r);
        }
        const double rms = std::sqrt(se / static_cast<double>(X.size()));
        if (debug) log_message("recover round %d: residual %.1f dB\n", it, 20 * std::log10(diag / (rms + 1e-300)));
        if (rms < 1e-7 * diag) break;  // 140 dB: far below anything a file stores
    }
    res.positions = input_positions(a.surface, X);
    if (global) displace(a.surface, res.positions, rec.global, true);  // exact up to rounding: a known map
    return res;
}

}  // namespace meshmark
