// Laplacian deformation (paper eq. 2-5) on the region around the gained windows.
//
// Energy, for the displacement d = V' - V of the unknown vertices R:
//   sum_i |L_i d - g(i) delta_i|^2 + alpha sum_edges |d_j - d_i|^2 + beta sum_{i in U} |d_i|^2
// L: cotangent Laplacian with L_ii = 1, L_ij = -w_ij / sum_j w_ij (paper eq. 5);
// delta = L V; g(i) = sum over the windows whose support holds i of gain x
// share (window_support; 0 outside them); U: held vertices, weighted by
// 1 - sum of shares. Vertices more than `rings` edges from a supported vertex
// are held exactly (their displacement in the paper's
// global solve is below 1e-6 of the patch displacement at 3 rings; measured in
// docs/method.md), which keeps the system small: one sparse Cholesky
// factorisation of K = L_R^T L_R + alpha E^T E + beta C^T C is reused for x,
// y, z and for every gain the closed loop tries.
#include "deform.hpp"
#include "ldlt3.hpp"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace meshmark {
namespace detail {

// Rings of free vertices around the gained patches; beyond them vertices are
// fixed. The response decays by orders of magnitude per ring (the vertex
// constraints hold every vertex outside the supports): with seeds 12345 and
// 20261214 on the 25 models of bench/attempt_sweep.py, 4 rings gave the same
// outcome, carriers and PSNR (to 0.01 dB) as 8 in all 50 embeddings, and
// euclid/dragon.ply's marked mesh is within 175 dB of the 8-ring one (3
// rings: 157 dB). Eight until 2026-12-15; 4 halves the systems the probe
// factorises (dragon: 26 windows, 41 801 unknowns at 8 rings). Recovery of a
// record made with 8 rings reads it with this forward model at no measurable
// cost (docs/method.md §4).
int region_rings() { return 4; }

struct LaplaceSystem::Impl {
    const Surface* s = nullptr;
    std::vector<int> var;               // surface vertex -> unknown index or -1
    std::vector<std::uint32_t> vert;    // unknown -> surface vertex
    std::vector<std::uint32_t> lrows;   // vertices with a Laplacian row
    std::vector<std::vector<std::pair<std::uint32_t, double>>> lap;  // per row: (vertex, coeff) incl. diagonal
    std::vector<std::vector<std::pair<int, double>>> row_gain;  // per row: (patch, share) of its vertex
    std::vector<std::vector<std::pair<int, double>>> patch_rows; // per patch: (row, share)
    Eigen::SparseMatrix<double> LR;     // Laplacian rows x unknowns
    Eigen::SparseMatrix<double, Eigen::RowMajor> LR_rows;  // the same by rows (response right-hand sides)
    Eigen::SparseMatrix<double> K;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> chol;
    Ldlt3 solver;  // chol.solve, three columns at once, the same result bit for bit
};

LaplaceSystem::LaplaceSystem(const Surface& s, const Metrics& m, const Support& support, const Params& p, int rings)
    : impl_(new Impl) {
    Impl& I = *impl_;
    I.s = &s;
    const std::size_t n = s.n();
    // Each vertex's gains: (patch, share), in patch order.
    std::vector<std::vector<std::pair<int, double>>> vgain(n);
    for (std::size_t k = 0; k < support.size(); ++k)
        for (auto [v, w] : support[k]) vgain[v].push_back({static_cast<int>(k), w});
    // Region: the vertices within `rings` edges of a gained vertex; their
    // Laplacian rows, and those of the ring around them (system_rows).
    std::vector<std::uint32_t> seeds;
    for (std::uint32_t v = 0; v < n; ++v)
        if (!vgain[v].empty()) seeds.push_back(v);
    const std::vector<int> depth = ring_depth(s, seeds, rings + 1);
    I.var.assign(n, -1);
    for (std::uint32_t v = 0; v < n; ++v)
        if (depth[v] >= 0 && depth[v] <= rings) { I.var[v] = static_cast<int>(I.vert.size()); I.vert.push_back(v); }
    const int nu = static_cast<int>(I.vert.size());
    // Laplacian rows: every vertex in R or adjacent to it.
    for (std::uint32_t v = 0; v < n; ++v)
        if (depth[v] >= 0) I.lrows.push_back(v);
    std::vector<Eigen::Triplet<double>> tl;
    I.lap.resize(I.lrows.size());
    I.row_gain.resize(I.lrows.size());
    I.patch_rows.resize(support.size());
    auto wt = [&](std::uint32_t k) { return m.cot_weight[s.edge_of_adj[k]]; };
    for (std::size_t r = 0; r < I.lrows.size(); ++r) {
        std::uint32_t i = I.lrows[r];
        double W = 0;
        for (std::uint32_t k = s.adj_start[i]; k < s.adj_start[i + 1]; ++k) W += wt(k);
        I.lap[r].push_back({i, 1.0});
        for (std::uint32_t k = s.adj_start[i]; k < s.adj_start[i + 1]; ++k)
            I.lap[r].push_back({s.adj[k], W > 0 ? -wt(k) / W : 0.0});
        for (auto& [v, c] : I.lap[r])
            if (I.var[v] >= 0) tl.emplace_back(static_cast<int>(r), I.var[v], c);
        I.row_gain[r] = vgain[i];
        for (auto [k, w] : vgain[i]) I.patch_rows[k].push_back({static_cast<int>(r), w});
    }
    I.LR.resize(static_cast<int>(I.lrows.size()), nu);
    I.LR.setFromTriplets(tl.begin(), tl.end());
    I.LR_rows = I.LR;
    // K = LR^T LR + alpha E^T E + beta C^T C.
    std::vector<Eigen::Triplet<double>> tk;
    const double a = p.alpha, b = p.beta;
    for (std::size_t e = 0; e < s.edges.size(); ++e) {
        int vi = I.var[s.edges[e][0]], vj = I.var[s.edges[e][1]];
        if (vi < 0 && vj < 0) continue;
        if (vi >= 0) tk.emplace_back(vi, vi, a);
        if (vj >= 0) tk.emplace_back(vj, vj, a);
        if (vi >= 0 && vj >= 0) { tk.emplace_back(vi, vj, -a); tk.emplace_back(vj, vi, -a); }
    }
    for (int u = 0; u < nu; ++u) {
        std::uint32_t v = I.vert[u];
        double wv = 0;
        for (auto& kw : vgain[v]) wv += kw.second;
        if (wv < 1) tk.emplace_back(u, u, b * (1 - wv));
    }
    Eigen::SparseMatrix<double> EC(nu, nu);
    EC.setFromTriplets(tk.begin(), tk.end());
    I.K = Eigen::SparseMatrix<double>(I.LR.transpose() * I.LR) + EC;
    I.chol.compute(I.K);
    if (I.chol.info() != Eigen::Success)
        throw Error(Status::internal, "deformation system could not be factorised (degenerate geometry?)");
    I.solver.init(I.chol, Ldlt3::Arithmetic::eigen);
}

LaplaceSystem::~LaplaceSystem() = default;

std::size_t LaplaceSystem::unknowns() const { return impl_->vert.size(); }

const std::vector<std::uint32_t>& LaplaceSystem::vertices() const { return impl_->vert; }

std::vector<int> ring_depth(const Surface& s, const std::vector<std::uint32_t>& seeds, int rings) {
    std::vector<int> depth(s.n(), -1);
    std::vector<std::uint32_t> frontier;
    for (std::uint32_t v : seeds)
        if (depth[v] < 0) { depth[v] = 0; frontier.push_back(v); }
    for (int r = 1; r <= rings; ++r) {
        std::vector<std::uint32_t> next;
        for (std::uint32_t u : frontier)
            for (std::uint32_t k = s.adj_start[u]; k < s.adj_start[u + 1]; ++k) {
                const std::uint32_t w = s.adj[k];
                if (depth[w] < 0) { depth[w] = r; next.push_back(w); }
            }
        frontier.swap(next);
    }
    return depth;
}

std::vector<std::uint32_t> system_rows(const Surface& s, const std::vector<std::pair<std::uint32_t, double>>& support,
                                       int rings) {
    std::vector<std::uint32_t> seeds;
    for (auto [v, w] : support) seeds.push_back(v);
    const std::vector<int> depth = ring_depth(s, seeds, rings + 1);
    std::vector<std::uint32_t> rows;
    for (std::uint32_t v = 0; v < s.n(); ++v)
        if (depth[v] >= 0) rows.push_back(v);
    return rows;
}

namespace {
// The right-hand side LR^T G_k delta of patch k's response (unknowns x 3),
// from the rows of patch k only: per unknown, the same products summed in the
// same (row) order as Eigen's LR^T * (rows x 3), without the terms of the rows
// that are zero (adding a zero to a sum changes nothing but the sign of a
// zero, and the sum starts from +0 in both).
Eigen::MatrixXd response_rhs(const LaplaceSystem::Impl& I, int k, const std::vector<Vec3>& P) {
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(I.LR.cols(), 3);
    for (auto [r, w] : I.patch_rows[k]) {  // rows in increasing order
        Vec3 d;
        for (auto& [v, c] : I.lap[r]) d += P[v] * c;
        d = d * w;
        for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(I.LR_rows, r); it; ++it) {
            rhs(it.col(), 0) += it.value() * d.x;
            rhs(it.col(), 1) += it.value() * d.y;
            rhs(it.col(), 2) += it.value() * d.z;
        }
    }
    return rhs;
}
}  // namespace

std::vector<Vec3> LaplaceSystem::response(int k, const std::vector<Vec3>& P) const {
    const Impl& I = *impl_;
    Eigen::MatrixXd rhs = response_rhs(I, k, P);
    const std::size_t nu = I.vert.size();
    std::vector<double> u(3 * nu);
    for (std::size_t q = 0; q < nu; ++q)
        for (int c = 0; c < 3; ++c) u[3 * q + c] = rhs(static_cast<Eigen::Index>(q), c);
    I.solver.solve(u.data(), u.data());
    std::vector<Vec3> out(I.s->n());
    for (std::size_t q = 0; q < nu; ++q) out[I.vert[q]] = Vec3(u[3 * q], u[3 * q + 1], u[3 * q + 2]);
    return out;
}

std::vector<std::vector<Vec3>> LaplaceSystem::responses(const std::vector<Vec3>& P) const {
    const Impl& I = *impl_;
    const int np = static_cast<int>(I.patch_rows.size());
    const std::size_t nu = I.vert.size();
    // Patches in batches: one pass over the factor per batch (Ldlt3::solve_columns),
    // the same values as response() one by one.
    constexpr int kBatch = 4;
    std::vector<std::vector<Vec3>> out(np);
    std::vector<double> u;
    for (int k0 = 0; k0 < np; k0 += kBatch) {
        const int b = std::min(kBatch, np - k0);
        const std::size_t w = 3 * static_cast<std::size_t>(b);
        u.assign(w * nu, 0.0);
        for (int i = 0; i < b; ++i) {
            Eigen::MatrixXd rhs = response_rhs(I, k0 + i, P);
            for (std::size_t q = 0; q < nu; ++q)
                for (int c = 0; c < 3; ++c) u[w * q + 3 * i + c] = rhs(static_cast<Eigen::Index>(q), c);
        }
        I.solver.solve_columns(u.data(), u.data(), w);
        for (int i = 0; i < b; ++i) {
            std::vector<Vec3>& o = out[k0 + i];
            o.assign(I.s->n(), Vec3());
            for (std::size_t q = 0; q < nu; ++q)
                o[I.vert[q]] = Vec3(u[w * q + 3 * i], u[w * q + 3 * i + 1], u[w * q + 3 * i + 2]);
        }
    }
    return out;
}

std::vector<Vec3> LaplaceSystem::invert(const std::vector<Vec3>& Y, const std::vector<double>& gains) const {
    const Impl& I = *impl_;
    const int nr = static_cast<int>(I.lrows.size());
    const int nu = static_cast<int>(I.vert.size());
    // (K + LR^T G LR) x = K y - LR^T G L_out y_out
    std::vector<double> g(nr, 0.0);
    for (int r = 0; r < nr; ++r)
        for (auto [k, w] : I.row_gain[r]) g[r] += gains[k] * w;
    Eigen::SparseMatrix<double> Gm(nr, nr);
    {
        std::vector<Eigen::Triplet<double>> t;
        for (int r = 0; r < nr; ++r) if (g[r] != 0) t.emplace_back(r, r, g[r]);
        Gm.setFromTriplets(t.begin(), t.end());
    }
    Eigen::SparseMatrix<double> A = I.K + Eigen::SparseMatrix<double>(I.LR.transpose() * Gm * I.LR);
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> chol(A);
    if (chol.info() != Eigen::Success) throw Error(Status::internal, "recovery system could not be factorised");
    Eigen::MatrixXd y(nu, 3), out_rows = Eigen::MatrixXd::Zero(nr, 3);
    for (int q = 0; q < nu; ++q) { const Vec3& v = Y[I.vert[q]]; y(q, 0) = v.x; y(q, 1) = v.y; y(q, 2) = v.z; }
    for (int r = 0; r < nr; ++r) {
        if (g[r] == 0) continue;
        Vec3 acc;
        for (auto& [v, c] : I.lap[r]) if (I.var[v] < 0) acc += Y[v] * c;
        out_rows(r, 0) = g[r] * acc.x; out_rows(r, 1) = g[r] * acc.y; out_rows(r, 2) = g[r] * acc.z;
    }
    Eigen::MatrixXd rhs = I.K * y - Eigen::MatrixXd(I.LR.transpose() * out_rows);
    Eigen::MatrixXd x = chol.solve(rhs);
    std::vector<Vec3> X = Y;
    for (int q = 0; q < nu; ++q) X[I.vert[q]] = Vec3(x(q, 0), x(q, 1), x(q, 2));
    return X;
}

}  // namespace detail
}  // namespace meshmark
