// Runs stages 1-3 on a surface and exposes them as meshmark::analyze.
#include <algorithm>
#include <cmath>

#include "internal.hpp"

namespace meshmark {
namespace detail {

void analyze_surface(Analyzed& a, const Params& p, double ref_length) {
    a.metrics = compute_metrics(a.surface);
    analyze_with_metrics(a, p, ref_length);
}

void analyze_with_metrics(Analyzed& a, const Params& p, double ref_length, const Diffusion* nearby,
                          std::vector<Vec3>* filtered) {
    if (!(a.metrics.area > 0)) throw Error(Status::invalid_mesh, "mesh has zero surface area");
    a.ref_length = ref_length > 0 ? ref_length : a.metrics.bbox_diag;
    a.kappa = curvature(a.surface, a.metrics, p.sigma * a.ref_length, a.ref_length, nearby, kFilterTolerance, filtered);
    a.patches = find_patches(a.surface, a.metrics, a.kappa, p);
    a.G = patch_distances(a.surface, a.metrics, a.patches);
}

}  // namespace detail

namespace {
void check_params(const Params& p) {
    auto bad = [](const char* what) { throw Error(Status::invalid_argument, what); };
    if (!(p.sigma > 0 && p.sigma < 1)) bad("parameter sigma must be in (0, 1)");
    if (!(p.growing_fraction > 0 && p.growing_fraction <= 1)) bad("parameter growing_fraction must be in (0, 1]");
    if (!(p.min_patch >= 0 && p.min_patch < 1)) bad("parameter min_patch must be in [0, 1)");
    if (!(p.h > 0 && p.h < 1)) bad("parameter h must be in (0, 1)");
    if (!(p.alpha >= 0) || !(p.beta > 0)) bad("parameters alpha >= 0 and beta > 0 are required");
    if (p.max_iterations < 1 || p.max_iterations > 100) bad("parameter max_iterations must be in [1, 100]");
    if (!(p.alpha_detect > 0 && p.alpha_detect < 1)) bad("parameter alpha_detect must be in (0, 1)");
}
}  // namespace

void validate_params(const Params& p) { check_params(p); }

namespace detail {
double checked_alpha(double alpha) {
    if (!(alpha > 0 && alpha < 1)) throw Error(Status::invalid_argument, "the detector's alpha must be in (0, 1)");
    return alpha;
}
}  // namespace detail

Analysis analyze(const MeshView& mesh, const Params& params) {
    check_params(params);
    detail::Analyzed a;
    a.surface = detail::build_surface(mesh);
    detail::analyze_surface(a, params, 0);
    Analysis out;
    const auto& s = a.surface;
    out.vertex_count = s.input_vertex_count;
    out.face_count = s.input_face_count;
    out.welded_vertex_count = s.n();
    out.used_face_count = s.T.size();
    out.components = s.components;
    out.boundary_edges = s.boundary_edges;
    out.nonmanifold_edges = s.nonmanifold_edges;
    std::vector<int> order = detail::geodesic_order(a.patches, a.G);
    std::vector<int> rank(order.size());
    for (std::size_t r = 0; r < order.size(); ++r) rank[order[r]] = static_cast<int>(r);
    for (int i : order) {
        Patch p = a.patches.patches[i];
        out.patches.push_back(std::move(p));
    }
    out.curvature.resize(s.input_vertex_count);
    out.patch_label.resize(s.input_vertex_count);
    for (std::size_t v = 0; v < s.input_vertex_count; ++v) {
        std::uint32_t w = s.welded_of_input[v];
        out.curvature[v] = a.kappa[w];
        int l = a.patches.label[w];
        out.patch_label[v] = l >= 0 ? rank[l] : -1;
    }
    out.capacity = out.patches.size() >= 3 ? out.patches.size() : 0;
    if (s.dropped_degenerate) out.warnings.push_back(std::to_string(s.dropped_degenerate) + " degenerate faces ignored");
    if (s.dropped_duplicate) out.warnings.push_back(std::to_string(s.dropped_duplicate) + " duplicate faces ignored");
    if (s.nonmanifold_edges) out.warnings.push_back(std::to_string(s.nonmanifold_edges) + " non-manifold edges");
    if (s.unreferenced) out.warnings.push_back(std::to_string(s.unreferenced) + " vertices not used by any face");
    return out;
}

}  // namespace meshmark
