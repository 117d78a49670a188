// The asset-level detection decision (docs/method.md section 6): one test per
// record entry, chosen from vertex and face counts before any bit is read, and
// the verdict on the entries' p-values combined over the number of entries
// (Simes; Bonferroni when entries share a seed).
// Assets are built here from two corpus meshes (spot, bunny), each its own
// glTF mesh; skipped when the corpus is absent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "meshmark/gltf.hpp"
#include "meshmark/io.hpp"
#include "test_gltf_util.hpp"

using namespace meshmark;

namespace {

// A .glb with one glTF mesh (one TRIANGLES primitive) per input mesh; mesh i
// is shifted by `shift` * i along x so the meshes do not overlap.
std::string asset_of(const std::vector<Mesh>& meshes, double shift) {
    gltf_test::Builder b;
    for (std::size_t i = 0; i < meshes.size(); ++i) {
        std::vector<float> p(meshes[i].positions.size());
        for (std::size_t k = 0; k < p.size(); ++k)
            p[k] = static_cast<float>(meshes[i].positions[k] + (k % 3 == 0 ? shift * static_cast<double>(i) : 0.0));
        tinygltf::Primitive pr;
        pr.mode = TINYGLTF_MODE_TRIANGLES;
        pr.attributes["POSITION"] = b.floats(p, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
        pr.indices = b.indices(meshes[i].faces);
        b.mesh("part" + std::to_string(i), {pr});
    }
    return b.glb();
}

std::vector<Mesh> two_corpus_meshes() {
    std::string d = gltf_test::corpus_dir();
    if (d.empty()) return {};
    return {io::Document::read(d + "/classic/alecjacobson/spot.obj").mesh(),
            io::Document::read(d + "/classic/libigl/bunny.off").mesh()};
}

gltf::AssetEmbedResult embed(const std::string& in, int nbits, std::uint64_t seed) {
    gltf::AssetEmbedOptions eo;
    eo.embed.nbits = nbits;
    eo.embed.seed = seed;
    eo.embed.carriers = nbits;  // one carrier per bit: p = 2^-nbits when read in full, as the tests below count
    eo.embed.global_layer = false;  // the asset's correction over the patches' exact p-values (the global layer's are tested apart)
    return gltf::embed_memory(in.data(), in.size(), eo, gltf::Format::glb);
}

// With MESHMARK_GLTF_TEST_OUT set, the assets and records are left there
// (to run other builds' `meshmark detect` on them).
void keep(const std::string& name, const std::string& bytes) {
    const char* d = std::getenv("MESHMARK_GLTF_TEST_OUT");
    if (d && *d) std::ofstream(std::string(d) + "/" + name, std::ios::binary) << bytes;
}

// The rules every asset report must satisfy, whatever the asset.
void expect_consistent(const gltf::AssetReport& d) {
    std::vector<double> p;
    std::size_t tests = 0;
    for (const auto& m : d.meshes) {
        EXPECT_LE(m.tests, 1u) << "entry " << m.entry;
        tests += m.tests;
        p.push_back(m.report.p_value);
        EXPECT_EQ(m.detected, m.tests == 1 && m.p_value_corrected <= d.alpha) << "entry " << m.entry;
        EXPECT_GE(m.p_value_corrected, m.report.p_value) << "entry " << m.entry;
        if (m.detected) EXPECT_TRUE(d.detected) << "an entry is claimed but not the asset";
    }
    EXPECT_EQ(d.tests, tests);
    // the asset's p-value, computed here from the sorted raw p-values
    std::sort(p.begin(), p.end());
    const double n = static_cast<double>(p.size());
    double expect = 1;
    for (std::size_t i = 0; i < p.size(); ++i)
        expect = std::min(expect, d.independent ? n / static_cast<double>(i + 1) * p[i] : n * p[i]);
    EXPECT_DOUBLE_EQ(d.overall.p_value, expect);
    // the verdict is the asset's p-value against the threshold
    EXPECT_EQ(d.detected, d.overall.p_value <= d.alpha);
    EXPECT_EQ(d.overall.detected, d.detected);
    EXPECT_EQ(d.overall.verdict, d.tests > 0 ? verdict_of(d.overall.p_value, d.alpha) : "not found");
}

// The faces [begin, end) of a mesh with the vertices they use, in first-use order.
Mesh faces_of(const Mesh& m, std::size_t begin, std::size_t end) {
    Mesh out;
    std::vector<std::int64_t> to(m.vertex_count(), -1);
    for (std::size_t f = begin; f < end; ++f)
        for (int c = 0; c < 3; ++c) {
            const std::uint32_t v = m.faces[3 * f + static_cast<std::size_t>(c)];
            if (to[v] < 0) {
                to[v] = static_cast<std::int64_t>(out.vertex_count());
                out.positions.insert(out.positions.end(), &m.positions[3 * v], &m.positions[3 * v] + 3);
            }
            out.faces.push_back(static_cast<std::uint32_t>(to[v]));
        }
    return out;
}

}  // namespace

// An 11-bit mark on 11 carriers read in full gives p = 1/1584 = 6.3e-4 per
// mesh (the keyed patterns of 11 carriers with 4 to 7 ones; docs/method.md
// §6). With two entries whose seeds differ, both read in full, the Simes
// p-value is max(p) = 6.3e-4: detected. With the first mesh marked and the
// second the unmarked original, the asset's p-value is 2/1584 = 1.3e-3: not detected
// (the code before this test called that asset detected, any mesh detected,
// while reporting that p-value). With the seeds made equal the entries are
// not independent and Bonferroni applies: 1.3e-3, not detected either.
TEST(GltfDecision, TheVerdictIsTheCorrectedPValue) {
    std::vector<Mesh> ms = two_corpus_meshes();
    if (ms.empty()) GTEST_SKIP() << "corpus not found (set MESHMARK_CORPUS)";
    std::string in = asset_of(ms, 3.0);
    gltf::AssetEmbedResult r = embed(in, 11, 11);
    keep("decision10.glb", in);
    keep("decision10.marked.glb", r.output);
    keep("decision10.record.json", r.record_json);
    ASSERT_EQ(r.meshes.size(), 2u);
    ASSERT_TRUE(r.meshes[0].marked) << r.meshes[0].reason;
    ASSERT_TRUE(r.meshes[1].marked) << r.meshes[1].reason;
    const double p10 = 1.0 / 1584;  // one pattern of the 1584 an 11-carrier key may be

    gltf::AssetReport d = gltf::detect_memory(r.output.data(), r.output.size(), r.record_json);
    expect_consistent(d);
    ASSERT_EQ(d.meshes.size(), 2u);
    EXPECT_TRUE(d.independent);
    for (const auto& m : d.meshes) {
        EXPECT_EQ(m.matched_mesh, m.record_mesh);
        EXPECT_EQ(m.chosen_by, "index");
        EXPECT_FALSE(m.tolerant_weld);
        EXPECT_EQ(m.tests, 1u);
        EXPECT_EQ(m.report.ber, 0.0);
        EXPECT_NEAR(m.report.p_value, p10, 1e-15);
        EXPECT_NEAR(m.p_value_corrected, p10, 1e-15);  // Hochberg: both at or below alpha / 1
        EXPECT_TRUE(m.detected);
    }
    EXPECT_NEAR(d.overall.p_value, p10, 1e-15);
    EXPECT_TRUE(d.detected);
    nlohmann::json j = nlohmann::json::parse(d.to_json());
    EXPECT_EQ(j["detected"], true);
    EXPECT_EQ(j["overall"]["entries"], 2);
    EXPECT_EQ(j["overall"]["tests"], 2);
    EXPECT_EQ(j["overall"]["correction"], "simes-hochberg");
    EXPECT_EQ(j["meshes"][0]["tests"], 1);
    EXPECT_EQ(j["meshes"][0]["mesh_detected"], true);
    EXPECT_EQ(j["meshes"][0]["meshes_considered"], 2);

    // the second mesh back to its unmarked original
    gltf::Asset marked = gltf::Asset::read_memory(r.output.data(), r.output.size());
    Mesh marked0 = marked.meshes()[0].surface;
    std::string half = asset_of({marked0, ms[1]}, 3.0);
    keep("decision10.half.glb", half);
    gltf::AssetReport dh = gltf::detect_memory(half.data(), half.size(), r.record_json);
    expect_consistent(dh);
    EXPECT_TRUE(dh.meshes[0].report.detected);   // the mesh alone passes its own test ...
    EXPECT_NEAR(dh.meshes[0].report.p_value, p10, 1e-15);
    EXPECT_GT(dh.meshes[1].report.p_value, 2 * p10);
    EXPECT_NEAR(dh.overall.p_value, 2 * p10, 1e-15);  // ... but it was one of two tests
    EXPECT_FALSE(dh.meshes[0].detected);
    EXPECT_FALSE(dh.detected);
    // recovery acts on the asset's decision: nothing detected, nothing restored
    try {
        gltf::recover_memory(half.data(), half.size(), r.record_json, gltf::Format::glb);
        ADD_FAILURE() << "recovered an asset that is not detected";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::not_detected);
    }

    // equal seeds: Bonferroni. A format 6 record's seed cannot be edited (the
    // pattern derives from it, so the edit is refused): the second mesh is
    // marked alone with the first entry's seed, and both marks go in one asset.
    nlohmann::ordered_json rec = nlohmann::ordered_json::parse(r.record_json);
    Record first = Record::from_json(rec["entries"][0]["record"].dump());
    {
        Record second = Record::from_json(rec["entries"][1]["record"].dump());
        second.seed = first.seed;
        nlohmann::ordered_json edited = rec;
        edited["entries"][1]["record"] = nlohmann::ordered_json::parse(second.to_json());
        EXPECT_THROW(gltf::detect_memory(r.output.data(), r.output.size(), edited.dump()), Error);
    }
    Mesh shifted = ms[1];
    for (std::size_t k = 0; k < shifted.positions.size(); k += 3) shifted.positions[k] += 3.0;  // where asset_of put it
    const std::string alone = asset_of({shifted}, 0.0);
    gltf::AssetEmbedResult r1 = embed(alone, 11, first.seed);
    ASSERT_TRUE(r1.meshes.at(0).marked) << r1.meshes[0].reason;
    const Mesh marked1 = gltf::Asset::read_memory(r1.output.data(), r1.output.size()).meshes()[0].surface;
    const std::string both = asset_of({marked0, marked1}, 0.0);
    rec["entries"][1]["record"] = nlohmann::ordered_json::parse(r1.record_json)["entries"][0]["record"];
    std::string same_seed = rec.dump();
    gltf::AssetReport db = gltf::detect_memory(both.data(), both.size(), same_seed);
    expect_consistent(db);
    EXPECT_FALSE(db.independent);
    EXPECT_NEAR(db.overall.p_value, 2 * p10, 1e-15);
    EXPECT_NEAR(db.meshes[1].p_value_corrected, 2 * p10, 1e-15);
    EXPECT_FALSE(db.detected);
    EXPECT_EQ(nlohmann::json::parse(db.to_json())["overall"]["correction"], "bonferroni");
}

// At 12 bits the same asset is detected (p = 2/3498 = 5.7e-4), also with
// its meshes reordered (the choice follows the counts, not the index) and
// with one mesh removed; the unmarked input is not. The mesh each entry is
// tested on does not change when the record's embedded bits are inverted
// (the choice never looks at bits), and then nothing is detected.
TEST(GltfDecision, OneTestPerEntryChosenBlindToTheBits) {
    std::vector<Mesh> ms = two_corpus_meshes();
    if (ms.empty()) GTEST_SKIP() << "corpus not found (set MESHMARK_CORPUS)";
    std::string in = asset_of(ms, 3.0);
    gltf::AssetEmbedResult r = embed(in, 12, 11);
    ASSERT_TRUE(r.meshes[0].marked) << r.meshes[0].reason;
    ASSERT_TRUE(r.meshes[1].marked) << r.meshes[1].reason;

    gltf::AssetReport d = gltf::detect_memory(r.output.data(), r.output.size(), r.record_json);
    expect_consistent(d);
    EXPECT_TRUE(d.detected);
    EXPECT_EQ(d.overall.ber, 0.0);
    EXPECT_NEAR(d.overall.p_value, 1.0 / 3498, 1e-15);  // Simes: both read in full (12 carriers, keys of 4-8 ones)
    EXPECT_EQ(d.tests, 2u);

    gltf::AssetReport d0 = gltf::detect_memory(in.data(), in.size(), r.record_json);
    expect_consistent(d0);
    EXPECT_FALSE(d0.detected);

    // reordered: mesh 1 of the file is the marked mesh 0 and vice versa
    {
        tinygltf::Model m = gltf_test::load(r.output);
        std::swap(m.meshes[0], m.meshes[1]);
        for (auto& node : m.nodes)
            if (node.mesh >= 0) node.mesh = 1 - node.mesh;
        std::string sw = gltf_test::write_glb(m);
        gltf::AssetReport ds = gltf::detect_memory(sw.data(), sw.size(), r.record_json);
        expect_consistent(ds);
        EXPECT_TRUE(ds.detected);
        ASSERT_EQ(ds.meshes.size(), 2u);
        EXPECT_EQ(ds.meshes[0].matched_mesh, 1);
        EXPECT_EQ(ds.meshes[1].matched_mesh, 0);
        EXPECT_EQ(ds.meshes[0].chosen_by, "counts");
        EXPECT_EQ(ds.overall.ber, 0.0);
    }
    // the second mesh removed: its entry is tested on the remaining mesh
    // (one test, not detected there), the first entry still detects the asset
    {
        tinygltf::Model m = gltf_test::load(r.output);
        m.meshes.pop_back();
        m.nodes.pop_back();
        m.scenes[0].nodes.pop_back();
        std::string one = gltf_test::write_glb(m);
        gltf::AssetReport d1 = gltf::detect_memory(one.data(), one.size(), r.record_json);
        expect_consistent(d1);
        EXPECT_TRUE(d1.detected);
        EXPECT_EQ(d1.meshes[1].matched_mesh, 0);
        EXPECT_EQ(d1.meshes[1].tests, 1u);
        EXPECT_FALSE(d1.meshes[1].detected);
    }
    // the same record with every embedded bit inverted (mask and per-patch
    // bit, so the payload is the same and the checksum is rewritten by
    // Record::to_json): the keyed pattern is no longer the one derived from
    // the record's commitment (format 6, docs/claims.md), so the asset
    // record is refused, naming the field
    nlohmann::ordered_json rec = nlohmann::ordered_json::parse(r.record_json);
    for (auto& e : rec["entries"]) {
        Record core = Record::from_json(e["record"].dump());
        for (char& c : core.mask) c = c == '1' ? '0' : '1';
        for (auto& pt : core.patches) pt.embedded = 1 - pt.embedded;
        e["record"] = nlohmann::ordered_json::parse(core.to_json());
    }
    std::string inverted = rec.dump();
    try {
        gltf::detect_memory(r.output.data(), r.output.size(), inverted);
        ADD_FAILURE() << "an inverted record was read";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::invalid_record);
        EXPECT_NE(std::string(e.what()).find("'embedded' disagrees with the key derived"), std::string::npos) << e.what();
    }
}

// The graded verdict: detected at p <= alpha, probable up to 10 alpha, else
// not found; `detected` is the first grade alone.
TEST(GltfDecision, TheGradedVerdictOfAPValue) {
    EXPECT_STREQ(verdict_of(1e-3, 1e-3), "detected");
    EXPECT_STREQ(verdict_of(1.0001e-3, 1e-3), "probable");
    EXPECT_STREQ(verdict_of(1.35e-3, 1e-3), "probable");  // the LOD of issue 20
    EXPECT_STREQ(verdict_of(1e-2, 1e-3), "probable");
    EXPECT_STREQ(verdict_of(1.0001e-2, 1e-3), "not found");
    EXPECT_STREQ(verdict_of(0.5, 0.05), "probable");
    EXPECT_STREQ(verdict_of(1.0, 0.05), "not found");

    std::vector<Mesh> ms = two_corpus_meshes();
    if (ms.empty()) GTEST_SKIP() << "corpus not found (set MESHMARK_CORPUS)";
    std::string in = asset_of(ms, 3.0);
    gltf::AssetEmbedResult r = embed(in, 12, 11);
    ASSERT_TRUE(r.meshes[0].marked && r.meshes[1].marked);
    gltf::AssetReport d = gltf::detect_memory(r.output.data(), r.output.size(), r.record_json);
    ASSERT_TRUE(d.detected);
    EXPECT_EQ(d.overall.verdict, "detected");
    DetectOptions o;
    o.alpha = d.overall.p_value / 2;  // the same reading just above a stricter threshold
    gltf::AssetReport strict = gltf::detect_memory(r.output.data(), r.output.size(), r.record_json, o);
    EXPECT_FALSE(strict.detected);
    EXPECT_EQ(strict.overall.verdict, "probable");
    EXPECT_NE(strict.to_json().find("\"verdict\":\"probable\""), std::string::npos);
    gltf::AssetReport none = gltf::detect_memory(in.data(), in.size(), r.record_json);
    EXPECT_EQ(none.overall.verdict, verdict_of(none.overall.p_value, none.alpha));
}

// A tool that writes each primitive of a mesh as a mesh of its own (trimesh's
// .glb export): the recorded mesh is found as the run of consecutive meshes
// whose summed counts are the record's, read as one surface (one test).
TEST(GltfDecision, AMeshSplitIntoMeshesIsReadAsOne) {
    std::vector<Mesh> ms = two_corpus_meshes();
    if (ms.empty()) GTEST_SKIP() << "corpus not found (set MESHMARK_CORPUS)";
    std::string in = asset_of(ms, 3.0);
    gltf::AssetEmbedResult r = embed(in, 12, 11);
    ASSERT_TRUE(r.meshes[0].marked && r.meshes[1].marked);
    gltf::Asset marked = gltf::Asset::read_memory(r.output.data(), r.output.size());
    const Mesh& spot = marked.meshes()[0].surface;
    const std::size_t nf = spot.face_count();
    std::vector<Mesh> split = {faces_of(spot, 0, nf / 3), faces_of(spot, nf / 3, 2 * nf / 3),
                               faces_of(spot, 2 * nf / 3, nf), marked.meshes()[1].surface};
    std::string suspect = asset_of(split, 0.0);
    gltf::AssetReport d = gltf::detect_memory(suspect.data(), suspect.size(), r.record_json);
    expect_consistent(d);
    ASSERT_EQ(d.meshes.size(), 2u);
    EXPECT_EQ(d.meshes[0].matched_mesh, 0);
    EXPECT_EQ(d.meshes[0].run, 3u);
    EXPECT_EQ(d.meshes[0].tests, 1u);
    EXPECT_EQ(d.meshes[0].report.ber, 0.0) << d.meshes[0].report.bits;
    EXPECT_EQ(d.meshes[1].matched_mesh, 3);  // bunny, by its counts
    EXPECT_EQ(d.meshes[1].run, 1u);
    EXPECT_TRUE(d.detected);
    EXPECT_EQ(d.overall.ber, 0.0);
    // the unmarked original split the same way: the same choice, not detected
    gltf::Asset orig = gltf::Asset::read_memory(in.data(), in.size());
    const Mesh& ospot = orig.meshes()[0].surface;
    std::vector<Mesh> osplit = {faces_of(ospot, 0, nf / 3), faces_of(ospot, nf / 3, 2 * nf / 3),
                                faces_of(ospot, 2 * nf / 3, nf), orig.meshes()[1].surface};
    std::string unmarked = asset_of(osplit, 0.0);
    gltf::AssetReport d0 = gltf::detect_memory(unmarked.data(), unmarked.size(), r.record_json);
    expect_consistent(d0);
    EXPECT_EQ(d0.meshes[0].run, 3u);
    EXPECT_FALSE(d0.detected);
}
