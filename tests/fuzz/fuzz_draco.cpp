// Fuzz target: bytes as the Draco data of a .glb primitive
// (KHR_draco_mesh_compression), decoded as meshmark reads an asset.
#include <cstring>

#include "fuzz_common.hpp"
#include "meshmark/gltf.hpp"

namespace {

void put32(std::string& s, std::uint32_t v) {
    for (int k = 0; k < 4; ++k) s.push_back(static_cast<char>((v >> (8 * k)) & 0xff));
}

// A .glb whose only primitive's Draco bufferView is the given bytes.
std::string glb_around(const std::uint8_t* data, std::size_t size) {
    std::string bin(reinterpret_cast<const char*>(data), size);
    while (bin.size() % 4) bin.push_back('\0');
    std::string json =
        "{\"asset\":{\"version\":\"2.0\"},\"extensionsUsed\":[\"KHR_draco_mesh_compression\"],"
        "\"buffers\":[{\"byteLength\":" + std::to_string(size) + "}],"
        "\"bufferViews\":[{\"buffer\":0,\"byteLength\":" + std::to_string(size) + "}],"
        "\"accessors\":[{\"componentType\":5126,\"type\":\"VEC3\",\"count\":0},"
        "{\"componentType\":5125,\"type\":\"SCALAR\",\"count\":0}],"
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1,"
        "\"extensions\":{\"KHR_draco_mesh_compression\":{\"bufferView\":0,\"attributes\":{\"POSITION\":0}}}}]}]}";
    while (json.size() % 4) json.push_back(' ');
    std::string glb = "glTF";
    put32(glb, 2);
    put32(glb, static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
    put32(glb, static_cast<std::uint32_t>(json.size()));
    put32(glb, 0x4E4F534Au);
    glb += json;
    put32(glb, static_cast<std::uint32_t>(bin.size()));
    put32(glb, 0x004E4942u);
    glb += bin;
    return glb;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    fuzz::small_limits();
    const std::string glb = glb_around(data, size);
    fuzz::expect_read_or_refusal([&] { meshmark::gltf::Asset::read_memory(glb.data(), glb.size()); });
    return 0;
}
