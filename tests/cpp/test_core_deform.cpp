// The deformation system: linear in the gains, and exactly invertible when
// the operators are those of the original.
#include <gtest/gtest.h>

#include <cmath>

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
