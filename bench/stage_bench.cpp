// meshmark-stages: times the analysis stages one by one on a model (a
// benchmark for work on the stages, not a test; not registered with ctest).
//
//   meshmark-stages MODEL [--reps N] [--dump FILE]
//
// Per stage, the median thread CPU time of N repetitions (default 5): surface,
// metrics, the curvature filter (a fresh Diffusion + solve, as detection and
// analysis use it), curvature on a slightly moved copy through
// Diffusion::solve_nearby (as the closed-loop embedder uses it), patches and
// patch distances. --dump writes kappa (base and moved) and the patch distance
// matrix as text, so that two builds can be compared number by number.
#include <algorithm>
#include <exception>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <functional>
#include <string>
#include <vector>

#include <limits>
#include <queue>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include "internal.hpp"
#include "textbook_distances.hpp"
#include "meshmark/io.hpp"
#include "meshmark/meshmark.hpp"

using namespace meshmark;
using namespace meshmark::detail;

namespace {
// Median of the repetitions' CPU time of this thread (the machine is shared:
// wall time includes waiting for a core).
double cpu_now() {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double median_time(int reps, const std::function<void()>& f) {
    std::vector<double> t;
    for (int r = 0; r < reps; ++r) {
        double t0 = cpu_now();
        f();
        t.push_back(cpu_now() - t0);
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
}

// A smooth, deterministic displacement of about `amp` of the diagonal (the
// size of the closed loop's moves).
Surface moved(const Surface& s, double diag, double amp) {
    Surface t = s;
    for (std::size_t v = 0; v < t.P.size(); ++v) {
        const Vec3& p = s.P[v];
        double f = std::sin(40.0 * p.x / diag) * std::cos(37.0 * p.y / diag) * std::sin(31.0 * p.z / diag + 0.3);
        t.P[v] += Vec3(f, -0.5 * f, 0.25 * f) * (amp * diag);
    }
    return t;
}
// References, written plainly, for the checks: the filter by a direct sparse
// LDLT factorisation, and patch distances by a textbook Dijkstra.
std::vector<double> reference_curvature(const Surface& s, const Metrics& m, double t, double ref) {
    const std::size_t n = s.n();
    std::vector<Eigen::Triplet<double>> tr;
    const double mean_area = m.area / static_cast<double>(n);
    for (std::size_t i = 0; i < n; ++i) {
        double d = m.vertex_area[i];
        for (std::uint32_t k = s.adj_start[i]; k < s.adj_start[i + 1]; ++k) {
            double w = t * m.cot_weight[s.edge_of_adj[k]];
            d += w;
            tr.emplace_back(static_cast<int>(i), static_cast<int>(s.adj[k]), -w);
        }
        if (!(d > 1e-30 * mean_area)) d = mean_area;
        tr.emplace_back(static_cast<int>(i), static_cast<int>(i), d);
    }
    Eigen::SparseMatrix<double> A(static_cast<int>(n), static_cast<int>(n));
    A.setFromTriplets(tr.begin(), tr.end());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(A);
    Eigen::MatrixXd b(static_cast<int>(n), 3);
    for (std::size_t i = 0; i < n; ++i) {
        b(i, 0) = m.vertex_normal[i].x * m.vertex_area[i];
        b(i, 1) = m.vertex_normal[i].y * m.vertex_area[i];
        b(i, 2) = m.vertex_normal[i].z * m.vertex_area[i];
    }
    Eigen::MatrixXd x = ldlt.solve(b);
    if (std::getenv("MM_LDLT_TIME")) {
        double t0 = cpu_now();
        for (int r = 0; r < 5; ++r) x = ldlt.solve(b);
        std::printf("  (LDLT 3-column solve: %.1f ms, nnz(L) %ld)\n", 1e3 * (cpu_now() - t0) / 5,
                    static_cast<long>(ldlt.matrixL().nestedExpression().nonZeros()));
    }
    std::vector<Vec3> N(n);
    for (std::size_t i = 0; i < n; ++i) N[i] = Vec3(x(i, 0), x(i, 1), x(i, 2));
    // kappa as curvature.cpp defines it: ref * sum |N_v - N_u| / sum |e_vu| over the 1-ring.
    for (Vec3& v : N) {
        double len = v.norm();
        v = len > 0 ? v * (1.0 / len) : Vec3();
    }
    std::vector<double> kappa(n, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
        if (!s.used[i]) continue;
        double num = 0, den = 0;
        for (std::uint32_t k = s.adj_start[i]; k < s.adj_start[i + 1]; ++k) {
            num += (N[i] - N[s.adj[k]]).norm();
            den += m.edge_length[s.edge_of_adj[k]];
        }
        kappa[i] = den > 0 ? ref * num / den : 0.0;
    }
    return kappa;
}

double max_rel_diff(const std::vector<double>& a, const std::vector<double>& b) {
    double mx = 0, d = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        mx = std::max(mx, std::fabs(b[i]));
        if (a[i] != b[i]) d = std::max(d, std::fabs(a[i] - b[i]));
    }
    return mx > 0 ? d / mx : d;
}
}  // namespace

int run(int argc, char** argv);

int main(int argc, char** argv) {
    try {
        return run(argc, argv);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "meshmark-stages: error: %s\n", e.what());
        return 3;
    }
}

int run(int argc, char** argv) {
    const char* usage = "usage: meshmark-stages MODEL [--reps N] [--dump FILE]\n";
    if (argc < 2 || argv[1][0] == '-') {
        std::fprintf(stderr, "%s", usage);
        return argc >= 2 && (!std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) ? 0 : 2;
    }
    std::string path = argv[1], dump;
    int reps = 5;
    for (int i = 2; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--reps") && i + 1 < argc) reps = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--dump") && i + 1 < argc) dump = argv[++i];
        else {
            std::fprintf(stderr, "meshmark-stages: unknown or incomplete option %s\n%s", argv[i], usage);
            return 2;
        }
    }
    if (reps < 1) {
        std::fprintf(stderr, "meshmark-stages: --reps must be at least 1\n");
        return 2;
    }
    Mesh mesh = io::Document::read(path).mesh();
    const MeshView view(mesh);
    Params p;
    Surface s;
    Metrics m;
    std::vector<double> kappa, kappa_moved;
    PatchSet ps;
    std::vector<std::vector<double>> G;

    double t_surface = median_time(reps, [&] { s = build_surface(view); });
    double t_metrics = median_time(reps, [&] { m = compute_metrics(s); });
    const double ref = m.bbox_diag, sig = p.sigma * ref, t = sig * sig / 4.0;
    double t_curv = 0;
    t_curv = median_time(reps, [&] { kappa = curvature(s, m, sig, ref); });
    double t_base = median_time(reps, [&] { Diffusion d(s, m, t); });
    Diffusion base(s, m, t);
    const char* amp = std::getenv("MM_AMP");
    Surface sm = moved(s, m.bbox_diag, amp ? std::atof(amp) : 2e-4);
    Metrics mm = compute_metrics(sm);
    double t_nearby = median_time(reps, [&] { kappa_moved = curvature(sm, mm, sig, ref, &base); });
    double t_patches = median_time(reps, [&] { ps = find_patches(s, m, kappa, p); });
    double t_dist = median_time(reps, [&] { G = patch_distances(s, m, ps); });

    std::printf("model %s: %zu vertices, %zu patches, %d reps (median thread CPU time, ms)\n", path.c_str(), s.n(),
                ps.patches.size(), reps);
    std::printf("  surface          %8.1f\n", 1e3 * t_surface);
    std::printf("  metrics          %8.1f\n", 1e3 * t_metrics);
    std::printf("  curvature        %8.1f  (fresh filter + solve)\n", 1e3 * t_curv);
    std::printf("  Diffusion ctor   %8.1f\n", 1e3 * t_base);
    std::printf("  curvature nearby %8.1f  (solve_nearby on a moved copy)\n", 1e3 * t_nearby);
    std::printf("  patches          %8.1f\n", 1e3 * t_patches);
    std::printf("  patch distances  %8.1f\n", 1e3 * t_dist);

    // Checks against the references: the filter to solver tolerance, the
    // distances bit for bit.
    std::vector<double> kref;
    std::vector<std::vector<double>> Gref;
    // The two filters interleaved, so that a change of the machine's load hits both alike.
    std::vector<double> ta, tb;
    for (int r = 0; r < reps; ++r) {
        ta.push_back(median_time(1, [&] { kappa = curvature(s, m, sig, ref); }));
        tb.push_back(median_time(1, [&] { kref = reference_curvature(s, m, t, ref); }));
    }
    std::sort(ta.begin(), ta.end());
    std::sort(tb.begin(), tb.end());
    t_curv = ta[ta.size() / 2];
    double t_kref = tb[tb.size() / 2];
    double t_gref = median_time(reps, [&] { Gref = testref::textbook_distances(s, m, ps); });
    std::printf("  reference: curvature by direct LDLT %8.1f, distances by textbook Dijkstra %8.1f\n", 1e3 * t_kref, 1e3 * t_gref);
    std::size_t gdiff = 0;
    for (std::size_t a = 0; a < G.size(); ++a)
        for (std::size_t b = 0; b < G.size(); ++b)
            if (!(G[a][b] == Gref[a][b])) ++gdiff;
    std::printf("  check: curvature vs direct LDLT: max |diff| / max |kappa| = %.2e\n", max_rel_diff(kappa, kref));
    std::printf("  check: patch distances vs textbook Dijkstra: %zu of %zu entries differ\n", gdiff, G.size() * G.size());

    if (!dump.empty()) {
        FILE* f = std::fopen(dump.c_str(), "w");
        if (!f) return 1;
        for (std::size_t v = 0; v < kappa.size(); ++v) std::fprintf(f, "k %.17g %.17g\n", kappa[v], kappa_moved[v]);
        for (auto& row : G)
            for (double g : row) std::fprintf(f, "g %.17g\n", g);
        std::fclose(f);
    }
    return 0;
}
