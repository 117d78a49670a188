// Uses the installed C++ API: a record that fails its checksum is refused.
#include <cstdio>
#include "meshmark/meshmark.hpp"
int main() {
    try {
        meshmark::Record::from_json("{\"format\":\"meshmark-record\",\"format_version\":1,\"checksum\":\"crc32:00000000\"}");
        return 1;
    } catch (const meshmark::Error& e) {
        if (e.code() != meshmark::Status::invalid_record) return 2;
        std::printf("consumer_cpp: %s\n", e.what());
    }
    return 0;
}
