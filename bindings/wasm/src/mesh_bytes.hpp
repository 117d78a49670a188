// Plain mesh formats (OBJ, PLY, OFF, STL) read from and written to memory, for
// the WebAssembly module, which has no filesystem. glTF/GLB goes through
// meshmark/gltf.hpp instead; sniff_format tells the two apart.
#pragma once

#include <string>

#include "meshmark/meshmark.hpp"

namespace meshmark {
namespace wasm {

// "glb", "gltf", "obj", "ply", "off", "stl", or "" when the bytes look like none.
std::string sniff_format(const std::string& bytes);

// A mesh read from bytes, with what is needed to write it back in its format.
struct MeshBytes {
    Mesh mesh;
    std::string format;   // obj, ply, off, stl
    bool binary = false;  // binary PLY/STL in, binary out
};

// Throws Error(invalid_mesh) naming the format and what is wrong.
MeshBytes read_mesh_bytes(const std::string& bytes, const std::string& format);

// The same mesh (same connectivity, same format) with new positions
// (vertex_count * 3 doubles), written with round-trip precision.
std::string write_mesh_bytes(const MeshBytes& in, const double* positions);

}  // namespace wasm
}  // namespace meshmark
