// File I/O at the edge of the library: OBJ, PLY, OFF, STL through OpenMesh.
// A Document keeps what the file had besides positions (normals, colours,
// texture coordinates as OpenMesh reads them) so that writing back changes
// only the positions.
//
// PLY files whose faces are triangle strips (element "tristrips", list
// vertex_indices, -1 restarting a strip; ascii or binary) are read by meshmark
// itself: the strips are decoded into triangles (odd triangles of a strip
// rewound, triangles with a repeated index skipped). Written as .ply, the
// output is the input file with only the vertices' x, y, z replaced (same
// header, same strips, every other property byte for byte); written as
// another format, it has the positions and the decoded triangles only.
#pragma once

#include <memory>
#include <string>

#include "meshmark/meshmark.hpp"
#include "meshmark/output.hpp"

namespace meshmark {
namespace io {

class Document {
public:
    Document();
    ~Document();
    Document(Document&&) noexcept;
    Document& operator=(Document&&) noexcept;

    // Throws Error(io_error) if the file cannot be opened, Error(invalid_mesh)
    // if it is not a readable triangle mesh.
    static Document read(const std::string& path);

    const Mesh& mesh() const;
    // Writes the document with new positions (vertex_count*3 doubles) to path,
    // through the output writer (meshmark/output.hpp): no partial output.
    void write(const std::string& path, const double* positions) const;
    // The same as the bytes of a file of path's format (by its extension), to
    // stage in an OutputSet with other outputs. Throws Error(io_error) if the
    // format cannot hold the mesh.
    std::string encode(const std::string& path, const double* positions) const;
    // The file the document was read from.
    const std::string& source_path() const;

    // True if path's extension is one of the formats handled here.
    static bool handles(const std::string& path);

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

std::string read_file(const std::string& path);  // throws Error(io_error)

}  // namespace io
}  // namespace meshmark
