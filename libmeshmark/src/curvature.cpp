// Stage 1: per-vertex mean curvature (paper eq. 1, engineered; docs/method.md §1).
//
// The paper filters face normals with a Gaussian of width sigma and averages
// the difference of the filtered normals over the edges around a vertex. We
// realise the filter as one implicit diffusion step of the vertex-normal
// field, (M + t L) N = M n, with the lumped mass matrix M, the (clamped)
// cotangent stiffness L and t = sigma^2 / 4 (the heat kernel of time t has the
// spread of exp(-d^2 / sigma^2)). This is independent of the triangulation,
// costs one sparse solve instead of a neighbourhood search per vertex, and is
// written with plain loops (no SIMD reductions) so that native and WebAssembly
// builds compute the same numbers.
#include <cmath>

#include "internal.hpp"

namespace meshmark {
namespace detail {

namespace {

// y = (M + t L) x for the three coordinates at once.
void apply(const Surface& s, const Metrics& m, double t, const std::vector<Vec3>& x, std::vector<Vec3>& y) {
    const std::size_t n = s.n();
    for (std::size_t i = 0; i < n; ++i) {
        Vec3 acc = x[i] * m.vertex_area[i];
        for (std::uint32_t k = s.adj_start[i]; k < s.adj_start[i + 1]; ++k) {
            double w = t * m.cot_weight[s.edge_of_adj[k]];
            acc += (x[i] - x[s.adj[k]]) * w;
        }
        y[i] = acc;
    }
}

}  // namespace

std::vector<Vec3> diffuse(const Surface& s, const Metrics& m, double t, const std::vector<Vec3>& field) {
    const std::size_t n = s.n();
    // Jacobi preconditioner.
    std::vector<double> inv_diag(n, 0.0);
    double mean_area = m.area / static_cast<double>(n);
    for (std::size_t i = 0; i < n; ++i) {
        double d = m.vertex_area[i];
        for (std::uint32_t k = s.adj_start[i]; k < s.adj_start[i + 1]; ++k) d += t * m.cot_weight[s.edge_of_adj[k]];
        if (!(d > 1e-30 * mean_area)) d = mean_area;  // unreferenced vertex: identity row
        inv_diag[i] = 1.0 / d;
    }
    std::vector<Vec3> b(n), x(n), r(n), z(n), p(n), q(n);
    for (std::size_t i = 0; i < n; ++i) {
        b[i] = field[i] * m.vertex_area[i];
        x[i] = field[i];  // good initial guess: the unfiltered field
    }
    apply(s, m, t, x, q);
    double bnorm[3] = {0, 0, 0};
    for (std::size_t i = 0; i < n; ++i) {
        r[i] = b[i] - q[i];
        z[i] = r[i] * inv_diag[i];
        p[i] = z[i];
        bnorm[0] += b[i].x * b[i].x; bnorm[1] += b[i].y * b[i].y; bnorm[2] += b[i].z * b[i].z;
    }
    double rz[3] = {0, 0, 0};
    for (std::size_t i = 0; i < n; ++i) { rz[0] += r[i].x * z[i].x; rz[1] += r[i].y * z[i].y; rz[2] += r[i].z * z[i].z; }
    const double tol2 = 1e-20;  // relative residual 1e-10
    for (int it = 0; it < 2000; ++it) {
        double rr[3] = {0, 0, 0};
        for (std::size_t i = 0; i < n; ++i) { rr[0] += r[i].x * r[i].x; rr[1] += r[i].y * r[i].y; rr[2] += r[i].z * r[i].z; }
        bool done = true;
        for (int c = 0; c < 3; ++c) if (rr[c] > tol2 * bnorm[c] && bnorm[c] > 0) done = false;
        if (done) break;
        apply(s, m, t, p, q);
        double pq[3] = {0, 0, 0};
        for (std::size_t i = 0; i < n; ++i) { pq[0] += p[i].x * q[i].x; pq[1] += p[i].y * q[i].y; pq[2] += p[i].z * q[i].z; }
        double al[3];
        for (int c = 0; c < 3; ++c) al[c] = pq[c] != 0 ? rz[c] / pq[c] : 0.0;
        double rz_new[3] = {0, 0, 0};
        for (std::size_t i = 0; i < n; ++i) {
            x[i].x += al[0] * p[i].x; x[i].y += al[1] * p[i].y; x[i].z += al[2] * p[i].z;
            r[i].x -= al[0] * q[i].x; r[i].y -= al[1] * q[i].y; r[i].z -= al[2] * q[i].z;
            z[i] = r[i] * inv_diag[i];
            rz_new[0] += r[i].x * z[i].x; rz_new[1] += r[i].y * z[i].y; rz_new[2] += r[i].z * z[i].z;
        }
        double be[3];
        for (int c = 0; c < 3; ++c) { be[c] = rz[c] != 0 ? rz_new[c] / rz[c] : 0.0; rz[c] = rz_new[c]; }
        for (std::size_t i = 0; i < n; ++i) {
            p[i].x = z[i].x + be[0] * p[i].x; p[i].y = z[i].y + be[1] * p[i].y; p[i].z = z[i].z + be[2] * p[i].z;
        }
    }
    return x;
}

std::vector<double> curvature(const Surface& s, const Metrics& m, double sigma, double ref_length) {
    const std::size_t n = s.n();
    std::vector<Vec3> x = diffuse(s, m, sigma * sigma / 4.0, m.vertex_normal);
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

}  // namespace detail
}  // namespace meshmark
