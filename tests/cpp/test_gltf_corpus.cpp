// glTF path on the real corpus (../shared/corpus or $MESHMARK_CORPUS).
//  - GltfCorpus.ReadMatchesManifest: every .glb/.gltf reads; stored V and F
//    per asset agree with manifest.json (skipped when the corpus is absent).
//  - GltfCorpus.Sweep: only when MESHMARK_GLTF_SWEEP names an output folder
//    (tests/gltf/corpus-check.sh sets it): embed every asset, detect on the
//    output, compare input and output contents, validate with the Khronos
//    validator, re-encode with draco_transcoder at qp 11 and 14 and detect
//    again (detected with BER 0 required, issue #5). Writes one JSON line per
//    asset to <folder>/sweep.jsonl.
//  - GltfCorpus.DracoEinsteinAfterDracoTranscoder: the Draco einstein,
//    marked, through draco_transcoder -qp 14 and 11 (skipped without it).
//    MESHMARK_GLTF_SWEEP_ONLY=substring limits the assets,
//    MESHMARK_GLTF_SWEEP_NBITS=n sets the payload length (default 12).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "meshmark/gltf.hpp"
#include "meshmark/io.hpp"
#include "test_gltf_util.hpp"

using namespace meshmark;

namespace {

struct CorpusAsset {
    std::string path;  // relative
    std::size_t V = 0, F = 0;
};

std::vector<CorpusAsset> corpus_assets(const std::string& dir) {
    std::vector<CorpusAsset> out;
    std::ifstream f(dir + "/manifest.json");
    nlohmann::json j = nlohmann::json::parse(f);
    for (const auto& e : j) {
        std::string p = e["path"].get<std::string>();
        if (!gltf::handles(p)) continue;
        out.push_back({p, e["V"].get<std::size_t>(), e["F"].get<std::size_t>()});
    }
    return out;
}

// What changed between two versions of an asset, read with tinygltf (which
// decodes Draco itself). Non-Draco primitives are compared element by
// element; Draco ones (whose vertex order a re-encode may change) as sets.
struct Diff {
    std::size_t positions_moved = 0;
    std::size_t normals_changed = 0;          // at moved vertices
    std::size_t normals_changed_unmoved = 0;  // must be 0
    std::size_t other_attribute_diffs = 0;    // UV, joints, weights, colours, indices, targets: must be 0
    std::size_t structure_diffs = 0;          // materials, nodes, skins, animations, images...: must be 0
    std::vector<std::string> notes;
};

// Per-vertex text keys of a primitive's attributes (all but `skip`), for
// comparing vertex sets whose order may differ.
std::vector<std::string> element_keys(const tinygltf::Model& m, const tinygltf::Primitive& p,
                                      const std::set<std::string>& skip) {
    std::vector<std::string> keys;
    for (const auto& a : p.attributes) {
        if (skip.count(a.first)) continue;
        std::vector<double> v = gltf_test::values(m, a.second);
        std::size_t n = m.accessors[static_cast<std::size_t>(a.second)].count;
        if (keys.empty()) keys.assign(n, std::string());
        std::size_t comps = n ? v.size() / n : 0;
        char buf[32];
        for (std::size_t i = 0; i < n && i < keys.size(); ++i) {
            keys[i] += a.first + ":";
            for (std::size_t c = 0; c < comps; ++c) {
                std::snprintf(buf, sizeof buf, "%.9g,", v[i * comps + c]);
                keys[i] += buf;
            }
        }
    }
    return keys;
}

Diff diff_assets(const std::string& in_bytes, const std::string& out_bytes) {
    tinygltf::Model a = gltf_test::load(in_bytes), b = gltf_test::load(out_bytes);
    Diff d;
    auto same = [&](bool eq, const std::string& what) {
        if (!eq) {
            ++d.structure_diffs;
            d.notes.push_back(what + " differ");
        }
    };
    same(a.materials == b.materials, "materials");
    same(a.nodes == b.nodes, "nodes");
    same(a.skins == b.skins, "skins");
    same(a.animations == b.animations, "animations");
    same(a.textures == b.textures, "textures");
    same(a.samplers == b.samplers, "samplers");
    same(a.scenes == b.scenes, "scenes");
    same(a.extensionsUsed == b.extensionsUsed, "extensionsUsed");
    same(a.extensionsRequired == b.extensionsRequired, "extensionsRequired");
    same(a.asset.extras == b.asset.extras, "asset extras");
    same(a.images.size() == b.images.size(), "image count");
    for (std::size_t i = 0; i < a.images.size() && i < b.images.size(); ++i) {
        same(a.images[i].uri == b.images[i].uri && a.images[i].mimeType == b.images[i].mimeType, "image " + std::to_string(i));
        if (a.images[i].bufferView >= 0 && b.images[i].bufferView >= 0) {
            auto bytes = [](const tinygltf::Model& m, int bv) {
                const auto& v = m.bufferViews[static_cast<std::size_t>(bv)];
                const auto& buf = m.buffers[static_cast<std::size_t>(v.buffer)].data;
                return std::string(reinterpret_cast<const char*>(buf.data() + v.byteOffset), v.byteLength);
            };
            same(bytes(a, a.images[i].bufferView) == bytes(b, b.images[i].bufferView), "image " + std::to_string(i) + " bytes");
        }
    }
    same(a.meshes.size() == b.meshes.size(), "mesh count");
    for (std::size_t mi = 0; mi < a.meshes.size() && mi < b.meshes.size(); ++mi) {
        const auto& ma = a.meshes[mi];
        const auto& mb = b.meshes[mi];
        same(ma.name == mb.name && ma.extras == mb.extras && ma.weights == mb.weights &&
                 ma.primitives.size() == mb.primitives.size(),
             "mesh " + std::to_string(mi));
        for (std::size_t pi = 0; pi < ma.primitives.size() && pi < mb.primitives.size(); ++pi) {
            const auto& pa = ma.primitives[pi];
            const auto& pb = mb.primitives[pi];
            std::string pw = "mesh " + std::to_string(mi) + " primitive " + std::to_string(pi);
            same(pa.material == pb.material && pa.mode == pb.mode && pa.extras == pb.extras, pw);
            std::set<std::string> ka, kb;
            for (const auto& x : pa.attributes) ka.insert(x.first);
            for (const auto& x : pb.attributes) kb.insert(x.first);
            same(ka == kb, pw + " attribute names");
            if (ka != kb || !pa.attributes.count("POSITION")) continue;
            bool draco = pa.extensions.count("KHR_draco_mesh_compression") > 0;
            std::vector<double> P0 = gltf_test::values(a, pa.attributes.at("POSITION"));
            std::vector<double> P1 = gltf_test::values(b, pb.attributes.at("POSITION"));
            if (!draco) {
                if (P0.size() != P1.size()) { ++d.structure_diffs; d.notes.push_back(pw + " vertex count"); continue; }
                std::size_t n = P0.size() / 3;
                std::vector<char> moved(n, 0);
                for (std::size_t i = 0; i < n; ++i)
                    if (P0[3 * i] != P1[3 * i] || P0[3 * i + 1] != P1[3 * i + 1] || P0[3 * i + 2] != P1[3 * i + 2]) moved[i] = 1;
                for (char c : moved) d.positions_moved += c ? 1 : 0;
                for (const auto& at : pa.attributes) {
                    if (at.first == "POSITION") continue;
                    auto ea = gltf_test::raw_elements(a, at.second), eb = gltf_test::raw_elements(b, pb.attributes.at(at.first));
                    bool normal_like = at.first == "NORMAL" || at.first == "TANGENT";
                    for (std::size_t i = 0; i < ea.size() && i < eb.size(); ++i) {
                        if (ea[i] == eb[i]) continue;
                        if (!normal_like) ++d.other_attribute_diffs;
                        else if (moved[i]) ++d.normals_changed;
                        else ++d.normals_changed_unmoved;
                    }
                    if (ea.size() != eb.size()) ++d.other_attribute_diffs;
                }
                if (pa.indices >= 0 && gltf_test::raw_elements(a, pa.indices) != gltf_test::raw_elements(b, pb.indices))
                    ++d.other_attribute_diffs;
                same(pa.targets.size() == pb.targets.size(), pw + " morph target count");
                for (std::size_t t = 0; t < pa.targets.size() && t < pb.targets.size(); ++t)
                    for (const auto& ta : pa.targets[t])
                        if (!pb.targets[t].count(ta.first) ||
                            gltf_test::raw_elements(a, ta.second) != gltf_test::raw_elements(b, pb.targets[t].at(ta.first)))
                            ++d.other_attribute_diffs;
            } else {
                // sets: the other attributes of all vertices must be the same multiset,
                // and an output vertex at an input position keeps that vertex's normal
                std::set<std::string> skip{"POSITION", "NORMAL", "TANGENT"};
                std::vector<std::string> ka0 = element_keys(a, pa, skip), kb0 = element_keys(b, pb, skip);
                if (std::multiset<std::string>(ka0.begin(), ka0.end()) != std::multiset<std::string>(kb0.begin(), kb0.end())) {
                    ++d.other_attribute_diffs;
                    d.notes.push_back(pw + ": Draco attributes other than position/normal differ");
                }
                std::set<std::string> skip_nt;  // keep POSITION, NORMAL, TANGENT
                for (const auto& at : pa.attributes)
                    if (at.first != "POSITION" && at.first != "NORMAL" && at.first != "TANGENT") skip_nt.insert(at.first);
                std::set<std::string> skip_all_but_pos = skip_nt;
                skip_all_but_pos.insert("NORMAL");
                skip_all_but_pos.insert("TANGENT");
                std::vector<std::string> fa = element_keys(a, pa, skip_nt), fb = element_keys(b, pb, skip_nt);
                std::vector<std::string> qa = element_keys(a, pa, skip_all_but_pos), qb = element_keys(b, pb, skip_all_but_pos);
                std::set<std::string> full_a(fa.begin(), fa.end()), pos_a(qa.begin(), qa.end());
                // A moved vertex can land on another vertex's input position
                // (Draco's grid; threedscans_rhino: 11 of its 8 044 moved
                // points, each at a position the output holds once more than
                // the input): the points at such a position cannot be told
                // apart, so they count as moved.
                std::map<std::string, long> count;
                for (const std::string& k : qa) ++count[k];
                for (const std::string& k : qb) --count[k];
                for (std::size_t i = 0; i < fb.size(); ++i) {
                    bool at_input = pos_a.count(qb[i]) > 0 && count[qb[i]] >= 0;
                    bool same_normal = full_a.count(fb[i]) > 0;
                    if (!at_input) {
                        ++d.positions_moved;
                        if (!same_normal) ++d.normals_changed;
                    } else if (!same_normal) {
                        ++d.normals_changed_unmoved;
                    }
                }
            }
        }
    }
    return d;
}

std::string shell_quote(const std::string& s) {
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

std::string run(const std::string& cmd, int* rc) {
    std::string out;
    FILE* p = popen((cmd + " 2>&1").c_str(), "r");
    if (!p) { *rc = -1; return out; }
    char buf[4096];
    std::size_t n;
    while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
    *rc = pclose(p);
    return out;
}

}  // namespace

TEST(GltfCorpus, ReadMatchesManifest) {
    std::string dir = gltf_test::corpus_dir();
    if (dir.empty()) GTEST_SKIP() << "corpus not found (set MESHMARK_CORPUS)";
    auto assets = corpus_assets(dir);
    ASSERT_GE(assets.size(), 20u);
    for (const auto& c : assets) {
        SCOPED_TRACE(c.path);
        gltf::Asset a = gltf::Asset::read_file(dir + "/" + c.path);
        std::size_t V = 0, F = 0;
        for (const auto& m : a.meshes()) {
            V += m.stored_vertices;
            F += m.surface.face_count();
        }
        EXPECT_EQ(V, c.V);
        EXPECT_EQ(F, c.F);
    }
}

// An asset that was Draco already, marked, then re-encoded by a third party
// (draco_transcoder, outside our code): the re-encode's point order is close
// to the input's in space, the record's vertex-order hints land near their
// centres, and detection read BER 0.25 at qp 11 and 14 (not detected) when it
// took them (base 87029be). Detection leaves the hints out on Draco
// edgebreaker data, and both read BER 0.
TEST(GltfCorpus, DracoEinsteinAfterDracoTranscoder) {
    std::string dir = gltf_test::corpus_dir();
    if (dir.empty()) GTEST_SKIP() << "corpus not found (set MESHMARK_CORPUS)";
    int rc = 0;
    run("command -v draco_transcoder", &rc);
    if (rc != 0) GTEST_SKIP() << "draco_transcoder not on PATH";
    const std::string tmp = testing::TempDir() + "/meshmark_einstein_transcode";
    run("mkdir -p " + shell_quote(tmp), &rc);
    gltf::AssetEmbedOptions eo;
    eo.embed.seed = 20261214;
    const std::string marked = tmp + "/marked.glb";
    gltf::AssetEmbedResult r = gltf::embed_file(dir + "/draco/threedscans_einstein.glb", marked, eo);
    ASSERT_EQ(r.meshes.size(), 1u);
    ASSERT_TRUE(r.meshes[0].marked) << r.summary_json;
    for (int qp : {14, 11}) {
        SCOPED_TRACE("qp " + std::to_string(qp));
        const std::string t = tmp + "/q" + std::to_string(qp) + ".glb";
        std::string msg = run("draco_transcoder -i " + shell_quote(marked) + " -o " + shell_quote(t) + " -qp " + std::to_string(qp), &rc);
        ASSERT_EQ(rc, 0) << msg;
        gltf::Asset a = gltf::Asset::read_file(t);
        ASSERT_EQ(a.meshes().size(), 1u);
        EXPECT_TRUE(a.meshes()[0].draco_edgebreaker);
        // the premise: the re-encode keeps the welded vertex count (the hints' precondition)
        EXPECT_EQ(a.meshes()[0].surface.vertex_count(), r.meshes[0].welded_vertices);
        gltf::AssetReport d = gltf::detect_file(t, r.record_json);
        ASSERT_EQ(d.meshes.size(), 1u);
        EXPECT_EQ(d.meshes[0].report.hinted, 0u);
        EXPECT_EQ(d.overall.ber, 0.0) << d.to_json();
        EXPECT_TRUE(d.detected);
    }
}

// AssetEmbedOptions::drop_fragile: a mesh whose mark fails the
// re-quantization check is left unmarked when other meshes' marks pass it.
// BrainStem_threejs-reexport with seed 20261214 had such a mesh (34: BER
// 0.42 on the 11-bit grid, after every round of the check); kept, it made
// the asset read BER 0.05 after draco_transcoder -qp 11. Since record
// format 6 drew its patterns anew, every mark of that seed passes after one
// round (meshes 22, 23, 31 and 34 read BER 0.17-0.5 at first): the check
// runs here without rounds, so those stay fragile.
TEST(GltfCorpus, FragileMarksAreLeftOutWhereOthersSurvive) {
    std::string dir = gltf_test::corpus_dir();
    if (dir.empty()) GTEST_SKIP() << "corpus not found (set MESHMARK_CORPUS)";
    const std::string in = io::read_file(dir + "/skinned/BrainStem_threejs-reexport.glb");
    gltf::AssetEmbedOptions eo;
    eo.embed.seed = 20261214;
    eo.requantize_rounds = 0;
    eo.drop_fragile = false;
    const gltf::AssetEmbedResult kept = gltf::embed_memory(in.data(), in.size(), eo, gltf::Format::glb);
    eo.drop_fragile = true;
    const gltf::AssetEmbedResult dropped = gltf::embed_memory(in.data(), in.size(), eo, gltf::Format::glb);
    ASSERT_EQ(kept.meshes.size(), dropped.meshes.size());
    int fragile = 0, surviving = 0;
    for (std::size_t i = 0; i < kept.meshes.size(); ++i) {
        const auto& a = kept.meshes[i];
        const auto& b = dropped.meshes[i];
        if (!a.marked) {
            EXPECT_FALSE(b.marked) << "mesh " << a.mesh;
            continue;
        }
        if (a.requantize_ber == 0) {
            ++surviving;
            EXPECT_TRUE(b.marked) << "mesh " << a.mesh;
            EXPECT_EQ(b.psnr, a.psnr) << "mesh " << a.mesh;
        } else {
            ++fragile;
            EXPECT_FALSE(b.marked) << "mesh " << a.mesh << ": " << dropped.summary_json;
            EXPECT_NE(b.reason.find("left unmarked"), std::string::npos) << b.reason;
        }
    }
    ASSERT_GE(fragile, 1) << "the premise: a mesh whose mark fails the check (" << kept.summary_json << ")";
    ASSERT_GE(surviving, 1);
    for (const auto& m : dropped.meshes)
        if (m.marked) EXPECT_EQ(m.requantize_ber, 0.0) << "mesh " << m.mesh;
    const gltf::AssetReport d = gltf::detect_memory(dropped.output.data(), dropped.output.size(), dropped.record_json);
    EXPECT_TRUE(d.detected);
    EXPECT_EQ(d.overall.ber, 0.0) << d.to_json();
    EXPECT_EQ(d.meshes.size(), static_cast<std::size_t>(surviving));
}

// Every mesh the embedder keeps marked reads back in full from the bytes it
// wrote. BrainStem_threejs-reexport (59 meshes, seed 20261214): its mesh 11
// was kept at PSNR 101.9 dB reading 11 of 12 bits from the output (detected,
// p 5.7e-4: the decision alone let it through) and none at 11 bits.
TEST(GltfCorpus, KeptMarksReadBackInFull) {
    std::string dir = gltf_test::corpus_dir();
    if (dir.empty()) GTEST_SKIP() << "corpus not found (set MESHMARK_CORPUS)";
    gltf::AssetEmbedOptions eo;
    eo.embed.seed = 20261214;
    const std::string in = io::read_file(dir + "/skinned/BrainStem_threejs-reexport.glb");
    gltf::AssetEmbedResult r = gltf::embed_memory(in.data(), in.size(), eo, gltf::Format::glb);
    int marked = 0;
    for (const auto& m : r.meshes) {
        if (!m.marked) continue;
        ++marked;
        EXPECT_EQ(m.verify_ber, 0.0) << "mesh " << m.mesh << ": " << r.summary_json;
    }
    EXPECT_GE(marked, 5);
    gltf::AssetReport d = gltf::detect_memory(r.output.data(), r.output.size(), r.record_json);
    EXPECT_TRUE(d.detected);
    EXPECT_EQ(d.overall.ber, 0.0) << d.to_json();
    for (const auto& m : d.meshes) EXPECT_EQ(m.report.ber, 0.0) << "mesh " << m.record_mesh;
}

TEST(GltfCorpus, Sweep) {
    const char* out_env = std::getenv("MESHMARK_GLTF_SWEEP");
    if (!out_env || !*out_env) GTEST_SKIP() << "set MESHMARK_GLTF_SWEEP=<folder> (tests/gltf/corpus-check.sh)";
    std::string dir = gltf_test::corpus_dir();
    ASSERT_FALSE(dir.empty()) << "corpus not found";
    std::string out = out_env;
    const char* only = std::getenv("MESHMARK_GLTF_SWEEP_ONLY");  // substring filter
    std::string validator = std::string(MESHMARK_SOURCE_DIR) + "/tests/gltf/validate.js";
    bool have_validator = std::ifstream(std::string(MESHMARK_SOURCE_DIR) + "/tests/gltf/node_modules/gltf-validator/package.json").good();
    std::ofstream log(out + "/sweep.jsonl");
    for (const auto& c : corpus_assets(dir)) {
        if (only && c.path.find(only) == std::string::npos) continue;
        SCOPED_TRACE(c.path);
        nlohmann::ordered_json j;
        j["asset"] = c.path;
        std::string in = dir + "/" + c.path;
        std::string stem = c.path;
        std::replace(stem.begin(), stem.end(), '/', '_');
        stem = stem.substr(0, stem.find_last_of('.'));
        std::string ext = gltf::format_for(c.path) == gltf::Format::gltf ? ".gltf" : ".glb";
        std::string marked = out + "/" + stem + ".marked" + ext;
        gltf::AssetEmbedOptions eo;
        eo.embed.seed = 20261214;
        if (const char* nb = std::getenv("MESHMARK_GLTF_SWEEP_NBITS")) eo.embed.nbits = std::atoi(nb);
        auto t0 = std::chrono::steady_clock::now();
        gltf::AssetEmbedResult r;
        try {
            r = gltf::embed_file(in, marked, eo);
        } catch (const Error& e) {
            j["embed_error"] = std::string(status_name(e.code())) + ": " + e.what();
            EXPECT_EQ(e.code(), Status::capacity) << e.what();  // the only acceptable failure
            EXPECT_FALSE(std::ifstream(marked).good()) << "output written despite the failure";
            log << j.dump() << "\n" << std::flush;
            continue;
        }
        j["embed_seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        j["summary"] = nlohmann::json::parse(r.summary_json);
        io::write_file_atomic(out + "/" + stem + ".record.json", r.record_json);
        // detection on the written file
        gltf::AssetReport d = gltf::detect_file(marked, r.record_json);
        j["detect"] = {{"detected", d.detected}, {"ber", d.overall.ber}, {"p_value", d.overall.p_value}};
        EXPECT_TRUE(d.detected);
        EXPECT_EQ(d.overall.ber, 0.0);
        // contents: nothing but positions, bounds, normals/tangents of moved vertices
        std::string in_bytes = io::read_file(in), out_bytes = io::read_file(marked);
        try {
            Diff df = ext == ".glb" ? diff_assets(in_bytes, out_bytes) : Diff();
            if (ext == ".gltf") {
                // tinygltf would need the external buffers: compare the
                // self-contained .glb encodings of both instead
                gltf::Asset ia = gltf::Asset::read_file(in), oa = gltf::Asset::read_file(marked);
                df = diff_assets(ia.encode({}, gltf::Format::glb), oa.encode({}, gltf::Format::glb));
            }
            j["diff"] = {{"positions_moved", df.positions_moved}, {"normals_changed", df.normals_changed},
                         {"normals_changed_unmoved", df.normals_changed_unmoved},
                         {"other_attribute_diffs", df.other_attribute_diffs}, {"structure_diffs", df.structure_diffs},
                         {"notes", df.notes}};
            EXPECT_EQ(df.other_attribute_diffs, 0u);
            EXPECT_EQ(df.structure_diffs, 0u);
            EXPECT_EQ(df.normals_changed_unmoved, 0u);
            EXPECT_GT(df.positions_moved, 0u);
        } catch (const std::exception& e) {
            j["diff_error"] = e.what();
            ADD_FAILURE() << e.what();
        }
        // validator: no issue the input did not have
        if (have_validator) {
            int rc = 0;
            std::string v = run("node " + shell_quote(validator) + " --compare " + shell_quote(in) + " " + shell_quote(marked), &rc);
            try {
                j["validator"] = nlohmann::json::parse(v.substr(v.find('{')));
            } catch (...) {
                j["validator"] = v;
            }
            EXPECT_EQ(rc, 0) << v;
        }
        // Draco re-encoding outside our code, then detection
        for (int qp : {11, 14}) {
            std::string t = out + "/" + stem + ".q" + std::to_string(qp) + ".glb";
            int rc = 0;
            std::string msg = run("draco_transcoder -i " + shell_quote(marked) + " -o " + shell_quote(t) + " -qp " + std::to_string(qp), &rc);
            std::string key = "transcode_qp" + std::to_string(qp);
            if (rc != 0) {
                j[key] = {{"error", msg}};
                continue;
            }
            try {
                gltf::AssetReport dq = gltf::detect_file(t, r.record_json);
                nlohmann::ordered_json per = nlohmann::ordered_json::array();
                for (const auto& m : dq.meshes)
                    per.push_back({{"mesh", m.record_mesh}, {"matched", m.matched_mesh}, {"detected", m.report.detected},
                                   {"ber", m.report.ber}});
                j[key] = {{"detected", dq.detected}, {"ber", dq.overall.ber}, {"p_value", dq.overall.p_value}, {"meshes", per}};
                // issue #5: BER 0 after a third party's Draco re-encode at qp 11 and 14
                EXPECT_TRUE(dq.detected) << key;
                EXPECT_EQ(dq.overall.ber, 0.0) << key;
            } catch (const Error& e) {
                j[key] = {{"error", e.what()}};
            }
        }
        log << j.dump() << "\n" << std::flush;
    }
}
