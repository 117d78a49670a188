// EXT_meshopt_compression buffer views (glTF-Transform, gltfpack), decoded and
// encoded with meshoptimizer's own codec (docs/gltf.md, "EXT_meshopt_compression").
#pragma once

#include <cstddef>
#include <string>

#include <nlohmann/json.hpp>

namespace meshmark {
namespace gltf {
namespace meshopt {

// One compressed buffer view, decoded.
struct View {
    std::string mode;          // ATTRIBUTES, TRIANGLES or INDICES
    std::string filter;        // NONE, OCTAHEDRAL, QUATERNION or EXPONENTIAL
    std::size_t count = 0;     // elements
    std::size_t stride = 0;    // bytes per element
    std::string unfiltered;    // the codec's output before the filter (what is compressed)
    std::string decoded;       // the view's bytes as accessors read them (byteLength long)
};

// Decodes the bytes the extension points at (compressed) into a view of
// view_length bytes. Throws Error(invalid_mesh) naming `where` when the
// extension's fields or the data are wrong.
View decode(const nlohmann::ordered_json& extension, const std::string& compressed, std::size_t view_length,
            const std::string& where);

// Compresses `now` (the view's decoded bytes after a write, as long as
// view.decoded) with the view's mode and filter. Elements equal to the
// decoded input keep their filtered bytes exactly; changed ones are filtered
// again (octahedral normals at the input's bit count, exponential values one
// component at a time with a 24-bit mantissa). Only ATTRIBUTES views are
// re-encoded; Error(internal) for any other, or a changed quaternion element.
std::string encode(const View& view, const std::string& now, const std::string& where);

}  // namespace meshopt
}  // namespace gltf
}  // namespace meshmark
