// The document layer (meshmark/io.hpp): a file's bytes read from memory give
// the document the file gives, in every format, through the same checks and
// limits; the format is told from the bytes; and the one exact weld
// (weld.hpp). Every fixture is written here.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include "meshmark/io.hpp"
#include "meshmark/limits.hpp"
#include "meshmark/meshmark.hpp"
#include "weld.hpp"

using namespace meshmark;

namespace {

using Points = std::vector<std::array<double, 3>>;
using Triangles = std::vector<std::array<int, 3>>;

// A small closed mesh: an octahedron.
const Points kOctaV = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
const Triangles kOctaF = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};

std::string num(double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%.9g", x);
    return b;
}

std::string line_of(const std::array<double, 3>& p) { return num(p[0]) + " " + num(p[1]) + " " + num(p[2]); }

std::string obj_text(const Points& V, const Triangles& F) {
    std::string s = "# fixture\n";
    for (const auto& p : V) s += "v " + line_of(p) + "\n";
    for (const auto& f : F) s += "f " + std::to_string(f[0] + 1) + " " + std::to_string(f[1] + 1) + " " + std::to_string(f[2] + 1) + "\n";
    return s;
}

std::string off_text(const Points& V, const Triangles& F) {
    std::string s = "OFF\n" + std::to_string(V.size()) + " " + std::to_string(F.size()) + " 0\n";
    for (const auto& p : V) s += line_of(p) + "\n";
    for (const auto& f : F) s += "3 " + std::to_string(f[0]) + " " + std::to_string(f[1]) + " " + std::to_string(f[2]) + "\n";
    return s;
}

std::string ply_header(const char* format, std::size_t nv, const std::string& faces) {
    return std::string("ply\nformat ") + format + " 1.0\nelement vertex " + std::to_string(nv) +
           "\nproperty float x\nproperty float y\nproperty float z\n" + faces + "end_header\n";
}

std::string ascii_ply(const Points& V, const Triangles& F) {
    std::string s = ply_header("ascii", V.size(), "element face " + std::to_string(F.size()) + "\nproperty list uchar int vertex_indices\n");
    for (const auto& p : V) s += line_of(p) + "\n";
    for (const auto& f : F) s += "3 " + std::to_string(f[0]) + " " + std::to_string(f[1]) + " " + std::to_string(f[2]) + "\n";
    return s;
}

template <class T>
void put(std::string& s, T x) {
    s.append(reinterpret_cast<const char*>(&x), sizeof x);
}

std::string binary_ply(const Points& V, const Triangles& F) {
    std::string s = ply_header("binary_little_endian", V.size(),
                               "element face " + std::to_string(F.size()) + "\nproperty list uchar int vertex_indices\n");
    for (const auto& p : V)
        for (double x : p) put(s, static_cast<float>(x));
    for (const auto& f : F) {
        put(s, std::uint8_t(3));
        for (int i : f) put(s, std::int32_t(i));
    }
    return s;
}

// The triangles as one strip each, restarted by -1.
std::string strip_ply(const Points& V, const Triangles& F) {
    std::string s = ply_header("ascii", V.size(), "element tristrips 1\nproperty list int int vertex_indices\n");
    for (const auto& p : V) s += line_of(p) + "\n";
    s += std::to_string(4 * F.size());
    for (const auto& f : F) s += " " + std::to_string(f[0]) + " " + std::to_string(f[1]) + " " + std::to_string(f[2]) + " -1";
    return s + "\n";
}

std::string ascii_stl(const Points& V, const Triangles& F) {
    std::string s = "solid fixture\n";
    for (const auto& f : F) {
        s += " facet normal 0 0 0\n  outer loop\n";
        for (int i : f) s += "   vertex " + line_of(V[static_cast<std::size_t>(i)]) + "\n";
        s += "  endloop\n endfacet\n";
    }
    return s + "endsolid fixture\n";
}

std::string binary_stl(const Points& V, const Triangles& F) {
    std::string s(80, ' ');
    put(s, static_cast<std::uint32_t>(F.size()));
    for (const auto& f : F) {
        for (int k = 0; k < 3; ++k) put(s, 0.0f);
        for (int i : f)
            for (double x : V[static_cast<std::size_t>(i)]) put(s, static_cast<float>(x));
        put(s, std::uint16_t(0));
    }
    return s;
}

struct Fixture {
    const char* name;  // file name: the extension says the format
    std::string (*write)(const Points&, const Triangles&);
};

const Fixture kFixtures[] = {
    {"m.obj", obj_text},     {"m.off", off_text},          {"ascii.ply", ascii_ply}, {"binary.ply", binary_ply},
    {"strips.ply", strip_ply}, {"ascii.stl", ascii_stl}, {"binary.stl", binary_stl},
};

std::string write_temp(const std::string& name, const std::string& bytes) {
    std::string path = (std::filesystem::temp_directory_path() / ("meshmark_document_" + name)).string();
    std::ofstream(path, std::ios::binary) << bytes;
    return path;
}

std::string error_of(const std::function<void()>& read) {
    try {
        read();
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::invalid_mesh) << e.what();
        return e.what();
    }
    return "";
}

// Limits in force for one scope, the defaults after it.
class ScopedLimits {
public:
    explicit ScopedLimits(const Limits& limits) { set_limits(limits); }
    ~ScopedLimits() { set_limits(Limits{}); }
};

}  // namespace

TEST(Document, BytesReadAsTheirFile) {
    for (const Fixture& fx : kFixtures) {
        SCOPED_TRACE(fx.name);
        const std::string bytes = fx.write(kOctaV, kOctaF);
        const std::string path = write_temp(fx.name, bytes);
        const io::Format format = io::format_of_path(path);
        EXPECT_EQ(io::sniff_format(bytes), format);
        io::Document file = io::Document::read(path);
        io::Document memory = io::Document::read_memory(bytes);  // format sniffed
        EXPECT_EQ(memory.format(), format);
        EXPECT_EQ(memory.source_path(), "");
        EXPECT_EQ(file.source_path(), path);
        EXPECT_EQ(memory.mesh().positions, file.mesh().positions);
        EXPECT_EQ(memory.mesh().faces, file.mesh().faces);
        EXPECT_EQ(file.mesh().face_count(), kOctaF.size());
        // new positions written alike into every format, without the file
        std::vector<double> moved = file.mesh().positions;
        for (double& x : moved) x *= 1.5;
        std::filesystem::remove(path);
        for (io::Format out : {io::Format::obj, io::Format::ply, io::Format::off, io::Format::stl})
            EXPECT_EQ(memory.encode(out, moved.data()), file.encode(out, moved.data())) << io::format_name(out);
    }
}

TEST(Document, NanVertexRefusedInEveryFormatFromBytesAndFiles) {
    Points V = kOctaV;
    V[3][1] = std::numeric_limits<double>::quiet_NaN();
    for (const Fixture& fx : kFixtures) {
        SCOPED_TRACE(fx.name);
        const std::string bytes = fx.write(V, kOctaF);
        const std::string path = write_temp(std::string("nan_") + fx.name, bytes);
        const std::string from_file = error_of([&] { io::Document::read(path); });
        const std::string from_memory = error_of([&] { io::Document::read_memory(bytes, io::Format::unknown, path); });
        EXPECT_NE(from_file.find("non-finite"), std::string::npos) << from_file;
        EXPECT_EQ(from_memory, from_file);
        std::filesystem::remove(path);
    }
}

TEST(Document, SniffsEachFormatAndRefusesTheUnknown) {
    EXPECT_EQ(io::sniff_format("glTF\x02\0\0\0"), io::Format::glb);
    EXPECT_EQ(io::sniff_format("  {\"asset\": {}}"), io::Format::gltf);
    EXPECT_EQ(io::sniff_format("\xEF\xBB\xBFOFF\n1 0 0\n"), io::Format::off);
    EXPECT_EQ(io::sniff_format("NOFF\n"), io::Format::off);
    EXPECT_EQ(io::sniff_format("# a comment\nmtllib a.mtl\nv 1 2 3\n"), io::Format::obj);
    EXPECT_EQ(io::sniff_format("\x01\x02\x03"), io::Format::unknown);
    EXPECT_EQ(io::format_named(".PLY"), io::Format::ply);
    EXPECT_EQ(io::format_named("xyz"), io::Format::unknown);
    const std::string e = error_of([] { io::Document::read_memory("\x01\x02\x03 not a mesh"); });
    EXPECT_NE(e.find("not a mesh of a known format"), std::string::npos) << e;
    try {
        io::Document::read_memory("glTF\x02\0\0\0", io::Format::unknown, "scene.glb");
        ADD_FAILURE() << "a glTF asset read as a mesh document";
    } catch (const Error& err) {
        EXPECT_EQ(err.code(), Status::invalid_argument);
    }
}

TEST(Document, LimitsApplyToBytesAsToFiles) {
    const std::string bytes = obj_text(kOctaV, kOctaF);
    {
        Limits small;
        small.max_file_bytes = bytes.size() - 1;
        ScopedLimits scoped(small);
        const std::string too_big = error_of([&] { io::Document::read_memory(bytes, io::Format::obj); });
        EXPECT_NE(too_big.find("max_file_bytes"), std::string::npos) << too_big;
    }
    Limits few;
    few.max_vertices = 5;
    ScopedLimits scoped(few);
    for (const Fixture& fx : kFixtures) {
        const std::string e = error_of([&] { io::Document::read_memory(fx.write(kOctaV, kOctaF)); });
        EXPECT_NE(e.find("max_vertices"), std::string::npos) << fx.name << ": " << e;
    }
}

// Our OFF reader feeds OpenMesh's importer: the mesh is the one OpenMesh's
// own reader makes of the file (polygons as fans, a non-manifold face on
// copies of its vertices).
TEST(Document, OffReadAsOpenMeshReadsIt) {
    Points V = kOctaV;
    V.push_back({0.25, 0.25, 0.75});
    std::string text = off_text(V, kOctaF);
    // a quad and a face that makes an edge non-manifold
    text.replace(text.find(" 8 0\n"), 5, " 10 0\n");
    text += "4 0 2 1 3\n3 0 2 6\n";
    const std::string path = write_temp("openmesh.off", text);
    struct Traits : OpenMesh::DefaultTraits {
        typedef OpenMesh::Vec3d Point;
    };
    OpenMesh::TriMesh_ArrayKernelT<Traits> om;
    ASSERT_TRUE(OpenMesh::IO::read_mesh(om, path));
    const Mesh ours = io::Document::read(path).mesh();
    ASSERT_EQ(ours.vertex_count(), om.n_vertices());
    ASSERT_EQ(ours.face_count(), om.n_faces());
    for (auto v : om.vertices())
        for (int k = 0; k < 3; ++k) EXPECT_EQ(ours.positions[3 * v.idx() + k], om.point(v)[k]);
    std::size_t at = 0;
    for (auto f : om.faces())
        for (auto v : om.fv_range(f)) EXPECT_EQ(ours.faces[at++], static_cast<std::uint32_t>(v.idx()));
    std::filesystem::remove(path);
}

TEST(Weld, MergesEqualPositionsInTheOrderOfTheirFirstCopy) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    // 0: a, 1: b, 2: a again, 3: -0 beside 0 (one position), 4: 0, 5, 6: NaN twice, 7: b again
    const std::vector<double> p = {1, 2, 3, 4, 5, 6, 1, 2, 3, -0.0, 0, 0, 0, 0, 0, nan, 0, 0, nan, 0, 0, 4, 5, 6};
    const detail::Weld w = detail::weld_exact(p.data(), p.size() / 3);
    EXPECT_EQ(w.welded_of, (std::vector<std::uint32_t>{0, 1, 0, 2, 2, 3, 3, 1}));
    EXPECT_EQ(w.first_of, (std::vector<std::uint32_t>{0, 1, 3, 5}));
    std::vector<double> z = {-0.0, 1.0, 0.0};
    detail::unsign_zeros(z);
    EXPECT_FALSE(std::signbit(z[0]));
    EXPECT_EQ(z[1], 1.0);
}
