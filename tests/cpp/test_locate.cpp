// Window placement under a change of pose (locate.cpp, docs/method.md §5): a
// limb bent at a joint keeps its vertex order, and the windows on the bent
// half are read at the record's vertex indices, not where one similarity
// would put them.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <vector>

#include "fixtures.hpp"
#include "meshmark/meshmark.hpp"

using namespace meshmark;

namespace {

// An ellipsoid (radii 1, 3, 1) with 8 Gaussian bumps in two rings near each
// end and a smooth middle: 18 significant patches, none near y = 0.
Mesh bumpy_limb() {
    Mesh m = fixtures::icosphere(5);
    struct Bump {
        double c[3], h, w;
    };
    std::vector<Bump> bumps;
    for (int k = 0; k < 16; ++k) {
        const double y = (k < 8 ? 1.0 : -1.0) * (1.6 + 0.5 * (k % 2));
        const double rho = std::sqrt(std::max(0.0, 1 - y * y / 9));
        const double az = 2 * M_PI * (k % 8) / 8 + 0.3 * (k % 2) + (k < 8 ? 0.0 : 0.2);
        bumps.push_back({{rho * std::cos(az), y, rho * std::sin(az)}, 0.10 + 0.03 * (k % 3), 0.26 + 0.03 * (k % 4)});
    }
    for (std::size_t i = 0; i < m.vertex_count(); ++i) {
        double* p = &m.positions[3 * i];
        const double q[3] = {p[0], 3 * p[1], p[2]};
        const double n[3] = {q[0], q[1] / 9, q[2]};  // the ellipsoid's normal direction
        const double ln = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        double d = 0;
        for (const Bump& b : bumps) {
            double e2 = 0;
            for (int k = 0; k < 3; ++k) e2 += (q[k] - b.c[k]) * (q[k] - b.c[k]);
            d += b.h * std::exp(-e2 / (b.w * b.w));
        }
        for (int k = 0; k < 3; ++k) p[k] = q[k] + d * n[k] / ln;
    }
    return m;
}

// Coordinates (u, v) of the upper half turned by `deg`, the angle blended
// smoothly over |y| < band: u' = c u - s v, v' = s u + c v.
Mesh blended_turn(const Mesh& in, double deg, double band, int u, int v) {
    Mesh m = in;
    for (std::size_t i = 0; i < m.vertex_count(); ++i) {
        double* p = &m.positions[3 * i];
        const double t = std::min(1.0, std::max(0.0, (p[1] + band) / (2 * band)));
        const double a = deg * M_PI / 180 * t * t * (3 - 2 * t);
        const double pu = p[u], pv = p[v];
        p[u] = std::cos(a) * pu - std::sin(a) * pv;
        p[v] = std::sin(a) * pu + std::cos(a) * pv;
    }
    return m;
}

// The upper half turned by `deg` about the x axis: a bent joint in the
// featureless middle.
Mesh bent(const Mesh& in, double deg, double band = 0.4) { return blended_turn(in, deg, band, 1, 2); }

// The upper half twisted by `deg` about the long (y) axis: every upper bump
// turns about the axis by the same small angle, which no similarity fitted
// to the lower half follows.
Mesh twisted(const Mesh& in, double deg, double band = 0.4) { return blended_turn(in, -deg, band, 0, 2); }

// The same surface with its vertices and faces in another order.
Mesh reordered(const Mesh& m, unsigned seed) {
    std::mt19937 rng(seed);
    std::vector<std::uint32_t> perm(m.vertex_count()), inv(m.vertex_count());
    std::iota(perm.begin(), perm.end(), 0u);
    std::shuffle(perm.begin(), perm.end(), rng);  // new index -> old index
    for (std::size_t i = 0; i < perm.size(); ++i) inv[perm[i]] = static_cast<std::uint32_t>(i);
    Mesh out;
    for (std::uint32_t v : perm) out.positions.insert(out.positions.end(), &m.positions[3 * v], &m.positions[3 * v + 3]);
    std::vector<std::uint32_t> fo(m.face_count());
    std::iota(fo.begin(), fo.end(), 0u);
    std::shuffle(fo.begin(), fo.end(), rng);
    for (std::uint32_t f : fo)
        for (int k = 0; k < 3; ++k) out.faces.push_back(inv[m.faces[3 * f + k]]);
    return out;
}

// The limb marked with the tests' payload and seed.
struct MarkedLimb {
    Mesh m, marked;
    EmbedOptions eo;
    EmbedResult r;
};
MarkedLimb marked_limb() {
    MarkedLimb k;
    k.m = bumpy_limb();
    k.eo.bits = "101100111000";
    k.eo.seed = 21;
    k.r = embed(k.m, k.eo);
    k.marked = k.m;
    k.marked.positions = k.r.positions;
    return k;
}

}  // namespace

TEST(Locate, BentLimbReadsAtTheRecordsVertices) {
    const MarkedLimb k = marked_limb();
    const Mesh& m = k.m;
    const EmbedOptions& eo = k.eo;
    const EmbedResult& r = k.r;
    const Mesh& marked = k.marked;
    const Report plain = detect(marked, r.record);
    EXPECT_EQ(plain.ber, 0.0);
    EXPECT_EQ(plain.hinted, 0u) << "unposed: every window where the registration puts it";
    // One similarity fits one half; before the vertex-order placement the
    // windows of the other half were read where that half used to be (BER 1
    // at each of these angles, measured with the library at 619cc98).
    // Windows in the bend itself change their values (30 deg: 4 of 16
    // carriers read the other bit), so the decision is asked of most angles,
    // and every angle must read far better than the BER 1 of before.
    int detected = 0;
    for (double deg : {30.0, 60.0, 90.0}) {
        const Report rep = detect(bent(marked, deg), r.record);
        detected += rep.detected;
        EXPECT_LE(rep.ber_read, 0.25) << deg << " deg: " << rep.to_json();
        EXPECT_LE(rep.ber, 0.25) << deg << " deg: " << rep.to_json();
        EXPECT_GE(rep.hinted, 4u) << deg << " deg";
        // never marked, bent alike: the windows go to the same vertices and read nothing
        const Report un = detect(bent(m, deg), r.record);
        EXPECT_FALSE(un.detected) << deg << " deg: " << un.to_json();
    }
    EXPECT_GE(detected, 2);
    // A reordered copy puts the record's indices at unrelated vertices: the
    // placement must not take them (it reads through the registration, as before).
    const Report perm = detect(reordered(marked, 4), r.record);
    EXPECT_EQ(perm.hinted, 0u);
    EXPECT_EQ(perm.bits, eo.bits) << perm.to_json();
    EXPECT_EQ(detect(reordered(bent(marked, 60), 4), r.record).hinted, 0u);
}

TEST(Locate, SmallTwistReadsAtTheRecordsVertices) {
    // A twist of a few degrees carries the upper windows by a fraction of a
    // window radius: below the 0.3 r beyond which the placement used to take
    // the record's vertices, yet far enough for the values to move (ARAP twist
    // on the goal models: BER 0 in 0 of 36 trials, windows 0.05-0.27 r off).
    // Measured with the 0.3 r rule: 6, 8, 10 deg read 3-4 of 16 carriers
    // unread or wrong (BER 0.083-0.167); every window at its vertex reads all 16.
    const MarkedLimb k = marked_limb();
    const std::size_t carriers = k.r.record.patches.size();
    for (double deg : {6.0, 8.0, 10.0}) {
        const Report rep = detect(twisted(k.marked, deg), k.r.record);
        EXPECT_EQ(rep.ber, 0.0) << deg << " deg: " << rep.to_json();
        EXPECT_EQ(rep.carriers_correct, carriers) << deg << " deg: " << rep.carrier_bits;
        EXPECT_GE(rep.hinted, carriers / 2) << deg << " deg: the twisted half's windows at their vertices";
        EXPECT_TRUE(rep.detected) << deg << " deg";
        // never marked, twisted alike: the same placement reads nothing
        const Report un = detect(twisted(k.m, deg), k.r.record);
        EXPECT_FALSE(un.detected) << deg << " deg: " << un.to_json();
    }
    // The marked file, transformed or reordered, reads as the embedder
    // verified it: no window moved off the registration's placement.
    EXPECT_EQ(detect(k.marked, k.r.record).hinted, 0u);
    EXPECT_EQ(detect(reordered(twisted(k.marked, 8), 4), k.r.record).hinted, 0u);
}
