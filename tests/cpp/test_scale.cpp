// The same surface at a finer sampling keeps its capacity (docs/scale.md):
// the closed loop's gain bounds follow the sampling density.
#include <gtest/gtest.h>

#include <string>

#include "fixtures.hpp"
#include "meshmark/meshmark.hpp"

using namespace meshmark;

namespace {

// The generated surface at 10 k vertices carries 12 bits; at 164 k, a fixed
// bound on the gains left some 1-patches short of their rise and the mesh
// was refused. With the bounds in the density's unit it carries them too.
TEST(Scale, FineSamplingCarriesTwelveBits) {
    const Mesh fine = fixtures::bumpy_sphere(7, 16);
    ASSERT_GT(fine.vertex_count(), 160000u);
    EmbedOptions eo;
    eo.seed = 9;
    eo.bits = "101100111000";
    EmbedResult r = embed(fine, eo);
    EXPECT_GE(r.psnr, 70.0);
    EXPECT_GE(r.record.patches.size(), eo.bits.size());
    Mesh marked = fine;
    marked.positions = r.positions;
    Report rep = detect(marked, r.record);
    EXPECT_TRUE(rep.detected);
    EXPECT_EQ(rep.bits, eo.bits);
    EXPECT_EQ(rep.ber, 0.0);
}

}  // namespace
