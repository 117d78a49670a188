// Stage 1: per-vertex mean curvature (paper eq. 1, engineered; docs/method.md §1).
//
// The paper filters face normals with a Gaussian of width sigma and averages
// the difference of the filtered normals over the edges around a vertex. We
// realise the filter as one implicit diffusion step of the vertex-normal
// field, (M + t L) N = M n, with the lumped mass matrix M, the (clamped)
// cotangent stiffness L and t = sigma^2 / 4 (the heat kernel of time t has the
// spread of exp(-d^2 / sigma^2)). This is independent of the triangulation and
// costs one sparse solve instead of a neighbourhood search per vertex.
//
// The solves (docs/benchmarks.md has the measurements):
// - a one-off filter (analysis, detection): A = M + tL is symmetric positive
//   definite and well conditioned, so conjugate gradients preconditioned by
//   symmetric Gauss-Seidel (in Eisenstat's form: one forward and one backward
//   sweep per iteration, no separate product with A) reach a relative residual
//   of 1e-10 in about 50 iterations, from the unfiltered field; about 1.4
//   times cheaper than a sparse LDLT factorisation and solve on 50 k vertices.
//   No matrix is assembled: the operator is applied from the surface's adjacency.
// - many slightly moved copies of one surface (the closed-loop embedder,
//   Diffusion::solve_nearby): the original is factorised once (LDLT) and each
//   moved system is solved by CG preconditioned with that factorisation,
//   started from the original's filtered normals or from the caller's start
//   (a nearby copy's solution), to the caller's tolerance (3 to 8 iterations
//   to 1e-10 from the original's), the three columns at once through the
//   factor (ldlt3.hpp). The original itself is solved directly by the factor.
//
// Determinism: every reduction is a plain sequential loop in vertex order and
// the iteration rule is fixed (each column stops at the first iteration whose
// residual is below the tolerance), so a native and a WebAssembly build
// perform the same floating-point operations.
#include <array>
#include <cmath>
#include <type_traits>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include "internal.hpp"
#include "ldlt3.hpp"

namespace meshmark {
namespace detail {

namespace {

// Relative residual |b - A x| / |b| at which CG stops, per column.
const double kTolerance = kFilterTolerance;
// A hard cap on iterations (never reached on the corpus; a guard against
// pathological input, where the result is then still the best iterate).
const int kMaxIterations = 2000;

// A = M + t L in the surface's CSR adjacency layout (neighbours sorted by
// index, so the entries j < i of row i come first).
struct Operator {
    std::vector<std::uint32_t> adj_start, adj;  // a copy of the surface's adjacency
    std::vector<std::uint32_t> upper;           // per row: first adjacency entry with j > i
    std::vector<double> diag;                   // per vertex
    std::vector<double> inv_diag;
    std::vector<double> off;                    // per adjacency entry: t * w_e > 0; A_ij = -off
};

Operator make_operator(const Surface& s, const Metrics& m, double t) {
    const std::size_t n = s.n();
    Operator op;
    op.adj_start = s.adj_start;
    op.adj = s.adj;
    op.upper.resize(n);
    op.diag.resize(n);
    op.inv_diag.resize(n);
    op.off.resize(s.adj.size());
    const double mean_area = m.area / static_cast<double>(n);
    for (std::size_t i = 0; i < n; ++i) {
        double d = m.vertex_area[i];
        std::uint32_t up = s.adj_start[i];
        for (std::uint32_t k = s.adj_start[i]; k < s.adj_start[i + 1]; ++k) {
            double w = t * m.cot_weight[s.edge_of_adj[k]];
            op.off[k] = w;
            d += w;
            if (s.adj[k] < i) up = k + 1;
        }
        if (!(d > 1e-30 * mean_area)) d = mean_area;  // unreferenced vertex: identity row
        op.upper[i] = up;
        op.diag[i] = d;
        op.inv_diag[i] = 1.0 / d;
    }
    return op;
}

// Fields are n x 3, interleaved (x0 y0 z0 x1 ...).
using Field = std::vector<double>;

// y = A x for the three columns at once.
void apply(const Operator& op, const Field& x, Field& y) {
    const std::size_t n = op.diag.size();
    const std::uint32_t* start = op.adj_start.data();
    const std::uint32_t* adj = op.adj.data();
    const double* off = op.off.data();
    const double* X = x.data();
    double* Y = y.data();
    for (std::size_t i = 0; i < n; ++i) {
        double ax = 0, ay = 0, az = 0;
        for (std::uint32_t k = start[i]; k < start[i + 1]; ++k) {
            const double* xj = X + 3 * static_cast<std::size_t>(adj[k]);
            ax += off[k] * xj[0];
            ay += off[k] * xj[1];
            az += off[k] * xj[2];
        }
        const double d = op.diag[i];
        Y[3 * i] = d * X[3 * i] - ax;
        Y[3 * i + 1] = d * X[3 * i + 1] - ay;
        Y[3 * i + 2] = d * X[3 * i + 2] - az;
    }
}

// The preconditioner of a CG run without one (z = r, and r itself is used).
struct Unpreconditioned {};

// What pcg3 does with a column whose right-hand side is zero (its solution is zero).
enum class ZeroRhs {
    // Zero that column of x and iterate it like the others, from the residual
    // of the start it was given (Diffusion::solve_nearby's rule).
    zero_start,
    // Leave the column inactive and untouched: the caller sets its solution.
    skip,
};

// The step both CG loops share: per column the step length rz / pq (a
// column whose pq is not positive breaks down and stops), x += alpha p,
// r -= alpha q, rr2 = r . r after, and the stopping test against the
// right-hand side's norm bn. Returns whether a column is still active.
inline bool cg3_step(bool active[3], const double rz[3], const double pq[3], const double bn[3], double tolerance,
                     const Field& p, const Field& q, Field& x, Field& r, double rr2[3]) {
    const std::size_t n = x.size() / 3;
    double alpha[3] = {0, 0, 0};
    for (int c = 0; c < 3; ++c) {
        if (active[c] && !(pq[c] > 0)) active[c] = false;  // breakdown (not for an SPD A)
        if (active[c]) alpha[c] = rz[c] / pq[c];
    }
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) {
            const std::size_t j = 3 * i + c;
            x[j] += alpha[c] * p[j];
            r[j] -= alpha[c] * q[j];
            rr2[c] += r[j] * r[j];
        }
    for (int c = 0; c < 3; ++c)
        if (active[c] && !(rr2[c] > tolerance * tolerance * bn[c])) active[c] = false;
    return active[0] || active[1] || active[2];
}

// Preconditioned CG on the three columns in lockstep, each column with its own
// step lengths and its own stopping test (a column that has converged keeps
// its iterate: its step lengths are zero from then on). x holds the start.
// product(v, out): out = A v; precondition(r, z): z = P^-1 r, or Unpreconditioned.
// Every reduction is a sequential loop in vertex order, per column. Returns
// which columns have a zero right-hand side.
template <class Product, class Precondition>
std::array<bool, 3> pcg3(Product&& product, Precondition&& precondition, const Field& b, Field& x, ZeroRhs zero_rhs,
                         double tolerance = kTolerance) {
    constexpr bool plain = std::is_same<std::decay_t<Precondition>, Unpreconditioned>::value;
    const std::size_t N = b.size(), n = N / 3;
    Field r(N), z(plain ? 0 : N), p(N), q(N);
    const Field& zr = plain ? r : z;  // the preconditioned residual
    product(x, q);
    for (std::size_t i = 0; i < N; ++i) r[i] = b[i] - q[i];
    if constexpr (!plain) precondition(r, z);
    p = zr;
    double bn[3] = {0, 0, 0}, rr[3] = {0, 0, 0}, rz[3] = {0, 0, 0};
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) {
            const std::size_t j = 3 * i + c;
            bn[c] += b[j] * b[j];
            rr[c] += r[j] * r[j];
            rz[c] += r[j] * zr[j];
        }
    bool active[3];
    std::array<bool, 3> zero{};
    for (int c = 0; c < 3; ++c) {
        active[c] = rr[c] > tolerance * tolerance * bn[c];
        zero[c] = bn[c] == 0;
        if (zero[c]) {
            if (zero_rhs == ZeroRhs::skip) active[c] = false;
            else
                for (std::size_t i = 0; i < n; ++i) x[3 * i + c] = 0;
        }
    }
    for (int it = 0; it < kMaxIterations && (active[0] || active[1] || active[2]); ++it) {
        product(p, q);
        double pq[3] = {0, 0, 0};
        for (std::size_t i = 0; i < n; ++i)
            for (int c = 0; c < 3; ++c) pq[c] += p[3 * i + c] * q[3 * i + c];
        double rr2[3] = {0, 0, 0};
        if (!cg3_step(active, rz, pq, bn, tolerance, p, q, x, r, rr2)) break;
        double rz2[3] = {rr2[0], rr2[1], rr2[2]};  // r . r when unpreconditioned
        if constexpr (!plain) {
            precondition(r, z);
            rz2[0] = rz2[1] = rz2[2] = 0;
            for (std::size_t i = 0; i < n; ++i)
                for (int c = 0; c < 3; ++c) rz2[c] += r[3 * i + c] * z[3 * i + c];
        }
        double beta[3] = {0, 0, 0};
        for (int c = 0; c < 3; ++c)
            if (active[c]) { beta[c] = rz2[c] / rz[c]; rz[c] = rz2[c]; }
        for (std::size_t i = 0; i < n; ++i)
            for (int c = 0; c < 3; ++c) p[3 * i + c] = zr[3 * i + c] + beta[c] * p[3 * i + c];
    }
    return zero;
}

// CG preconditioned by symmetric Gauss-Seidel, in Eisenstat's form. With
// A = D - E - E^T (E: the strict lower off-diagonal weights) and the split
// preconditioner S = (D - E) D^-1/2, CG runs on the SPD system
//   S^-1 A S^-T y = S^-1 b,  x = S^-T y,
// and since A = (D - E) + (D - E^T) - D, a product with S^-1 A S^-T is one
// forward and one backward sweep, no separate product with A:
//   w = D^1/2 v;  t = (D - E^T)^-1 w;  u = (D - E)^-1 (w - D t);  result D^1/2 (t + u).
// The three columns run in lockstep, each with its own step lengths and its
// own stopping test on the transformed residual (a converged column keeps its
// iterate: its steps are zero from then on).
struct Sweeps {
    const Operator& op;
    std::vector<double> sqrt_d, inv_sqrt_d;
    explicit Sweeps(const Operator& o) : op(o), sqrt_d(o.diag.size()), inv_sqrt_d(o.diag.size()) {
        for (std::size_t i = 0; i < o.diag.size(); ++i) {
            sqrt_d[i] = std::sqrt(o.diag[i]);
            inv_sqrt_d[i] = 1.0 / sqrt_d[i];
        }
    }
    // u = (D - E)^-1 w (u may not alias w)
    void forward(const double* W, double* U) const {
        const std::size_t n = op.diag.size();
        const std::uint32_t *start = op.adj_start.data(), *upper = op.upper.data(), *adj = op.adj.data();
        const double* off = op.off.data();
        for (std::size_t i = 0; i < n; ++i) {
            double sx = W[3 * i], sy = W[3 * i + 1], sz = W[3 * i + 2];
            for (std::uint32_t k = start[i]; k < upper[i]; ++k) {
                const double* uj = U + 3 * static_cast<std::size_t>(adj[k]);
                sx += off[k] * uj[0];
                sy += off[k] * uj[1];
                sz += off[k] * uj[2];
            }
            const double di = op.inv_diag[i];
            U[3 * i] = sx * di;
            U[3 * i + 1] = sy * di;
            U[3 * i + 2] = sz * di;
        }
    }
    // out = S^-1 A S^-T v, i.e. w = D^1/2 v; t = (D - E^T)^-1 w; w -= D t;
    // u = (D - E)^-1 w; out = D^1/2 (t + u), in one backward and one forward
    // sweep (each row's operations are those of the separate passes, in the
    // same order). t, w, u: work buffers. The product of product_fused
    // without the direction update (v is only read then) and without pq.
    void product(const double* V, double* T, double* W, double* U, double* OUT) const {
        double unused[3] = {0, 0, 0};
        product_fused(nullptr, nullptr, const_cast<double*>(V), T, W, U, OUT, unused);
    }
    // The product inside CG (cg3_sgs): first the deferred direction
    // update P = R + beta P (beta null: none, P only read) at each row of the backward
    // sweep, where the row reads its P; then OUT = S^-1 A S^-T P, and
    // pq[c] += P . OUT per column in vertex order, during the forward sweep.
    // Each entry gets the operations of the separate passes, in their order.
    void product_fused(const double* R, const double* beta, double* P, double* T, double* W, double* U, double* OUT,
                       double pq[3]) const {
        const std::size_t n = op.diag.size();
        const std::uint32_t *start = op.adj_start.data(), *upper = op.upper.data(), *adj = op.adj.data();
        const double* off = op.off.data();
        for (std::size_t i = n; i-- > 0;) {
            if (beta) {
                P[3 * i] = R[3 * i] + beta[0] * P[3 * i];
                P[3 * i + 1] = R[3 * i + 1] + beta[1] * P[3 * i + 1];
                P[3 * i + 2] = R[3 * i + 2] + beta[2] * P[3 * i + 2];
            }
            const double s = sqrt_d[i];
            const double w0 = s * P[3 * i], w1 = s * P[3 * i + 1], w2 = s * P[3 * i + 2];
            double sx = w0, sy = w1, sz = w2;
            for (std::uint32_t k = upper[i]; k < start[i + 1]; ++k) {
                const double* tj = T + 3 * static_cast<std::size_t>(adj[k]);
                sx += off[k] * tj[0];
                sy += off[k] * tj[1];
                sz += off[k] * tj[2];
            }
            const double di = op.inv_diag[i], dd = op.diag[i];
            const double t0 = sx * di, t1 = sy * di, t2 = sz * di;
            T[3 * i] = t0;
            T[3 * i + 1] = t1;
            T[3 * i + 2] = t2;
            W[3 * i] = w0 - dd * t0;
            W[3 * i + 1] = w1 - dd * t1;
            W[3 * i + 2] = w2 - dd * t2;
        }
        for (std::size_t i = 0; i < n; ++i) {
            double sx = W[3 * i], sy = W[3 * i + 1], sz = W[3 * i + 2];
            for (std::uint32_t k = start[i]; k < upper[i]; ++k) {
                const double* uj = U + 3 * static_cast<std::size_t>(adj[k]);
                sx += off[k] * uj[0];
                sy += off[k] * uj[1];
                sz += off[k] * uj[2];
            }
            const double di = op.inv_diag[i], s = sqrt_d[i];
            const double u0 = sx * di, u1 = sy * di, u2 = sz * di;
            U[3 * i] = u0;
            U[3 * i + 1] = u1;
            U[3 * i + 2] = u2;
            const double q0 = s * (T[3 * i] + u0), q1 = s * (T[3 * i + 1] + u1), q2 = s * (T[3 * i + 2] + u2);
            OUT[3 * i] = q0;
            OUT[3 * i + 1] = q1;
            OUT[3 * i + 2] = q2;
            pq[0] += P[3 * i] * q0;
            pq[1] += P[3 * i + 1] * q1;
            pq[2] += P[3 * i + 2] * q2;
        }
    }
    // t = (D - E^T)^-1 w (t may not alias w)
    void backward(const double* W, double* T) const {
        const std::size_t n = op.diag.size();
        const std::uint32_t *start = op.adj_start.data(), *upper = op.upper.data(), *adj = op.adj.data();
        const double* off = op.off.data();
        for (std::size_t i = n; i-- > 0;) {
            double sx = W[3 * i], sy = W[3 * i + 1], sz = W[3 * i + 2];
            for (std::uint32_t k = upper[i]; k < start[i + 1]; ++k) {
                const double* tj = T + 3 * static_cast<std::size_t>(adj[k]);
                sx += off[k] * tj[0];
                sy += off[k] * tj[1];
                sz += off[k] * tj[2];
            }
            const double di = op.inv_diag[i];
            T[3 * i] = sx * di;
            T[3 * i + 1] = sy * di;
            T[3 * i + 2] = sz * di;
        }
    }
};

// pcg3 without a preconditioner (ZeroRhs::skip), on the transformed system of
// solve_sgs_cg, with the passes fused into the sweeps (Sweeps::product_fused):
// the same floating-point operations in the same order as pcg3, so the same
// iterates bit for bit, with two passes over the vectors fewer per iteration.
std::array<bool, 3> cg3_sgs(const Sweeps& sw, Field& t, Field& w, Field& u, const Field& b, Field& x) {
    const std::size_t N = b.size(), n = N / 3;
    const double tolerance = kTolerance;
    Field r(N), p(N), q(N);
    sw.product(x.data(), t.data(), w.data(), u.data(), q.data());
    for (std::size_t i = 0; i < N; ++i) r[i] = b[i] - q[i];
    p = r;
    double bn[3] = {0, 0, 0}, rr[3] = {0, 0, 0}, rz[3] = {0, 0, 0};
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) {
            const std::size_t j = 3 * i + c;
            bn[c] += b[j] * b[j];
            rr[c] += r[j] * r[j];
            rz[c] += r[j] * r[j];
        }
    bool active[3];
    std::array<bool, 3> zero{};
    for (int c = 0; c < 3; ++c) {
        active[c] = rr[c] > tolerance * tolerance * bn[c];
        zero[c] = bn[c] == 0;
        if (zero[c]) active[c] = false;
    }
    double beta[3] = {0, 0, 0};
    bool first = true;
    for (int it = 0; it < kMaxIterations && (active[0] || active[1] || active[2]); ++it) {
        double pq[3] = {0, 0, 0};
        sw.product_fused(r.data(), first ? nullptr : beta, p.data(), t.data(), w.data(), u.data(), q.data(), pq);
        first = false;
        double rr2[3] = {0, 0, 0};
        if (!cg3_step(active, rz, pq, bn, tolerance, p, q, x, r, rr2)) break;
        for (int c = 0; c < 3; ++c) {
            beta[c] = 0;
            if (active[c]) { beta[c] = rr2[c] / rz[c]; rz[c] = rr2[c]; }
        }
        // p = r + beta p: deferred into the next product
    }
    return zero;
}

void solve_sgs_cg(const Operator& op, const Field& b, Field& x) {
    const std::size_t n = op.diag.size(), N = 3 * n;
    const Sweeps sw(op);
    Field w(N), t(N), u(N), y(N), bh(N);
    // y0 = S^T x0 = D^-1/2 (D - E^T) x0
    {
        const std::uint32_t *start = op.adj_start.data(), *upper = op.upper.data(), *adj = op.adj.data();
        const double* off = op.off.data();
        for (std::size_t i = 0; i < n; ++i) {
            double sx = op.diag[i] * x[3 * i], sy = op.diag[i] * x[3 * i + 1], sz = op.diag[i] * x[3 * i + 2];
            for (std::uint32_t k = upper[i]; k < start[i + 1]; ++k) {
                const double* xj = &x[3 * static_cast<std::size_t>(adj[k])];
                sx -= off[k] * xj[0];
                sy -= off[k] * xj[1];
                sz -= off[k] * xj[2];
            }
            y[3 * i] = sx * sw.inv_sqrt_d[i];
            y[3 * i + 1] = sy * sw.inv_sqrt_d[i];
            y[3 * i + 2] = sz * sw.inv_sqrt_d[i];
        }
    }
    // transformed right-hand side bh = S^-1 b = D^1/2 (D - E)^-1 b
    sw.forward(b.data(), u.data());
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) bh[3 * i + c] = sw.sqrt_d[i] * u[3 * i + c];
    const std::array<bool, 3> zero = cg3_sgs(sw, t, w, u, bh, y);
    // x = S^-T y = (D - E^T)^-1 D^1/2 y
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) w[3 * i + c] = sw.sqrt_d[i] * y[3 * i + c];
    sw.backward(w.data(), x.data());
    for (int c = 0; c < 3; ++c)
        if (zero[c])  // zero right-hand side: the solution is zero
            for (std::size_t i = 0; i < n; ++i) x[3 * i + c] = 0;
}

Field rhs_of(const Metrics& m, const std::vector<Vec3>& field) {
    Field b(3 * field.size());
    for (std::size_t i = 0; i < field.size(); ++i) {
        b[3 * i] = field[i].x * m.vertex_area[i];
        b[3 * i + 1] = field[i].y * m.vertex_area[i];
        b[3 * i + 2] = field[i].z * m.vertex_area[i];
    }
    return b;
}

std::vector<Vec3> to_vec3(const Field& x) {
    std::vector<Vec3> out(x.size() / 3);
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = Vec3(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
    for (const Vec3& v : out)
        if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
            throw Error(Status::invalid_mesh, "curvature filter could not be solved (degenerate geometry)");
    return out;
}

Field solve_fresh(const Operator& op, const Metrics& m, const std::vector<Vec3>& field) {
    Field b = rhs_of(m, field);
    // Start from the field itself: the filter keeps its smooth part (L F ~ 0),
    // which is what CG would be slowest to build up, so the first residual
    // -t L F is mostly of high frequency.
    Field x(b.size());
    for (std::size_t i = 0; i < field.size(); ++i) {
        x[3 * i] = field[i].x;
        x[3 * i + 1] = field[i].y;
        x[3 * i + 2] = field[i].z;
    }
    solve_sgs_cg(op, b, x);
    return x;
}

// The operator as an Eigen matrix, for the factorisation.
Eigen::SparseMatrix<double> to_sparse(const Operator& op) {
    const std::size_t n = op.diag.size();
    std::vector<Eigen::Triplet<double>> tr;
    tr.reserve(n + op.adj.size());
    for (std::size_t i = 0; i < n; ++i) {
        for (std::uint32_t k = op.adj_start[i]; k < op.adj_start[i + 1]; ++k)
            tr.emplace_back(static_cast<int>(i), static_cast<int>(op.adj[k]), -op.off[k]);
        tr.emplace_back(static_cast<int>(i), static_cast<int>(i), op.diag[i]);
    }
    Eigen::SparseMatrix<double> A(static_cast<int>(n), static_cast<int>(n));
    A.setFromTriplets(tr.begin(), tr.end());
    return A;
}

using LDLT = Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>;

}  // namespace

struct Diffusion::Impl {
    double t = 0;
    Operator op;
    LDLT chol;
    Ldlt3 solver;  // z = A0^-1 r through chol, three columns at once
    Ldlt3 precond;  // an approximation of it (Ldlt3::Values::preconditioner): solve_nearby's preconditioner
    Field base;  // the filtered vertex normals of the original surface
};

Diffusion::Diffusion(const Surface& s, const Metrics& m, double t) : impl_(new Impl) {
    impl_->t = t;
    impl_->op = make_operator(s, m, t);
    impl_->chol.compute(to_sparse(impl_->op));
    if (impl_->chol.info() != Eigen::Success)
        throw Error(Status::invalid_mesh, "curvature filter could not be factorised (degenerate geometry)");
    impl_->solver.init(impl_->chol, Ldlt3::Arithmetic::divide);
    impl_->precond.init(impl_->chol, Ldlt3::Arithmetic::divide, Ldlt3::Values::preconditioner);
    Field b = rhs_of(m, m.vertex_normal);
    impl_->base = b;
    impl_->solver.solve(b.data(), impl_->base.data());
}
Diffusion::~Diffusion() = default;

std::vector<Vec3> Diffusion::solve(const Metrics& m, const std::vector<Vec3>& field) const {
    Field b = rhs_of(m, field), x(b.size());
    impl_->solver.solve(b.data(), x.data());
    return to_vec3(x);
}

std::vector<Vec3> Diffusion::solve_nearby(const Surface& s, const Metrics& m, const std::vector<Vec3>& field, double t,
                                          double tolerance, const std::vector<Vec3>* start) const {
    // CG on the moved system, preconditioned by the original's factorisation
    // (a few iterations), from the original's filtered normals or the given start.
    // The moved system has its own filter time: the detector's scale follows
    // the area, which the mark changes (solving at the original's time made
    // the embedder's check read salient values the detector does not: a
    // carrier of armadillo off by 10 % of h).
    Operator op = make_operator(s, m, t);
    Field b = rhs_of(m, field);
    Field x = impl_->base;
    if (x.size() != b.size() || op.off.size() != impl_->op.off.size())
        throw Error(Status::internal, "Diffusion::solve_nearby: the surface's connectivity is not the original's");
    if (start && start->size() * 3 == x.size())
        for (std::size_t i = 0; i < start->size(); ++i) {
            x[3 * i] = (*start)[i].x;
            x[3 * i + 1] = (*start)[i].y;
            x[3 * i + 2] = (*start)[i].z;
        }
    pcg3([&](const Field& v, Field& out) { apply(op, v, out); },
         [&](const Field& r, Field& z) { impl_->precond.solve(r.data(), z.data()); }, b, x, ZeroRhs::zero_start, tolerance);
    return to_vec3(x);
}

std::vector<Vec3> diffuse(const Surface& s, const Metrics& m, double t, const std::vector<Vec3>& field) {
    return to_vec3(solve_fresh(make_operator(s, m, t), m, field));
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
                              const Diffusion* nearby, double tolerance, std::vector<Vec3>* filtered) {
    std::vector<Vec3> x = nearby ? nearby->solve_nearby(s, m, m.vertex_normal, sigma * sigma / 4.0, tolerance,
                                                        filtered && !filtered->empty() ? filtered : nullptr)
                                 : diffuse(s, m, sigma * sigma / 4.0, m.vertex_normal);
    if (filtered) *filtered = x;
    return curvature_from_normals(s, m, std::move(x), ref_length);
}

}  // namespace detail
}  // namespace meshmark
