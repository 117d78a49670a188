// Shared by the fuzz targets: every input is handed to a reader, which must
// either read it or refuse it with meshmark::Error; anything else (a crash, a
// sanitizer report, another exception) is a finding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <unistd.h>

#include "meshmark/limits.hpp"
#include "meshmark/meshmark.hpp"

namespace fuzz {

// Limits small enough that one input stays cheap; the checks are the same
// at any size.
inline void small_limits() {
    static bool done = false;
    if (done) return;
    meshmark::Limits l;
    l.max_file_bytes = 4u << 20;
    l.max_vertices = 200000;
    l.max_faces = 400000;
    meshmark::set_limits(l);
    done = true;
}

// A file of this process holding the input, for the readers that take a
// path; its extension picks the format.
inline std::string as_file(const std::uint8_t* data, std::size_t size, const char* ext) {
    std::string path = "/tmp/meshmark-fuzz-" + std::to_string(static_cast<long>(getpid())) + "." + ext;
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) std::abort();
    if (size) std::fwrite(data, 1, size, f);
    std::fclose(f);
    return path;
}

// Runs read(); a meshmark::Error is a refusal and fine.
template <class F>
void expect_read_or_refusal(F&& read) {
    try {
        read();
    } catch (const meshmark::Error&) {
    }
}

}  // namespace fuzz
