// The global layer (docs/method.md §8): its statistic's invariances, the
// mark through both layers, the decision under H0, old records.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include <nlohmann/json.hpp>

#include "fixtures.hpp"
#include "global_layer.hpp"
#include "internal.hpp"
#include "record_edit.hpp"
#include "tuning.hpp"

using namespace meshmark;
using namespace meshmark::detail;

namespace {

struct Stats {
    std::vector<double> edges, means;
};

Stats stats_of(const Mesh& m, const std::vector<double>* edges = nullptr) {
    const Surface s = build_surface(m);
    const RadialFrame f = radial_frame(s.P, s.T);
    Stats out;
    out.edges = edges ? *edges : radial_edges(s.P, s.T, f);
    out.means = bin_means(s.P, s.T, f, out.edges);
    return out;
}

double max_difference(const std::vector<double>& a, const std::vector<double>& b) {
    double d = 0;
    for (std::size_t i = 0; i < a.size(); ++i) d = std::max(d, std::fabs(a[i] - b[i]));
    return d;
}

// Rotation about (1, 2, 2)/3 by 0.7 rad, scale 2.5, a translation, and the
// vertices and faces in reverse order.
Mesh similar_reordered(const Mesh& m) {
    const double ax[3] = {1 / 3.0, 2 / 3.0, 2 / 3.0}, c = std::cos(0.7), s = std::sin(0.7);
    double R[3][3];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) R[i][j] = (i == j ? c : 0) + (1 - c) * ax[i] * ax[j];
    R[0][1] -= s * ax[2]; R[1][0] += s * ax[2];
    R[0][2] += s * ax[1]; R[2][0] -= s * ax[1];
    R[1][2] -= s * ax[0]; R[2][1] += s * ax[0];
    const std::size_t n = m.vertex_count();
    Mesh out;
    out.positions.resize(3 * n);
    for (std::size_t v = 0; v < n; ++v)
        for (int i = 0; i < 3; ++i) {
            double x = 0;
            for (int j = 0; j < 3; ++j) x += R[i][j] * m.positions[3 * v + j];
            out.positions[3 * (n - 1 - v) + i] = 2.5 * x + (i + 1) * 0.3;
        }
    for (std::size_t f = m.face_count(); f-- > 0;)
        for (int k = 0; k < 3; ++k) out.faces.push_back(static_cast<std::uint32_t>(n - 1 - m.faces[3 * f + k]));
    return out;
}

// One round of 1-to-4 midpoint subdivision: the same surface, four times the triangles.
Mesh midpoint_subdivided(const Mesh& m) {
    Mesh out = m;
    out.faces.clear();
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
    auto at = [&](std::uint32_t a, std::uint32_t b) {
        const auto key = std::make_pair(std::min(a, b), std::max(a, b));
        auto it = mid.find(key);
        if (it != mid.end()) return it->second;
        const std::uint32_t v = static_cast<std::uint32_t>(out.positions.size() / 3);
        for (int k = 0; k < 3; ++k) out.positions.push_back(0.5 * (m.positions[3 * a + k] + m.positions[3 * b + k]));
        mid[key] = v;
        return v;
    };
    for (std::size_t f = 0; f < m.face_count(); ++f) {
        const std::uint32_t a = m.faces[3 * f], b = m.faces[3 * f + 1], c = m.faces[3 * f + 2];
        const std::uint32_t ab = at(a, b), bc = at(b, c), ca = at(c, a);
        for (std::uint32_t t : {a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca}) out.faces.push_back(t);
    }
    return out;
}

// A bumpy ellipsoid: a sphere's distances to the centre are too alike for
// radial bins (each bin narrower than a triangle), models' are not.
Mesh ellipsoid() {
    Mesh m = fixtures::bumpy_sphere(5, 16);
    for (std::size_t v = 0; v < m.vertex_count(); ++v) {
        m.positions[3 * v] *= 1.6;
        m.positions[3 * v + 2] *= 0.6;
    }
    return m;
}

EmbedResult marked(const Mesh& m, std::uint64_t seed) {
    EmbedOptions o;
    o.seed = seed;
    o.bits = "101100111000";
    return embed(m, o);
}

}  // namespace

TEST(GlobalLayer, StatisticIgnoresSimilarityAndOrder) {
    const Mesh m = ellipsoid();
    const Stats a = stats_of(m);
    const Stats b = stats_of(similar_reordered(m), &a.edges);
    EXPECT_LT(max_difference(a.means, b.means), 1e-9);
    const Stats c = stats_of(similar_reordered(m));
    EXPECT_LT(max_difference(a.edges, c.edges), 1e-9);
}

TEST(GlobalLayer, StatisticIgnoresResampling) {
    // Midpoint subdivision keeps the surface and redraws every sample: the
    // area integrals move by their quadrature error only, far below the
    // pair differences the embedder writes (targets of 2e-4 and more).
    const Mesh m = ellipsoid();
    const Stats a = stats_of(m);
    const Stats b = stats_of(midpoint_subdivided(m), &a.edges);
    double pair = 0;
    for (std::size_t j = 0; 2 * j + 1 < a.means.size(); ++j)
        pair = std::max(pair, std::fabs((b.means[2 * j] - a.means[2 * j]) - (b.means[2 * j + 1] - a.means[2 * j + 1])));
    EXPECT_LT(pair, 2e-5);
}

TEST(GlobalLayer, BothLayersReadAndRecover) {
    const Mesh m = ellipsoid();
    const EmbedResult r = marked(m, 11);
    ASSERT_TRUE(r.record.global.present());
    EXPECT_GE(r.psnr, 70.0);
    Mesh w = m;
    w.positions = r.positions;
    const Report rep = detect(w, r.record);
    EXPECT_TRUE(rep.detected);
    EXPECT_TRUE(rep.global_layer);
    EXPECT_EQ(rep.ber, 0.0);
    EXPECT_EQ(rep.global_carriers_read, r.record.global.carriers());
    EXPECT_EQ(rep.global_carriers_correct, r.record.global.carriers());
    EXPECT_DOUBLE_EQ(rep.p_value, std::min(1.0, 2 * std::min(rep.local_p_value, rep.global_p_value)));
    EXPECT_EQ(Record::from_json(r.record.to_json()).to_json(), r.record.to_json());
    const RecoverResult back = recover(w, r.record);
    EXPECT_TRUE(back.report.global_layer);
    EXPECT_GE(psnr(m, back.positions.data()), 90.0);
}

TEST(GlobalLayer, UnmarkedOriginalReadsNothing) {
    const Mesh m = ellipsoid();
    const EmbedResult r = marked(m, 11);
    const Report rep = detect(m, r.record);
    EXPECT_FALSE(rep.detected);
    EXPECT_EQ(rep.global_carriers_read, 0u);  // every pair exactly the original's: no sign
    EXPECT_EQ(rep.global_p_value, 1.0);
}

TEST(GlobalLayer, OtherKeysAgreeByChance) {
    // The reading does not depend on the key; over keys, the agreements of
    // a fixed reading are Bin(24, 1/2), so the p-value is exact.
    const Mesh m = ellipsoid();
    const EmbedResult r = marked(m, 11);
    Mesh w = m;
    w.positions = r.positions;
    const GlobalReading read = read_global(build_surface(w), r.record);
    ASSERT_EQ(read.read, 24);
    // The signs the pairs read (what the reading is before any key).
    std::string sign = read.bits;
    for (std::size_t j = 0; j < sign.size(); ++j) sign[j] = static_cast<char>('0' + ((sign[j] - '0') ^ (r.record.global.mask[j] - '0')));
    GlobalLayer other = r.record.global;
    const int trials = 4000;
    int significant = 0;
    double total = 0;
    for (int k = 0; k < trials; ++k) {
        key_carriers(1000 + k, static_cast<int>(other.carriers()), static_cast<int>(r.record.bits.size()), other);
        int correct = 0;
        for (std::size_t j = 0; j < sign.size(); ++j)
            correct += ((sign[j] - '0') ^ (other.mask[j] - '0')) == r.record.bits[other.code_bit[j]] - '0';
        total += correct;
        significant += binomial_tail_half(24, correct) <= 1e-2;
    }
    EXPECT_NEAR(total / trials, 12.0, 0.25);
    // p <= 1e-2 means 19 or more of 24 (P(Bin(24, 1/2) >= 19) = 0.0033; >= 18 is 0.0113).
    EXPECT_LE(significant, static_cast<int>(0.0033 * trials + 4 * std::sqrt(0.0033 * trials)));
}

// The layer cannot be dropped from a record (its measurements are part of
// the commitment the keys come from, docs/claims.md); a mark made without
// it reads the patches alone.
TEST(GlobalLayer, RecordWithoutTheLayerReadsThePatchesAlone) {
    const Mesh m = ellipsoid();
    const EmbedResult r = marked(m, 11);
    nlohmann::json j = nlohmann::json::parse(r.record.to_json());
    j.erase("global");
    record_edit::expect_refused(j, "disagrees with the key derived");
    EmbedOptions o;
    o.seed = 11;
    o.bits = "101100111000";
    o.global_layer = false;
    const EmbedResult local = embed(m, o);
    const Record old = Record::from_json(local.record.to_json());
    EXPECT_FALSE(old.global.present());
    Mesh w = m;
    w.positions = local.positions;
    const Report rep = detect(w, old);
    EXPECT_FALSE(rep.global_layer);
    EXPECT_EQ(rep.p_value, rep.local_p_value);
    EXPECT_EQ(nlohmann::json::parse(rep.to_json()).count("global"), 0u);
}

TEST(GlobalLayer, DamagedLayerIsRefused) {
    const Mesh m = ellipsoid();
    const EmbedResult r = marked(m, 11);
    nlohmann::json j = nlohmann::json::parse(r.record.to_json());
    nlohmann::json e = j;
    e["global"]["edges"][3] = e["global"]["edges"][2];
    record_edit::expect_refused(e, "global: 'edges'");
    e = j;
    e["global"]["code_bits"][0] = 99;
    record_edit::expect_refused(e, "global: 'code_bits'");
    e = j;
    e["global"]["stats"].erase(std::size_t{0});
    record_edit::expect_refused(e, "'stats' in global");
}

TEST(GlobalLayer, TargetPsnrIsSharedByBothLayers) {
    // The patches mark at the target + 3 dB, the global layer takes the
    // rest: the total keeps the target and both layers read.
    const Mesh m = ellipsoid();
    EmbedOptions o;
    o.seed = 11;
    o.bits = "101100111000";
    o.target_psnr = 71;
    const EmbedResult r = embed(m, o);
    ASSERT_TRUE(r.record.global.present());
    EXPECT_GE(r.psnr, 71.0);
    Mesh w = m;
    w.positions = r.positions;
    const Report rep = detect(w, r.record);
    EXPECT_TRUE(rep.detected);
    EXPECT_EQ(rep.global_carriers_correct, r.record.global.carriers());
    EXPECT_EQ(rep.carriers_correct, r.record.patches.size());
    o.global_layer = false;
    EXPECT_FALSE(embed(m, o).record.global.present());
}

TEST(GlobalLayer, InverseIsExactWhereTheSlopeIsSteep) {
    // A layer written by hand with offset slopes up to about +-0.9 along the
    // normals: the map is injective, but a fixed point contracts by only
    // about 0.9 a round there (8 rounds of X = Y - offset(X): 98.7 dB);
    // recovery's per-vertex Newton root undoes it (203 dB).
    const Mesh m = ellipsoid();
    const Surface s = build_surface(m);
    const RadialFrame f = radial_frame(s.P, s.T);
    GlobalLayer g;
    g.edges = radial_edges(s.P, s.T, f);
    g.centre[0] = f.centre.x;
    g.centre[1] = f.centre.y;
    g.centre[2] = f.centre.z;
    g.radius = f.radius;
    g.amplitude.assign(kGlobalBins, 0.0);
    for (int k = 0; k < kGlobalBins; ++k) {
        const double w = g.edges[k + 1] - g.edges[k];
        g.amplitude[k] = (k % 2 ? -0.9 : 0.9) / (1 + 6 * g.edges[k + 1] / w);  // |slope| <= 0.9
    }
    std::vector<double> x = m.positions;
    displace(s, x, g, false);
    const double steepest = largest_fold_slope(s, m.positions, g);
    EXPECT_GT(steepest, 0.6);
    EXPECT_LT(steepest, 0.9);
    EXPECT_LT(psnr(m, x.data()), 80.0);  // a displacement far above what rounding leaves
    displace(s, x, g, true);
    EXPECT_GE(psnr(m, x.data()), 180.0);
}

TEST(GlobalLayer, DemoModelRecoversBothLayers) {
    // The demo model (make demo: bumpy_sphere(6, 20), seed 2026) had steep
    // global profiles: its offset slope reached 3.98, so the map folded and
    // recover stopped at 70.8 dB. Within the fold bound it is undone too.
    const Mesh m = fixtures::bumpy_sphere(6, 20);
    EmbedOptions o;
    o.seed = 2026;
    o.bits = "101100111000";
    const EmbedResult r = embed(m, o);
    ASSERT_TRUE(r.record.global.present());
    EXPECT_GE(r.psnr, 70.0);
    EXPECT_LE(largest_fold_slope(build_surface(m), m.positions, r.record.global), tuning::kGlobalMaxSlope);
    Mesh w = m;
    w.positions = r.positions;
    const RecoverResult back = recover(w, r.record);
    EXPECT_TRUE(back.report.detected);
    EXPECT_EQ(back.report.global_carriers_correct, r.record.global.carriers());
    EXPECT_GE(psnr(m, back.positions.data()), 90.0);
}
