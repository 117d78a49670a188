// File I/O through OpenMesh (OBJ, PLY, OFF, STL). Positions are read into
// double precision; what else the file had and OpenMesh reads (vertex
// normals, colours, texture coordinates) is kept and written back unchanged.
// PLY files whose faces are triangle strips, which OpenMesh does not read, go
// through ply_strips.cpp instead.
#include "meshmark/io.hpp"

#include "input_guard.hpp"
#include "mesh_checks.hpp"
#include "ply_strips.hpp"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <sys/stat.h>
#include <unistd.h>

namespace meshmark {
namespace io {

namespace {

struct Traits : public OpenMesh::DefaultTraits {
    typedef OpenMesh::Vec3d Point;
    typedef OpenMesh::Vec3d Normal;
};
using OMesh = OpenMesh::TriMesh_ArrayKernelT<Traits>;

std::string lower_ext(const std::string& path) {
    auto dot = path.find_last_of('.');
    auto slash = path.find_last_of('/');
    if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
    std::string e = path.substr(dot + 1);
    std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return e;
}

}  // namespace

struct Document::Impl {
    OMesh om;
    OpenMesh::IO::Options opt;
    Mesh mesh;
    std::string ext;
    std::string source_path;
    std::unique_ptr<ply::StripFile> strips;  // set for a PLY read by our own reader (om is then empty)
};

namespace {
// OBJ in, OBJ out: the input's lines are copied and only the coordinates of
// its `v` lines are replaced, so materials, groups, texture coordinates,
// normals, comments and the vertex order survive byte for byte (OpenMesh's
// writer re-indexes texture coordinates, and its output with face texture
// coordinates does not always read back). Vertices OpenMesh appended for
// non-manifold faces are copies of file vertices and are not written.
std::string rewrite_obj(const std::string& source, const double* positions, std::size_t vertex_count) {
    std::string in = read_file(source), out;
    out.reserve(in.size() + in.size() / 8);
    std::size_t pos = 0, v = 0;
    char buf[128];
    while (pos < in.size()) {
        std::size_t end = in.find('\n', pos);
        if (end == std::string::npos) end = in.size();
        const char* line = in.data() + pos;
        std::size_t len = end - pos;
        if (len >= 2 && line[0] == 'v' && (line[1] == ' ' || line[1] == '\t')) {
            if (v >= vertex_count) throw Error(Status::internal, source + ": more vertices than were read");
            // skip "v" and the three numbers; keep whatever follows (vertex colours)
            std::string l(line, len);
            const char* c = l.c_str() + 1;
            char* e = nullptr;
            for (int k = 0; k < 3; ++k) { std::strtod(c, &e); c = e; }
            std::snprintf(buf, sizeof buf, "v %.17g %.17g %.17g", positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]);
            out += buf;
            out.append(c, l.c_str() + l.size() - c);
            ++v;
        } else {
            out.append(line, len);
        }
        if (end < in.size()) out += '\n';
        pos = end + 1;
    }
    return out;
}
}  // namespace

Document::Document() : impl_(new Impl) {}
Document::~Document() = default;
Document::Document(Document&&) noexcept = default;
Document& Document::operator=(Document&&) noexcept = default;

bool Document::handles(const std::string& path) {
    std::string e = lower_ext(path);
    return e == "obj" || e == "ply" || e == "off" || e == "stl";
}

std::string read_file(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw Error(Status::io_error, path + ": cannot open (" + std::strerror(errno) + ")");
    // Read at most one byte past the limit, so that a device or a pipe
    // (a name like /dev/zero) cannot make us read without end.
    const std::uint64_t limit = current_limits().max_file_bytes;
    std::string bytes;
    char chunk[1 << 16];
    while (f && bytes.size() <= limit) {
        f.read(chunk, sizeof chunk);
        bytes.append(chunk, static_cast<std::size_t>(f.gcount()));
    }
    if (f.bad()) throw Error(Status::io_error, path + ": read failed");
    guard::at_most(bytes.size(), limit, "max_file_bytes", path + ": the file's size in bytes");
    return bytes;
}

namespace {
// OpenMesh logs to its own streams (omout/omlog/omerr); a library must not print.
void quiet_openmesh() {
    // once per process, safely when threads read files at once
    static const bool quiet = [] {
        omout().disable();
        omlog().disable();
        omerr().disable();
        return true;
    }();
    (void)quiet;
}
}  // namespace

Document Document::read(const std::string& path) {
    quiet_openmesh();
    if (!handles(path))
        throw Error(Status::invalid_argument, path + ": unsupported file type (use .obj, .ply, .off, .stl" +
#ifdef MESHMARK_WITH_GLTF
                                                  std::string(", .glb, .gltf)")
#else
                                                  std::string(")")
#endif
        );
    Document d;
    Impl& I = *d.impl_;
    I.ext = lower_ext(path);
    I.source_path = path;
    const Limits limits = current_limits();
    std::string bytes = read_file(path);
    if (bytes.empty()) throw Error(Status::invalid_mesh, path + ": file is empty");
    std::istringstream checked;  // the bytes OpenMesh reads (OBJ: without its material library)
    if (I.ext == "obj") checked.str(checked_obj(path, bytes, limits));
    if (I.ext == "off") check_off(path, bytes, limits);
    if (I.ext == "stl") check_stl(path, bytes, limits);
    if (I.ext == "ply") {
        // Our reader checks every PLY; OpenMesh reads the ones it can (it
        // keeps normals, colours and texture coordinates for other formats).
        ply::StripFile parsed = ply::read(path, std::move(bytes), limits);
        if (parsed.has_tristrips || parsed.faces_first) {
            I.strips.reset(new ply::StripFile(std::move(parsed)));
            I.mesh.positions = I.strips->positions;
            I.mesh.faces = I.strips->triangles;
            return d;
        }
    }
    I.om.request_vertex_normals();
    I.om.request_vertex_colors();
    I.om.request_vertex_texcoords2D();
    I.om.request_halfedge_texcoords2D();
    I.om.request_face_texture_index();
    I.opt = OpenMesh::IO::Options::VertexNormal | OpenMesh::IO::Options::VertexColor |
            OpenMesh::IO::Options::VertexTexCoord | OpenMesh::IO::Options::FaceTexCoord;
    // OpenMesh prints its complaints to std::cerr; keep them out of our output.
    std::streambuf* old = std::cerr.rdbuf();
    std::ostringstream sink;
    std::cerr.rdbuf(sink.rdbuf());
    bool ok = I.ext == "obj" ? OpenMesh::IO::read_mesh(I.om, checked, ".obj", I.opt)
                             : OpenMesh::IO::read_mesh(I.om, path, I.opt);
    std::cerr.rdbuf(old);
    if (!ok) throw Error(Status::invalid_mesh, path + ": not a readable " + I.ext + " mesh (parse error or truncated file)");
    // The STL reader reports back the properties asked for, though STL holds
    // positions only: keep just whether the file was binary.
    if (I.ext == "stl") I.opt = I.opt.check(OpenMesh::IO::Options::Binary) ? OpenMesh::IO::Options(OpenMesh::IO::Options::Binary)
                                                                          : OpenMesh::IO::Options();
    if (I.om.n_vertices() == 0) throw Error(Status::invalid_mesh, path + ": no vertices");
    if (I.om.n_faces() == 0) throw Error(Status::invalid_mesh, path + ": no faces");
    guard::at_most(I.om.n_vertices(), limits.max_vertices, "max_vertices", path + ": the vertex count");
    guard::at_most(I.om.n_faces(), limits.max_faces, "max_faces", path + ": the face count");
    if (!I.opt.check(OpenMesh::IO::Options::VertexNormal)) I.om.release_vertex_normals();
    if (!I.opt.check(OpenMesh::IO::Options::VertexColor)) I.om.release_vertex_colors();
    if (!I.opt.check(OpenMesh::IO::Options::VertexTexCoord)) I.om.release_vertex_texcoords2D();
    if (!I.opt.check(OpenMesh::IO::Options::FaceTexCoord)) {
        I.om.release_halfedge_texcoords2D();
        I.om.release_face_texture_index();
    }
    // Write back only what the mesh really holds (the writers dereference
    // properties the options name).
    using O = OpenMesh::IO::Options;
    if (!I.om.has_vertex_normals()) I.opt -= O::VertexNormal;
    if (!I.om.has_vertex_colors()) I.opt -= O::VertexColor;
    if (!I.om.has_vertex_texcoords2D()) I.opt -= O::VertexTexCoord;
    if (!I.om.has_halfedge_texcoords2D()) I.opt -= O::FaceTexCoord;
    I.opt -= O::FaceColor;
    I.opt -= O::FaceNormal;
    I.mesh.positions.resize(I.om.n_vertices() * 3);
    for (auto v : I.om.vertices()) {
        const auto& p = I.om.point(v);
        for (int k = 0; k < 3; ++k) I.mesh.positions[3 * v.idx() + k] = p[k];
    }
    I.mesh.faces.reserve(I.om.n_faces() * 3);
    for (auto f : I.om.faces()) {
        int c = 0;
        for (auto v : I.om.fv_range(f)) {
            I.mesh.faces.push_back(static_cast<std::uint32_t>(v.idx()));
            ++c;
        }
        if (c != 3) throw Error(Status::invalid_mesh, path + ": face " + std::to_string(f.idx()) + " is not a triangle");
    }
    return d;
}

const Mesh& Document::mesh() const { return impl_->mesh; }

void Document::write(const std::string& path, const double* positions) const {
    write_file_atomic(path, encode(path, positions));
}

const std::string& Document::source_path() const { return impl_->source_path; }

namespace {
// An OpenMesh mesh for writing: the document's, or for triangle strips the
// positions and the decoded triangles only. A triangle OpenMesh cannot attach
// (non-manifold) gets copies of its vertices, appended after the file's, as
// OpenMesh's own readers do.
OMesh mesh_for_writing(const OMesh& read, const Mesh& decoded, bool from_strips, const double* positions) {
    OMesh om;
    if (from_strips) {
        const std::size_t nv = decoded.vertex_count();
        for (std::size_t i = 0; i < nv; ++i)
            om.add_vertex(OMesh::Point(positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]));
        for (std::size_t t = 0; t < decoded.face_count(); ++t) {
            OMesh::VertexHandle h[3];
            for (int k = 0; k < 3; ++k) h[k] = om.vertex_handle(static_cast<int>(decoded.faces[3 * t + k]));
            if (om.add_face(h[0], h[1], h[2]).is_valid()) continue;
            OMesh::VertexHandle c[3];
            for (int k = 0; k < 3; ++k) c[k] = om.add_vertex(om.point(h[k]));
            om.add_face(c[0], c[1], c[2]);
        }
        return om;
    }
    om = read;  // copy: the document stays as read
    for (auto v : om.vertices())
        om.set_point(v, OMesh::Point(positions[3 * v.idx()], positions[3 * v.idx() + 1], positions[3 * v.idx() + 2]));
    return om;
}

// The options to write ext with: what the input had that ext can hold. The
// Binary flag comes from the output's format alone (a binary STL input would
// otherwise ask the OBJ writer for binary output, which it refuses).
OpenMesh::IO::Options write_options(OpenMesh::IO::Options read, const std::string& input_ext, const std::string& ext) {
    using O = OpenMesh::IO::Options;
    O opt = read;
    opt -= O::Binary;
    opt -= O::LSB;
    opt -= O::MSB;
    opt -= O::Swap;
    if (ext == "stl") opt = O();  // STL holds positions only
    if (ext == "obj") opt -= O::VertexColor;  // which OpenMesh's OBJ writer refuses
    if (ext == input_ext && read.check(O::Binary) && (ext == "ply" || ext == "stl")) opt += O::Binary;
    return opt;
}
}  // namespace

std::string Document::encode(const std::string& path, const double* positions) const {
    const Impl& I = *impl_;
    std::string ext = lower_ext(path);
    if (!handles(path)) throw Error(Status::invalid_argument, path + ": unsupported output file type");
    if (ext == "obj" && I.ext == "obj") return rewrite_obj(I.source_path, positions, I.om.n_vertices());
    // the input's bytes, header and strips included, with new x, y, z
    if (I.strips && ext == "ply") return ply::rewrite(*I.strips, positions);
    OMesh om = mesh_for_writing(I.om, I.mesh, I.strips != nullptr, positions);
    OpenMesh::IO::Options wopt = I.strips ? OpenMesh::IO::Options() : write_options(I.opt, I.ext, ext);
    if (om.has_vertex_normals() && wopt.check(OpenMesh::IO::Options::VertexNormal)) {
        // Keep normals consistent with the moved surface.
        om.request_face_normals();
        om.update_normals();
    }
    // Into our own buffer, so that the writer's failures show as a failed
    // stream rather than a short file.
    std::ostringstream bytes(std::ios::out | std::ios::binary);
    std::streambuf* old = std::cerr.rdbuf();
    std::ostringstream sink;
    std::cerr.rdbuf(sink.rdbuf());
    bool ok = OpenMesh::IO::write_mesh(om, bytes, "." + ext, wopt, 17);
    std::cerr.rdbuf(old);
    if (!ok || !bytes) throw Error(Status::io_error, path + ": cannot encode the mesh as a ." + ext + " file");
    return bytes.str();
}

}  // namespace io
}  // namespace meshmark
