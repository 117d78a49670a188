// The document layer (io.hpp): OBJ, PLY, OFF, STL from bytes, whether they
// came from a file or from memory. Positions are read into double precision;
// what else the file had and OpenMesh reads (vertex normals, colours, texture
// coordinates) is kept and written back unchanged. OBJ, PLY and STL go through
// OpenMesh after our checks (mesh_checks.cpp); PLY files whose faces are
// triangle strips, which OpenMesh does not read, go through ply_strips.cpp;
// OFF files are read by mesh_checks.cpp into OpenMesh's importer.
#include "meshmark/io.hpp"

#include "input_guard.hpp"
#include "mesh_checks.hpp"
#include "ply_strips.hpp"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/IO/importer/ImporterT.hh>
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
    std::string ext;          // the format's name
    std::string name;         // the file, or what stands for it in messages
    std::string source_path;  // empty for bytes from memory
    std::string obj_text;     // an OBJ's lines, rewritten with new positions on encode
    std::unique_ptr<ply::StripFile> strips;  // set for a PLY read by our own reader (om is then empty)
};

namespace {
// OBJ in, OBJ out: the input's lines are copied and only the coordinates of
// its `v` lines are replaced, so materials, groups, texture coordinates,
// normals, comments and the vertex order survive byte for byte (OpenMesh's
// writer re-indexes texture coordinates, and its output with face texture
// coordinates does not always read back). Vertices OpenMesh appended for
// non-manifold faces are copies of file vertices and are not written.
std::string rewrite_obj(const std::string& in, const std::string& source, const double* positions,
                        std::size_t vertex_count) {
    std::string out;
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

namespace {
const Format kMeshFormats[] = {Format::obj, Format::ply, Format::off, Format::stl};
const Format kAllFormats[] = {Format::obj, Format::ply, Format::off, Format::stl, Format::glb, Format::gltf};

bool is_mesh_format(Format f) {
    return std::find(std::begin(kMeshFormats), std::end(kMeshFormats), f) != std::end(kMeshFormats);
}

bool starts_with_ci(const std::string& s, std::size_t at, const char* word) {
    std::size_t n = std::strlen(word);
    if (s.size() < at + n) return false;
    for (std::size_t i = 0; i < n; ++i)
        if (std::tolower(static_cast<unsigned char>(s[at + i])) != word[i]) return false;
    return true;
}

// Where the text starts: after a UTF-8 byte order mark and white space.
std::size_t text_start(const std::string& s) {
    std::size_t i = 0;
    if (s.size() >= 3 && static_cast<unsigned char>(s[0]) == 0xEF && static_cast<unsigned char>(s[1]) == 0xBB &&
        static_cast<unsigned char>(s[2]) == 0xBF)
        i = 3;
    while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    return i;
}

// A binary STL: an 80-byte header, a facet count, 50 bytes per facet (the
// test OpenMesh's reader makes of a file).
bool is_binary_stl(const std::string& s) {
    if (s.size() < 84) return false;
    std::uint32_t n = 0;
    std::memcpy(&n, s.data() + 80, 4);
    return s.size() == 84 + std::uint64_t(n) * 50;
}

// An OFF header: [ST][C][N][4][n]OFF.
bool has_off_header(const std::string& s, std::size_t at) {
    std::size_t j = at;
    while (j < s.size() && j < at + 6 && std::strchr("STCN4n", s[j])) ++j;
    return starts_with_ci(s, j, "off");
}

// An OBJ: a line starting "v " within the first MiB (after comments, groups, mtllib...).
bool has_obj_vertex_line(const std::string& s, std::size_t at) {
    for (std::size_t line = at; line < s.size() && line < (std::size_t(1) << 20);) {
        if (s.compare(line, 2, "v ") == 0 || s.compare(line, 2, "v\t") == 0) return true;
        std::size_t nl = s.find('\n', line);
        if (nl == std::string::npos) break;
        line = nl + 1;
    }
    return false;
}
}  // namespace

std::string format_name(Format format) {
    switch (format) {
        case Format::obj: return "obj";
        case Format::ply: return "ply";
        case Format::off: return "off";
        case Format::stl: return "stl";
        case Format::glb: return "glb";
        case Format::gltf: return "gltf";
        case Format::unknown: break;
    }
    return "";
}

Format format_named(const std::string& name) {
    std::string n = name.size() > 0 && name[0] == '.' ? name.substr(1) : name;
    std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    for (Format f : kAllFormats)
        if (n == format_name(f)) return f;
    return Format::unknown;
}

Format format_of_path(const std::string& path) { return format_named(lower_ext(path)); }

Format sniff_format(const std::string& b) {
    if (b.size() >= 4 && std::memcmp(b.data(), "glTF", 4) == 0) return Format::glb;
    if (is_binary_stl(b)) return Format::stl;
    const std::size_t i = text_start(b);
    if (i < b.size() && b[i] == '{') return Format::gltf;
    if (starts_with_ci(b, i, "ply")) return Format::ply;
    if (starts_with_ci(b, i, "solid")) return Format::stl;
    if (has_off_header(b, i)) return Format::off;
    if (has_obj_vertex_line(b, i)) return Format::obj;
    return Format::unknown;
}

bool is_asset_format(Format format) { return format == Format::glb || format == Format::gltf; }

Document::Document() : impl_(new Impl) {}
Document::~Document() = default;
Document::Document(Document&&) noexcept = default;
Document& Document::operator=(Document&&) noexcept = default;

bool Document::handles(const std::string& path) { return is_mesh_format(format_of_path(path)); }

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

namespace {
// OpenMesh's reader on bytes, its complaints (on std::cerr) kept out of our output.
bool openmesh_read(OMesh& om, const std::string& bytes, const std::string& ext, OpenMesh::IO::Options& opt) {
    std::istringstream in(bytes, std::ios::in | std::ios::binary);
    std::streambuf* old = std::cerr.rdbuf();
    std::ostringstream sink;
    std::cerr.rdbuf(sink.rdbuf());
    bool ok = OpenMesh::IO::read_mesh(om, in, "." + ext, opt);
    std::cerr.rdbuf(old);
    return ok;
}

// An OFF read by read_off into OpenMesh's importer, which makes the same mesh
// of the vertices and polygons as OpenMesh's own reader (polygons as fans, a
// face that cannot join the mesh on copies of its vertices).
void import_off(OMesh& om, const OffFile& off, OpenMesh::IO::Options& opt) {
    OpenMesh::IO::ImporterT<OMesh> importer(om);
    const std::size_t nv = off.positions.size() / 3;
    importer.reserve(static_cast<unsigned>(nv), static_cast<unsigned>(3 * nv), static_cast<unsigned>(off.sizes.size()));
    const float* p = off.positions.data();
    for (std::size_t v = 0; v < nv; ++v) {
        OpenMesh::VertexHandle h = importer.add_vertex(OpenMesh::Vec3f(p[3 * v], p[3 * v + 1], p[3 * v + 2]));
        if (!off.normals.empty())
            importer.set_normal(h, OpenMesh::Vec3f(off.normals[3 * v], off.normals[3 * v + 1], off.normals[3 * v + 2]));
    }
    OpenMesh::IO::BaseImporter::VHandles corners;
    std::size_t at = 0;
    for (std::uint32_t n : off.sizes) {
        corners.clear();
        for (std::uint32_t k = 0; k < n; ++k) corners.push_back(OpenMesh::VertexHandle(static_cast<int>(off.corners[at + k])));
        importer.add_face(corners);
        at += n;
    }
    opt = off.normals.empty() ? OpenMesh::IO::Options() : OpenMesh::IO::Options(OpenMesh::IO::Options::VertexNormal);
}

// The properties OpenMesh is asked to read (kept for writing back).
OpenMesh::IO::Options request_properties(OMesh& om) {
    om.request_vertex_normals();
    om.request_vertex_colors();
    om.request_vertex_texcoords2D();
    om.request_halfedge_texcoords2D();
    om.request_face_texture_index();
    return OpenMesh::IO::Options::VertexNormal | OpenMesh::IO::Options::VertexColor |
           OpenMesh::IO::Options::VertexTexCoord | OpenMesh::IO::Options::FaceTexCoord;
}

// After a read: the properties the file did not have released, and the
// options cut to what the mesh holds (the writers dereference properties the
// options name).
void keep_read_properties(OMesh& om, OpenMesh::IO::Options& opt, const std::string& ext) {
    using O = OpenMesh::IO::Options;
    // The STL reader reports back the properties asked for, though STL holds
    // positions only: keep just whether the file was binary.
    if (ext == "stl") opt = opt.check(O::Binary) ? O(O::Binary) : O();
    if (!opt.check(O::VertexNormal)) om.release_vertex_normals();
    if (!opt.check(O::VertexColor)) om.release_vertex_colors();
    if (!opt.check(O::VertexTexCoord)) om.release_vertex_texcoords2D();
    if (!opt.check(O::FaceTexCoord)) {
        om.release_halfedge_texcoords2D();
        om.release_face_texture_index();
    }
    if (!om.has_vertex_normals()) opt -= O::VertexNormal;
    if (!om.has_vertex_colors()) opt -= O::VertexColor;
    if (!om.has_vertex_texcoords2D()) opt -= O::VertexTexCoord;
    if (!om.has_halfedge_texcoords2D()) opt -= O::FaceTexCoord;
    opt -= O::FaceColor;
    opt -= O::FaceNormal;
}

// The mesh OpenMesh read, as positions and triangles, checked against the limits.
Mesh mesh_of(const OMesh& om, const std::string& name, const Limits& limits) {
    if (om.n_vertices() == 0) throw Error(Status::invalid_mesh, name + ": no vertices");
    if (om.n_faces() == 0) throw Error(Status::invalid_mesh, name + ": no faces");
    guard::at_most(om.n_vertices(), limits.max_vertices, "max_vertices", name + ": the vertex count");
    guard::at_most(om.n_faces(), limits.max_faces, "max_faces", name + ": the face count");
    Mesh mesh;
    mesh.positions.resize(om.n_vertices() * 3);
    for (auto v : om.vertices()) {
        const auto& p = om.point(v);
        for (int k = 0; k < 3; ++k) mesh.positions[3 * v.idx() + k] = p[k];
    }
    mesh.faces.reserve(om.n_faces() * 3);
    for (auto f : om.faces()) {
        int c = 0;
        for (auto v : om.fv_range(f)) {
            mesh.faces.push_back(static_cast<std::uint32_t>(v.idx()));
            ++c;
        }
        if (c != 3) throw Error(Status::invalid_mesh, name + ": face " + std::to_string(f.idx()) + " is not a triangle");
    }
    return mesh;
}

// The name bytes from memory go by in messages.
std::string memory_name(const std::string& name, Format format) {
    return name.empty() ? "<" + format_name(format) + " bytes>" : name;
}
}  // namespace

Document Document::read(const std::string& path) {
    if (!handles(path))
        throw Error(Status::invalid_argument, path + ": unsupported file type (use .obj, .ply, .off, .stl" +
#ifdef MESHMARK_WITH_GLTF
                                                  std::string(", .glb, .gltf)")
#else
                                                  std::string(")")
#endif
        );
    Document d = read_memory(read_file(path), format_of_path(path), path);
    d.impl_->source_path = path;
    return d;
}

Document Document::read_memory(std::string bytes, Format format, const std::string& name) {
    quiet_openmesh();
    if (format == Format::unknown) format = sniff_format(bytes);
    const std::string where = memory_name(name, format);
    if (format == Format::unknown)
        throw Error(Status::invalid_mesh, where + ": not a mesh of a known format (obj, ply, off, stl, glb, gltf)");
    if (is_asset_format(format))
        throw Error(Status::invalid_argument, where + ": a glTF asset is read as a gltf::Asset, not a mesh document");
    const Limits limits = current_limits();
    guard::at_most(bytes.size(), limits.max_file_bytes, "max_file_bytes", where + ": the file's size in bytes");
    if (bytes.empty()) throw Error(Status::invalid_mesh, where + ": file is empty");
    Document d;
    Impl& I = *d.impl_;
    I.ext = format_name(format);
    I.name = where;
    if (format == Format::ply) {
        // Our reader checks every PLY; OpenMesh reads the ones it can (it
        // keeps normals, colours and texture coordinates for other formats).
        ply::StripFile parsed = ply::read(where, std::move(bytes), limits);
        if (parsed.has_tristrips || parsed.faces_first) {
            I.strips.reset(new ply::StripFile(std::move(parsed)));
            I.mesh.positions = I.strips->positions;
            I.mesh.faces = I.strips->triangles;
            return d;
        }
        bytes = std::move(parsed.bytes);
    }
    I.opt = request_properties(I.om);
    bool ok = true;
    if (format == Format::off) {
        import_off(I.om, read_off(where, bytes, limits), I.opt);
    } else if (format == Format::obj) {
        I.obj_text = std::move(bytes);
        ok = openmesh_read(I.om, checked_obj(where, I.obj_text, limits), "obj", I.opt);  // without its material library
    } else {
        if (format == Format::stl) check_stl(where, bytes, limits);
        // OpenMesh's STL reader, given a stream, is told whether it is binary
        if (format == Format::stl && is_binary_stl(bytes)) I.opt += OpenMesh::IO::Options::Binary;
        ok = openmesh_read(I.om, bytes, I.ext, I.opt);
    }
    if (!ok) throw Error(Status::invalid_mesh, where + ": not a readable " + I.ext + " mesh (parse error or truncated file)");
    keep_read_properties(I.om, I.opt, I.ext);
    I.mesh = mesh_of(I.om, where, limits);
    return d;
}

const Mesh& Document::mesh() const { return impl_->mesh; }

void Document::write(const std::string& path, const double* positions) const {
    write_file_atomic(path, encode(path, positions));
}

const std::string& Document::source_path() const { return impl_->source_path; }

Format Document::format() const { return format_named(impl_->ext); }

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
    if (!handles(path)) throw Error(Status::invalid_argument, path + ": unsupported output file type");
    try {
        return encode(format_of_path(path), positions);
    } catch (const Error& e) {
        if (e.code() != Status::io_error) throw;
        throw Error(Status::io_error, path + ": " + e.what());
    }
}

std::string Document::encode(Format format, const double* positions) const {
    const Impl& I = *impl_;
    const std::string ext = format_name(format);
    if (!is_mesh_format(format))
        throw Error(Status::invalid_argument, "a mesh document cannot be written as '" + ext + "'");
    if (ext == "obj" && I.ext == "obj") return rewrite_obj(I.obj_text, I.name, positions, I.om.n_vertices());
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
    if (!ok || !bytes) throw Error(Status::io_error, "cannot encode the mesh as a ." + ext + " file");
    return bytes.str();
}

}  // namespace io
}  // namespace meshmark
