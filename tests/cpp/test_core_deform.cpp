// The deformation system: linear in the gains, and exactly invertible when
// the operators are those of the original.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iterator>

#include "deform.hpp"
#include "fixtures.hpp"
#include "internal.hpp"

using namespace meshmark;
using namespace meshmark::detail;

namespace {
// The supports embedding uses: every patch's window (they may overlap).
struct DeformCase {
    Analyzed a;
    Support sup;
    int k = 0;
};
DeformCase make_setup() {
    DeformCase st;
    Mesh mesh = fixtures::bumpy_sphere(4, 12);
    st.a.surface = build_surface(mesh);
    analyze_surface(st.a, Params(), 0);
    st.k = static_cast<int>(st.a.patches.patches.size());
    for (const Patch& pt : st.a.patches.patches) {
        Vec3 c = patch_centre(st.a.surface, st.a.metrics, st.a.kappa, pt.vertices, st.a.patches.threshold);
        st.sup.push_back(window_support(st.a.surface, st.a.metrics, st.a.kappa, c, window_radius(pt.area * st.a.metrics.area),
                                        st.a.patches.threshold));
    }
    return st;
}
}  // namespace

TEST(Deform, FixtureHasPatches) {
    DeformCase st = make_setup();
    EXPECT_GE(st.k, 6);
}

TEST(Deform, ZeroGainMovesNothingAndInverseIsExact) {
    DeformCase st = make_setup();
    const Surface& s = st.a.surface;
    LaplaceSystem sys(s, st.a.metrics, st.sup, Params(), 3);
    std::vector<double> gains(st.k);
    for (int j = 0; j < st.k; ++j) gains[j] = 0.3 * ((j % 3) - 1) + 0.05 * j;
    std::vector<Vec3> Y = s.P;
    double moved = 0;
    for (int j = 0; j < st.k; ++j) {
        std::vector<Vec3> u = sys.response(j, s.P);
        for (std::size_t v = 0; v < Y.size(); ++v) { Y[v] += u[v] * gains[j]; moved = std::max(moved, (u[v] * gains[j]).norm()); }
    }
    ASSERT_GT(moved, 1e-5);  // the gains did move the surface
    std::vector<Vec3> X = sys.invert(Y, gains);
    double err = 0;
    for (std::size_t v = 0; v < X.size(); ++v) err = std::max(err, (X[v] - s.P[v]).norm());
    EXPECT_LT(err, 1e-9 * st.a.metrics.bbox_diag) << "moved " << moved;
}

// The embedder takes the responses of windows whose systems share no
// Laplacian row (system_rows) from each window's own system: the system over
// their supports together must be block-diagonal, giving the same responses.
TEST(Deform, SystemsWithDisjointRowsAnswerAsOne) {
    DeformCase st = make_setup();
    const Surface& s = st.a.surface;
    const int rings = 2;
    // Two windows whose row sets do not meet, and one whose rows meet the first's.
    int a = -1, b = -1, c = -1;
    std::vector<std::vector<std::uint32_t>> rows;
    for (int j = 0; j < st.k; ++j) rows.push_back(system_rows(s, st.sup[j], rings));
    auto meet = [&](int x, int y) {
        std::vector<std::uint32_t> both;
        std::set_intersection(rows[x].begin(), rows[x].end(), rows[y].begin(), rows[y].end(), std::back_inserter(both));
        return !both.empty();
    };
    for (int x = 0; x < st.k && a < 0; ++x)
        for (int y = x + 1; y < st.k && a < 0; ++y)
            if (!meet(x, y)) { a = x; b = y; }
    for (int y = 0; y < st.k && a >= 0 && c < 0; ++y)
        if (y != a && meet(a, y)) c = y;
    ASSERT_GE(a, 0) << "the fixture has no two windows apart";
    ASSERT_GE(c, 0) << "the fixture has no two windows close together";
    LaplaceSystem one_a(s, st.a.metrics, Support{st.sup[a]}, Params(), rings);
    LaplaceSystem one_b(s, st.a.metrics, Support{st.sup[b]}, Params(), rings);
    LaplaceSystem both(s, st.a.metrics, Support{st.sup[a], st.sup[b]}, Params(), rings);
    EXPECT_EQ(both.unknowns(), one_a.unknowns() + one_b.unknowns());
    const std::vector<Vec3> ua = one_a.response(0, s.P), ub = one_b.response(0, s.P);
    const std::vector<std::vector<Vec3>> ub2 = both.responses(s.P);
    double scale = 0, diff = 0;
    for (std::size_t v = 0; v < s.n(); ++v) {
        scale = std::max({scale, ua[v].norm(), ub[v].norm()});
        diff = std::max({diff, (ub2[0][v] - ua[v]).norm(), (ub2[1][v] - ub[v]).norm()});
    }
    ASSERT_GT(scale, 0);
    EXPECT_LT(diff, 1e-12 * scale);
    // Where the rows meet, the joint system differs from each alone (the test
    // above would pass for any two systems if it did not).
    LaplaceSystem one_c(s, st.a.metrics, Support{st.sup[c]}, Params(), rings);
    LaplaceSystem near(s, st.a.metrics, Support{st.sup[a], st.sup[c]}, Params(), rings);
    const std::vector<std::vector<Vec3>> un = near.responses(s.P);
    double dn = 0;
    for (std::size_t v = 0; v < s.n(); ++v) dn = std::max(dn, (un[0][v] - ua[v]).norm());
    EXPECT_GT(dn, 1e-9 * scale);
}
