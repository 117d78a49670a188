// Input limits (meshmark/limits.hpp) and the checks of input_guard.hpp.
#include <mutex>

#include "input_guard.hpp"

namespace meshmark {

namespace {
std::mutex limits_mutex;
Limits process_limits;  // as set; resolved when read

template <class T>
void fill(T& field, T fallback) {
    if (field == 0) field = fallback;
}
}  // namespace

Limits resolved(Limits l) {
    fill<std::uint64_t>(l.max_file_bytes, 512ull << 20);
    fill<std::uint64_t>(l.max_vertices, 10000000);
    fill<std::uint64_t>(l.max_faces, 20000000);
    fill<std::uint32_t>(l.max_polygon_vertices, 256);
    fill<std::uint32_t>(l.max_vertex_faces, 1024);
    fill<std::uint32_t>(l.max_json_depth, 64);
    fill<std::uint64_t>(l.max_record_bytes, 16ull << 20);
    fill<std::uint32_t>(l.max_record_patches, 1024);
    return l;
}

void set_limits(const Limits& limits) {
    std::lock_guard<std::mutex> lock(limits_mutex);
    process_limits = limits;
}

Limits current_limits() {
    std::lock_guard<std::mutex> lock(limits_mutex);
    return resolved(process_limits);
}

namespace guard {

void at_most(std::uint64_t value, std::uint64_t limit, const char* limit_name, const std::string& what, Status status) {
    if (value <= limit) return;
    throw Error(status, what + " (" + std::to_string(value) + ") is over the limit of " + std::to_string(limit) + " (" +
                            limit_name + ")");
}

std::size_t json_too_deep(const std::string& text, std::uint32_t max_depth) {
    std::uint32_t depth = 0;
    bool in_string = false;
    for (std::size_t i = 0; i < text.size(); ++i) {
        const char c = text[i];
        if (in_string) {
            if (c == '\\') ++i;  // the escaped character cannot end the string
            else if (c == '"') in_string = false;
        } else if (c == '"') {
            in_string = true;
        } else if (c == '[' || c == '{') {
            if (++depth > max_depth) return i;
        } else if ((c == ']' || c == '}') && depth > 0) {
            --depth;
        }
    }
    return std::string::npos;
}

void json_text(const std::string& text, std::uint64_t max_bytes, const char* bytes_limit_name, std::uint32_t max_depth,
               const std::string& what, Status status) {
    at_most(text.size(), max_bytes, bytes_limit_name, what + ": the JSON's size in bytes", status);
    const std::size_t at = json_too_deep(text, max_depth);
    if (at != std::string::npos)
        throw Error(status, what + ": JSON nests deeper than " + std::to_string(max_depth) + " levels at byte " +
                                std::to_string(at) + " (max_json_depth)");
}

std::string printable(const std::string& text) {
    static const char* hex = "0123456789abcdef";
    std::string out;
    out.reserve(text.size());
    for (std::size_t i = 0; i < text.size(); ++i) {
        const unsigned char c = static_cast<unsigned char>(text[i]);
        std::size_t len = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
        bool ok = len > 0 && i + len <= text.size();
        for (std::size_t k = 1; ok && k < len; ++k) ok = (static_cast<unsigned char>(text[i + k]) >> 6) == 2;
        if (ok && len == 1 && (c < 0x20 || c == 0x7f)) ok = false;
        if (ok) {
            out.append(text, i, len);
            i += len - 1;
        } else if (c == '\n') {
            out += "\\n";
        } else {
            out += "\\x";
            out += hex[c >> 4];
            out += hex[c & 15];
        }
    }
    return out;
}

}  // namespace guard
}  // namespace meshmark
