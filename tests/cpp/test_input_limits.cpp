// Bounded, checked reading: the input limits (meshmark/limits.hpp), the
// checks our readers make before OpenMesh sees a file, and the JSON guards.
// Every fixture is written here.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "input_guard.hpp"
#include "mesh_checks.hpp"
#include "meshmark/io.hpp"
#include "meshmark/limits.hpp"
#include "meshmark/meshmark.hpp"

using namespace meshmark;

namespace {

std::string write_temp(const std::string& name, const std::string& bytes) {
    std::string path = (std::filesystem::temp_directory_path() / ("meshmark_limits_" + name)).string();
    std::ofstream(path, std::ios::binary) << bytes;
    return path;
}

// An OBJ with one n-gon (a disc, so it triangulates without overlaps).
std::string ngon_obj(int n) {
    std::string s;
    for (int i = 0; i < n; ++i) {
        double a = 6.283185307179586 * i / n;
        s += "v " + std::to_string(std::cos(a)) + " " + std::to_string(std::sin(a)) + " 0\n";
    }
    s += "f";
    for (int i = 1; i <= n; ++i) s += " " + std::to_string(i);
    return s + "\n";
}

std::string error_of(const std::string& path) {
    try {
        io::Document::read(path);
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::invalid_mesh) << e.what();
        return e.what();
    }
    return "";
}

struct DefaultLimits : ::testing::Test {
    void TearDown() override { set_limits(Limits{}); }
};

}  // namespace

TEST_F(DefaultLimits, ZeroFieldsMeanDefaults) {
    Limits r = resolved(Limits{});
    EXPECT_EQ(r.max_polygon_vertices, 256u);
    EXPECT_EQ(r.max_json_depth, 64u);
    Limits mine;
    mine.max_vertices = 7;
    set_limits(mine);
    EXPECT_EQ(current_limits().max_vertices, 7u);
    EXPECT_EQ(current_limits().max_faces, r.max_faces);
}

TEST_F(DefaultLimits, PolygonOverTheLimitIsRefusedUntilRaised) {
    const std::string path = write_temp("ngon.obj", ngon_obj(300));
    EXPECT_NE(error_of(path).find("max_polygon_vertices"), std::string::npos);
    Limits raised;
    raised.max_polygon_vertices = 300;
    set_limits(raised);
    EXPECT_EQ(io::Document::read(path).mesh().face_count(), 298u);
    std::remove(path.c_str());
}

TEST_F(DefaultLimits, ObjMaterialLibraryIsNotHandedToOpenMesh) {
    const std::string text = "mtllib /dev/zero\nusemtl m\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    const std::string given = io::checked_obj("m.obj", text, current_limits());
    EXPECT_EQ(given.find("mtllib"), std::string::npos);
    EXPECT_EQ(given.size(), text.size());  // same lines, so messages keep their line numbers
    const std::string path = write_temp("mtl.obj", text);
    EXPECT_EQ(io::Document::read(path).mesh().face_count(), 1u);
    std::remove(path.c_str());
}

TEST_F(DefaultLimits, FileOverTheByteLimitIsRefused) {
    const std::string path = write_temp("big.obj", ngon_obj(8));
    Limits small;
    small.max_file_bytes = 16;
    set_limits(small);
    EXPECT_NE(error_of(path).find("max_file_bytes"), std::string::npos);
    std::remove(path.c_str());
}

TEST_F(DefaultLimits, OffWithColoursIsRead) {
    const std::string path = write_temp("c.off", "COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2 1 1 1\n");
    EXPECT_EQ(io::Document::read(path).mesh().face_count(), 1u);
    std::remove(path.c_str());
}

TEST_F(DefaultLimits, OffFaceIndexOutOfRangeNamesTheFace) {
    const std::string path = write_temp("bad.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
    EXPECT_NE(error_of(path).find("face 0 refers to vertex '7' of 3"), std::string::npos);
    std::remove(path.c_str());
}

TEST_F(DefaultLimits, PlyListLengthMustFitItsType) {
    const std::string head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                             "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
    const std::string path = write_temp("list.ply", head + "256 0 1 2\n");
    EXPECT_NE(error_of(path).find("invalid list length 256 for its count type uchar"), std::string::npos);
    std::remove(path.c_str());
}

TEST_F(DefaultLimits, PlyWithFacesBeforeVerticesIsRead) {
    const std::string path = write_temp("first.ply",
        "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\nelement vertex 3\n"
        "property float x\nproperty float y\nproperty float z\nend_header\n3 0 1 2\n0 0 0\n1 0 0\n0 1 0\n");
    io::Document d = io::Document::read(path);
    EXPECT_EQ(d.mesh().face_count(), 1u);
    EXPECT_EQ(d.mesh().positions[3], 1.0);
    std::remove(path.c_str());
}

TEST_F(DefaultLimits, BinaryStlCountMustMatchItsSize) {
    std::string stl(84, '\0');
    stl[80] = 2;  // two facets declared, none present
    const std::string path = write_temp("short.stl", stl);
    EXPECT_NE(error_of(path).find("declares 2 facets"), std::string::npos);
    std::remove(path.c_str());
}

TEST(JsonGuard, DepthCountsBracketsOutsideStrings) {
    EXPECT_EQ(guard::json_too_deep("[[[\"[[[[\"]]]", 3), std::string::npos);
    EXPECT_EQ(guard::json_too_deep("{\"a\":[[1]]}", 2), 6u);
    EXPECT_EQ(guard::json_too_deep("[\"\\\"[[\"]", 1), std::string::npos);  // an escaped quote does not end the string
}

TEST(JsonGuard, DeepRecordIsRefusedAsARecordError) {
    std::string text = "{\"format\":\"meshmark-record\",\"x\":" + std::string(100, '[') + std::string(100, ']') + "}";
    try {
        Record::from_json(text);
        FAIL() << "accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::invalid_record);
        EXPECT_NE(std::string(e.what()).find("max_json_depth"), std::string::npos) << e.what();
    }
}

TEST(Printable, ControlCharactersAndBrokenUtf8AreEscaped) {
    EXPECT_EQ(guard::printable("a\nb\x1b[31m"), "a\\nb\\x1b[31m");
    EXPECT_EQ(guard::printable("caf\xc3\xa9"), "caf\xc3\xa9");
    EXPECT_EQ(guard::printable("bad\xc3("), "bad\\xc3(");
}

TEST(CheckedArithmetic, OverflowIsReported) {
    std::uint64_t out = 0;
    EXPECT_FALSE(guard::mul(1ull << 62, 5, out));
    EXPECT_FALSE(guard::add(~0ull, 1, out));
    EXPECT_TRUE(guard::mul(1ull << 31, 4, out));
    EXPECT_EQ(out, 1ull << 33);
}
