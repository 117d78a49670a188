// EXT_meshopt_compression: assets compressed here with meshoptimizer's own
// encoder the way gltfpack and glTF-Transform lay them out, read, marked,
// written back compressed and detected. (The real tools run in
// tests/pipeline, the gauntlet.)
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include <meshoptimizer.h>
#include <nlohmann/json.hpp>

#include "meshmark/gltf.hpp"
#include "meshmark/io.hpp"
#include "test_gltf_util.hpp"

using namespace meshmark;
using json = nlohmann::ordered_json;

namespace {

struct Glb {
    json doc;
    std::string bin;
};

Glb parse_glb(const std::string& bytes) {
    std::uint32_t jlen;
    std::memcpy(&jlen, bytes.data() + 12, 4);
    Glb g;
    g.doc = json::parse(bytes.substr(20, jlen));
    std::size_t at = 20 + jlen;
    if (at + 8 <= bytes.size()) {
        std::uint32_t blen;
        std::memcpy(&blen, bytes.data() + at, 4);
        g.bin = bytes.substr(at + 8, blen);
    }
    return g;
}

std::string make_glb(const Glb& g) {
    std::string js = g.doc.dump(), bin = g.bin;
    while (js.size() % 4) js.push_back(' ');
    while (bin.size() % 4) bin.push_back('\0');
    std::string out = "glTF";
    auto u32 = [&](std::uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
    u32(2);
    u32(static_cast<std::uint32_t>(28 + js.size() + bin.size()));
    u32(static_cast<std::uint32_t>(js.size()));
    u32(0x4E4F534Au);
    out += js;
    u32(static_cast<std::uint32_t>(bin.size()));
    u32(0x004E4942u);
    return out + bin;
}

struct Compress {
    bool exp_positions = false;  // POSITION through the exponential filter (gltfpack -vpf)
    bool oct_normals = false;    // NORMAL as 8-bit octahedral bytes (gltfpack's default)
};

std::vector<float> floats_of(const std::string& bin, std::size_t off, std::size_t n) {
    std::vector<float> f(n);
    std::memcpy(f.data(), bin.data() + off, 4 * n);
    return f;
}

// The asset compressed as gltfpack lays it out: every view's data through
// meshoptimizer's encoder into buffer 0, the views themselves on a fallback
// buffer without bytes. Expects one accessor per view, at offset 0.
std::string meshopt_glb(const std::string& glb, Compress opt) {
    Glb g = parse_glb(glb);
    json& views = g.doc["bufferViews"];
    std::set<long long> index_views;
    long long position_view = -1, normal_view = -1;
    for (auto& m : g.doc["meshes"])
        for (auto& p : m["primitives"]) {
            if (p.contains("indices")) index_views.insert(g.doc["accessors"][p["indices"].get<std::size_t>()]["bufferView"].get<long long>());
            position_view = g.doc["accessors"][p["attributes"]["POSITION"].get<std::size_t>()]["bufferView"];
            if (p["attributes"].contains("NORMAL"))
                normal_view = g.doc["accessors"][p["attributes"]["NORMAL"].get<std::size_t>()]["bufferView"];
        }
    std::string packed;
    std::size_t fallback_size = 0;
    for (std::size_t vi = 0; vi < views.size(); ++vi) {
        json& v = views[vi];
        json* acc = nullptr;
        for (auto& a : g.doc["accessors"])
            if (a["bufferView"] == static_cast<long long>(vi)) acc = &a;
        int cs = (*acc)["componentType"].get<int>() == 5123 ? 2 : 4;
        std::string t = (*acc)["type"];
        std::size_t comps = t == "SCALAR" ? 1 : t == "VEC2" ? 2 : t == "VEC3" ? 3 : 4;
        std::size_t count = (*acc)["count"];
        std::size_t off = v.value("byteOffset", 0ull);
        std::string raw = g.bin.substr(off, v["byteLength"].get<std::size_t>());
        json ext = {{"buffer", 0}, {"byteOffset", packed.size()}};
        std::string data;
        if (index_views.count(static_cast<long long>(vi))) {
            std::vector<std::uint32_t> idx(count);
            for (std::size_t i = 0; i < count; ++i) {
                std::uint16_t s = 0;
                if (cs == 2) std::memcpy(&s, raw.data() + 2 * i, 2);
                else std::memcpy(&idx[i], raw.data() + 4 * i, 4);
                if (cs == 2) idx[i] = s;
            }
            data.resize(meshopt_encodeIndexBufferBound(count, count));
            data.resize(meshopt_encodeIndexBuffer(reinterpret_cast<unsigned char*>(&data[0]), data.size(), idx.data(), count));
            ext.update({{"byteStride", cs}, {"mode", "TRIANGLES"}, {"count", count}});
        } else {
            std::size_t stride = comps * static_cast<std::size_t>(cs);
            std::string filtered = raw;
            if (opt.exp_positions && static_cast<long long>(vi) == position_view) {
                std::vector<float> f = floats_of(raw, 0, count * comps);
                meshopt_encodeFilterExp(&filtered[0], count * comps, 4, 20, f.data());
                ext["filter"] = "EXPONENTIAL";
            }
            if (opt.oct_normals && static_cast<long long>(vi) == normal_view) {
                std::vector<float> f3 = floats_of(raw, 0, count * 3), f4;
                for (std::size_t i = 0; i < count; ++i) f4.insert(f4.end(), {f3[3 * i], f3[3 * i + 1], f3[3 * i + 2], 0.f});
                stride = 4;
                filtered.assign(4 * count, '\0');
                meshopt_encodeFilterOct(&filtered[0], count, 4, 8, f4.data());
                ext["filter"] = "OCTAHEDRAL";
                (*acc)["componentType"] = 5120;
                (*acc)["normalized"] = true;
                acc->erase("min");
                acc->erase("max");
            }
            data.resize(meshopt_encodeVertexBufferBound(count, stride));
            data.resize(meshopt_encodeVertexBuffer(reinterpret_cast<unsigned char*>(&data[0]), data.size(),
                                                   filtered.data(), count, stride));
            ext.update({{"byteStride", stride}, {"mode", "ATTRIBUTES"}, {"count", count}});
            v["byteStride"] = stride;
            v["byteLength"] = stride * count;
        }
        ext["byteLength"] = data.size();
        packed += data;
        while (packed.size() % 4) packed.push_back('\0');
        v["buffer"] = 1;
        v["byteOffset"] = fallback_size;
        fallback_size += v["byteLength"].get<std::size_t>();
        while (fallback_size % 4) ++fallback_size;
        v["extensions"] = {{"EXT_meshopt_compression", ext}};
    }
    g.doc["buffers"] = json::array({{{"byteLength", packed.size()}},
                                    {{"byteLength", fallback_size},
                                     {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}}});
    for (const char* k : {"extensionsUsed", "extensionsRequired"}) {
        g.doc[k] = json::array({"EXT_meshopt_compression"});
        if (opt.oct_normals) g.doc[k].push_back("KHR_mesh_quantization");
    }
    g.bin = packed;
    return make_glb(g);
}

std::string tennyson() {
    std::string d = gltf_test::corpus_dir();
    return d.empty() ? "" : io::read_file(d + "/classic/threedscans/tennyson_10k.glb");
}

// Each triangle's corners rotated so that the least index comes first.
std::vector<std::uint32_t> rotated_to_least(std::vector<std::uint32_t> f) {
    for (std::size_t t = 0; t + 2 < f.size(); t += 3)
        while (f[t] > f[t + 1] || f[t] > f[t + 2]) std::rotate(f.begin() + t, f.begin() + t + 1, f.begin() + t + 3);
    return f;
}

gltf::Asset read(const std::string& bytes) { return gltf::Asset::read_memory(bytes.data(), bytes.size()); }

void expect_bad(const std::string& bytes, const std::string& what) {
    try {
        read(bytes);
        ADD_FAILURE() << "no error; expected one mentioning '" << what << "'";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::invalid_mesh) << e.what();
        EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << "message: " << e.what();
    }
}

}  // namespace

TEST(GltfMeshopt, ReadsTheSurfaceOfThePlainAsset) {
    std::string plain = gltf_test::seam_asset(12, 9, 5).glb();
    std::string packed = meshopt_glb(plain, Compress());
    gltf::Asset a = read(plain), b = read(packed);
    ASSERT_EQ(a.meshes().size(), 1u);
    ASSERT_EQ(b.meshes().size(), 1u);
    EXPECT_EQ(b.meshes()[0].unusable, "");
    EXPECT_EQ(a.meshes()[0].surface.positions, b.meshes()[0].surface.positions);
    // (the index codec may rotate a triangle's corners; it keeps its orientation)
    EXPECT_EQ(rotated_to_least(a.meshes()[0].surface.faces), rotated_to_least(b.meshes()[0].surface.faces));
    // writing it unchanged keeps the compressed data as it was
    Glb in = parse_glb(packed), out = parse_glb(b.encode({}, gltf::Format::glb));
    EXPECT_EQ(in.bin, out.bin);
    EXPECT_EQ(in.doc["bufferViews"], out.doc["bufferViews"]);
    EXPECT_EQ(in.doc["buffers"], out.doc["buffers"]);
}

TEST(GltfMeshopt, MarkedAssetStaysCompressedAndDetects) {
    std::string src = tennyson();
    if (src.empty()) GTEST_SKIP() << "corpus not found (set MESHMARK_CORPUS)";
    Compress c;
    c.oct_normals = true;
    std::string packed = meshopt_glb(src, c);
    gltf::AssetEmbedOptions eo;
    eo.embed.seed = 11;
    gltf::AssetEmbedResult r = gltf::embed_memory(packed.data(), packed.size(), eo, gltf::Format::glb);
    ASSERT_TRUE(r.meshes[0].marked) << r.meshes[0].reason;
    EXPECT_GT(r.stats.normals_updated, 0u);

    Glb in = parse_glb(packed), out = parse_glb(r.output);
    EXPECT_EQ(out.doc["extensionsRequired"], in.doc["extensionsRequired"]);
    ASSERT_EQ(out.doc["bufferViews"].size(), in.doc["bufferViews"].size());
    for (std::size_t i = 0; i < in.doc["bufferViews"].size(); ++i) {
        const json& e0 = in.doc["bufferViews"][i]["extensions"]["EXT_meshopt_compression"];
        const json& e1 = out.doc["bufferViews"][i]["extensions"]["EXT_meshopt_compression"];
        for (const char* k : {"mode", "byteStride", "count"}) EXPECT_EQ(e0[k], e1[k]) << "view " << i << " " << k;
        EXPECT_EQ(e0.value("filter", "NONE"), e1.value("filter", "NONE")) << "view " << i;
    }
    EXPECT_EQ(out.doc["buffers"][1], in.doc["buffers"][1]);  // the fallback buffer, still without bytes
    EXPECT_LT(r.output.size(), packed.size() * 3 / 2);

    gltf::AssetReport d = gltf::detect_memory(r.output.data(), r.output.size(), r.record_json);
    EXPECT_TRUE(d.detected);
    EXPECT_EQ(d.overall.ber, 0.0);
    gltf::AssetReport d0 = gltf::detect_memory(packed.data(), packed.size(), r.record_json);
    EXPECT_FALSE(d0.detected);
    EXPECT_EQ(read(r.output).meshes()[0].surface.faces, read(packed).meshes()[0].surface.faces);
    EXPECT_EQ(read(r.output).meshes()[0].surface.vertex_count(), read(src).meshes()[0].surface.vertex_count());
}

TEST(GltfMeshopt, ExponentialPositionsMarkAndDetect) {
    std::string src = tennyson();
    if (src.empty()) GTEST_SKIP() << "corpus not found (set MESHMARK_CORPUS)";
    Compress c;
    c.exp_positions = true;
    std::string packed = meshopt_glb(src, c);
    gltf::AssetEmbedOptions eo;
    eo.embed.seed = 12;
    gltf::AssetEmbedResult r = gltf::embed_memory(packed.data(), packed.size(), eo, gltf::Format::glb);
    ASSERT_TRUE(r.meshes[0].marked) << r.meshes[0].reason;
    gltf::AssetReport d = gltf::detect_memory(r.output.data(), r.output.size(), r.record_json);
    EXPECT_TRUE(d.detected);
    EXPECT_EQ(d.overall.ber, 0.0);
    Glb out = parse_glb(r.output);
    EXPECT_EQ(out.doc["bufferViews"][1]["extensions"]["EXT_meshopt_compression"]["filter"], "EXPONENTIAL");
}

TEST(GltfMeshopt, BadDataNamesTheView) {
    std::string packed = meshopt_glb(gltf_test::seam_asset(12, 9, 5).glb(), Compress());
    Glb g = parse_glb(packed);
    {
        Glb b = g;
        json& e = b.doc["bufferViews"][1]["extensions"]["EXT_meshopt_compression"];
        std::size_t off = e["byteOffset"];
        for (std::size_t k = 1; k < 24; ++k) b.bin[off + k] = static_cast<char>(0xff);
        e["byteLength"] = 24;
        expect_bad(make_glb(b), "bufferView 1: EXT_meshopt_compression ATTRIBUTES data does not decode");
    }
    {
        Glb b = g;
        b.doc["bufferViews"][1]["extensions"]["EXT_meshopt_compression"]["count"] = 1000000;
        expect_bad(make_glb(b), "exceeds the view's byteLength");
    }
    {
        Glb b = g;
        b.doc["bufferViews"][1]["extensions"]["EXT_meshopt_compression"]["filter"] = "OCTAHEDRAL";
        expect_bad(make_glb(b), "OCTAHEDRAL filter needs byteStride 4 or 8");
    }
    {
        Glb b = g;
        b.doc["bufferViews"][1].erase("extensions");
        expect_bad(make_glb(b), "bufferView 1: buffer 1 is an EXT_meshopt_compression fallback");
    }
}
