#include "mesh_bytes.hpp"

#include <cctype>
#include <cmath>
#include <cstring>
#include <iostream>
#include <locale>
#include <sstream>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

namespace meshmark {
namespace wasm {
namespace {

struct Traits : public OpenMesh::DefaultTraits {
    typedef OpenMesh::Vec3d Point;
    typedef OpenMesh::Vec3d Normal;
};
using OMesh = OpenMesh::TriMesh_ArrayKernelT<Traits>;

bool starts_with_ci(const std::string& s, std::size_t at, const char* word) {
    std::size_t n = std::strlen(word);
    if (s.size() < at + n) return false;
    for (std::size_t i = 0; i < n; ++i)
        if (std::tolower(static_cast<unsigned char>(s[at + i])) != word[i]) return false;
    return true;
}

std::size_t skip_space(const std::string& s) {
    std::size_t i = 0;
    if (s.size() >= 3 && static_cast<unsigned char>(s[0]) == 0xEF &&
        static_cast<unsigned char>(s[1]) == 0xBB && static_cast<unsigned char>(s[2]) == 0xBF)
        i = 3;  // UTF-8 byte order mark
    while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    return i;
}

bool binary_stl_size_matches(const std::string& s) {
    if (s.size() < 84) return false;
    std::uint32_t n = 0;
    std::memcpy(&n, s.data() + 80, 4);  // little-endian on wasm
    return s.size() == 84 + std::uint64_t(n) * 50;
}

}  // namespace

std::string sniff_format(const std::string& b) {
    if (b.size() >= 4 && std::memcmp(b.data(), "glTF", 4) == 0) return "glb";
    if (binary_stl_size_matches(b)) return "stl";
    std::size_t i = skip_space(b);
    if (i < b.size() && b[i] == '{') return "gltf";
    if (starts_with_ci(b, i, "ply")) return "ply";
    if (starts_with_ci(b, i, "solid")) return "stl";
    // OFF and its variants: [ST][C][N][4][n]OFF
    {
        std::size_t j = i;
        while (j < b.size() && j < i + 6 && std::strchr("STCN4n", b[j])) ++j;
        if (starts_with_ci(b, j, "off")) return "off";
    }
    // OBJ: a line that starts with "v " (after comments, groups, mtllib...)
    std::size_t line = i;
    while (line < b.size() && line < (std::size_t(1) << 20)) {
        if (b.compare(line, 2, "v ") == 0 || b.compare(line, 2, "v\t") == 0) return "obj";
        std::size_t nl = b.find('\n', line);
        if (nl == std::string::npos) break;
        line = nl + 1;
    }
    return "";
}

MeshBytes read_mesh_bytes(const std::string& bytes, const std::string& format) {
    if (format != "obj" && format != "ply" && format != "off" && format != "stl")
        throw Error(Status::invalid_argument, "read_mesh_bytes: unsupported format '" + format + "'");
    if (bytes.empty()) throw Error(Status::invalid_mesh, format + " input is empty");

    // Read as the native library's io.cpp reads files (double positions, the
    // same properties requested), so both see the same mesh.
    OMesh om;
    om.request_vertex_normals();
    om.request_vertex_colors();
    om.request_vertex_texcoords2D();
    OpenMesh::IO::Options opt = OpenMesh::IO::Options::VertexNormal | OpenMesh::IO::Options::VertexColor |
                                OpenMesh::IO::Options::VertexTexCoord;
    std::istringstream in(bytes, std::ios::in | std::ios::binary);
    // PLY and STL headers say whether they are binary; OpenMesh's stream
    // readers want it said up front.
    bool binary = false;
    if (format == "ply") {
        std::size_t end = bytes.find("end_header");
        std::string head = bytes.substr(0, end == std::string::npos ? std::min<std::size_t>(bytes.size(), 4096) : end);
        if (head.find("format binary_big_endian") != std::string::npos) {
            binary = true;
            opt += OpenMesh::IO::Options::Binary;
            opt += OpenMesh::IO::Options::MSB;
        } else if (head.find("format binary_little_endian") != std::string::npos) {
            binary = true;
            opt += OpenMesh::IO::Options::Binary;
            opt += OpenMesh::IO::Options::LSB;
        }
    } else if (format == "stl") {
        binary = binary_stl_size_matches(bytes);
        if (binary) opt += OpenMesh::IO::Options::Binary;
    }
    std::streambuf* old_cerr = std::cerr.rdbuf();  // OpenMesh complains on std::cerr
    std::ostringstream sink;
    std::cerr.rdbuf(sink.rdbuf());
    bool ok = OpenMesh::IO::read_mesh(om, in, "." + format, opt);
    std::cerr.rdbuf(old_cerr);
    if (!ok)
        throw Error(Status::invalid_mesh, "could not parse the " + format + " data (" +
                                              std::to_string(bytes.size()) + " bytes)");
    if (om.n_vertices() == 0 || om.n_faces() == 0)
        throw Error(Status::invalid_mesh, format + " data has " + std::to_string(om.n_vertices()) +
                                              " vertices and " + std::to_string(om.n_faces()) +
                                              " faces: not a triangle mesh");

    MeshBytes out;
    out.format = format;
    out.binary = binary;
    out.mesh.positions.reserve(om.n_vertices() * 3);
    for (auto v : om.vertices()) {
        const auto& p = om.point(v);
        for (int k = 0; k < 3; ++k) {
            if (!std::isfinite(p[k]))
                throw Error(Status::invalid_mesh, format + " vertex " + std::to_string(v.idx()) +
                                                      " has a non-finite coordinate");
            out.mesh.positions.push_back(p[k]);
        }
    }
    out.mesh.faces.reserve(om.n_faces() * 3);
    for (auto f : om.faces()) {
        for (auto v : om.fv_range(f)) out.mesh.faces.push_back(static_cast<std::uint32_t>(v.idx()));
    }
    return out;
}

std::string write_mesh_bytes(const MeshBytes& in, const double* positions) {
    // Written here rather than through OpenMesh so that every face is kept as
    // it was read (OpenMesh drops faces it cannot add to a manifold mesh).
    const std::size_t nv = in.mesh.vertex_count(), nf = in.mesh.face_count();
    const auto* F = in.mesh.faces.data();
    std::ostringstream out(std::ios::out | std::ios::binary);
    out.imbue(std::locale::classic());
    out.precision(17);  // doubles round-trip through text exactly
    auto put_u32 = [&](std::uint32_t x) { out.write(reinterpret_cast<const char*>(&x), 4); };
    auto put_f32 = [&](float x) { out.write(reinterpret_cast<const char*>(&x), 4); };
    auto put_f64 = [&](double x) { out.write(reinterpret_cast<const char*>(&x), 8); };
    if (in.format == "obj") {
        out << "# written by meshmark (wasm)\n";
        for (std::size_t i = 0; i < nv; ++i)
            out << "v " << positions[3 * i] << ' ' << positions[3 * i + 1] << ' ' << positions[3 * i + 2] << '\n';
        for (std::size_t f = 0; f < nf; ++f)
            out << "f " << F[3 * f] + 1 << ' ' << F[3 * f + 1] + 1 << ' ' << F[3 * f + 2] + 1 << '\n';
    } else if (in.format == "off") {
        out << "OFF\n" << nv << ' ' << nf << " 0\n";
        for (std::size_t i = 0; i < nv; ++i)
            out << positions[3 * i] << ' ' << positions[3 * i + 1] << ' ' << positions[3 * i + 2] << '\n';
        for (std::size_t f = 0; f < nf; ++f) out << "3 " << F[3 * f] << ' ' << F[3 * f + 1] << ' ' << F[3 * f + 2] << '\n';
    } else if (in.format == "ply") {
        out << "ply\nformat " << (in.binary ? "binary_little_endian" : "ascii") << " 1.0\n"
            << "comment written by meshmark (wasm)\n"
            << "element vertex " << nv << "\nproperty double x\nproperty double y\nproperty double z\n"
            << "element face " << nf << "\nproperty list uchar uint vertex_indices\nend_header\n";
        for (std::size_t i = 0; i < nv; ++i) {
            if (in.binary) {
                for (int k = 0; k < 3; ++k) put_f64(positions[3 * i + k]);
            } else {
                out << positions[3 * i] << ' ' << positions[3 * i + 1] << ' ' << positions[3 * i + 2] << '\n';
            }
        }
        for (std::size_t f = 0; f < nf; ++f) {
            if (in.binary) {
                out.put(char(3));
                for (int k = 0; k < 3; ++k) put_u32(F[3 * f + k]);
            } else {
                out << "3 " << F[3 * f] << ' ' << F[3 * f + 1] << ' ' << F[3 * f + 2] << '\n';
            }
        }
    } else if (in.format == "stl") {
        // STL stores float triangles; a marked STL keeps float precision only.
        std::string header(80, ' ');
        std::memcpy(&header[0], "meshmark (wasm)", 15);
        out.write(header.data(), 80);
        put_u32(static_cast<std::uint32_t>(nf));
        for (std::size_t f = 0; f < nf; ++f) {
            const double* a = positions + 3 * F[3 * f];
            const double* b = positions + 3 * F[3 * f + 1];
            const double* c = positions + 3 * F[3 * f + 2];
            double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
            double w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
            double n[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
            double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
            for (int k = 0; k < 3; ++k) put_f32(len > 0 ? float(n[k] / len) : 0.0f);
            for (const double* p : {a, b, c})
                for (int k = 0; k < 3; ++k) put_f32(float(p[k]));
            out.put(0);
            out.put(0);
        }
    } else {
        throw Error(Status::invalid_argument, "write_mesh_bytes: unsupported format '" + in.format + "'");
    }
    return out.str();
}

}  // namespace wasm
}  // namespace meshmark
