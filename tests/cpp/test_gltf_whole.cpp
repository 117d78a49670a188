// One payload per asset: an asset of several meshes, each stored in a frame
// of its own under a node that places it, marked as one surface in the
// scene's frame; detected on the asset, on the same surface merged into one
// mesh (what gltfpack and an OBJ export make of it) and split another way.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fixtures.hpp"
#include "meshmark/gltf.hpp"
#include "meshmark/io.hpp"
#include "test_gltf_util.hpp"

using namespace meshmark;
using gltf_test::Builder;
using json = nlohmann::ordered_json;

namespace {

// A node transform x -> s R x + t, R about the axis (1, 2, 3) by `angle`.
struct Trs {
    double angle, scale;
    std::array<double, 3> t;
    std::array<double, 9> rotation() const {
        const double n = std::sqrt(14.0), x = 1 / n, y = 2 / n, z = 3 / n;
        const double c = std::cos(angle), s = std::sin(angle), k = 1 - c;
        return {{c + x * x * k, x * y * k - z * s, x * z * k + y * s, y * x * k + z * s, c + y * y * k,
                 y * z * k - x * s, z * x * k - y * s, z * y * k + x * s, c + z * z * k}};
    }
    std::vector<double> quaternion() const {  // x, y, z, w
        const double n = std::sqrt(14.0), h = std::sin(angle / 2);
        return {h / n, 2 * h / n, 3 * h / n, std::cos(angle / 2)};
    }
    // the local coordinates that the node puts at scene point p
    std::array<double, 3> local(const double* p) const {
        const auto R = rotation();
        std::array<double, 3> out{};
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) out[r] += R[3 * c + r] * (p[c] - t[c]) / scale;
        return out;
    }
};

// The mesh's triangles grouped by `part_of` (triangle index -> part), one
// glTF mesh per part under a node with the part's transform.
std::string split_asset(const Mesh& scene, int parts, const std::vector<int>& part_of, const std::vector<Trs>& nodes) {
    Builder b;
    for (int k = 0; k < parts; ++k) {
        std::map<std::uint32_t, std::uint32_t> local_index;
        std::vector<float> P;
        std::vector<std::uint32_t> idx;
        for (std::size_t f = 0; f < scene.face_count(); ++f) {
            if (part_of[f] != k) continue;
            for (int c = 0; c < 3; ++c) {
                const std::uint32_t v = scene.faces[3 * f + static_cast<std::size_t>(c)];
                auto ins = local_index.emplace(v, static_cast<std::uint32_t>(P.size() / 3));
                if (ins.second) {
                    const auto x = nodes[static_cast<std::size_t>(k)].local(&scene.positions[3 * v]);
                    P.insert(P.end(), {static_cast<float>(x[0]), static_cast<float>(x[1]), static_cast<float>(x[2])});
                }
                idx.push_back(ins.first->second);
            }
        }
        tinygltf::Primitive p;
        p.mode = TINYGLTF_MODE_TRIANGLES;
        p.attributes["POSITION"] = b.floats(P, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
        p.indices = b.indices(idx);
        b.mesh("part" + std::to_string(k), {p});
        tinygltf::Node& n = b.m.nodes.back();
        const Trs& T = nodes[static_cast<std::size_t>(k)];
        n.rotation = T.quaternion();
        n.scale = {T.scale, T.scale, T.scale};
        n.translation = {T.t[0], T.t[1], T.t[2]};
    }
    return b.glb();
}

// Quadrants of the sphere by the signs of x and y of each triangle's first vertex.
std::vector<int> quadrants(const Mesh& m) {
    std::vector<int> part(m.face_count());
    for (std::size_t f = 0; f < m.face_count(); ++f) {
        const double* p = &m.positions[3 * m.faces[3 * f]];
        part[f] = (p[0] < 0 ? 1 : 0) + (p[1] < 0 ? 2 : 0);
    }
    return part;
}

const std::vector<Trs> kNodes = {{0.3, 2.0, {{1, 0, 0}}}, {-1.1, 0.5, {{0, 3, -2}}},
                                 {2.0, 1.0, {{-4, 0.5, 0}}}, {0.0, 1.0, {{0, 0, 0}}}};

// The asset's scene surface, every mesh placed and merged into one mesh.
Mesh scene_of(const std::string& glb) {
    gltf::Asset a = gltf::Asset::read_memory(glb.data(), glb.size());
    Mesh out;
    for (const auto& part : a.meshes()) {
        const std::uint32_t base = static_cast<std::uint32_t>(out.vertex_count());
        for (std::size_t v = 0; v < part.surface.vertex_count(); ++v)
            for (int r = 0; r < 3; ++r) {
                double x = part.scene_offset[static_cast<std::size_t>(r)];
                for (int c = 0; c < 3; ++c)
                    x += part.scene_linear[static_cast<std::size_t>(3 * r + c)] * part.surface.positions[3 * v + static_cast<std::size_t>(c)];
                out.positions.push_back(x);
            }
        for (std::uint32_t f : part.surface.faces) out.faces.push_back(base + f);
    }
    return out;
}

}  // namespace

TEST(GltfWholeAsset, NodeTransformsPlaceEachMesh) {
    const Mesh sphere = fixtures::bumpy_sphere(4, 12);
    const std::string glb = split_asset(sphere, 4, quadrants(sphere), kNodes);
    const Mesh placed = scene_of(glb);
    // every placed vertex is a vertex of the sphere (within float32 rounding)
    double worst = 0;
    for (std::size_t v = 0; v < placed.vertex_count(); ++v) {
        double best = 1e300;
        for (std::size_t w = 0; w < sphere.vertex_count(); ++w) {
            double d = 0;
            for (int c = 0; c < 3; ++c) d += std::pow(placed.positions[3 * v + c] - sphere.positions[3 * w + c], 2);
            best = std::min(best, d);
        }
        worst = std::max(worst, std::sqrt(best));
    }
    EXPECT_LT(worst, 1e-5);
}

TEST(GltfWholeAsset, MarkedAsOneSurfaceAndReadHoweverTheMeshesAreCut) {
    const Mesh sphere = fixtures::bumpy_sphere(5, 16);
    const std::string in = split_asset(sphere, 4, quadrants(sphere), kNodes);
    gltf::AssetEmbedOptions eo;
    eo.embed.seed = 11;
    eo.embed.bits = "101100111000";
    eo.whole_asset = true;
    const gltf::AssetEmbedResult r = gltf::embed_memory(in.data(), in.size(), eo, gltf::Format::glb);
    ASSERT_TRUE(r.whole_asset);
    EXPECT_GE(r.psnr, 70.0);
    EXPECT_GE(r.capacity, 12u);
    for (const auto& m : r.meshes) EXPECT_TRUE(m.marked) << m.mesh << ": " << m.reason;
    const json rec = json::parse(r.record_json);
    ASSERT_EQ(rec["entries"].size(), 1u);
    EXPECT_TRUE(rec["entries"][0]["whole_asset"].get<bool>());
    EXPECT_EQ(rec["entries"][0]["meshes"].size(), 4u);

    // the asset as written
    const gltf::AssetReport same = gltf::detect_memory(r.output.data(), r.output.size(), r.record_json);
    EXPECT_TRUE(same.detected);
    EXPECT_EQ(same.overall.ber, 0.0);
    ASSERT_EQ(same.meshes.size(), 1u);
    EXPECT_TRUE(same.meshes[0].whole_asset);

    // merged into one mesh in the scene's frame (an OBJ export, gltfpack's merge)
    const Mesh merged = scene_of(r.output);
    const gltf::AssetReport one = gltf::detect_surface(merged, r.record_json);
    EXPECT_TRUE(one.detected) << one.to_json();
    EXPECT_EQ(one.overall.ber, 0.0);

    // cut another way: two halves by the sign of z, both under identity nodes
    std::vector<int> halves(merged.face_count());
    for (std::size_t f = 0; f < merged.face_count(); ++f) halves[f] = merged.positions[3 * merged.faces[3 * f] + 2] < 0;
    const std::vector<Trs> identity(2, Trs{0.0, 1.0, {{0, 0, 0}}});
    const std::string recut = split_asset(merged, 2, halves, identity);
    const gltf::AssetReport two = gltf::detect_memory(recut.data(), recut.size(), r.record_json);
    EXPECT_TRUE(two.detected) << two.to_json();
    EXPECT_EQ(two.overall.ber, 0.0);

    // the unmarked asset, with the record: not detected
    const gltf::AssetReport none = gltf::detect_memory(in.data(), in.size(), r.record_json);
    EXPECT_FALSE(none.detected);

    // recovery undoes the mark in each mesh's own frame
    const gltf::AssetRecoverResult back = gltf::recover_memory(r.output.data(), r.output.size(), r.record_json,
                                                               gltf::Format::glb);
    const gltf::Asset orig = gltf::Asset::read_memory(in.data(), in.size());
    const gltf::Asset marked = gltf::Asset::read_memory(r.output.data(), r.output.size());
    const gltf::Asset restored = gltf::Asset::read_memory(back.output.data(), back.output.size());
    auto largest_change = [&](const gltf::Asset& other) {
        double worst = 0;
        for (std::size_t k = 0; k < orig.meshes().size(); ++k) {
            const auto& a = orig.meshes()[k].surface.positions;
            const auto& b = other.meshes()[k].surface.positions;
            EXPECT_EQ(a.size(), b.size());
            for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) worst = std::max(worst, std::fabs(a[i] - b[i]));
        }
        return worst;
    };
    EXPECT_GT(largest_change(marked), 0.0);
    EXPECT_LT(largest_change(restored), 0.1 * largest_change(marked));
}

TEST(GltfWholeAsset, AnAssetOfSmallMeshesIsMarkedWholeWithoutBeingAsked) {
    // twelve strips of the sphere: none alone holds 12 bits
    const Mesh sphere = fixtures::bumpy_sphere(5, 16);
    std::vector<int> strips(sphere.face_count());
    for (std::size_t f = 0; f < sphere.face_count(); ++f) {
        const double* p = &sphere.positions[3 * sphere.faces[3 * f]];
        strips[f] = static_cast<int>(std::floor((std::atan2(p[1], p[0]) + M_PI) / (2 * M_PI) * 12)) % 12;
    }
    std::vector<Trs> nodes;
    for (int k = 0; k < 12; ++k) nodes.push_back(Trs{0.25 * k, 1.0 + 0.1 * k, {{0.1 * k, -0.2 * k, 0.3}}});
    const std::string in = split_asset(sphere, 12, strips, nodes);
    gltf::AssetEmbedOptions eo;
    eo.embed.seed = 5;
    const gltf::AssetEmbedResult r = gltf::embed_memory(in.data(), in.size(), eo, gltf::Format::glb);
    EXPECT_TRUE(r.whole_asset);
    EXPECT_GE(r.psnr, 70.0);
    const gltf::AssetReport rep = gltf::detect_memory(r.output.data(), r.output.size(), r.record_json);
    EXPECT_TRUE(rep.detected);
    EXPECT_EQ(rep.overall.ber, 0.0);
}

TEST(GltfWholeAsset, TooLittleSurfaceSaysHowManyBitsTheAssetHolds) {
    const Mesh sphere = fixtures::bumpy_sphere(2, 4);
    const std::string in = split_asset(sphere, 4, quadrants(sphere), kNodes);
    gltf::AssetEmbedOptions eo;
    eo.embed.seed = 5;
    eo.embed.nbits = 64;
    try {
        gltf::embed_memory(in.data(), in.size(), eo, gltf::Format::glb);
        ADD_FAILURE() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::capacity);
        const std::string what = e.what();
        EXPECT_NE(what.find("the asset's 4 meshes together hold"), std::string::npos) << what;
        EXPECT_NE(what.find("64 requested"), std::string::npos) << what;
    }
}
