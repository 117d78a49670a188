// Fuzz target: bytes as a record (Record::from_json) and as an asset record
// (gltf::is_asset_record, which every record reader asks first).
#include "fuzz_common.hpp"
#include "meshmark/gltf.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    fuzz::small_limits();
    const std::string text(reinterpret_cast<const char*>(data), size);
    (void)meshmark::gltf::is_asset_record(text);
    fuzz::expect_read_or_refusal([&] { meshmark::Record::from_json(text); });
    return 0;
}
