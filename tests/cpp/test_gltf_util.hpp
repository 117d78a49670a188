// Helpers of the glTF tests: build small assets with tinygltf, read assets
// back with tinygltf (an independent reader, Draco-aware) to check what
// meshmark wrote.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <tiny_gltf.h>

namespace gltf_test {

// A model under construction with one buffer.
struct Builder {
    tinygltf::Model m;
    Builder();
    int view(const std::string& bytes, int target);
    int accessor(int view, int component_type, int type, std::size_t count, bool normalized = false);
    int floats(const std::vector<float>& v, int type, int target, bool minmax = false);
    int indices(const std::vector<std::uint32_t>& idx);
    int mesh(const std::string& name, const std::vector<tinygltf::Primitive>& prims);  // + a node in scene 0
    std::string glb() const;
    std::string gltf() const;  // JSON, buffers as data URIs
};

tinygltf::Model load(const std::string& bytes);
std::string write_glb(const tinygltf::Model& m);  // .glb or .gltf bytes; throws std::runtime_error
std::vector<double> values(const tinygltf::Model& m, int accessor);  // dequantized
std::vector<std::string> raw_elements(const tinygltf::Model& m, int accessor);  // bytes per element

// A bumpy height field split into two primitives at column `split`, each with
// its own POSITION / NORMAL / TEXCOORD_0 accessors (the seam column is stored
// twice, with different UVs).
Builder seam_asset(int nx, int ny, int split);

std::string corpus_dir();  // MESHMARK_CORPUS or ../shared/corpus; "" if absent

}  // namespace gltf_test
