// Where the default scene places each mesh (glTF nodes: matrix or TRS,
// children), so that an asset's meshes can be read as one surface in the
// scene's frame (docs/gltf.md, "One payload per asset").
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "meshmark/gltf.hpp"

namespace meshmark {
namespace gltf {

// The affine map of a mesh's first node in the default scene: x -> A x + t
// (A row-major), and how many nodes of that scene draw the mesh.
struct Placement {
    std::array<double, 9> linear{{1, 0, 0, 0, 1, 0, 0, 0, 1}};
    std::array<double, 3> offset{{0, 0, 0}};
    int instances = 0;  // 0: the mesh is in no node of the scene (identity)
};

// A skin's first inverse bind matrix (16 numbers, column-major), read by the
// asset's accessor reader; identity if the skin has none.
using InverseBind = std::function<std::array<double, 16>(std::size_t skin)>;

// One placement per entry of doc["meshes"]. Nodes are visited depth first
// from the scene's roots in array order (the first visit of a mesh gives its
// placement); a node reached twice (a cycle, or a node with two parents) is
// not descended again. A skinned mesh is placed as its skin's first joint
// puts it (the joint's scene transform times its inverse bind matrix), as a
// viewer draws it in the stored pose: tools that quantize a skinned mesh move
// the dequantization into the inverse bind matrices, not the mesh's node.
// Error(invalid_mesh) names a malformed transform.
std::vector<Placement> mesh_placements(const nlohmann::ordered_json& doc, std::size_t mesh_count,
                                       const InverseBind& inverse_bind);

// The placement's inverse linear part, or false if it is (near) singular.
bool invert_linear(const Placement& p, std::array<double, 9>& inverse);

// The asset as one surface: every usable mesh placed by its first node
// (later instances are not in it), positions that coincide in the scene
// merged, faces that a merge collapses dropped.
struct SceneSurface {
    Mesh surface;
    std::vector<int> meshes;  // the mesh indices in it, ascending
    // [mesh index][vertex of the mesh's surface] -> vertex of surface
    // (empty for meshes not in it)
    std::vector<std::vector<std::uint32_t>> vertex_of;
    std::vector<std::array<double, 9>> inverse;  // [mesh index] inverse linear part
    std::vector<std::string> left_out;           // "mesh k: why" for the meshes not in it
};
SceneSurface scene_surface(const std::vector<MeshPart>& parts);

// New positions of each mesh's own surface (local frame) from new positions
// of the scene surface: each vertex moved by its scene vertex's displacement,
// taken back through the node's inverse. Meshes not in it stay empty.
std::vector<std::vector<double>> local_positions(const std::vector<MeshPart>& parts, const SceneSurface& scene,
                                                 const std::vector<double>& scene_positions);

}  // namespace gltf
}  // namespace meshmark
