// Fuzz target: bytes as a .ply file through io::Document::read.
#include "fuzz_common.hpp"
#include "meshmark/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    fuzz::small_limits();
    const std::string path = fuzz::as_file(data, size, "ply");
    fuzz::expect_read_or_refusal([&] { meshmark::io::Document::read(path); });
    std::remove(path.c_str());
    return 0;
}
