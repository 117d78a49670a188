// EXT_meshopt_compression through meshoptimizer's codec (see gltf_meshopt.hpp).
#include "gltf_meshopt.hpp"

#include <cstdint>
#include <cstring>
#include <vector>

#include <meshoptimizer.h>

#include "meshmark/meshmark.hpp"

namespace meshmark {
namespace gltf {
namespace meshopt {

namespace {

using json = nlohmann::ordered_json;

[[noreturn]] void bad(const std::string& what) { throw Error(Status::invalid_mesh, what); }

std::size_t need_size(const json& ext, const char* key, const std::string& where) {
    auto it = ext.find(key);
    if (it == ext.end()) bad(where + ": EXT_meshopt_compression has no '" + key + "'");
    if (!it->is_number_unsigned() && !(it->is_number_integer() && it->get<long long>() >= 0))
        bad(where + ": EXT_meshopt_compression '" + key + "' is not a non-negative integer");
    return it->get<std::size_t>();
}

std::string string_field(const json& ext, const char* key, const char* def, const std::string& where) {
    auto it = ext.find(key);
    if (it == ext.end()) return def;
    if (!it->is_string()) bad(where + ": EXT_meshopt_compression '" + key + "' is not a string");
    return it->get<std::string>();
}

// The mode, filter and stride combinations the extension allows.
void check_shape(const View& v, const std::string& where) {
    const std::string w = where + ": EXT_meshopt_compression ";
    if (v.mode == "ATTRIBUTES") {
        if (v.stride == 0 || v.stride > 256 || v.stride % 4 != 0)
            bad(w + "ATTRIBUTES byteStride " + std::to_string(v.stride) + " is not a multiple of 4 in 4..256");
        if (v.filter == "OCTAHEDRAL" && v.stride != 4 && v.stride != 8)
            bad(w + "OCTAHEDRAL filter needs byteStride 4 or 8, not " + std::to_string(v.stride));
        if (v.filter == "QUATERNION" && v.stride != 8)
            bad(w + "QUATERNION filter needs byteStride 8, not " + std::to_string(v.stride));
        if (v.filter != "NONE" && v.filter != "OCTAHEDRAL" && v.filter != "QUATERNION" && v.filter != "EXPONENTIAL")
            bad(w + "filter '" + v.filter + "' is not one meshmark reads (NONE, OCTAHEDRAL, QUATERNION, EXPONENTIAL)");
    } else if (v.mode == "TRIANGLES" || v.mode == "INDICES") {
        if (v.stride != 2 && v.stride != 4)
            bad(w + v.mode + " byteStride " + std::to_string(v.stride) + " is not 2 or 4");
        if (v.filter != "NONE") bad(w + "filter '" + v.filter + "' on " + v.mode + " data (filters are for ATTRIBUTES)");
        if (v.mode == "TRIANGLES" && v.count % 3 != 0)
            bad(w + "TRIANGLES count " + std::to_string(v.count) + " is not a multiple of 3");
    } else {
        bad(w + "mode '" + v.mode + "' is not ATTRIBUTES, TRIANGLES or INDICES");
    }
}

void apply_filter(const View& v, std::string& bytes) {
    if (v.filter == "OCTAHEDRAL") meshopt_decodeFilterOct(&bytes[0], v.count, v.stride);
    else if (v.filter == "QUATERNION") meshopt_decodeFilterQuat(&bytes[0], v.count, v.stride);
    else if (v.filter == "EXPONENTIAL") meshopt_decodeFilterExp(&bytes[0], v.count, v.stride);
}

// The bit count K of octahedral data: the encoder stores 1.0 in Z as the
// K-bit signed maximum, 2^(K-1) - 1.
int octahedral_bits(const View& v, const std::string& where) {
    long z = v.stride == 4 ? static_cast<signed char>(v.unfiltered[2])
                           : [&] { std::int16_t s; std::memcpy(&s, &v.unfiltered[4], 2); return static_cast<long>(s); }();
    for (int k = 2; k <= 16; ++k)
        if (z == (1L << (k - 1)) - 1) return k;
    throw Error(Status::internal, where + ": octahedral data stores " + std::to_string(z) +
                                      " as 1.0, which is no bit count's maximum");
}

// Filters one changed element of `now` (at `at`) into `raw` (same offset).
void refilter_element(const View& v, const std::string& now, std::size_t at, int oct_bits, std::string& raw,
                      const std::string& where) {
    unsigned char* out = reinterpret_cast<unsigned char*>(&raw[at]);
    const char* in = &now[at];
    if (v.filter == "NONE") {
        std::memcpy(out, in, v.stride);
    } else if (v.filter == "OCTAHEDRAL") {
        float f[4];
        for (int c = 0; c < 4; ++c) {
            if (v.stride == 4) {
                f[c] = static_cast<signed char>(in[c]) / 127.0f;
            } else {
                std::int16_t s;
                std::memcpy(&s, in + 2 * c, 2);
                f[c] = s / 32767.0f;
            }
        }
        meshopt_encodeFilterOct(out, 1, v.stride, oct_bits, f);
    } else if (v.filter == "EXPONENTIAL") {
        std::vector<float> f(v.stride / 4);
        std::memcpy(f.data(), in, v.stride);
        meshopt_encodeFilterExp(out, f.size(), 4, 24, f.data());
    } else {
        throw Error(Status::internal, where + ": a " + v.filter + "-filtered element changed; meshmark does not re-encode those");
    }
}

}  // namespace

View decode(const json& ext, const std::string& compressed, std::size_t view_length, const std::string& where) {
    if (!ext.is_object()) bad(where + ": EXT_meshopt_compression is not an object");
    View v;
    v.count = need_size(ext, "count", where);
    v.stride = need_size(ext, "byteStride", where);
    v.mode = string_field(ext, "mode", "", where);
    v.filter = string_field(ext, "filter", "NONE", where);
    check_shape(v, where);
    if (v.count > view_length / v.stride)
        bad(where + ": EXT_meshopt_compression count " + std::to_string(v.count) + " x byteStride " +
            std::to_string(v.stride) + " exceeds the view's byteLength " + std::to_string(view_length));
    // The codecs spend at least 2 bits per 16 attribute bytes and a byte per
    // triangle: a claim past that bound cannot be real data (and would
    // allocate without limit).
    if (v.count * v.stride > 128 * compressed.size() + 65536)
        bad(where + ": EXT_meshopt_compression claims " + std::to_string(v.count * v.stride) + " bytes from " +
            std::to_string(compressed.size()) + " compressed bytes");
    // The view's own length past its data is padding: bounded the same way.
    if (view_length > v.count * v.stride + 65536)
        bad(where + ": byteLength " + std::to_string(view_length) + " is far past the " +
            std::to_string(v.count * v.stride) + " bytes its EXT_meshopt_compression data decodes to");
    v.unfiltered.assign(v.count * v.stride, '\0');
    const auto* src = reinterpret_cast<const unsigned char*>(compressed.data());
    int rc = 0;
    if (v.count > 0) {
        if (v.mode == "ATTRIBUTES")
            rc = meshopt_decodeVertexBuffer(&v.unfiltered[0], v.count, v.stride, src, compressed.size());
        else if (v.mode == "TRIANGLES")
            rc = meshopt_decodeIndexBuffer(&v.unfiltered[0], v.count, v.stride, src, compressed.size());
        else
            rc = meshopt_decodeIndexSequence(&v.unfiltered[0], v.count, v.stride, src, compressed.size());
    }
    if (rc != 0)
        bad(where + ": EXT_meshopt_compression " + v.mode + " data does not decode (meshoptimizer error " +
            std::to_string(rc) + ")");
    v.decoded = v.unfiltered;
    if (v.count > 0) apply_filter(v, v.decoded);
    v.decoded.resize(view_length, '\0');
    return v;
}

std::string encode(const View& v, const std::string& now, const std::string& where) {
    if (now.size() != v.decoded.size())
        throw Error(Status::internal, where + ": re-encoding a meshopt view of another size");
    if (v.mode != "ATTRIBUTES")
        throw Error(Status::internal, where + ": meshmark re-encodes vertex data, not " + v.mode + " views");
    std::string raw = v.unfiltered;
    int oct_bits = v.filter == "OCTAHEDRAL" && v.count > 0 ? octahedral_bits(v, where) : 0;
    for (std::size_t i = 0; i < v.count; ++i) {
        std::size_t at = i * v.stride;
        if (now.compare(at, v.stride, v.decoded, at, v.stride) != 0) refilter_element(v, now, at, oct_bits, raw, where);
    }
    std::string out(meshopt_encodeVertexBufferBound(v.count, v.stride), '\0');
    out.resize(meshopt_encodeVertexBuffer(reinterpret_cast<unsigned char*>(&out[0]), out.size(),
                                          reinterpret_cast<const unsigned char*>(raw.data()), v.count, v.stride));
    if (out.empty() && v.count > 0) throw Error(Status::internal, where + ": meshoptimizer could not encode the view");
    return out;
}

}  // namespace meshopt
}  // namespace gltf
}  // namespace meshmark
