// Each stage on small generated meshes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <random>

#include <nlohmann/json.hpp>

#include "fixtures.hpp"
#include "internal.hpp"
#include "record_edit.hpp"

using namespace meshmark;
using namespace meshmark::detail;

namespace {
Mesh model() { return fixtures::bumpy_sphere(5, 16); }

// Random rotation, uniform scale, translation and a permutation of vertices and faces.
Mesh similar(const Mesh& m, unsigned seed, std::vector<std::uint32_t>* perm_out = nullptr) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> nd;
    double q[4] = {nd(rng), nd(rng), nd(rng), nd(rng)};
    double l = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (double& x : q) x /= l;
    double R[3][3] = {{1 - 2 * (q[2] * q[2] + q[3] * q[3]), 2 * (q[1] * q[2] - q[0] * q[3]), 2 * (q[1] * q[3] + q[0] * q[2])},
                      {2 * (q[1] * q[2] + q[0] * q[3]), 1 - 2 * (q[1] * q[1] + q[3] * q[3]), 2 * (q[2] * q[3] - q[0] * q[1])},
                      {2 * (q[1] * q[3] - q[0] * q[2]), 2 * (q[2] * q[3] + q[0] * q[1]), 1 - 2 * (q[1] * q[1] + q[2] * q[2])}};
    double s = 7.3, t[3] = {3, -20, 11};
    std::vector<std::uint32_t> perm(m.vertex_count());
    std::iota(perm.begin(), perm.end(), 0u);
    std::shuffle(perm.begin(), perm.end(), rng);  // new index -> old index
    std::vector<std::uint32_t> inv(perm.size());
    for (std::size_t i = 0; i < perm.size(); ++i) inv[perm[i]] = static_cast<std::uint32_t>(i);
    Mesh out;
    out.positions.resize(m.positions.size());
    for (std::size_t i = 0; i < perm.size(); ++i) {
        const double* p = &m.positions[3 * perm[i]];
        for (int r = 0; r < 3; ++r) out.positions[3 * i + r] = s * (R[r][0] * p[0] + R[r][1] * p[1] + R[r][2] * p[2]) + t[r];
    }
    std::vector<std::uint32_t> fo(m.face_count());
    std::iota(fo.begin(), fo.end(), 0u);
    std::shuffle(fo.begin(), fo.end(), rng);
    for (std::uint32_t f : fo)
        for (int k = 0; k < 3; ++k) out.faces.push_back(inv[m.faces[3 * f + (k + f) % 3]]);  // also rotate corners
    if (perm_out) *perm_out = perm;
    return out;
}
}  // namespace

TEST(Surface, WeldsSplitVerticesAndDropsBadFaces) {
    // two triangles sharing an edge, with the shared vertices duplicated, plus a
    // degenerate and a duplicate face
    Mesh m;
    m.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0};
    m.faces = {0, 1, 2, 3, 5, 4, 0, 0, 1, 0, 1, 2};
    Surface s = build_surface(m);
    EXPECT_EQ(s.n(), 4u);
    EXPECT_EQ(s.T.size(), 2u);
    EXPECT_EQ(s.dropped_degenerate, 1u);
    EXPECT_EQ(s.dropped_duplicate, 1u);
    EXPECT_EQ(s.welded_of_input[3], s.welded_of_input[1]);
    EXPECT_EQ(s.boundary_edges, 4u);
    EXPECT_EQ(s.components, 1u);
}

// Scans repeat faces, sometimes with the opposite winding; which copy is kept
// enters the vertex normals, so it must not depend on the order of the faces.
TEST(Surface, DuplicateWindingDoesNotDependOnFaceOrder) {
    Mesh m = model();
    const std::size_t nf = m.face_count();
    // face 3 repeated reversed once (tie: the neighbours decide for the
    // original winding), face 11 reversed twice (majority: reversed)
    auto add_reversed = [&](std::size_t f) {
        m.faces.insert(m.faces.end(), {m.faces[3 * f], m.faces[3 * f + 2], m.faces[3 * f + 1]});
    };
    add_reversed(3);
    add_reversed(11);
    add_reversed(11);
    Surface a = build_surface(m);
    Metrics ma = compute_metrics(a);
    EXPECT_EQ(a.dropped_duplicate, 3u);
    std::mt19937 rng(5);
    for (int trial = 0; trial < 4; ++trial) {
        std::vector<std::uint32_t> fo(m.face_count());
        std::iota(fo.begin(), fo.end(), 0u);
        std::shuffle(fo.begin(), fo.end(), rng);
        Mesh r = m;
        r.faces.clear();
        for (std::uint32_t f : fo) r.faces.insert(r.faces.end(), {m.faces[3 * f], m.faces[3 * f + 1], m.faces[3 * f + 2]});
        Surface b = build_surface(r);
        Metrics mb = compute_metrics(b);
        ASSERT_EQ(b.n(), a.n());
        double worst = 0;
        for (std::size_t v = 0; v < a.n(); ++v) worst = std::max(worst, (ma.vertex_normal[v] - mb.vertex_normal[v]).norm());
        EXPECT_LT(worst, 1e-12) << "face order " << trial << " changed a vertex normal";
    }
    // the tie went to the neighbours' winding: face 3's vertices keep the normals of the clean model
    Mesh clean = model();
    Metrics mc = compute_metrics(build_surface(clean));
    for (int k = 0; k < 3; ++k) {
        std::uint32_t v = a.welded_of_input[m.faces[3 * 3 + k]];
        EXPECT_LT((mc.vertex_normal[v] - ma.vertex_normal[v]).norm(), 1e-12);
    }
    (void)nf;
}

TEST(Surface, RejectsNonFiniteAndOutOfRange) {
    Mesh m = model();
    m.positions[3 * 5 + 2] = std::numeric_limits<double>::infinity();
    try {
        build_surface(m);
        FAIL() << "accepted an infinite coordinate";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::invalid_mesh);
        EXPECT_NE(std::string(e.what()).find("vertex 5"), std::string::npos) << e.what();
    }
    m = model();
    m.faces[3 * 7 + 1] = static_cast<std::uint32_t>(m.vertex_count());
    EXPECT_THROW(build_surface(m), Error);
    Mesh empty;
    EXPECT_THROW(build_surface(empty), Error);
}

TEST(Curvature, SimilarityInvariant) {
    Mesh m = model();
    std::vector<std::uint32_t> perm;
    Mesh t = similar(m, 11, &perm);
    Analysis a = analyze(m), b = analyze(t);
    ASSERT_EQ(a.curvature.size(), b.curvature.size());
    double worst = 0;
    for (std::size_t i = 0; i < perm.size(); ++i)
        worst = std::max(worst, std::fabs(b.curvature[i] - a.curvature[perm[i]]) / (1e-12 + a.curvature[perm[i]]));
    // the bounding-box diagonal is not rotation-invariant: curvature is
    // normalised by it (paper), so allow the diagonal's change
    EXPECT_LT(worst, 0.05);
    EXPECT_EQ(a.patches.size(), b.patches.size());
}

TEST(Curvature, BumpsAreMoreCurvedThanTheSphere) {
    Mesh plain = fixtures::icosphere(5);
    Analysis a = analyze(plain);
    double lo = 1e300, hi = 0;
    for (double k : a.curvature) { lo = std::min(lo, k); hi = std::max(hi, k); }
    EXPECT_LT((hi - lo) / hi, 0.1) << "a sphere has nearly constant curvature";
    EXPECT_EQ(a.capacity, 0u) << "and no significant patch";
    Analysis b = analyze(model());
    EXPECT_GE(b.capacity, 12u);
}

TEST(Patches, SizeFilterAndLabels) {
    Analysis a = analyze(model());
    std::size_t labelled = 0;
    for (int l : a.patch_label) labelled += l >= 0;
    std::size_t in_patches = 0;
    for (auto& p : a.patches) {
        EXPECT_GE(p.area, Params().min_patch);
        in_patches += p.vertices.size();
    }
    EXPECT_EQ(labelled, in_patches);
    // the growing area is 30% of the surface; patches are a subset of it
    double total = 0;
    for (auto& p : a.patches) total += p.area;
    EXPECT_LE(total, 0.30 + 1e-9);
    EXPECT_GT(total, 0.05);
}

TEST(Record, RoundTripAndChecksum) {
    EmbedOptions eo;
    eo.bits = "110010101100";
    eo.seed = 3;
    EmbedResult r = embed(model(), eo);
    std::string j = r.record.to_json();
    Record back = Record::from_json(j);
    EXPECT_EQ(back.to_json(), j);
    EXPECT_EQ(back.bits, eo.bits);
    // any change of a value is caught
    std::string edited = j;
    auto pos = edited.find("\"salient\":");
    ASSERT_NE(pos, std::string::npos);
    edited[pos + 11] = edited[pos + 11] == '1' ? '2' : '1';
    try {
        Record::from_json(edited);
        FAIL() << "edited record accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::invalid_record);
        EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos);
    }
    EXPECT_THROW(Record::from_json("{}"), Error);
    EXPECT_THROW(Record::from_json("not json"), Error);
    EXPECT_THROW(Record::from_json(j.substr(0, j.size() / 2)), Error);
}

using record_edit::rechecksum;
void expect_record_refused(const nlohmann::json& j, const char* needle) { record_edit::expect_refused(j, needle); }

// params.deformation: written by every embed, read back; records made
// before it existed (no field) were embedded jointly and are read so.
TEST(Record, DeformationField) {
    EmbedOptions eo;
    eo.seed = 3;
    EmbedResult r = embed(model(), eo);
    EXPECT_EQ(r.record.params.deformation, Deformation::superposed);
    const nlohmann::json j = nlohmann::json::parse(r.record.to_json());
    EXPECT_EQ(j["params"]["deformation"], "superposed");
    EXPECT_EQ(Record::from_json(r.record.to_json()).params.deformation, Deformation::superposed);
    // Without the field (checksum made anew) it reads joint, which the
    // record's commitment does not hold: refused (format 6, docs/claims.md).
    nlohmann::json old = j;
    old["params"].erase("deformation");
    expect_record_refused(old, "disagrees with the key derived");
    nlohmann::json bad = j;
    bad["params"]["deformation"] = "sideways";
    expect_record_refused(bad, "sideways");
}

// patches[i].boundary_clearance: written by every embed (1 on a closed
// model: no boundary in any window), read back; records made before it
// existed read -1 (not known), which the commitment of a format 6 record
// does not hold (refused); outside [0, 1] the record is refused, naming the field.
TEST(Record, BoundaryClearanceField) {
    EmbedOptions eo;
    eo.seed = 3;
    EmbedResult r = embed(model(), eo);
    const nlohmann::json j = nlohmann::json::parse(r.record.to_json());
    for (const auto& p : j["patches"]) EXPECT_EQ(p["boundary_clearance"], 1.0);
    EXPECT_EQ(Record::from_json(r.record.to_json()).patches[0].boundary_clearance, 1.0);
    nlohmann::json old = j;
    for (auto& p : old["patches"]) p.erase("boundary_clearance");
    expect_record_refused(old, "disagrees with the key derived");
    nlohmann::json bad = j;
    bad["patches"][2]["boundary_clearance"] = 1.5;
    expect_record_refused(bad, "boundary_clearance");
}

// A window's shape (docs/method.md §5): recorded for every carrier of a
// mark, read back as no change on the marked mesh moved rigidly and scaled,
// as a change of the stretch where the window is stretched, and as "cannot
// tell" on another connectivity. The record keeps the field, reads records
// without it, and refuses a malformed one by name.
TEST(Record, ShapeOfTheWindows) {
    EmbedOptions eo;
    eo.seed = 3;
    const Mesh m = model();
    EmbedResult r = embed(m, eo);
    Mesh marked = m;
    marked.positions = r.positions;
    const Surface s = build_surface(marked);
    for (const RecordPatch& p : r.record.patches) {
        ASSERT_GT(p.shape_hops, 0);
        ASSERT_GE(p.shape_count, 2);
        EXPECT_LT(shape_change(s, p.centre_vertex, p), 1e-12);
    }
    // a rigid motion and a uniform scale: no change
    Surface moved = s;
    const double c = std::cos(0.7), sn = std::sin(0.7);
    for (Vec3& q : moved.P) q = Vec3(3.5 * (c * q.x - sn * q.y) + 2, 3.5 * (sn * q.x + c * q.y) - 1, 3.5 * q.z + 4);
    // stretched by 8 % along x: the log distances change by up to log 1.08
    Surface stretched = s;
    for (Vec3& q : stretched.P) q.x *= 1.08;
    for (const RecordPatch& p : r.record.patches) {
        EXPECT_LT(shape_change(moved, p.centre_vertex, p), 1e-9);
        const double ch = shape_change(stretched, p.centre_vertex, p);
        EXPECT_GT(ch, 0.005);
        EXPECT_LT(ch, std::log(1.08));
    }
    // another connectivity around the centre: a face split adds a vertex to the window
    const RecordPatch& p0 = r.record.patches[0];
    Mesh split = marked;
    std::uint32_t f = 0;
    for (; f < split.face_count(); ++f)
        if (split.faces[3 * f] == static_cast<std::uint32_t>(p0.centre_vertex)) break;
    ASSERT_LT(f, split.face_count());
    const std::uint32_t a = split.faces[3 * f], b = split.faces[3 * f + 1], cc = split.faces[3 * f + 2];
    const std::uint32_t nv = static_cast<std::uint32_t>(split.vertex_count());
    for (int k = 0; k < 3; ++k)
        split.positions.push_back((split.positions[3 * a + k] + split.positions[3 * b + k] + split.positions[3 * cc + k]) / 3);
    split.faces[3 * f + 2] = nv;
    for (std::uint32_t t : {b, cc, nv, cc, a, nv}) split.faces.push_back(t);
    EXPECT_EQ(shape_change(build_surface(split), p0.centre_vertex, p0), -1.0);

    const nlohmann::json j = nlohmann::json::parse(r.record.to_json());
    for (const auto& p : j["patches"]) EXPECT_EQ(p["shape"]["sums"].size(), static_cast<std::size_t>(RecordPatch::kShapeSums));
    const Record back = Record::from_json(r.record.to_json());
    for (std::size_t i = 0; i < back.patches.size(); ++i) {
        EXPECT_EQ(back.patches[i].shape_hops, r.record.patches[i].shape_hops);
        EXPECT_EQ(back.patches[i].shape_count, r.record.patches[i].shape_count);
        for (int k = 0; k < RecordPatch::kShapeSums; ++k)
            EXPECT_EQ(back.patches[i].shape_sums[k], r.record.patches[i].shape_sums[k]);  // exactly
    }
    nlohmann::json old = j;
    for (auto& p : old["patches"]) p.erase("shape");
    for (const auto& p : Record::from_json(rechecksum(old)).patches) EXPECT_EQ(p.shape_hops, 0);
    nlohmann::json bad = j;
    bad["patches"][1]["shape"]["hops"] = 0;
    expect_record_refused(bad, "hops");
    bad = j;
    bad["patches"][1]["shape"]["sums"].erase(0);
    expect_record_refused(bad, "sums");
    bad = j;
    bad["patches"][1]["shape"]["count"] = 1;
    expect_record_refused(bad, "count");
}

// EmbedOptions::target_psnr: the strongest mark of the ladder h x 1.5^k
// whose PSNR keeps the budget. Checked against the marks at the chosen
// strength and one step above, made directly: the chosen one is the same
// mark, the one above is refused or below the target. A budget above the
// default mark's PSNR gives a weaker mark that keeps it; one below min_psnr
// is an invalid argument. The patches' own ladder: without the global layer
// (test_global_layer.cpp checks the budget shared by both).
TEST(EmbedDetect, TargetPsnrSpendsTheBudget) {
    const Mesh m = model();
    EmbedOptions eo;
    eo.bits = "101100111000";
    eo.seed = 21;
    eo.global_layer = false;
    const EmbedResult plain = embed(m, eo);
    EmbedOptions to = eo;
    to.target_psnr = plain.psnr - 6;
    const EmbedResult r = embed(m, to);
    EXPECT_GE(r.psnr, to.target_psnr);
    EXPECT_GT(r.record.params.h, eo.params.h * 1.4) << "6 dB of budget bought no strength";
    EXPECT_LT(r.psnr, plain.psnr);
    EmbedOptions same = eo;
    same.params.h = r.record.params.h;
    const EmbedResult direct = embed(m, same);
    EXPECT_EQ(direct.positions, r.positions);
    EmbedOptions above = same;
    above.params.h *= 1.5;
    bool refused = false;
    double above_psnr = 0;
    try {
        above_psnr = embed(m, above).psnr;
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::capacity);
        refused = true;
    }
    if (r.record.params.h < eo.params.h * std::pow(1.5, 6) * 0.999) EXPECT_TRUE(refused || above_psnr < to.target_psnr) << above_psnr;
    Mesh marked = m;
    marked.positions = r.positions;
    const Report rep = detect(marked, r.record);
    EXPECT_TRUE(rep.detected);
    EXPECT_EQ(rep.bits, eo.bits);
    // a budget the default strength overspends: weaker, within it
    EmbedOptions weaker = eo;
    weaker.target_psnr = plain.psnr + 2;
    const EmbedResult w = embed(m, weaker);
    EXPECT_GE(w.psnr, weaker.target_psnr);
    EXPECT_LT(w.record.params.h, eo.params.h);
    // below the floor: refused before any work
    EmbedOptions low = eo;
    low.target_psnr = low.params.min_psnr - 1;
    try {
        embed(m, low);
        FAIL() << "target below min_psnr accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::invalid_argument);
        EXPECT_NE(std::string(e.what()).find("target_psnr"), std::string::npos) << e.what();
    }
}

TEST(EmbedDetect, ReadsBackAndSurvivesSimilarity) {
    Mesh m = model();
    EmbedOptions eo;
    eo.bits = "101100111000";
    eo.seed = 21;
    EmbedResult r = embed(m, eo);
    EXPECT_GE(r.psnr, 70.0);
    Mesh marked = m;
    marked.positions = r.positions;
    Report rep = detect(marked, r.record);
    EXPECT_TRUE(rep.detected);
    EXPECT_EQ(rep.bits, eo.bits);
    EXPECT_EQ(rep.ber, 0.0);
    Report sim = detect(similar(marked, 5), r.record);
    EXPECT_EQ(sim.bits, eo.bits) << sim.to_json();
    EXPECT_TRUE(sim.detected);
    // never marked: the original against its own would-be record
    Report un = detect(m, r.record);
    EXPECT_FALSE(un.detected) << un.to_json();
    EXPECT_GE(un.ber, 0.25);
    // the record's embedded pattern is balanced, whatever the payload
    EmbedOptions zeros = eo;
    zeros.bits = "000000000000";
    EmbedResult rz = embed(m, zeros);
    int ones = 0;
    for (auto& p : rz.record.patches) ones += p.embedded;
    int lo = 0, hi = 0;
    pattern_ones_range(static_cast<int>(rz.record.patches.size()), &lo, &hi);
    EXPECT_GE(ones, lo);
    EXPECT_LE(ones, hi);
    EXPECT_GT(lo, 0);
    EXPECT_FALSE(detect(m, rz.record).detected) << "an unmarked mesh reads all zeros";
}

// More carriers than payload bits: the extra carriers carry parity checks
// of the payload (docs/method.md §6), so cutting away the window of the only
// carrier of a payload bit loses a carrier, not the bit.
TEST(EmbedDetect, CarriersOutliveALostWindow) {
    const Mesh m = model();
    EmbedOptions eo;
    eo.seed = 5;
    eo.bits = "101100111000";
    EmbedResult r = embed(m, eo);
    const Record& rec = r.record;
    ASSERT_GT(rec.patches.size(), rec.bits.size()) << "the fixture should have room for extra carriers";
    ASSERT_EQ(rec.parity.size(), rec.patches.size() - rec.bits.size());
    EXPECT_EQ(rec.format_version, 6);
    std::vector<int> count(rec.bits.size() + rec.parity.size(), 0);
    for (const RecordPatch& p : rec.patches) ++count[static_cast<std::size_t>(p.payload_bit)];
    for (int c : count) EXPECT_EQ(c, 1) << "one carrier per code bit";
    // one carrier per bit when asked: no parity
    EmbedOptions one = eo;
    one.carriers = 12;
    EmbedResult r1 = embed(m, one);
    EXPECT_EQ(r1.record.patches.size(), 12u);
    EXPECT_TRUE(r1.record.parity.empty());
    EXPECT_EQ(Record::from_json(r1.record.to_json()).format_version, 6);
    // the carrier of payload bit 0: cut away the far side of its window (a
    // crop through it; its centre stays on the surface)
    int victim = -1;
    for (std::size_t i = 0; i < rec.patches.size() && victim < 0; ++i)
        if (rec.patches[i].payload_bit == 0) victim = static_cast<int>(i);
    ASSERT_GE(victim, 0);
    const RecordPatch& v = rec.patches[victim];
    // a tangent direction of the sphere at the centre (the fixture is centred at the origin)
    double u[3] = {v.centre[1], -v.centre[0], 0};
    if (std::hypot(u[0], u[1]) < 1e-3 * v.radius) { u[0] = 1; u[1] = 0; }
    const double ul = std::hypot(u[0], u[1]);
    u[0] /= ul;
    u[1] /= ul;
    Mesh holed;
    holed.positions = r.positions;
    for (std::size_t f = 0; f < m.face_count(); ++f) {
        double c[3] = {0, 0, 0};
        for (int k = 0; k < 3; ++k)
            for (int d = 0; d < 3; ++d) c[d] += r.positions[3 * m.faces[3 * f + k] + d] / 3;
        double d2 = 0, along = 0;
        for (int d = 0; d < 3; ++d) d2 += (c[d] - v.centre[d]) * (c[d] - v.centre[d]);
        for (int d = 0; d < 2; ++d) along += (c[d] - v.centre[d]) * u[d];
        if (!(d2 < v.radius * v.radius && along > 0.2 * v.radius))
            for (int k = 0; k < 3; ++k) holed.faces.push_back(m.faces[3 * f + k]);
    }
    ASSERT_LT(holed.face_count(), m.face_count());
    Report rep = detect(holed, rec);
    EXPECT_FALSE(rep.per_patch[victim].located) << "a window cut in half is not read: " << rep.to_json();
    EXPECT_EQ(rep.carrier_bits[victim], '?');
    EXPECT_EQ(rep.bits, rec.bits) << rep.to_json();
    EXPECT_EQ(rep.ber, 0.0);
    EXPECT_TRUE(rep.detected);
    EXPECT_LT(rep.carriers_read, rec.patches.size());
}

// The decision's null distribution: a reading fixed, the keyed pattern drawn
// among the balanced ones.
TEST(Decision, BalancedTailIsTheKeysDistribution) {
    EXPECT_DOUBLE_EQ(balanced_tail(12, 6, 12, 6, 0), 1.0);
    EXPECT_NEAR(balanced_tail(12, 6, 12, 6, 12), 1.0 / 924, 1e-12);  // another key, read in full
    EXPECT_NEAR(balanced_tail(12, 6, 12, 0, 6), 1.0, 1e-12);         // all zeros agree in exactly 6
    EXPECT_NEAR(balanced_tail(12, 6, 12, 0, 7), 0.0, 1e-12);
    // keys with 4 to 8 ones of 12 (3498 patterns): another key read in full
    // agrees everywhere with probability 1/3498, below the threshold of 1e-3
    int lo = 0, hi = 0;
    pattern_ones_range(12, &lo, &hi);
    EXPECT_EQ(lo, 4);
    EXPECT_EQ(hi, 8);
    EXPECT_NEAR(pattern_tail(12, 12, 6, 12), 1.0 / 3498, 1e-12);
    EXPECT_NEAR(pattern_tail(12, 12, 0, 9), 0.0, 1e-12);  // all zeros agree in at most 8
    // against a simulation of the key: a reading of 24 carriers, 18 read, 11 ones
    std::mt19937 rng(3);
    const int n = 24, n1 = 12, r = 18, w = 11;
    std::vector<int> reading(n, -1);
    for (int i = 0; i < r; ++i) reading[i] = i < w ? 1 : 0;
    std::vector<int> key(n, 0);
    for (int i = 0; i < n1; ++i) key[i] = 1;
    std::vector<long> at_least(n + 1, 0);
    const int trials = 200000;
    for (int t = 0; t < trials; ++t) {
        std::shuffle(key.begin(), key.end(), rng);
        int agree = 0;
        for (int i = 0; i < n; ++i) agree += reading[i] >= 0 && reading[i] == key[i];
        for (int c = 0; c <= agree; ++c) ++at_least[c];
    }
    for (int c : {9, 12, 14, 16}) {
        const double sim = static_cast<double>(at_least[c]) / trials, exact = balanced_tail(n, n1, r, w, c);
        EXPECT_NEAR(sim, exact, 4 * std::sqrt(exact * (1 - exact) / trials) + 1e-5) << "c = " << c;
    }
}

TEST(EmbedDetect, Deterministic) {
    EmbedOptions eo;
    eo.seed = 99;
    EmbedResult a = embed(model(), eo), b = embed(model(), eo);
    EXPECT_EQ(a.positions, b.positions);
    EXPECT_EQ(a.record.to_json(), b.record.to_json());
    EXPECT_EQ(a.record.bits.size(), 12u);
}

// EmbedOptions::avoid_centres: patches whose window is centred at a listed
// vertex carry no bit, and the mark still reads back in full. Listing every
// patch's centre leaves nothing to carry with: the capacity error.
TEST(EmbedDetect, AvoidedCentresCarryNoBit) {
    EmbedOptions eo;
    eo.seed = 99;
    const Mesh m = model();
    const EmbedResult first = embed(m, eo);
    std::vector<long> avoid;
    for (std::size_t i = 0; i < first.record.patches.size() && avoid.size() < 3; ++i)
        if (first.record.patches[i].centre_vertex >= 0) avoid.push_back(first.record.patches[i].centre_vertex);
    ASSERT_EQ(avoid.size(), 3u);
    eo.avoid_centres = avoid;
    const EmbedResult again = embed(m, eo);
    for (const RecordPatch& rp : again.record.patches)
        EXPECT_EQ(std::find(avoid.begin(), avoid.end(), rp.centre_vertex), avoid.end()) << rp.centre_vertex;
    Mesh marked = m;
    marked.positions = again.positions;
    const Report r = detect(marked, again.record);
    EXPECT_TRUE(r.detected);
    EXPECT_EQ(r.ber, 0.0);
    EXPECT_NE(again.positions, first.positions);

    const Analysis an = analyze(m, eo.params);
    eo.avoid_centres.clear();
    for (long v = 0; v < static_cast<long>(m.vertex_count()); ++v) eo.avoid_centres.push_back(v);
    try {
        embed(m, eo);
        FAIL() << "every centre avoided, yet " << an.capacity << " patches marked";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::capacity);
    }
}

TEST(EmbedDetect, CapacityError) {
    EmbedOptions eo;
    eo.nbits = 200;
    try {
        embed(model(), eo);
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::capacity);
        EXPECT_NE(std::string(e.what()).find("requested"), std::string::npos);
    }
    eo.nbits = 12;
    EXPECT_THROW(embed(fixtures::icosphere(4), eo), Error);
    eo.params.h = 5;
    EXPECT_THROW(embed(model(), eo), Error);
}

TEST(Recover, AboveNinetyDecibels) {
    Mesh m = model();
    EmbedOptions eo;
    eo.seed = 4;
    EmbedResult r = embed(m, eo);
    Mesh marked = m;
    marked.positions = r.positions;
    RecoverResult rr = recover(marked, r.record);
    EXPECT_GE(psnr(m, rr.positions.data()), 90.0);
    EXPECT_GT(psnr(m, rr.positions.data()), r.psnr + 15);
    std::printf("recovered %.1f dB (marked %.1f dB)\n", psnr(m, rr.positions.data()), r.psnr);
    // The marked mesh rotated, scaled, moved and reordered recovers to the
    // original under the same transform (PSNR is relative to the diagonal).
    Mesh moved = similar(marked, 21);
    RecoverResult rm = recover(moved, r.record);
    Mesh target = similar(m, 21);
    std::printf("recovered after similarity + reordering %.1f dB\n", psnr(target, rm.positions.data()));
    // Measured 130.8 and 131.0 dB (2026-12-15; the same before and after each
    // window got its own deformation system): the operators are rebuilt exactly (docs/method.md §7);
    // 110 dB leaves room for other fixtures and flags a return to inexact operators.
    EXPECT_GE(psnr(m, rr.positions.data()), 110.0);
    EXPECT_GE(psnr(target, rm.positions.data()), 110.0);
    // A mark embedded with one system over all the windows (the records
    // before params.deformation) recovers through that system.
    EmbedOptions ej = eo;
    ej.params.deformation = Deformation::joint;
    EmbedResult rj = embed(m, ej);
    ASSERT_EQ(rj.record.params.deformation, Deformation::joint);
    EXPECT_NE(rj.positions, r.positions);
    Mesh marked_j = m;
    marked_j.positions = rj.positions;
    RecoverResult rrj = recover(marked_j, rj.record);
    std::printf("joint deformation: recovered %.1f dB (marked %.1f dB)\n", psnr(m, rrj.positions.data()), rj.psnr);
    EXPECT_GE(psnr(m, rrj.positions.data()), 110.0);
    try {
        recover(m, r.record);
        FAIL() << "recovered an unmarked mesh";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::not_detected);
    }
}
