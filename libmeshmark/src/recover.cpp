// Stage 7: semi-reversal (paper eq. 8), made exact for a known system.
//
// The embedding solved K d = L^T G L V for the displacement d (deform.cpp).
// Given the marked positions Y and the gains in the record, the original
// satisfies (K + L^T G L) X = K Y (restricted to the region), one sparse solve.
// The operators (cotangent weights, patch sets) must be those of the original,
// which recovery does not have: it starts from the marked mesh's and repeats
// with the operators of its own estimate, which converge to the original's.
#include <cmath>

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
    if (!res.report.detected)
        throw Error(Status::not_detected,
                    "the record's watermark is not on this mesh (p-value " + std::to_string(res.report.p_value) +
                        "): refusing to recover");
    const std::vector<Vec3> Y = a.surface.P;
    const int m = static_cast<int>(rec.patches.size());
    std::vector<Vec3> X = Y;
    for (int it = 0; it < 3; ++it) {
        std::vector<int> gain_patch(a.surface.n(), -1);
        std::vector<double> gains;
        for (int i = 0; i < m; ++i) {
            if (!rec.patches[i].embedded || match.found[i] < 0) continue;
            for (std::uint32_t v : a.patches.patches[match.found[i]].vertices)
                gain_patch[v] = static_cast<int>(gains.size());
            gains.push_back(rec.patches[i].gain);
        }
        if (gains.empty()) break;
        LaplaceSystem sys(a.surface, a.metrics, gain_patch, static_cast<int>(gains.size()), rec.params, 3);
        X = sys.invert(Y, gains);
        if (it == 2) break;
        // Operators of the new estimate.
        a.surface.P = X;
        a.metrics = compute_metrics(a.surface);
        analyze_surface(a, rec.params, reference_length_for(a.metrics, rec));
        match = match_patches(rec, a.patches, a.G);
    }
    res.positions.resize(a.surface.input_vertex_count * 3);
    for (std::size_t v = 0; v < a.surface.input_vertex_count; ++v) {
        const Vec3& q = X[a.surface.welded_of_input[v]];
        res.positions[3 * v] = q.x;
        res.positions[3 * v + 1] = q.y;
        res.positions[3 * v + 2] = q.z;
    }
    return res;
}

}  // namespace meshmark
