// Fuzz target: bytes as a .glb or .gltf (JSON with data URIs) through
// gltf::Asset::read_memory.
#include "fuzz_common.hpp"
#include "meshmark/gltf.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    fuzz::small_limits();
    fuzz::expect_read_or_refusal([&] { meshmark::gltf::Asset::read_memory(data, size); });
    return 0;
}
