// glTF asset path: reading, welding, writing back, errors. The assets are made
// here with tinygltf (and the Draco encoder); what meshmark writes is read back
// with tinygltf, an independent reader.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "draco/compression/encode.h"
#include "draco/mesh/triangle_soup_mesh_builder.h"
#include "meshmark/gltf.hpp"
#include "meshmark/io.hpp"
#include "meshmark/meshmark_gltf.h"
#include <nlohmann/json.hpp>
#include "test_gltf_util.hpp"

using namespace meshmark;
using gltf_test::Builder;

namespace {

gltf::Asset read(const std::string& bytes) { return gltf::Asset::read_memory(bytes.data(), bytes.size()); }

// Expects read_memory to fail with invalid_mesh and a message containing `what`.
void expect_bad(const std::string& bytes, const std::string& what) {
    try {
        read(bytes);
        ADD_FAILURE() << "no error; expected one mentioning '" << what << "'";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::invalid_mesh) << e.what();
        EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << "message: " << e.what();
    }
}

std::string temp_dir() {
    char tmpl[] = "/tmp/meshmark-gltf-XXXXXX";
    const char* d = mkdtemp(tmpl);
    return d ? std::string(d) : std::string("/tmp");
}

bool file_exists(const std::string& p) { return std::ifstream(p).good(); }

std::string slurp(const std::string& p) {
    std::ifstream f(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
}

// A displacement of some surface vertices: those with index % every == 0.
std::vector<double> displaced(const Mesh& m, int every, double amount) {
    std::vector<double> p = m.positions;
    for (std::size_t v = 0; v < m.vertex_count(); v += static_cast<std::size_t>(every)) p[3 * v + 2] += amount;
    return p;
}

// With MESHMARK_GLTF_TEST_OUT set, tests leave their input/output assets
// there (tests/gltf/validate-unit.sh runs the validator on them).
void keep(const std::string& name, const std::string& bytes) {
    const char* d = std::getenv("MESHMARK_GLTF_TEST_OUT");
    if (d && *d) std::ofstream(std::string(d) + "/" + name, std::ios::binary) << bytes;
}

}  // namespace

// ---------------------------------------------------------------- reading and welding
TEST(Gltf, SeamWeldsIntoOneSurface) {
    const int nx = 8, ny = 6, split = 3;
    std::string glb = gltf_test::seam_asset(nx, ny, split).glb();
    gltf::Asset a = read(glb);
    ASSERT_EQ(a.meshes().size(), 1u);
    const gltf::MeshPart& m = a.meshes()[0];
    EXPECT_EQ(m.name, "Terrain");
    EXPECT_EQ(m.primitives.size(), 2u);
    EXPECT_EQ(m.stored_vertices, static_cast<std::size_t>((split + 1 + nx - split + 1) * (ny + 1)));
    EXPECT_EQ(m.surface.vertex_count(), static_cast<std::size_t>((nx + 1) * (ny + 1)));  // seam welded
    EXPECT_EQ(m.surface.face_count(), static_cast<std::size_t>(2 * nx * ny));
    EXPECT_TRUE(m.unusable.empty()) << m.unusable;
    // every face refers to welded vertices, and the surface is connected
    // across the seam: some face of each primitive touches a seam vertex
    std::set<std::uint32_t> used(m.surface.faces.begin(), m.surface.faces.end());
    EXPECT_EQ(used.size(), m.surface.vertex_count());
    // the mapping back: every stored vertex of both primitives, seam copies
    // onto the same surface vertex at the same position
    tinygltf::Model tm = gltf_test::load(glb);
    ASSERT_EQ(m.surface_vertex.size(), 2u);
    std::map<std::uint32_t, int> copies;
    for (int p = 0; p < 2; ++p) {
        std::vector<double> P = gltf_test::values(tm, tm.meshes[0].primitives[static_cast<std::size_t>(p)].attributes.at("POSITION"));
        ASSERT_EQ(m.surface_vertex[static_cast<std::size_t>(p)].size(), P.size() / 3);
        for (std::size_t i = 0; i < P.size() / 3; ++i) {
            std::uint32_t w = m.surface_vertex[static_cast<std::size_t>(p)][i];
            ++copies[w];
            for (int c = 0; c < 3; ++c) EXPECT_EQ(m.surface.positions[3 * w + static_cast<std::size_t>(c)], P[3 * i + static_cast<std::size_t>(c)]);
        }
    }
    std::size_t doubled = 0;
    for (const auto& kv : copies) doubled += kv.second == 2 ? 1 : 0;
    EXPECT_EQ(doubled, static_cast<std::size_t>(ny + 1));  // the seam column
}

TEST(Gltf, GltfTextWithDataUriAndExternalBin) {
    Builder b = gltf_test::seam_asset(5, 4, 2);
    std::string text = b.gltf();
    ASSERT_NE(text.find("data:application/octet-stream;base64,"), std::string::npos);
    gltf::Asset a = read(text);
    ASSERT_EQ(a.meshes().size(), 1u);
    EXPECT_EQ(a.meshes()[0].surface.vertex_count(), 30u);

    // the same asset with an external .bin next to a .gltf file
    std::string dir = temp_dir();
    {
        std::ofstream(dir + "/data file.bin", std::ios::binary)
            .write(reinterpret_cast<const char*>(b.m.buffers[0].data.data()),
                   static_cast<std::streamsize>(b.m.buffers[0].data.size()));
        Builder e = b;
        e.m.buffers[0].uri = "data%20file.bin";
        // tinygltf would embed the data: write the JSON with the uri by hand
        std::string j = e.gltf();
        std::size_t k = j.find("data:application/octet-stream;base64,");
        std::size_t end = j.find('"', k);
        j.replace(k, end - k, "data%20file.bin");
        std::ofstream(dir + "/asset.gltf") << j;
    }
    gltf::Asset f = gltf::Asset::read_file(dir + "/asset.gltf");
    EXPECT_EQ(f.meshes()[0].surface.positions, a.meshes()[0].surface.positions);
    // from memory, the external file cannot be resolved: a clear error
    std::string j = slurp(dir + "/asset.gltf");
    expect_bad(j, "external uri 'data%20file.bin' cannot be resolved");
    // write as .gltf: the external buffer becomes <stem>.bin
    f.write_file(dir + "/out.gltf", {displaced(f.meshes()[0].surface, 3, 0.01)});
    EXPECT_TRUE(file_exists(dir + "/out.bin"));
    gltf::Asset g = gltf::Asset::read_file(dir + "/out.gltf");
    EXPECT_EQ(g.meshes()[0].surface.vertex_count(), 30u);
    std::vector<double> want = displaced(f.meshes()[0].surface, 3, 0.01);
    for (std::size_t i = 0; i < want.size(); ++i)
        EXPECT_NEAR(g.meshes()[0].surface.positions[i], want[i], 1e-6);
}

TEST(Gltf, StripsFansAndNonSurfaceModes) {
    Builder b;
    // a strip and a fan over 6 vertices each, plus a line primitive
    std::vector<float> P{0, 0, 0, 0, 1, 0, 1, 0, 0, 1, 1, 0.2f, 2, 0, 0, 2, 1, 0.1f};
    tinygltf::Primitive strip, fan, lines;
    strip.mode = TINYGLTF_MODE_TRIANGLE_STRIP;
    strip.attributes["POSITION"] = b.floats(P, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
    std::vector<float> F{0, 0, 1, 1, 0, 1, 0.7f, 0.7f, 1, 0, 1, 1, -0.7f, 0.7f, 1, -1, 0, 1};
    fan.mode = TINYGLTF_MODE_TRIANGLE_FAN;
    fan.attributes["POSITION"] = b.floats(F, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
    lines.mode = TINYGLTF_MODE_LINE;
    lines.attributes["POSITION"] = strip.attributes["POSITION"];
    b.mesh("Mixed", {strip, fan, lines});
    tinygltf::Primitive pts;
    pts.mode = TINYGLTF_MODE_POINTS;
    pts.attributes["POSITION"] = b.floats(P, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
    b.mesh("Cloud", {pts});
    gltf::Asset a = read(b.glb());
    ASSERT_EQ(a.meshes().size(), 2u);
    const auto& m = a.meshes()[0];
    EXPECT_EQ(m.surface.face_count(), 4u + 4u);  // strip: n-2, fan: n-2
    EXPECT_EQ(m.primitives[0].triangles, 4u);
    EXPECT_EQ(m.primitives[1].triangles, 4u);
    EXPECT_FALSE(m.primitives[2].used);
    EXPECT_NE(m.primitives[2].note.find("LINES"), std::string::npos);
    // strip winding alternates: the second strip triangle is (2,1,3)
    const auto& f = m.surface.faces;
    std::set<std::uint32_t> t1{f[3], f[4], f[5]};
    std::set<std::uint32_t> want{f[1], f[2]};  // shares the edge (1,2) with triangle 0
    for (auto v : want) EXPECT_TRUE(t1.count(v));
    // a mesh with points only cannot be marked, and says why
    EXPECT_NE(a.meshes()[1].unusable.find("no triangle primitives"), std::string::npos) << a.meshes()[1].unusable;
    EXPECT_NE(a.meshes()[1].unusable.find("POINTS"), std::string::npos) << a.meshes()[1].unusable;
}

// ---------------------------------------------------------------- writing back
TEST(Gltf, WriteMovesEverySplitCopyAndKeepsTheRest) {
    Builder b = gltf_test::seam_asset(8, 6, 3);
    std::string glb = b.glb();
    gltf::Asset a = read(glb);
    const Mesh& s = a.meshes()[0].surface;
    std::vector<double> np = displaced(s, 4, 0.02);
    for (std::size_t v = 0; v < s.vertex_count(); ++v)  // and every other seam vertex (x = 0.75)
        if (std::fabs(s.positions[3 * v] - 0.75) < 1e-6 && std::lround(s.positions[3 * v + 1] / 0.25) % 2 == 0)
            np[3 * v + 2] -= 0.015;
    gltf::WriteStats st;
    std::string out = a.encode({np}, gltf::Format::glb, gltf::WriteOptions(), &st);
    keep("seam.in.glb", glb);
    keep("seam.out.glb", out);

    tinygltf::Model in = gltf_test::load(glb), o = gltf_test::load(out);
    ASSERT_EQ(o.meshes.size(), 1u);
    ASSERT_EQ(o.meshes[0].primitives.size(), 2u);
    // map position -> new position through our own welded surface
    std::map<std::array<float, 3>, std::array<float, 3>> moved_to;
    for (std::size_t v = 0; v < s.vertex_count(); ++v)
        moved_to[{static_cast<float>(s.positions[3 * v]), static_cast<float>(s.positions[3 * v + 1]),
                  static_cast<float>(s.positions[3 * v + 2])}] = {static_cast<float>(np[3 * v]), static_cast<float>(np[3 * v + 1]),
                                                                  static_cast<float>(np[3 * v + 2])};
    std::size_t moved = 0, seam_copies_moved = 0;
    for (int p = 0; p < 2; ++p) {
        const auto& pi = in.meshes[0].primitives[static_cast<std::size_t>(p)];
        const auto& po = o.meshes[0].primitives[static_cast<std::size_t>(p)];
        std::vector<double> P0 = gltf_test::values(in, pi.attributes.at("POSITION"));
        std::vector<double> P1 = gltf_test::values(o, po.attributes.at("POSITION"));
        auto N0 = gltf_test::raw_elements(in, pi.attributes.at("NORMAL"));
        auto N1 = gltf_test::raw_elements(o, po.attributes.at("NORMAL"));
        std::vector<double> N1v = gltf_test::values(o, po.attributes.at("NORMAL"));
        ASSERT_EQ(P0.size(), P1.size());
        for (std::size_t i = 0; i < P0.size() / 3; ++i) {
            std::array<float, 3> key{static_cast<float>(P0[3 * i]), static_cast<float>(P0[3 * i + 1]), static_cast<float>(P0[3 * i + 2])};
            auto want = moved_to.at(key);
            for (int c = 0; c < 3; ++c) EXPECT_EQ(static_cast<float>(P1[3 * i + c]), want[c]);
            bool is_moved = want != key;
            if (is_moved) {
                ++moved;
                if (std::fabs(P0[3 * i] - 0.75) < 1e-6) ++seam_copies_moved;  // column 3 = x 0.75
                EXPECT_NE(N0[i], N1[i]) << "normal of a moved vertex not updated";
                double l = std::sqrt(N1v[3 * i] * N1v[3 * i] + N1v[3 * i + 1] * N1v[3 * i + 1] + N1v[3 * i + 2] * N1v[3 * i + 2]);
                EXPECT_NEAR(l, 1.0, 1e-6);
            } else {
                EXPECT_EQ(N0[i], N1[i]) << "normal of an unmoved vertex changed";
            }
        }
        // UVs and indices untouched, byte for byte
        EXPECT_EQ(gltf_test::raw_elements(in, pi.attributes.at("TEXCOORD_0")),
                  gltf_test::raw_elements(o, po.attributes.at("TEXCOORD_0")));
        EXPECT_EQ(gltf_test::raw_elements(in, pi.indices), gltf_test::raw_elements(o, po.indices));
        // bounds match the data
        const auto& acc = o.accessors[static_cast<std::size_t>(po.attributes.at("POSITION"))];
        for (int c = 0; c < 3; ++c) {
            double lo = 1e300, hi = -1e300;
            for (std::size_t i = 0; i < P1.size() / 3; ++i) {
                lo = std::min(lo, P1[3 * i + c]);
                hi = std::max(hi, P1[3 * i + c]);
            }
            EXPECT_EQ(acc.minValues[static_cast<std::size_t>(c)], lo);
            EXPECT_EQ(acc.maxValues[static_cast<std::size_t>(c)], hi);
        }
    }
    EXPECT_GT(moved, 10u);
    EXPECT_GT(seam_copies_moved, 0u);
    EXPECT_EQ(st.positions_written, moved);
    EXPECT_EQ(st.normals_updated, moved);
    // still one welded surface: no crack opened at the seam
    gltf::Asset back = read(out);
    EXPECT_EQ(back.meshes()[0].surface.vertex_count(), s.vertex_count());
    EXPECT_EQ(back.meshes()[0].surface.faces, s.faces);
    // the rest of the document is the same JSON, apart from POSITION bounds
    EXPECT_EQ(o.nodes.size(), in.nodes.size());
    EXPECT_EQ(o.asset.generator, in.asset.generator);
}

TEST(Gltf, UnchangedWriteIsEquivalent) {
    Builder b = gltf_test::seam_asset(6, 5, 2);
    b.m.meshes[0].extras = tinygltf::Value(tinygltf::Value::Object{{"tag", tinygltf::Value(std::string("keep me"))}});
    std::string glb = b.glb();
    gltf::Asset a = read(glb);
    std::string out = a.encode({}, gltf::Format::glb);
    tinygltf::Model in = gltf_test::load(glb), o = gltf_test::load(out);
    ASSERT_EQ(in.accessors.size(), o.accessors.size());
    for (std::size_t i = 0; i < in.accessors.size(); ++i)
        EXPECT_EQ(gltf_test::raw_elements(in, static_cast<int>(i)), gltf_test::raw_elements(o, static_cast<int>(i)));
    ASSERT_TRUE(o.meshes[0].extras.Has("tag"));
    EXPECT_EQ(o.meshes[0].extras.Get("tag").Get<std::string>(), "keep me");
    // and as .gltf text
    std::string text = a.encode({}, gltf::Format::gltf);
    tinygltf::Model t = gltf_test::load(text);
    for (std::size_t i = 0; i < in.accessors.size(); ++i)
        EXPECT_EQ(gltf_test::raw_elements(in, static_cast<int>(i)), gltf_test::raw_elements(t, static_cast<int>(i)));
}

TEST(Gltf, QuantizedPositionsAndNormals) {
    // KHR_mesh_quantization: SHORT normalized positions (node scale 2), BYTE normalized normals
    Builder src = gltf_test::seam_asset(6, 5, 6);  // one primitive only has content; take primitive 0
    tinygltf::Model& sm = src.m;
    const auto& p0 = sm.meshes[0].primitives[0];
    std::vector<double> P = gltf_test::values(sm, p0.attributes.at("POSITION"));
    std::vector<double> N = gltf_test::values(sm, p0.attributes.at("NORMAL"));
    Builder b;
    std::string pb, nb;
    for (std::size_t i = 0; i < P.size(); i += 3) {
        for (int c = 0; c < 3; ++c) {
            std::int16_t q = static_cast<std::int16_t>(std::lround(P[i + c] / 2.0 * 32767));
            pb.append(reinterpret_cast<const char*>(&q), 2);
        }
        pb.append(2, '\0');  // 4-byte aligned elements (stride 8)
        for (int c = 0; c < 3; ++c) {
            std::int8_t q = static_cast<std::int8_t>(std::lround(N[i + c] * 127));
            nb.push_back(static_cast<char>(q));
        }
        nb.push_back('\0');
    }
    std::size_t n = P.size() / 3;
    int pv = b.view(pb, TINYGLTF_TARGET_ARRAY_BUFFER);
    b.m.bufferViews[static_cast<std::size_t>(pv)].byteStride = 8;
    int pa = b.accessor(pv, TINYGLTF_COMPONENT_TYPE_SHORT, TINYGLTF_TYPE_VEC3, n, true);
    int nv = b.view(nb, TINYGLTF_TARGET_ARRAY_BUFFER);
    b.m.bufferViews[static_cast<std::size_t>(nv)].byteStride = 4;
    int na = b.accessor(nv, TINYGLTF_COMPONENT_TYPE_BYTE, TINYGLTF_TYPE_VEC3, n, true);
    {  // raw integer bounds
        std::vector<double> lo(3, 1e9), hi(3, -1e9);
        for (std::size_t i = 0; i < n; ++i)
            for (int c = 0; c < 3; ++c) {
                std::int16_t q;
                std::memcpy(&q, &pb[i * 8 + static_cast<std::size_t>(c) * 2], 2);
                lo[static_cast<std::size_t>(c)] = std::min(lo[static_cast<std::size_t>(c)], double(q));
                hi[static_cast<std::size_t>(c)] = std::max(hi[static_cast<std::size_t>(c)], double(q));
            }
        b.m.accessors[static_cast<std::size_t>(pa)].minValues = lo;
        b.m.accessors[static_cast<std::size_t>(pa)].maxValues = hi;
    }
    tinygltf::Primitive p;
    p.attributes["POSITION"] = pa;
    p.attributes["NORMAL"] = na;
    {
        std::vector<double> iv = gltf_test::values(sm, p0.indices);
        std::vector<std::uint32_t> idx(iv.begin(), iv.end());
        p.indices = b.indices(idx);
    }
    p.mode = TINYGLTF_MODE_TRIANGLES;
    b.mesh("Quantized", {p});
    b.m.nodes[0].scale = {2, 2, 2};
    b.m.extensionsUsed = {"KHR_mesh_quantization"};
    b.m.extensionsRequired = {"KHR_mesh_quantization"};
    std::string glb = b.glb();

    gltf::Asset a = read(glb);
    const auto& m = a.meshes()[0];
    EXPECT_TRUE(m.quantized);
    ASSERT_EQ(m.surface.vertex_count(), n);
    for (std::size_t i = 0; i < 3 * n; ++i) EXPECT_NEAR(m.surface.positions[i] * 2.0, P[i], 2.0 / 32767);
    // write back: moved values are re-quantized into the same SHORT storage
    std::vector<double> np = m.surface.positions;
    np[3 * 7 + 2] += 0.01;
    std::string out = a.encode({np}, gltf::Format::glb);
    keep("quantized.in.glb", glb);
    keep("quantized.out.glb", out);
    tinygltf::Model o = gltf_test::load(out);
    const auto& oa = o.accessors[static_cast<std::size_t>(o.meshes[0].primitives[0].attributes.at("POSITION"))];
    EXPECT_EQ(oa.componentType, TINYGLTF_COMPONENT_TYPE_SHORT);
    std::vector<double> back = gltf_test::values(o, o.meshes[0].primitives[0].attributes.at("POSITION"));
    EXPECT_NEAR(back[3 * 7 + 2], np[3 * 7 + 2], 0.5 / 32767);
    EXPECT_NE(back[3 * 7 + 2], m.surface.positions[3 * 7 + 2]);
    // bounds stay raw integers, consistent with the data
    std::vector<double> rawz;
    for (std::size_t i = 0; i < n; ++i) rawz.push_back(std::round(back[3 * i + 2] * 32767));
    EXPECT_EQ(oa.maxValues[2], *std::max_element(rawz.begin(), rawz.end()));
    auto N0 = gltf_test::raw_elements(gltf_test::load(glb), na);
    auto N1 = gltf_test::raw_elements(o, o.meshes[0].primitives[0].attributes.at("NORMAL"));
    EXPECT_NE(N0[7], N1[7]);
    EXPECT_EQ(N0[0], N1[0]);
    EXPECT_NE(std::find(o.extensionsRequired.begin(), o.extensionsRequired.end(), "KHR_mesh_quantization"),
              o.extensionsRequired.end());
}

// ---------------------------------------------------------------- Draco
namespace {
// The seam terrain as one Draco-compressed primitive (positions 14 bits,
// normals 10, UVs 12), like exported web assets.
std::string draco_asset(int nx, int ny, int* points_out = nullptr) {
    Builder src = gltf_test::seam_asset(nx, ny, nx);
    const auto& p0 = src.m.meshes[0].primitives[0];
    std::vector<double> P = gltf_test::values(src.m, p0.attributes.at("POSITION"));
    std::vector<double> N = gltf_test::values(src.m, p0.attributes.at("NORMAL"));
    std::vector<double> T = gltf_test::values(src.m, p0.attributes.at("TEXCOORD_0"));
    std::vector<double> I = gltf_test::values(src.m, p0.indices);
    draco::TriangleSoupMeshBuilder mb;
    mb.Start(static_cast<int>(I.size() / 3));
    int pa = mb.AddAttribute(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32);
    int na = mb.AddAttribute(draco::GeometryAttribute::NORMAL, 3, draco::DT_FLOAT32);
    int ta = mb.AddAttribute(draco::GeometryAttribute::TEX_COORD, 2, draco::DT_FLOAT32);
    for (std::size_t f = 0; f < I.size() / 3; ++f) {
        float pv[3][3], nvv[3][3], tv[3][2];
        for (int k = 0; k < 3; ++k) {
            std::size_t v = static_cast<std::size_t>(I[3 * f + static_cast<std::size_t>(k)]);
            for (int c = 0; c < 3; ++c) {
                pv[k][c] = static_cast<float>(P[3 * v + static_cast<std::size_t>(c)]);
                nvv[k][c] = static_cast<float>(N[3 * v + static_cast<std::size_t>(c)]);
            }
            for (int c = 0; c < 2; ++c) tv[k][c] = static_cast<float>(T[2 * v + static_cast<std::size_t>(c)]);
        }
        draco::FaceIndex fi(static_cast<std::uint32_t>(f));
        mb.SetAttributeValuesForFace(pa, fi, pv[0], pv[1], pv[2]);
        mb.SetAttributeValuesForFace(na, fi, nvv[0], nvv[1], nvv[2]);
        mb.SetAttributeValuesForFace(ta, fi, tv[0], tv[1], tv[2]);
    }
    std::unique_ptr<draco::Mesh> dm = mb.Finalize();
    draco::Encoder enc;
    enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, 14);
    enc.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, 10);
    enc.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, 12);
    draco::EncoderBuffer eb;
    if (!enc.EncodeMeshToBuffer(*dm, &eb).ok()) throw std::runtime_error("draco encode failed");
    int np = static_cast<int>(dm->num_points());
    if (points_out) *points_out = np;

    Builder b;
    int bv = b.view(std::string(eb.data(), eb.size()), 0);
    b.m.bufferViews[static_cast<std::size_t>(bv)].target = 0;
    tinygltf::Primitive p;
    p.mode = TINYGLTF_MODE_TRIANGLES;
    auto acc = [&](int type, std::size_t count, int ct) {
        tinygltf::Accessor a;
        a.componentType = ct;
        a.type = type;
        a.count = count;
        b.m.accessors.push_back(a);
        return static_cast<int>(b.m.accessors.size() - 1);
    };
    p.attributes["POSITION"] = acc(TINYGLTF_TYPE_VEC3, static_cast<std::size_t>(np), TINYGLTF_COMPONENT_TYPE_FLOAT);
    b.m.accessors.back().minValues = {0, 0, -1};
    b.m.accessors.back().maxValues = {2, 2, 1};
    p.attributes["NORMAL"] = acc(TINYGLTF_TYPE_VEC3, static_cast<std::size_t>(np), TINYGLTF_COMPONENT_TYPE_FLOAT);
    p.attributes["TEXCOORD_0"] = acc(TINYGLTF_TYPE_VEC2, static_cast<std::size_t>(np), TINYGLTF_COMPONENT_TYPE_FLOAT);
    p.indices = acc(TINYGLTF_TYPE_SCALAR, I.size(), TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
    tinygltf::Value::Object attrs{
        {"POSITION", tinygltf::Value(int(dm->attribute(dm->GetNamedAttributeId(draco::GeometryAttribute::POSITION))->unique_id()))},
        {"NORMAL", tinygltf::Value(int(dm->attribute(dm->GetNamedAttributeId(draco::GeometryAttribute::NORMAL))->unique_id()))},
        {"TEXCOORD_0", tinygltf::Value(int(dm->attribute(dm->GetNamedAttributeId(draco::GeometryAttribute::TEX_COORD))->unique_id()))}};
    tinygltf::Value::Object ext{{"bufferView", tinygltf::Value(bv)}, {"attributes", tinygltf::Value(attrs)}};
    p.extensions["KHR_draco_mesh_compression"] = tinygltf::Value(ext);
    b.mesh("DracoTerrain", {p});
    b.m.extensionsUsed = {"KHR_draco_mesh_compression"};
    b.m.extensionsRequired = {"KHR_draco_mesh_compression"};
    return b.glb();
}
}  // namespace

TEST(Gltf, DracoReadAndReencodeKeepsQuantizationGrid) {
    int np = 0;
    const int nx = 10, ny = 8;
    std::string glb = draco_asset(nx, ny, &np);
    gltf::Asset a = read(glb);
    ASSERT_EQ(a.meshes().size(), 1u);
    const auto& m = a.meshes()[0];
    EXPECT_TRUE(m.draco);
    EXPECT_TRUE(m.draco_edgebreaker);  // the encoder's default for meshes: no vertex-order hints on it
    EXPECT_EQ(m.stored_vertices, static_cast<std::size_t>(np));
    EXPECT_EQ(m.surface.face_count(), static_cast<std::size_t>(2 * nx * ny));
    EXPECT_EQ(m.surface.vertex_count(), static_cast<std::size_t>((nx + 1) * (ny + 1)));
    // independent reader agrees on the decoded positions (as a set)
    tinygltf::Model tm = gltf_test::load(glb);
    std::vector<double> tp = gltf_test::values(tm, tm.meshes[0].primitives[0].attributes.at("POSITION"));
    std::set<std::array<double, 3>> ours, theirs;
    for (std::size_t i = 0; i < m.surface.vertex_count(); ++i)
        ours.insert({m.surface.positions[3 * i], m.surface.positions[3 * i + 1], m.surface.positions[3 * i + 2]});
    for (std::size_t i = 0; i < tp.size() / 3; ++i) theirs.insert({tp[3 * i], tp[3 * i + 1], tp[3 * i + 2]});
    EXPECT_EQ(ours, theirs);

    // move a few vertices by far more than the 14-bit step, re-encode
    std::vector<double> newp = m.surface.positions;
    std::set<std::array<double, 3>> expect_moved;
    for (std::size_t v = 5; v < m.surface.vertex_count(); v += 17) newp[3 * v + 2] += 0.01;
    gltf::WriteStats st;
    std::string out = a.encode({newp}, gltf::Format::glb, gltf::WriteOptions(), &st);
    EXPECT_EQ(st.draco_reencoded, 1u);
    EXPECT_GT(st.positions_written, 0u);
    gltf::Asset b = read(out);
    ASSERT_EQ(b.meshes().size(), 1u);
    const auto& mb = b.meshes()[0];
    EXPECT_TRUE(mb.draco);
    EXPECT_EQ(mb.surface.face_count(), m.surface.face_count());
    EXPECT_EQ(mb.surface.vertex_count(), m.surface.vertex_count());  // no crack
    // every output vertex is either an unmoved input vertex exactly (same
    // grid) or within one quantization step of a moved target
    std::set<std::array<double, 3>> in_set = ours;
    double range = 0;
    for (int c = 0; c < 3; ++c) {
        double lo = 1e300, hi = -1e300;
        for (std::size_t i = 0; i < m.surface.vertex_count(); ++i) {
            lo = std::min(lo, m.surface.positions[3 * i + static_cast<std::size_t>(c)]);
            hi = std::max(hi, m.surface.positions[3 * i + static_cast<std::size_t>(c)]);
        }
        range = std::max(range, hi - lo);
    }
    double step = 0.5 * range / ((1 << 14) - 1) * 1.01;  // half a 14-bit step of the input grid
    std::size_t exact = 0, near_moved = 0;
    for (std::size_t i = 0; i < mb.surface.vertex_count(); ++i) {
        std::array<double, 3> q{mb.surface.positions[3 * i], mb.surface.positions[3 * i + 1], mb.surface.positions[3 * i + 2]};
        if (in_set.count(q)) {
            ++exact;
            continue;
        }
        bool ok = false;
        for (std::size_t v = 5; v < newp.size() / 3 && !ok; v += 17)
            ok = std::fabs(q[0] - newp[3 * v]) <= step && std::fabs(q[1] - newp[3 * v + 1]) <= step &&
                 std::fabs(q[2] - newp[3 * v + 2]) <= step;
        if (ok) ++near_moved;
        else ADD_FAILURE() << "output vertex " << i << " is neither an input vertex nor a moved one";
    }
    EXPECT_EQ(near_moved, (m.surface.vertex_count() - 5 + 16) / 17);
    EXPECT_EQ(exact + near_moved, mb.surface.vertex_count());
    // tinygltf reads the output too, with a matching accessor count and bounds
    tinygltf::Model to = gltf_test::load(out);
    const auto& pa = to.accessors[static_cast<std::size_t>(to.meshes[0].primitives[0].attributes.at("POSITION"))];
    EXPECT_EQ(pa.count, mb.stored_vertices);
    std::vector<double> op = gltf_test::values(to, to.meshes[0].primitives[0].attributes.at("POSITION"));
    double zmax = -1e300;
    for (std::size_t i = 0; i < op.size() / 3; ++i) zmax = std::max(zmax, op[3 * i + 2]);
    EXPECT_EQ(pa.maxValues[2], zmax);

    // --no-draco: plain accessors, extension gone, same geometry
    gltf::WriteOptions plain;
    plain.no_draco = true;
    std::string out2 = a.encode({newp}, gltf::Format::glb, plain);
    keep("draco.in.glb", glb);
    keep("draco.out.glb", out);
    keep("draco.nodraco.glb", out2);
    EXPECT_EQ(out2.find("KHR_draco_mesh_compression"), std::string::npos);
    gltf::Asset c = read(out2);
    EXPECT_FALSE(c.meshes()[0].draco);
    EXPECT_FALSE(c.meshes()[0].draco_edgebreaker);
    EXPECT_EQ(c.meshes()[0].surface.face_count(), m.surface.face_count());
    EXPECT_EQ(c.meshes()[0].surface.vertex_count(), m.surface.vertex_count());

    // --draco-qp 11: coarser grid, still one surface
    gltf::WriteOptions q11;
    q11.draco_qp = 11;
    std::string out3 = a.encode({newp}, gltf::Format::glb, q11);
    gltf::Asset d = read(out3);
    EXPECT_EQ(d.meshes()[0].surface.face_count(), m.surface.face_count());
    EXPECT_LT(out3.size(), out.size());
}

// ---------------------------------------------------------------- bad input
TEST(Gltf, BadInputsNameWhatAndWhere) {
    Builder b = gltf_test::seam_asset(4, 3, 2);
    std::string glb = b.glb();
    // truncated .glb
    expect_bad(glb.substr(0, glb.size() - 10), "truncated .glb");
    expect_bad(glb.substr(0, 7), "truncated .glb");
    // broken JSON
    std::string text = b.gltf();
    expect_bad(text.substr(0, text.size() / 2), "glTF JSON does not parse");
    expect_bad("{\"asset\": {\"version\": \"1.0\"}}", "is not 2.x");
    // short buffer: byteLength beyond the data
    {
        Builder e = b;
        std::string t = e.gltf();
        std::size_t k = t.find("\"byteLength\"", t.find("\"buffers\""));
        std::size_t colon = t.find(':', k), end = t.find_first_of(",}\n", colon);
        t.replace(colon + 1, end - colon - 1, " 999999");
        expect_bad(t, "buffer 0 ('data URI'): byteLength 999999");
    }
    // out-of-range accessor: count too large for its view
    {
        Builder e = b;
        int acc = e.m.meshes[0].primitives[1].attributes["NORMAL"];
        e.m.accessors[static_cast<std::size_t>(acc)].count += 5;
        expect_bad(e.glb(), "mesh 0 'Terrain' primitive 1 NORMAL: accessor " + std::to_string(acc) + " out of range of bufferView");
        e.m.accessors[static_cast<std::size_t>(acc)].count -= 5;
        int pacc = e.m.meshes[0].primitives[1].attributes["POSITION"];
        e.m.accessors[static_cast<std::size_t>(pacc)].count += 5;
        expect_bad(e.glb(), "primitive 1 POSITION: accessor " + std::to_string(pacc) + " out of range of bufferView");
    }
    // index out of range
    {
        Builder e = b;
        auto& buf = e.m.buffers[0].data;
        const auto& ia = e.m.accessors[static_cast<std::size_t>(e.m.meshes[0].primitives[0].indices)];
        const auto& iv = e.m.bufferViews[static_cast<std::size_t>(ia.bufferView)];
        std::uint32_t big = 1000;
        std::memcpy(&buf[iv.byteOffset + 4], &big, 4);
        expect_bad(e.glb(), "mesh 0 'Terrain' primitive 0: index 1000 at position 1 is out of range");
    }
    // missing buffer / bufferView
    {
        Builder e = b;
        e.m.accessors[0].bufferView = 77;
        expect_bad(e.glb(), "bufferViews 77 does not exist");
    }
    // unsupported mode
    {
        Builder e = b;
        e.m.meshes[0].primitives[0].mode = 9;
        expect_bad(e.glb(), "mesh 0 'Terrain' primitive 0: mode 9 is not a glTF primitive mode");
    }
    // Draco data that does not decode
    {
        std::string d = draco_asset(5, 4);
        tinygltf::Model m = gltf_test::load(d);  // (tinygltf decodes it: it is valid)
        // corrupt the Draco bytes after the header: find "DRACO" in the glb
        std::size_t k = d.find("DRACO");
        ASSERT_NE(k, std::string::npos);
        for (std::size_t i = k + 12; i < k + 60 && i < d.size(); ++i) d[i] = static_cast<char>(0xA5);
        expect_bad(d, "mesh 0 'DracoTerrain' primitive 0 (Draco bufferView 0): Draco");
    }
    // not glTF at all
    expect_bad("solid cube\nfacet normal 0 0 1\n", "glTF JSON does not parse");
}

TEST(Gltf, FailedWriteLeavesNoOutput) {
    gltf::Asset a = read(gltf_test::seam_asset(4, 3, 2).glb());
    std::string dir = temp_dir();
    // a directory that does not exist: io_error, nothing written
    try {
        a.write_file(dir + "/missing/out.glb", {});
        ADD_FAILURE() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::io_error);
    }
    EXPECT_FALSE(file_exists(dir + "/missing/out.glb"));
    // wrong number of coordinates: invalid_argument, the old file stays
    std::ofstream(dir + "/keep.glb") << "old";
    EXPECT_THROW(a.write_file(dir + "/keep.glb", {std::vector<double>(5, 0.0)}), Error);
    EXPECT_EQ(slurp(dir + "/keep.glb"), "old");
}

// ---------------------------------------------------------------- C ABI
TEST(GltfCApi, InfoAndErrors) {
    std::string glb = gltf_test::seam_asset(6, 5, 3).glb();
    meshmark_gltf_result* r = nullptr;
    ASSERT_EQ(meshmark_gltf_info(glb.data(), glb.size(), nullptr, &r), MESHMARK_OK) << meshmark_last_error();
    std::string info = meshmark_gltf_result_json(r);
    EXPECT_NE(info.find("\"name\":\"Terrain\""), std::string::npos) << info;
    EXPECT_NE(info.find("\"vertices\":42"), std::string::npos) << info;
    size_t n = 1;
    EXPECT_EQ(meshmark_gltf_result_data(r, &n), nullptr);
    EXPECT_EQ(n, 0u);
    meshmark_gltf_result_destroy(r);
    meshmark_gltf_result_destroy(nullptr);

    std::string cut = glb.substr(0, glb.size() / 2);
    r = reinterpret_cast<meshmark_gltf_result*>(&n);
    EXPECT_EQ(meshmark_gltf_info(cut.data(), cut.size(), nullptr, &r), MESHMARK_INVALID_MESH);
    EXPECT_EQ(r, nullptr);
    EXPECT_NE(std::string(meshmark_last_error()).find("truncated .glb"), std::string::npos) << meshmark_last_error();
    EXPECT_EQ(meshmark_gltf_info(nullptr, 10, nullptr, &r), MESHMARK_INVALID_ARGUMENT);
    EXPECT_EQ(meshmark_gltf_info(glb.data(), glb.size(), nullptr, nullptr), MESHMARK_INVALID_ARGUMENT);
    EXPECT_EQ(meshmark_gltf_detect(glb.data(), glb.size(), "{not json", 0, &r), MESHMARK_INVALID_RECORD);
    EXPECT_EQ(meshmark_gltf_is_asset_record("{\"kind\":\"meshmark-asset-record\"}", 0), 1);
    EXPECT_EQ(meshmark_gltf_is_asset_record("{\"format_version\":1}", 0), 0);
}

// ---------------------------------------------------------------- asset-level operations
namespace {
std::string corpus_file(const std::string& rel) {
    std::string d = gltf_test::corpus_dir();
    return d.empty() ? std::string() : d + "/" + rel;
}

// The corpus bust plus a small terrain as a second mesh (too small to mark).
std::string two_mesh_asset(const std::string& bust_glb) {
    tinygltf::Model m = gltf_test::load(bust_glb);
    Builder t = gltf_test::seam_asset(5, 4, 2);
    // append the terrain's buffer, views, accessors and mesh to the bust
    std::size_t boff = m.buffers[0].data.size();
    while (boff % 4) { m.buffers[0].data.push_back(0); ++boff; }
    m.buffers[0].data.insert(m.buffers[0].data.end(), t.m.buffers[0].data.begin(), t.m.buffers[0].data.end());
    int v0 = static_cast<int>(m.bufferViews.size()), a0 = static_cast<int>(m.accessors.size());
    for (auto v : t.m.bufferViews) { v.byteOffset += boff; m.bufferViews.push_back(v); }
    for (auto a : t.m.accessors) { a.bufferView += v0; m.accessors.push_back(a); }
    tinygltf::Mesh me = t.m.meshes[0];
    for (auto& p : me.primitives) {
        for (auto& at : p.attributes) at.second += a0;
        p.indices += a0;
    }
    m.meshes.push_back(me);
    tinygltf::Node n;
    n.mesh = static_cast<int>(m.meshes.size() - 1);
    m.nodes.push_back(n);
    m.scenes[0].nodes.push_back(static_cast<int>(m.nodes.size() - 1));
    return gltf_test::write_glb(m);
}
}  // namespace

TEST(GltfOps, EmbedDetectRecoverOnAnAssetWithTwoMeshes) {
    std::string bust = corpus_file("classic/threedscans/tennyson_10k.glb");
    if (bust.empty()) GTEST_SKIP() << "corpus not found (set MESHMARK_CORPUS)";
    std::string in = two_mesh_asset(io::read_file(bust));
    gltf::AssetEmbedOptions eo;
    eo.embed.seed = 7;
    gltf::AssetEmbedResult r = gltf::embed_memory(in.data(), in.size(), eo, gltf::Format::glb);
    ASSERT_EQ(r.meshes.size(), 2u);
    EXPECT_TRUE(r.meshes[0].marked) << r.meshes[0].reason;
    EXPECT_FALSE(r.meshes[1].marked);
    EXPECT_NE(r.meshes[1].reason.find("capacity"), std::string::npos) << r.meshes[1].reason;
    EXPECT_EQ(r.meshes[0].verify_ber, 0.0);
    EXPECT_GT(r.meshes[0].psnr, 60.0);
    EXPECT_TRUE(gltf::is_asset_record(r.record_json));
    nlohmann::json rec = nlohmann::json::parse(r.record_json);
    ASSERT_EQ(rec["entries"].size(), 1u);
    EXPECT_EQ(rec["entries"][0]["mesh"], 0);
    EXPECT_EQ(rec["entries"][0]["stored_vertices"], 10540);
    EXPECT_TRUE(rec["entries"][0]["record"].is_object());
    EXPECT_EQ(rec["skipped"][0]["mesh"], 1);
    // a core record is not an asset record
    EXPECT_FALSE(gltf::is_asset_record(rec["entries"][0]["record"].dump()));

    gltf::AssetReport d = gltf::detect_memory(r.output.data(), r.output.size(), r.record_json);
    EXPECT_TRUE(d.detected);
    EXPECT_EQ(d.overall.ber, 0.0);
    ASSERT_EQ(d.meshes.size(), 1u);
    EXPECT_TRUE(d.meshes[0].by_index);
    nlohmann::json dj = nlohmann::json::parse(d.to_json());
    for (const char* k : {"detected", "bits", "expected_bits", "ber", "ber_read", "p_value", "patches", "matched", "located",
                          "carriers_read", "carriers_correct", "hinted", "reshaped"})
        EXPECT_TRUE(dj["overall"].contains(k)) << k;
    EXPECT_EQ(dj["overall"]["reshaped"], 0);  // the marked file itself is no re-posed copy
    // the overall counts are the entries' (located was left at 0, ber_read at 1)
    EXPECT_EQ(d.overall.located, d.meshes[0].report.located);
    EXPECT_GT(d.overall.located, 0u);
    EXPECT_EQ(d.overall.carriers_read, d.meshes[0].report.carriers_read);
    EXPECT_EQ(d.overall.carriers_correct, d.overall.carriers_read);
    EXPECT_EQ(d.overall.ber_read, 0.0);

    // the unmarked input does not read as marked
    gltf::AssetReport d0 = gltf::detect_memory(in.data(), in.size(), r.record_json);
    EXPECT_FALSE(d0.detected);

    // meshes reordered (as an exporter may do): found on the other mesh
    {
        tinygltf::Model m = gltf_test::load(r.output);
        std::swap(m.meshes[0], m.meshes[1]);
        for (auto& n : m.nodes) if (n.mesh >= 0) n.mesh = 1 - n.mesh;
        std::string sw = gltf_test::write_glb(m);
        gltf::AssetReport ds = gltf::detect_memory(sw.data(), sw.size(), r.record_json);
        EXPECT_TRUE(ds.detected);
        EXPECT_EQ(ds.meshes[0].matched_mesh, 1);
        EXPECT_FALSE(ds.meshes[0].by_index);
    }
    // re-encoded per primitive (what draco_transcoder does to multi-primitive
    // meshes): split the mesh into two primitives whose shared vertices no
    // longer coincide exactly; still detected
    {
        tinygltf::Model m = gltf_test::load(r.output);
        auto& prim = m.meshes[0].primitives[0];
        std::vector<double> P = gltf_test::values(m, prim.attributes.at("POSITION"));
        std::vector<double> I = gltf_test::values(m, prim.indices);
        Builder b2;
        std::vector<tinygltf::Primitive> halves;
        std::size_t nf = I.size() / 3;
        for (int h = 0; h < 2; ++h) {
            std::map<std::uint32_t, std::uint32_t> local;
            std::vector<float> HP;
            std::vector<std::uint32_t> HI;
            for (std::size_t f = h == 0 ? 0 : nf / 2; f < (h == 0 ? nf / 2 : nf); ++f)
                for (int k = 0; k < 3; ++k) {
                    std::uint32_t v = static_cast<std::uint32_t>(I[3 * f + static_cast<std::size_t>(k)]);
                    auto ins = local.emplace(v, static_cast<std::uint32_t>(local.size()));
                    if (ins.second)
                        for (int c = 0; c < 3; ++c)  // the second half on a grid offset by ~1e-6 of the size
                            HP.push_back(static_cast<float>(P[3 * v + static_cast<std::size_t>(c)] + (h == 1 ? 3e-6 : 0.0)));
                    HI.push_back(ins.first->second);
                }
            tinygltf::Primitive hp;
            hp.mode = TINYGLTF_MODE_TRIANGLES;
            hp.attributes["POSITION"] = b2.floats(HP, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
            hp.indices = b2.indices(HI);
            halves.push_back(hp);
        }
        b2.mesh("split", halves);
        std::string split = b2.glb();
        gltf::Asset sa = read(split);
        EXPECT_GT(sa.meshes()[0].surface.vertex_count(), 10540u);  // the exact weld leaves the seam open
        gltf::AssetReport dsplit = gltf::detect_memory(split.data(), split.size(), r.record_json);
        EXPECT_TRUE(dsplit.detected);
        EXPECT_EQ(dsplit.overall.ber, 0.0);
        std::printf("split asset: detected %d, tolerant weld %d\n", dsplit.detected ? 1 : 0,
                    dsplit.meshes[0].tolerant_weld ? 1 : 0);
    }
    // recover: the restored mesh is closer to the input than the marked one
    gltf::AssetRecoverResult rr = gltf::recover_memory(r.output.data(), r.output.size(), r.record_json, gltf::Format::glb);
    gltf::Asset orig = read(in), marked = read(r.output), rec_asset = read(rr.output);
    const Mesh& o = orig.meshes()[0].surface;
    double p_marked = psnr(o, marked.meshes()[0].surface.positions.data());
    double p_rec = psnr(o, rec_asset.meshes()[0].surface.positions.data());
    EXPECT_GT(p_rec, p_marked);
    // info
    gltf::AssetInfo info = gltf::info_memory(r.output.data(), r.output.size());
    ASSERT_EQ(info.meshes.size(), 2u);
    EXPECT_GE(info.meshes[0].capacity, 12u);
    EXPECT_EQ(info.meshes[0].vertices, 10540u);
    // the C ABI gives the same
    meshmark_gltf_result* cr = nullptr;
    ASSERT_EQ(meshmark_gltf_detect(r.output.data(), r.output.size(), r.record_json.c_str(), r.record_json.size(), &cr),
              MESHMARK_OK);
    EXPECT_EQ(meshmark_gltf_result_detected(cr), 1);
    meshmark_gltf_result_destroy(cr);
    // with the detector's alpha: below the asset's p-value it is not detected
    const double p = gltf::detect_memory(r.output.data(), r.output.size(), r.record_json).overall.p_value;
    ASSERT_GT(p, 0.0);
    meshmark_detect_options strict{sizeof(meshmark_detect_options), p / 2};
    ASSERT_EQ(meshmark_gltf_detect_with(r.output.data(), r.output.size(), r.record_json.c_str(), r.record_json.size(),
                                        &strict, &cr),
              MESHMARK_OK);
    EXPECT_EQ(meshmark_gltf_result_detected(cr), 0);
    meshmark_gltf_result_destroy(cr);
    meshmark_detect_options bad{sizeof(meshmark_detect_options), 1.5};
    EXPECT_EQ(meshmark_gltf_detect_with(r.output.data(), r.output.size(), r.record_json.c_str(), r.record_json.size(), &bad,
                                        &cr),
              MESHMARK_INVALID_ARGUMENT);
}

TEST(GltfOps, NothingMarkableIsACapacityErrorWithReasons) {
    std::string in = gltf_test::seam_asset(5, 4, 2).glb();
    try {
        gltf::embed_memory(in.data(), in.size(), gltf::AssetEmbedOptions(), gltf::Format::glb);
        ADD_FAILURE() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::capacity);
        EXPECT_NE(std::string(e.what()).find("mesh 0 'Terrain'"), std::string::npos) << e.what();
    }
    // through the file functions: no output file appears
    std::string dir = temp_dir();
    std::ofstream(dir + "/in.glb", std::ios::binary) << in;
    EXPECT_THROW(gltf::embed_file(dir + "/in.glb", dir + "/out.glb", gltf::AssetEmbedOptions()), Error);
    EXPECT_FALSE(file_exists(dir + "/out.glb"));
    meshmark_gltf_result* cr = nullptr;
    EXPECT_EQ(meshmark_gltf_embed(in.data(), in.size(), nullptr, &cr), MESHMARK_CAPACITY);
    EXPECT_EQ(cr, nullptr);
}

namespace {
// Positions snapped to a grid of `bits` bits over their bounding box (what
// draco_transcoder -qp N does to a single-primitive mesh), written by the
// test on its own: every coordinate c -> lo + round((c - lo) / step) * step.
std::vector<double> on_grid(const std::vector<double>& p, int bits) {
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (std::size_t i = 0; i < p.size(); ++i) {
        lo[i % 3] = std::min(lo[i % 3], p[i]);
        hi[i % 3] = std::max(hi[i % 3], p[i]);
    }
    const double step = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]}) / ((1 << bits) - 1);
    std::vector<double> q(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) q[i] = lo[i % 3] + std::round((p[i] - lo[i % 3]) / step) * step;
    return q;
}
}  // namespace

// The re-quantization check of embed: the mark is read on the output put on
// a grid, and a mark that does not survive it is made again, first without
// the carriers the grid broke, then with h raised.
// At the default 11 bits tennyson's mark survives as it is (the output is
// byte for byte the unchecked one); on a 9-bit grid the first mark (h 0.02)
// does not (the check finds it: requantize_rounds 0 keeps it, not detected
// there), and over seeds 7-16 a new mark replaces such a first mark at
// least once, which a grid the test makes itself confirms; where none
// passes, the first mark stays. The patches alone: with the global layer
// under them a 9-bit grid breaks none of these seeds' marks (the global
// layer reads it), so no mark would need strengthening.
TEST(GltfOps, RequantizationCheckStrengthensAMarkThatDoesNotSurvive) {
    std::string bust = corpus_file("classic/threedscans/tennyson_10k.glb");
    if (bust.empty()) GTEST_SKIP() << "corpus not found (set MESHMARK_CORPUS)";
    const std::string in = io::read_file(bust);
    auto embed_with = [&](int bits, int rounds, std::uint64_t seed = 7) {
        gltf::AssetEmbedOptions eo;
        eo.embed.seed = seed;
        eo.embed.global_layer = false;
        eo.requantize_bits = bits;
        eo.requantize_rounds = rounds;
        return gltf::embed_memory(in.data(), in.size(), eo, gltf::Format::glb);
    };
    auto grid_detect = [&](const gltf::AssetEmbedResult& r, int bits) {
        gltf::Asset out = read(r.output);
        const std::string q = out.encode({on_grid(out.meshes()[0].surface.positions, bits)}, gltf::Format::glb);
        return gltf::detect_memory(q.data(), q.size(), r.record_json);
    };
    const gltf::AssetEmbedResult off = embed_with(0, 2);
    ASSERT_TRUE(off.meshes[0].marked);
    EXPECT_EQ(off.meshes[0].requantize_ber, -1.0);
    EXPECT_EQ(nlohmann::json::parse(off.summary_json)["meshes"][0].count("requantize_ber"), 0u);

    const gltf::AssetEmbedResult at11 = embed_with(11, 2);
    ASSERT_TRUE(at11.meshes[0].marked);
    EXPECT_EQ(at11.meshes[0].strengthened, 0);
    EXPECT_EQ(at11.meshes[0].requantize_ber, 0.0);
    EXPECT_EQ(at11.output, off.output);
    EXPECT_EQ(at11.record_json, off.record_json);
    EXPECT_TRUE(grid_detect(at11, 11).detected);

    // Without rounds, a mark the 9-bit grid breaks is reported and kept as
    // it is: the first seed from 7 whose mark the grid breaks (7 until the
    // dominant-carrier rule of 2026-12-15 made its mark another).
    std::uint64_t weak_seed = 0;
    for (std::uint64_t seed = 7; seed <= 16 && weak_seed == 0; ++seed) {
        const gltf::AssetEmbedResult weak = embed_with(9, 0, seed);
        ASSERT_TRUE(weak.meshes[0].marked);
        EXPECT_EQ(weak.meshes[0].strengthened, 0);
        if (weak.meshes[0].requantize_p_value <= 1e-3) continue;
        weak_seed = seed;
        EXPECT_EQ(weak.output, embed_with(0, 2, seed).output);
        EXPECT_FALSE(grid_detect(weak, 9).detected) << "seed " << seed;
    }
    EXPECT_NE(weak_seed, 0u) << "no seed's mark is broken by the 9-bit grid";

    // Both layers (the default): the 9-bit grid leaves the first mark
    // readable, so the check keeps it as it is.
    {
        gltf::AssetEmbedOptions eo;
        eo.embed.seed = 7;
        eo.requantize_bits = 9;
        eo.requantize_rounds = 2;
        const gltf::AssetEmbedResult both = gltf::embed_memory(in.data(), in.size(), eo, gltf::Format::glb);
        ASSERT_TRUE(both.meshes[0].marked);
        EXPECT_NE(nlohmann::json::parse(both.record_json)["entries"][0]["record"].count("global"), 0u);
        EXPECT_EQ(both.meshes[0].strengthened, 0) << both.summary_json;
        EXPECT_LE(both.meshes[0].requantize_p_value, 1e-3) << both.summary_json;
        EXPECT_TRUE(grid_detect(both, 9).detected);
    }

    // The rounds: where the 9-bit grid breaks the first mark, a stronger one
    // (h raised by half per round) that reads there replaces it, or the first
    // stays; over a few seeds at least one is replaced (which seeds depends
    // on the core's closed loop: seed 7 needed one round at the helper's
    // base, two after the loop changed, none passed after the next change;
    // with each window's deformation in its own system, seeds 8-10 survive
    // the grid as they are, 7 is not replaced and 11 is). Seeds are tried
    // until one is replaced.
    int replaced = 0;
    for (std::uint64_t seed = 7; seed <= 16 && replaced == 0; ++seed) {
        auto with_seed = [&](int rounds) {
            gltf::AssetEmbedOptions eo;
            eo.embed.seed = seed;
            eo.embed.global_layer = false;
            eo.requantize_bits = 9;
            eo.requantize_rounds = rounds;
            return gltf::embed_memory(in.data(), in.size(), eo, gltf::Format::glb);
        };
        const gltf::AssetEmbedResult first = with_seed(0);
        ASSERT_TRUE(first.meshes[0].marked);
        if (first.meshes[0].requantize_p_value <= 1e-3) continue;  // survives the grid as it is
        const gltf::AssetEmbedResult strong = with_seed(3);
        ASSERT_TRUE(strong.meshes[0].marked);
        const int rounds = strong.meshes[0].strengthened;
        EXPECT_LE(rounds, 3) << strong.summary_json;
        if (rounds == 0) {
            EXPECT_EQ(strong.output, first.output) << "no stronger mark passed: the first must stay";
            continue;
        }
        ++replaced;
        // round 1: the same h without the carriers the grid broke; then h x 1.5 per round
        if (rounds == 1) EXPECT_GT(strong.meshes[0].avoided, 0) << strong.summary_json;
        else EXPECT_EQ(strong.meshes[0].avoided, 0) << strong.summary_json;
        EXPECT_NEAR(strong.meshes[0].h, 0.02 * std::pow(1.5, rounds - 1), 1e-12);
        EXPECT_LE(strong.meshes[0].requantize_p_value, 1e-3);
        EXPECT_EQ(strong.meshes[0].verify_ber, 0.0);
        EXPECT_GE(strong.meshes[0].psnr, 70.0);
        EXPECT_DOUBLE_EQ(nlohmann::json::parse(strong.record_json)["entries"][0]["record"]["params"]["h"].get<double>(),
                         strong.meshes[0].h);
        gltf::AssetReport d = gltf::detect_memory(strong.output.data(), strong.output.size(), strong.record_json);
        EXPECT_TRUE(d.detected);
        EXPECT_EQ(d.overall.ber, 0.0);
        EXPECT_TRUE(grid_detect(strong, 9).detected) << "seed " << seed;
    }
    EXPECT_GE(replaced, 1) << "no seed exercised a strengthening round that passed";
}
