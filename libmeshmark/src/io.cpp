// File I/O through OpenMesh (OBJ, PLY, OFF, STL). Positions are read into
// double precision; what else the file had and OpenMesh reads (vertex
// normals, colours, texture coordinates) is kept and written back unchanged.
#include "meshmark/io.hpp"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <algorithm>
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
};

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
    std::ostringstream ss;
    ss << f.rdbuf();
    if (f.bad()) throw Error(Status::io_error, path + ": read failed");
    return ss.str();
}

void write_file_atomic(const std::string& path, const std::string& bytes) {
    std::string tmp = path + ".tmp-meshmark-" + std::to_string(static_cast<long>(getpid()));
    {
        std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
        if (!f) throw Error(Status::io_error, path + ": cannot write (" + std::strerror(errno) + ")");
        f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        f.flush();
        if (!f) {
            f.close();
            std::remove(tmp.c_str());
            throw Error(Status::io_error, path + ": write failed");
        }
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        int err = errno;
        std::remove(tmp.c_str());
        throw Error(Status::io_error, path + ": cannot rename into place (" + std::strerror(err) + ")");
    }
}

namespace {
// OpenMesh logs to its own streams (omout/omlog/omerr); a library must not print.
void quiet_openmesh() {
    static bool done = false;
    if (done) return;
    omout().disable();
    omlog().disable();
    omerr().disable();
    done = true;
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
    struct stat st;
    if (stat(path.c_str(), &st) != 0) throw Error(Status::io_error, path + ": cannot open (" + std::strerror(errno) + ")");
    if (st.st_size == 0) throw Error(Status::invalid_mesh, path + ": file is empty");
    Document d;
    Impl& I = *d.impl_;
    I.ext = lower_ext(path);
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
    bool ok = OpenMesh::IO::read_mesh(I.om, path, I.opt);
    std::cerr.rdbuf(old);
    if (!ok) throw Error(Status::invalid_mesh, path + ": not a readable " + I.ext + " mesh (parse error or truncated file)");
    if (I.om.n_vertices() == 0) throw Error(Status::invalid_mesh, path + ": no vertices");
    if (I.om.n_faces() == 0) throw Error(Status::invalid_mesh, path + ": no faces");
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
    Impl& I = *impl_;
    std::string ext = lower_ext(path);
    if (!handles(path)) throw Error(Status::invalid_argument, path + ": unsupported output file type");
    OMesh om = I.om;  // copy: the document stays as read
    for (auto v : om.vertices())
        om.set_point(v, OMesh::Point(positions[3 * v.idx()], positions[3 * v.idx() + 1], positions[3 * v.idx() + 2]));
    OpenMesh::IO::Options wopt = I.opt;
    if (om.has_vertex_normals() && wopt.check(OpenMesh::IO::Options::VertexNormal)) {
        // Keep normals consistent with the moved surface.
        om.request_face_normals();
        om.update_normals();
    }
    // Write to a temporary file next to the target, then rename.
    std::string tmp = path + ".tmp-meshmark-" + std::to_string(static_cast<long>(getpid())) + "." + ext;
    std::streambuf* old = std::cerr.rdbuf();
    std::ostringstream sink;
    std::cerr.rdbuf(sink.rdbuf());
    bool ok = OpenMesh::IO::write_mesh(om, tmp, wopt, 17);
    std::cerr.rdbuf(old);
    if (!ok) {
        std::remove(tmp.c_str());
        throw Error(Status::io_error, path + ": cannot write " + ext + " file");
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        int err = errno;
        std::remove(tmp.c_str());
        throw Error(Status::io_error, path + ": cannot rename into place (" + std::strerror(err) + ")");
    }
}

}  // namespace io
}  // namespace meshmark
