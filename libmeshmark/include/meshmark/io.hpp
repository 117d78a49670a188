// The document layer at the edge of the library: OBJ, PLY, OFF and STL read
// from a file or from bytes in memory, through the same checks and limits
// (docs/hostile-input.md), and written back with new positions. A Document
// keeps what the file had besides positions (normals, colours, texture
// coordinates as OpenMesh reads them) so that writing back changes only the
// positions. glTF assets are read by meshmark/gltf.hpp; sniff_format tells
// the families apart.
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

enum class Format { unknown, obj, ply, off, stl, glb, gltf };

// "obj", "ply", "off", "stl", "glb", "gltf", or "" for unknown.
std::string format_name(Format format);
// The format named by "obj", ".ply", "GLB"... (unknown for any other name).
Format format_named(const std::string& name);
// The format a path's extension names (unknown if it names none).
Format format_of_path(const std::string& path);
// The format the bytes hold, judged by their content (unknown if they look
// like none of them).
Format sniff_format(const std::string& bytes);
// True for glb and gltf (read by meshmark/gltf.hpp, not by a Document).
bool is_asset_format(Format format);

class Document {
public:
    Document();
    ~Document();
    Document(Document&&) noexcept;
    Document& operator=(Document&&) noexcept;

    // Throws Error(io_error) if the file cannot be opened, Error(invalid_mesh)
    // if it is not a readable triangle mesh. The format is the extension's.
    static Document read(const std::string& path);
    // The same from a file's bytes: format unknown is sniffed from them; name
    // stands for the file in messages. Throws Error(invalid_argument) for a
    // format this class does not read.
    static Document read_memory(std::string bytes, Format format = Format::unknown,
                                const std::string& name = "");

    const Mesh& mesh() const;
    // Writes the document with new positions (vertex_count*3 doubles) to path,
    // through the output writer (meshmark/output.hpp): no partial output.
    void write(const std::string& path, const double* positions) const;
    // The same as the bytes of a file of path's format (by its extension), to
    // stage in an OutputSet with other outputs. Throws Error(io_error) if the
    // format cannot hold the mesh.
    std::string encode(const std::string& path, const double* positions) const;
    // The same as the bytes of a file of the given format.
    std::string encode(Format format, const double* positions) const;
    // The format the document was read as.
    Format format() const;
    // The file the document was read from (empty for read_memory).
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
