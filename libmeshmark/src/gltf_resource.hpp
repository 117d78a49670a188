// Resolution of a glTF asset's external files (gltf_resource.cpp).
#pragma once

#include <string>

#include "meshmark/meshmark.hpp"

namespace meshmark {
namespace gltf {

// The real path of decoded_uri (percent-decoded, relative) taken against
// asset_dir (empty, or ending in '/'), if it is a regular file inside that
// folder or inside allowed_dir (empty: none allowed; then a `..` segment is
// refused outright). Throws Error(invalid_mesh) saying why otherwise.
std::string resolve_resource(const std::string& asset_dir, const std::string& decoded_uri,
                             const std::string& allowed_dir);

}  // namespace gltf
}  // namespace meshmark
