// One reading path (docs/reading.md): on the same suspect, embed's
// verification, detect, recover and the glTF check read the same bits, the
// same p-value and the same decision. Suspects: a marked corpus model, a crop
// of it, a similarity with its vertices and faces reordered, and the unmarked
// original. Skipped when the corpus is absent.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>
#include <string>

#include "internal.hpp"
#include "meshmark/io.hpp"
#include "meshmark/meshmark.hpp"
#ifdef MESHMARK_WITH_GLTF
#include "meshmark/gltf.hpp"
#endif

using namespace meshmark;

namespace {

std::string corpus_path(const std::string& rel) {
    const char* env = std::getenv("MESHMARK_CORPUS");
    const std::string dir = env && *env ? env : std::string(MESHMARK_SOURCE_DIR) + "/../shared/corpus";
    return dir + "/" + rel;
}

// The faces whose centroids lie below the plane x = x_min + keep * (x_max - x_min),
// with the unused vertices dropped and the rest renumbered in order.
Mesh crop_x(const Mesh& m, double keep) {
    double lo = INFINITY, hi = -INFINITY;
    for (std::size_t v = 0; v < m.vertex_count(); ++v) {
        lo = std::min(lo, m.positions[3 * v]);
        hi = std::max(hi, m.positions[3 * v]);
    }
    const double cut = lo + keep * (hi - lo);
    std::vector<long> renumber(m.vertex_count(), -1);
    Mesh out;
    for (std::size_t f = 0; f < m.face_count(); ++f) {
        double cx = 0;
        for (int k = 0; k < 3; ++k) cx += m.positions[3 * m.faces[3 * f + k]] / 3;
        if (cx > cut) continue;
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t v = m.faces[3 * f + k];
            if (renumber[v] < 0) {
                renumber[v] = static_cast<long>(out.positions.size() / 3);
                out.positions.insert(out.positions.end(), &m.positions[3 * v], &m.positions[3 * v] + 3);
            }
            out.faces.push_back(static_cast<std::uint32_t>(renumber[v]));
        }
    }
    return out;
}

// A rotation about z and x, a scale of 1.7 and a shift, with the vertices and
// the faces shuffled (a fixed seed).
Mesh similar_reordered(const Mesh& m) {
    std::mt19937 rng(20261222);
    std::vector<std::uint32_t> perm(m.vertex_count());
    for (std::size_t i = 0; i < perm.size(); ++i) perm[i] = static_cast<std::uint32_t>(i);
    std::shuffle(perm.begin(), perm.end(), rng);
    std::vector<std::uint32_t> inv(perm.size());
    for (std::size_t i = 0; i < perm.size(); ++i) inv[perm[i]] = static_cast<std::uint32_t>(i);
    const double a = 0.7, b = -1.1, s = 1.7;
    Mesh o;
    o.positions.resize(m.positions.size());
    for (std::size_t i = 0; i < perm.size(); ++i) {
        const double* p = &m.positions[3 * perm[i]];
        const double x = std::cos(a) * p[0] - std::sin(a) * p[1], y = std::sin(a) * p[0] + std::cos(a) * p[1];
        const double y2 = std::cos(b) * y - std::sin(b) * p[2], z2 = std::sin(b) * y + std::cos(b) * p[2];
        o.positions[3 * i] = s * x + 4;
        o.positions[3 * i + 1] = s * y2 - 2;
        o.positions[3 * i + 2] = s * z2 + 1;
    }
    std::vector<std::uint32_t> order(m.face_count());
    for (std::size_t f = 0; f < order.size(); ++f) order[f] = static_cast<std::uint32_t>(f);
    std::shuffle(order.begin(), order.end(), rng);
    for (std::uint32_t f : order)
        for (int k = 0; k < 3; ++k) o.faces.push_back(inv[m.faces[3 * f + k]]);
    return o;
}

// What each reader makes of a suspect.
struct Readings {
    Report verification, detection, recovery, gltf;
    bool recover_refused = false;
};

Readings read_all(const Mesh& suspect, const Record& rec) {
    Readings r;
    // embed's verification: the call the closed loop makes on its analysis
    // of the marked surface.
    detail::Analyzed a;
    a.surface = detail::build_surface(suspect);
    a.metrics = detail::compute_metrics(a.surface);
    detail::analyze_with_metrics(a, rec.params, detail::reference_length_for(a.metrics, rec));
    r.verification = detail::read_mark(a, rec, detail::ReadingOptions::verification()).report;
    r.detection = detect(suspect, rec);
    try {
        r.recovery = recover(suspect, rec).report;
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::not_detected) << e.what();
        r.recover_refused = true;
    }
#ifdef MESHMARK_WITH_GLTF
    const gltf::AssetReport g = gltf::detect_surface(suspect, rec.to_json());
    EXPECT_EQ(g.meshes.size(), 1u);
    if (!g.meshes.empty()) r.gltf = g.meshes[0].report;
#else
    r.gltf = r.detection;
#endif
    return r;
}

void expect_alike(const Report& x, const Report& y, const std::string& what) {
    EXPECT_EQ(x.bits, y.bits) << what;
    EXPECT_EQ(x.p_value, y.p_value) << what;
    EXPECT_EQ(x.detected, y.detected) << what;
    EXPECT_EQ(x.carrier_bits, y.carrier_bits) << what;
}

void expect_one_reading(const Mesh& suspect, const Record& rec, const std::string& name) {
    const Readings r = read_all(suspect, rec);
    expect_alike(r.verification, r.detection, name + ": embed's verification against detect");
    expect_alike(r.gltf, r.detection, name + ": the glTF check against detect");
    // recover refuses exactly where detect's reading does not locate the mark.
    EXPECT_EQ(r.recover_refused, !r.detection.detected && r.detection.ber > 0) << name;
    if (!r.recover_refused) expect_alike(r.recovery, r.detection, name + ": recover against detect");
}

struct Marked {
    Mesh original, marked;
    Record record;
};

Marked mark(const std::string& rel) {
    Marked mk;
    mk.original = io::Document::read(corpus_path(rel)).mesh();
    EmbedOptions eo;
    eo.seed = 7;
    EmbedResult res = embed(mk.original, eo);
    mk.marked = mk.original;
    mk.marked.positions = res.positions;
    mk.record = res.record;
    return mk;
}

const char* kModel = "classic/correspondence/kitten.obj";  // a development model (tools/meshmark_eval/splits.py)

bool have_corpus() {
    struct stat st;
    return stat(corpus_path(kModel).c_str(), &st) == 0;
}

}  // namespace

TEST(OneReading, AllReadersAgreeOnEachSuspect) {
    if (!have_corpus()) GTEST_SKIP() << "corpus model missing: " << corpus_path(kModel);
    const Marked mk = mark(kModel);
    const Report on_mark = detect(mk.marked, mk.record);
    ASSERT_TRUE(on_mark.detected);
    EXPECT_EQ(on_mark.bits, mk.record.bits);
    expect_one_reading(mk.marked, mk.record, "the marked model");
    expect_one_reading(crop_x(mk.marked, 0.8), mk.record, "a crop to 80 % of its width");
    expect_one_reading(similar_reordered(mk.marked), mk.record, "a similarity with vertices and faces reordered");
    const Report on_original = detect(mk.original, mk.record);
    EXPECT_FALSE(on_original.detected);
    expect_one_reading(mk.original, mk.record, "the unmarked original");
}

TEST(OneReading, RecoverDecidesAsDetectOnACrop) {
    // Before the one reading path, recover read a single analysis without the
    // scale rounds and refused crops detect reported detected; now its report
    // is detect's and it recovers what it reads.
    if (!have_corpus()) GTEST_SKIP() << "corpus model missing: " << corpus_path(kModel);
    const Marked mk = mark(kModel);
    const Mesh crop = crop_x(mk.marked, 0.8);
    const Report d = detect(crop, mk.record);
    if (!d.detected) GTEST_SKIP() << "the crop is not detected: nothing to recover";
    const RecoverResult r = recover(crop, mk.record);
    expect_alike(r.report, d, "recover's report on the crop");
    EXPECT_EQ(r.positions.size(), crop.positions.size());
}
