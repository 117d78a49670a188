// Stage 1: per-vertex mean curvature (paper eq. 1, engineered; docs/method.md §1).
//
// The paper filters face normals with a Gaussian of width sigma and averages
// the difference of the filtered normals over the edges around a vertex. We
// realise the filter as one implicit diffusion step of the vertex-normal
// field, (M + t L) N = M n, with the lumped mass matrix M, the (clamped)
// cotangent stiffness L and t = sigma^2 / 4 (the heat kernel of time t has the
// spread of exp(-d^2 / sigma^2)). This is independent of the triangulation and
// costs one sparse factorisation instead of a neighbourhood search per vertex.
//
// The closed-loop embedder evaluates the curvature of many slightly moved
// copies of one surface: it factorises once and solves the moved systems by
// conjugate gradients preconditioned with that factorisation (2-4 steps).
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include "internal.hpp"

namespace meshmark {
namespace detail {

namespace {

Eigen::SparseMatrix<double> diffusion_matrix(const Surface& s, const Metrics& m, double t) {
    const std::size_t n = s.n();
    std::vector<Eigen::Triplet<double>> tr;
    tr.reserve(n + s.adj.size());
    double mean_area = m.area / static_cast<double>(n);
    for (std::size_t i = 0; i < n; ++i) {
        double d = m.vertex_area[i];
        for (std::uint32_t k = s.adj_start[i]; k < s.adj_start[i + 1]; ++k) {
            double w = t * m.cot_weight[s.edge_of_adj[k]];
            d += w;
            tr.emplace_back(static_cast<int>(i), static_cast<int>(s.adj[k]), -w);
        }
        if (!(d > 1e-30 * mean_area)) d = mean_area;  // unreferenced vertex: identity row
        tr.emplace_back(static_cast<int>(i), static_cast<int>(i), d);
    }
    Eigen::SparseMatrix<double> A(static_cast<int>(n), static_cast<int>(n));
    A.setFromTriplets(tr.begin(), tr.end());
    return A;
}

Eigen::MatrixXd rhs_of(const Metrics& m, const std::vector<Vec3>& field) {
    Eigen::MatrixXd b(static_cast<int>(field.size()), 3);
    for (std::size_t i = 0; i < field.size(); ++i) {
        b(i, 0) = field[i].x * m.vertex_area[i];
        b(i, 1) = field[i].y * m.vertex_area[i];
        b(i, 2) = field[i].z * m.vertex_area[i];
    }
    return b;
}

std::vector<Vec3> to_vec3(const Eigen::MatrixXd& x) {
    std::vector<Vec3> out(static_cast<std::size_t>(x.rows()));
    for (Eigen::Index i = 0; i < x.rows(); ++i) out[i] = Vec3(x(i, 0), x(i, 1), x(i, 2));
    return out;
}

}  // namespace

struct Diffusion::Impl {
    double t = 0;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> chol;
};

Diffusion::Diffusion(const Surface& s, const Metrics& m, double t) : impl_(new Impl) {
    impl_->t = t;
    impl_->chol.compute(diffusion_matrix(s, m, t));
    if (impl_->chol.info() != Eigen::Success)
        throw Error(Status::invalid_mesh, "curvature filter could not be factorised (degenerate geometry)");
}
Diffusion::~Diffusion() = default;

std::vector<Vec3> Diffusion::solve(const Metrics& m, const std::vector<Vec3>& field) const {
    return to_vec3(impl_->chol.solve(rhs_of(m, field)));
}

std::vector<Vec3> Diffusion::solve_nearby(const Surface& s, const Metrics& m, const std::vector<Vec3>& field) const {
    // Preconditioned CG on the moved system, one column at a time.
    Eigen::SparseMatrix<double> A = diffusion_matrix(s, m, impl_->t);
    Eigen::MatrixXd B = rhs_of(m, field);
    Eigen::MatrixXd X = impl_->chol.solve(B);
    for (int c = 0; c < 3; ++c) {
        Eigen::VectorXd b = B.col(c), x = X.col(c);
        Eigen::VectorXd r = b - A * x;
        double bn = b.squaredNorm();
        if (bn == 0) continue;
        Eigen::VectorXd z = impl_->chol.solve(r), p = z;
        double rz = r.dot(z);
        int it = 0;
        for (; it < 50 && r.squaredNorm() > 1e-14 * bn; ++it) {
            Eigen::VectorXd q = A * p;
            double pq = p.dot(q);
            if (pq == 0) break;
            double al = rz / pq;
            x += al * p;
            r -= al * q;
            z = impl_->chol.solve(r);
            double rz2 = r.dot(z);
            p = z + (rz2 / rz) * p;
            rz = rz2;
        }
        X.col(c) = x;
        if (std::getenv("MESHMARK_DEBUG_CG")) std::fprintf(stderr, "pcg %d\n", it);
    }
    return to_vec3(X);
}

std::vector<Vec3> diffuse(const Surface& s, const Metrics& m, double t, const std::vector<Vec3>& field) {
    return Diffusion(s, m, t).solve(m, field);
}

std::vector<double> curvature_from_normals(const Surface& s, const Metrics& m, std::vector<Vec3> x, double ref_length) {
    const std::size_t n = s.n();
    for (std::size_t i = 0; i < n; ++i) {
        double len = x[i].norm();
        x[i] = len > 0 ? x[i] * (1.0 / len) : Vec3();
    }
    std::vector<double> kappa(n, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
        if (!s.used[i]) continue;
        double num = 0, den = 0;
        for (std::uint32_t k = s.adj_start[i]; k < s.adj_start[i + 1]; ++k) {
            std::uint32_t j = s.adj[k];
            num += (x[i] - x[j]).norm();
            den += m.edge_length[s.edge_of_adj[k]];
        }
        kappa[i] = den > 0 ? ref_length * num / den : 0.0;
    }
    return kappa;
}

std::vector<double> curvature(const Surface& s, const Metrics& m, double sigma, double ref_length,
                              const Diffusion* nearby) {
    std::vector<Vec3> x = nearby ? nearby->solve_nearby(s, m, m.vertex_normal)
                                 : diffuse(s, m, sigma * sigma / 4.0, m.vertex_normal);
    return curvature_from_normals(s, m, std::move(x), ref_length);
}

}  // namespace detail
}  // namespace meshmark
