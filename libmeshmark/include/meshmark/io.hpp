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
    // through a temporary file renamed into place: no partial output.
    void write(const std::string& path, const double* positions) const;

    // True if path's extension is one of the formats handled here.
    static bool handles(const std::string& path);

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Writes bytes to path through a temporary file in the same folder and a rename.
void write_file_atomic(const std::string& path, const std::string& bytes);
std::string read_file(const std::string& path);  // throws Error(io_error)

}  // namespace io
}  // namespace meshmark
