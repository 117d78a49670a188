// The fast paths of the stages give the results of the plain algorithms they
// replace, bit for bit: patch distances by the bucket search (and its Dijkstra
// fallback) against a textbook Dijkstra, and the three-column LDLT solves
// against Eigen's own solve and the column-by-column substitution.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <queue>
#include <random>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include "fixtures.hpp"
#include "internal.hpp"
#include "ldlt3.hpp"
#include "textbook_distances.hpp"

using namespace meshmark;
using namespace meshmark::detail;

namespace {
void expect_same_distances(const Mesh& mesh) {
    Analyzed a;
    a.surface = build_surface(mesh);
    analyze_surface(a, Params(), 0);
    ASSERT_GE(a.patches.patches.size(), 3u);
    const auto ref = testref::textbook_distances(a.surface, a.metrics, a.patches);
    ASSERT_EQ(a.G.size(), ref.size());
    for (std::size_t i = 0; i < ref.size(); ++i)
        for (std::size_t j = 0; j < ref.size(); ++j)
            EXPECT_EQ(std::memcmp(&a.G[i][j], &ref[i][j], sizeof(double)), 0) << i << " " << j;
}
}  // namespace

TEST(Paths, PatchDistancesAreDijkstrasBitForBit) { expect_same_distances(fixtures::bumpy_sphere(5, 16)); }

TEST(Paths, PatchDistancesWithWidelySpreadEdgeLengths) {
    // A few vertices pulled far out make edges a million times the mean: the
    // bucket search gives up for the sources whose labels would need too many
    // buckets and Dijkstra takes over; the distances must not change.
    Mesh m = fixtures::bumpy_sphere(5, 16);
    for (std::size_t v = 0; v < m.vertex_count(); v += 997)
        for (int c = 0; c < 3; ++c) m.positions[3 * v + c] *= 1e6;
    expect_same_distances(m);
}

TEST(Paths, Ldlt3MatchesEigenAndTheColumnSolve) {
    // A = M + t L of the fixture (the curvature filter's system).
    Mesh mesh = fixtures::bumpy_sphere(4, 12);
    Surface s = build_surface(mesh);
    Metrics m = compute_metrics(s);
    const std::size_t n = s.n();
    const double t = 0.01;
    std::vector<Eigen::Triplet<double>> tr;
    for (std::size_t i = 0; i < n; ++i) {
        double d = m.vertex_area[i];
        for (std::uint32_t k = s.adj_start[i]; k < s.adj_start[i + 1]; ++k) {
            double w = t * m.cot_weight[s.edge_of_adj[k]];
            d += w;
            tr.emplace_back(static_cast<int>(i), static_cast<int>(s.adj[k]), -w);
        }
        tr.emplace_back(static_cast<int>(i), static_cast<int>(i), d);
    }
    Eigen::SparseMatrix<double> A(static_cast<int>(n), static_cast<int>(n));
    A.setFromTriplets(tr.begin(), tr.end());
    Ldlt3::Factor chol(A);
    ASSERT_EQ(chol.info(), Eigen::Success);
    // A right-hand side with exact zeros (as the deformation's are, away from the patches).
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> ud(-1, 1);
    std::vector<double> r(3 * n);
    for (std::size_t i = 0; i < 3 * n; ++i) r[i] = (i / 3) % 5 == 0 || i % 7 == 0 ? 0.0 : ud(rng);

    // Eigen's solve, column by column.
    Eigen::MatrixXd R(n, 3);
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) R(static_cast<Eigen::Index>(i), c) = r[3 * i + c];
    Eigen::MatrixXd Z = chol.solve(R);
    std::vector<double> z(3 * n);
    Ldlt3(chol, Ldlt3::Arithmetic::eigen).solve(r.data(), z.data());
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) {
            const double e = Z(static_cast<Eigen::Index>(i), c);
            EXPECT_EQ(std::memcmp(&z[3 * i + c], &e, sizeof(double)), 0) << i << " " << c;
        }

    // The column-by-column substitution with divisions by D.
    const auto& L = chol.matrixL().nestedExpression();
    const auto& D = chol.vectorD();
    const auto& P = chol.permutationP().indices();
    const auto& Pinv = chol.permutationPinv().indices();
    std::vector<double> y(3 * n), want(3 * n);
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) y[3 * static_cast<std::size_t>(P[i]) + c] = r[3 * i + c];
    for (std::size_t j = 0; j < n; ++j)
        for (int p = L.outerIndexPtr()[j]; p < L.outerIndexPtr()[j + 1]; ++p)
            for (int c = 0; c < 3; ++c) y[3 * static_cast<std::size_t>(L.innerIndexPtr()[p]) + c] -= L.valuePtr()[p] * y[3 * j + c];
    for (std::size_t j = 0; j < n; ++j)
        for (int c = 0; c < 3; ++c) y[3 * j + c] /= D[static_cast<Eigen::Index>(j)];
    for (std::size_t j = n; j-- > 0;)
        for (int c = 0; c < 3; ++c) {
            double acc = y[3 * j + c];
            for (int p = L.outerIndexPtr()[j]; p < L.outerIndexPtr()[j + 1]; ++p)
                acc -= L.valuePtr()[p] * y[3 * static_cast<std::size_t>(L.innerIndexPtr()[p]) + c];
            y[3 * j + c] = acc;
        }
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) want[3 * static_cast<std::size_t>(Pinv[i]) + c] = y[3 * i + c];
    Ldlt3(chol, Ldlt3::Arithmetic::divide).solve(r.data(), z.data());
    EXPECT_EQ(std::memcmp(z.data(), want.data(), sizeof(double) * z.size()), 0);
}
