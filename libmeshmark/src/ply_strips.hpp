// PLY files whose faces are triangle strips (an element "tristrips" with a
// list property vertex_indices, -1 restarting a strip), which OpenMesh's PLY
// reader does not read. Read and written here, ascii and binary (both
// endiannesses), keeping the file byte for byte except the vertex positions.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "meshmark/limits.hpp"

namespace meshmark {
namespace io {
namespace ply {

enum class Type : std::uint8_t { i8, u8, i16, u16, i32, u32, f32, f64 };

struct StripFile {
    std::string path;   // for messages
    std::string bytes;  // the whole file as read
    enum class Format { ascii, binary_le, binary_be } format = Format::ascii;
    Type xyz_type[3] = {Type::f32, Type::f32, Type::f32};
    // per vertex and coordinate (3 per vertex): where the value is in bytes
    // (binary: its first byte; ascii: its token, of length xyz_len)
    std::vector<std::uint64_t> xyz_at;
    std::vector<std::uint32_t> xyz_len;  // ascii only

    std::vector<double> positions;        // 3 per vertex, file order
    std::vector<std::uint32_t> triangles;  // 3 per triangle, strips (and faces) decoded
    std::size_t strips = 0;                // strips read (restarts count)
    std::size_t degenerate = 0;            // strip triangles skipped for a repeated index
    bool has_tristrips = false;            // the header declares a "tristrips" element
    bool faces_first = false;              // an element of faces or strips comes before the vertices
};

// Reads a PLY (bytes, the file at path): its vertices, its faces
// (fan-triangulated) and its triangle strips, checking every count and list
// length against the bytes left and the limits.
// Strip triangle k (counted from the strip's start, degenerate ones included)
// is (s[k], s[k+1], s[k+2]) for even k and (s[k+1], s[k], s[k+2]) for odd k;
// triangles with a repeated index are skipped; -1 starts a new strip.
// Throws Error(invalid_mesh) naming the file and the problem.
StripFile read(const std::string& path, std::string bytes, const Limits& limits);

// The input file with the x, y, z of every vertex replaced by positions
// (3 per vertex); header, strips and every other property are unchanged.
// Throws Error(invalid_argument) if the coordinates are of an integer type.
std::string rewrite(const StripFile& file, const double* positions);

}  // namespace ply
}  // namespace io
}  // namespace meshmark
