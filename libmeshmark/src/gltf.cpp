// glTF 2.0 asset reading and writing (see meshmark/gltf.hpp).
//
// The JSON is kept as an order-preserving document and patched in place; the
// binary buffers are kept as bytes and written in place where the layout does
// not change (plain accessors), so everything the watermark does not touch
// survives as it was: unknown properties, extras, extensions, images, skins,
// animations, morph targets. Draco primitives are decoded with the Draco
// library and, when their positions change, re-encoded with the quantization
// they had (the same grid when the marked positions still fit in it).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "draco/attributes/attribute_octahedron_transform.h"
#include "draco/attributes/attribute_quantization_transform.h"
#include "draco/compression/config/compression_shared.h"
#include "draco/compression/decode.h"
#include "draco/compression/expert_encode.h"
#include "draco/core/decoder_buffer.h"
#include "draco/core/encoder_buffer.h"
#include "draco/mesh/mesh.h"

#include "input_guard.hpp"
#include "meshmark/gltf.hpp"
#include "meshmark/io.hpp"
#include "gltf_resource.hpp"

#include "gltf_meshopt.hpp"
#include "gltf_scene.hpp"
#include "weld.hpp"

namespace meshmark {
namespace gltf {

using json = nlohmann::ordered_json;

namespace {

// glTF's numbers: accessor component types, buffer view targets, the GLB
// container's magic, version and chunk types.
constexpr int kByte = 5120, kUnsignedByte = 5121, kShort = 5122, kUnsignedShort = 5123, kUnsignedInt = 5125,
              kFloat = 5126;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;
constexpr const char* kGlbMagic = "glTF";
constexpr std::uint32_t kGlbVersion = 2, kChunkJson = 0x4E4F534Au, kChunkBin = 0x004E4942u;

[[noreturn]] void bad(const std::string& what) { throw Error(Status::invalid_mesh, what); }

std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

bool ends_with(const std::string& s, const std::string& suffix) {
    return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// ---------------------------------------------------------------- base64 / URIs
int b64_value(unsigned char c) {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+' || c == '-') return 62;
    if (c == '/' || c == '_') return 63;
    return -1;
}

bool base64_decode(const std::string& in, std::size_t start, std::string& out) {
    out.clear();
    out.reserve((in.size() - start) * 3 / 4);
    unsigned acc = 0;
    int bits = 0;
    for (std::size_t i = start; i < in.size(); ++i) {
        unsigned char c = static_cast<unsigned char>(in[i]);
        if (c == '=') break;
        if (c == '\r' || c == '\n' || c == ' ') continue;
        int v = b64_value(c);
        if (v < 0) return false;
        acc = (acc << 6) | static_cast<unsigned>(v);
        bits += 6;
        if (bits >= 8) {
            bits -= 8;
            out.push_back(static_cast<char>((acc >> bits) & 0xff));
        }
    }
    return true;
}

std::string base64_encode(const std::string& in) {
    static const char* tbl = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((in.size() + 2) / 3 * 4);
    std::size_t i = 0;
    for (; i + 2 < in.size(); i += 3) {
        unsigned v = (static_cast<unsigned char>(in[i]) << 16) |
                     (static_cast<unsigned char>(in[i + 1]) << 8) | static_cast<unsigned char>(in[i + 2]);
        out.push_back(tbl[(v >> 18) & 63]);
        out.push_back(tbl[(v >> 12) & 63]);
        out.push_back(tbl[(v >> 6) & 63]);
        out.push_back(tbl[v & 63]);
    }
    if (i < in.size()) {
        unsigned v = static_cast<unsigned char>(in[i]) << 16;
        if (i + 1 < in.size()) v |= static_cast<unsigned char>(in[i + 1]) << 8;
        out.push_back(tbl[(v >> 18) & 63]);
        out.push_back(tbl[(v >> 12) & 63]);
        out.push_back(i + 1 < in.size() ? tbl[(v >> 6) & 63] : '=');
        out.push_back('=');
    }
    return out;
}

std::string percent_decode(const std::string& s) {
    std::string out;
    for (std::size_t i = 0; i < s.size(); ++i) {
        if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
            std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
            out.push_back(static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16)));
            i += 2;
        } else {
            out.push_back(s[i]);
        }
    }
    return out;
}

std::string dirname_of(const std::string& path) {
    std::size_t k = path.find_last_of('/');
    if (k == std::string::npos) return "";
    return path.substr(0, k + 1);
}

std::string stem_of(const std::string& path) {
    std::size_t k = path.find_last_of('/');
    std::string base = k == std::string::npos ? path : path.substr(k + 1);
    std::size_t d = base.find_last_of('.');
    return d == std::string::npos ? base : base.substr(0, d);
}

// ---------------------------------------------------------------- JSON access
const char* mode_name(int mode) {
    static const char* names[] = {"POINTS", "LINES", "LINE_LOOP", "LINE_STRIP",
                                  "TRIANGLES", "TRIANGLE_STRIP", "TRIANGLE_FAN"};
    return mode >= 0 && mode <= 6 ? names[mode] : "unknown";
}

// Integer member, or def if absent; throws if present and not a non-negative integer.
long long get_int(const json& obj, const char* key, long long def, const std::string& where) {
    auto it = obj.find(key);
    if (it == obj.end()) return def;
    if (!it->is_number_integer() && !it->is_number_unsigned()) bad(where + ": '" + key + "' is not an integer");
    long long v = it->get<long long>();
    if (v < 0) bad(where + ": '" + key + "' is negative");
    return v;
}

long long need_int(const json& obj, const char* key, const std::string& where) {
    if (!obj.is_object() || obj.find(key) == obj.end()) bad(where + ": missing '" + key + "'");
    return get_int(obj, key, 0, where);
}

const json& array_at(const json& doc, const char* name, long long index, const std::string& where) {
    auto it = doc.find(name);
    if (it == doc.end() || !it->is_array() || index < 0 || static_cast<std::size_t>(index) >= it->size()) {
        std::ostringstream os;
        os << where << ": " << name << " " << index << " does not exist (the asset has "
           << (it == doc.end() || !it->is_array() ? 0 : it->size()) << ")";
        bad(os.str());
    }
    const json& e = (*it)[static_cast<std::size_t>(index)];
    if (!e.is_object()) bad(where + ": " + name + " " + std::to_string(index) + " is not an object");
    return e;
}

// A buffer glTF-Transform and gltfpack leave without bytes: every view on it
// is EXT_meshopt_compression data decoded from another buffer.
bool is_meshopt_fallback(const json& buffer) {
    auto e = buffer.find("extensions");
    if (e == buffer.end() || !e->is_object()) return false;
    auto m = e->find("EXT_meshopt_compression");
    return m != e->end() && m->is_object() && m->value("fallback", false) == true;
}

int component_size(int ct) {
    switch (ct) {
        case kByte: case kUnsignedByte: return 1;
        case kShort: case kUnsignedShort: return 2;
        case kUnsignedInt: case kFloat: return 4;
        default: return 0;
    }
}

int type_components(const std::string& t) {
    if (t == "SCALAR") return 1;
    if (t == "VEC2") return 2;
    if (t == "VEC3") return 3;
    if (t == "VEC4") return 4;
    if (t == "MAT2") return 4;
    if (t == "MAT3") return 9;
    if (t == "MAT4") return 16;
    return 0;
}

double read_component(const unsigned char* p, int ct, bool normalized) {
    switch (ct) {
        case kFloat: { float f; std::memcpy(&f, p, 4); return f; }
        case kByte: { std::int8_t v; std::memcpy(&v, p, 1); return normalized ? std::max(v / 127.0, -1.0) : v; }
        case kUnsignedByte: { std::uint8_t v = *p; return normalized ? v / 255.0 : v; }
        case kShort: { std::int16_t v; std::memcpy(&v, p, 2); return normalized ? std::max(v / 32767.0, -1.0) : v; }
        case kUnsignedShort: { std::uint16_t v; std::memcpy(&v, p, 2); return normalized ? v / 65535.0 : v; }
        case kUnsignedInt: { std::uint32_t v; std::memcpy(&v, p, 4); return normalized ? v / 4294967295.0 : v; }
        default: return 0;
    }
}

// Bytes of v stored as component type ct (rounded and clamped for integers).
void encode_component(unsigned char* p, int ct, bool normalized, double v) {
    auto q = [&](double lo, double hi, double scale) {
        double x = normalized ? v * scale : v;
        x = std::round(x);
        return std::min(hi, std::max(lo, x));
    };
    switch (ct) {
        case kFloat: { float f = static_cast<float>(v); std::memcpy(p, &f, 4); break; }
        case kByte: { std::int8_t x = static_cast<std::int8_t>(q(-128, 127, 127)); std::memcpy(p, &x, 1); break; }
        case kUnsignedByte: { std::uint8_t x = static_cast<std::uint8_t>(q(0, 255, 255)); *p = x; break; }
        case kShort: { std::int16_t x = static_cast<std::int16_t>(q(-32768, 32767, 32767)); std::memcpy(p, &x, 2); break; }
        case kUnsignedShort: { std::uint16_t x = static_cast<std::uint16_t>(q(0, 65535, 65535)); std::memcpy(p, &x, 2); break; }
        case kUnsignedInt: { std::uint32_t x = static_cast<std::uint32_t>(q(0, 4294967295.0, 4294967295.0)); std::memcpy(p, &x, 4); break; }
        default: break;
    }
}

using V3 = std::array<double, 3>;
V3 sub(const V3& a, const V3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
V3 cross(const V3& a, const V3& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm(const V3& a) { return std::sqrt(dot(a, a)); }

// The rotation taking unit a to unit b, applied to v (Rodrigues).
V3 rotate(const V3& a, const V3& b, const V3& v) {
    V3 k = cross(a, b);
    double s = norm(k), c = dot(a, b);
    if (s < 1e-15) return v;  // parallel (or antiparallel: leave alone)
    k = {k[0] / s, k[1] / s, k[2] / s};
    V3 kxv = cross(k, v);
    double kv = dot(k, v);
    V3 r;
    for (int i = 0; i < 3; ++i) r[i] = v[i] * c + kxv[i] * s + k[i] * kv * (1 - c);
    return r;
}

}  // namespace

// ---------------------------------------------------------------- public helpers
bool handles(const std::string& path) {
    std::string p = lower(path);
    return ends_with(p, ".glb") || ends_with(p, ".gltf");
}

Format format_for(const std::string& path) {
    return ends_with(lower(path), ".gltf") ? Format::gltf : Format::glb;
}

bool is_asset_record(const std::string& text) {
    // too deep to parse here: the record reader refuses it and says why
    if (guard::json_too_deep(text, current_limits().max_json_depth) != std::string::npos) return false;
    json j = json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return false;
    auto it = j.find("kind");
    return it != j.end() && it->is_string() && it->get<std::string>() == "meshmark-asset-record";
}

// ---------------------------------------------------------------- the asset
namespace {

struct Layout {  // where an accessor's elements live
    int buffer = -1;
    std::size_t offset = 0, stride = 0;
    int ct = 0, comps = 0;
    bool normalized = false, has_view = false, sparse = false;
    std::size_t count = 0;
};

struct DracoAttQuant {
    int bits = -1;          // -1: not quantized
    bool octahedron = false;
    std::vector<float> origin;
    float range = 0;
};

struct DracoBlob {
    int buffer_view = -1;
    std::string where;
    std::shared_ptr<const draco::Mesh> mesh;
    int method = 1;                      // MESH_SEQUENTIAL_ENCODING 0 / EDGEBREAKER 1
    std::vector<DracoAttQuant> quant;    // per attribute id
    int pos_att = -1;                    // attribute id of POSITION
    bool keep_order = false;             // other accessors depend on the point order
};

struct Source {
    bool draco = false;
    int accessor = -1;       // plain: POSITION accessor
    int blob = -1;           // draco: index into blobs
    std::size_t count = 0;
    std::vector<double> pos; // 3 * count, as stored (dequantized)
    int owner_mesh = -1;     // first mesh using this source
};

struct Prim {
    int mesh = 0, index = 0, mode = 4;
    bool used = false;
    int source = -1;
    int normal = -1, tangent = -1;          // plain accessors (-1: none)
    int d_normal = -1, d_tangent = -1;      // draco attribute ids (-1: none)
    std::vector<std::uint32_t> tris;        // source-local vertex indices
};

struct MeshoptSlot {
    meshopt::View view;
    int decoded_buffer = -1;      // index in Impl::buffers of view.decoded
};

struct MeshData {
    std::vector<int> sources;                      // distinct sources, order of first use
    std::vector<std::vector<std::uint32_t>> weld;  // per source: source vertex -> welded vertex
    std::vector<int> prims;                        // indices into Impl::prims (used ones)
};

// What build() keeps across meshes: the source each POSITION accessor (or,
// as -1 - blob, each Draco blob) became, and the blob each Draco bufferView became.
struct SourceIndex {
    std::map<long long, int> source_of_accessor, blob_of_view;
};

// One mesh as build() reads it, and why it cannot be marked.
struct MeshBuild {
    MeshPart part;
    MeshData md;
    std::vector<std::string> unusable;
};

// What a write builds up: the document and buffers being written, new
// buffer views, and per source the new stored positions and which of its
// vertices moved.
struct Work {
    json doc;
    std::vector<std::string> buffers;
    std::map<int, std::string> view_replace;   // bufferView -> new bytes
    std::vector<std::pair<int, std::string>> new_views;  // (json index, bytes), appended to buffer 0
    std::map<int, int> new_view_target;                  // json index -> bufferView target
    std::vector<std::vector<double>> newpos;  // per source: new stored positions (empty: unchanged)
    std::vector<std::vector<char>> moved;     // per source: which stored vertices moved
    std::vector<int> decompress_views;        // Draco views written as plain accessors
    WriteStats stats;
};

// The mesh's surface vertices: every stored vertex of its sources welded by
// exact position (weld.hpp), a stored -0 taken as 0.
void weld_sources(const std::vector<Source>& sources, MeshData& md, MeshPart& part) {
    std::vector<double> stored;
    for (int si : md.sources) {
        const Source& s = sources[static_cast<std::size_t>(si)];
        part.stored_vertices += s.count;
        stored.insert(stored.end(), s.pos.begin(), s.pos.end());
    }
    detail::unsign_zeros(stored);
    const detail::Weld weld = detail::weld_exact(stored.data(), stored.size() / 3);
    std::vector<double>& welded = part.surface.positions;
    for (std::uint32_t r : weld.first_of) welded.insert(welded.end(), &stored[3 * r], &stored[3 * r] + 3);
    md.weld.resize(md.sources.size());
    std::size_t at = 0;
    for (std::size_t si = 0; si < md.sources.size(); ++si) {
        const std::size_t count = sources[static_cast<std::size_t>(md.sources[si])].count;
        md.weld[si].assign(weld.welded_of.begin() + static_cast<std::ptrdiff_t>(at),
                           weld.welded_of.begin() + static_cast<std::ptrdiff_t>(at + count));
        at += count;
    }
}

}  // namespace

struct Asset::Impl {
    json doc;
    std::vector<std::string> buffers;
    // 0: GLB BIN chunk, 1: data URI, 2: external file, 3: EXT_meshopt_compression
    // fallback (no bytes), 4: a decoded meshopt view (ours, never written)
    std::vector<int> buffer_kind;
    std::map<long long, MeshoptSlot> meshopt_views;  // compressed bufferView -> its decoding
    std::size_t file_buffers = 0;  // buffers of the document (the rest are decoded views)
    bool surface_only = false;     // made by of_surface: no document to write into
    std::vector<Layout> layouts;   // per accessor, resolved lazily (-2 = unresolved)
    std::vector<DracoBlob> blobs;
    std::vector<Source> sources;
    std::vector<Prim> prims;
    std::vector<MeshData> mesh_data;
    std::vector<MeshPart> parts;
    bool draco = false;
    std::vector<std::string> source_files;  // the asset file and the external buffers read
    std::string allow_dir;                  // ReadOptions::allow_dir

    void load(const std::string& bytes, const std::string* base_dir);
    void decode_meshopt_view(long long index, const json& view, const std::string& where);
    void recompress_meshopt(json& out_doc, std::vector<std::string>& out_buffers) const;
    void relayout_meshopt_buffer(std::size_t b, const std::map<long long, std::string>& fresh, json& out_doc,
                                 std::string& buf) const;
    bool is_fallback(std::size_t b) const { return b < buffer_kind.size() && buffer_kind[b] == 3; }
    bool holds_meshopt_data(std::size_t b) const;
    Layout layout(long long accessor, const std::string& where) const;
    std::vector<double> read_accessor(long long accessor, const std::string& where) const;
    std::vector<std::uint32_t> read_indices(long long accessor, const std::string& where) const;
    void build();

    // load's and build's stages
    std::string read_buffer(std::size_t i, const json& b, bool glb, const std::string& bin,
                            const std::string* base_dir, int& kind);
    void read_buffers(bool glb, const std::string& bin, const std::string* base_dir, const Limits& limits);
    void check_views();
    int draco_blob(long long bv, const std::string& pw, SourceIndex& index);
    std::size_t read_draco_primitive(const json& p, const json& dext, long long pos_acc, const std::string& pw,
                                     SourceIndex& index, Prim& prim, std::vector<std::uint32_t>& idx, MeshBuild& mb);
    std::size_t read_plain_primitive(const json& p, long long pos_acc, const std::string& pw, SourceIndex& index,
                                     Prim& prim, std::vector<std::uint32_t>& idx, MeshBuild& mb);
    void read_primitive(const json& p, std::size_t mi, std::size_t pi, const std::string& mw, SourceIndex& index,
                        MeshBuild& mb);
    void assemble_surface(MeshBuild& mb) const;
    void build_mesh(std::size_t mi, SourceIndex& index);
    void place_meshes();
    std::string encode(const std::vector<std::vector<double>>& positions, Format format,
                       const WriteOptions& options, WriteStats* stats,
                       const std::string* external_stem,
                       std::vector<std::pair<std::string, std::string>>* side_files) const;

    // encode's stages
    void check_write(const std::vector<std::vector<double>>& positions, const WriteOptions& opt) const;
    void map_to_stored(const std::vector<std::vector<double>>& positions, Work& w) const;
    void write_plain_positions(Work& w) const;
    std::vector<const std::vector<std::uint32_t>*> source_triangles(int s) const;
    std::size_t rotate_plain_accessor(Work& w, int acc, std::size_t s, const std::vector<V3>& n_old,
                                      const std::vector<V3>& n_new) const;
    void rotate_plain_normals(Work& w) const;
    int source_of_blob(std::size_t b) const;
    void move_draco_positions(const DracoBlob& blob, int s, draco::Mesh& mesh, const WriteOptions& opt, Work& w) const;
    void rotate_draco_normals(int s, draco::Mesh& mesh, Work& w) const;
    void write_plain_attribute(const draco::Mesh& mesh, int att_id, long long acc, bool is_position, Work& w) const;
    void write_plain_indices(const draco::Mesh& mesh, long long acc, Work& w) const;
    void decompress_draco(const DracoBlob& blob, int s, const draco::Mesh& mesh, Work& w) const;
    void reencode_draco(const DracoBlob& blob, int s, const draco::Mesh& mesh, const WriteOptions& opt, Work& w) const;
    void write_draco(const WriteOptions& opt, Work& w) const;
    std::string lay_out_buffer(std::size_t b, const std::set<int>& drop_views, Work& w) const;
    void lay_out_buffers(Work& w) const;
    std::string serialise_glb(Work& w) const;
    std::string serialise_gltf(Work& w, const std::string* external_stem,
                               std::vector<std::pair<std::string, std::string>>* side_files) const;
};

Asset::Asset() : impl_(new Impl) {}
Asset::~Asset() = default;
Asset::Asset(Asset&&) noexcept = default;
Asset& Asset::operator=(Asset&&) noexcept = default;

const std::vector<MeshPart>& Asset::meshes() const { return impl_->parts; }
bool Asset::had_draco() const { return impl_->draco; }
const std::vector<std::string>& Asset::source_files() const { return impl_->source_files; }

Asset Asset::read_file(const std::string& path, const ReadOptions& options) {
    std::string bytes = io::read_file(path);
    Asset a;
    a.impl_->allow_dir = options.allow_dir;
    a.impl_->source_files.push_back(path);
    std::string dir = dirname_of(path);
    try {
        a.impl_->load(bytes, &dir);
    } catch (const Error& e) {
        if (e.code() == Status::invalid_mesh) throw Error(e.code(), path + ": " + e.what());
        throw;
    }
    return a;
}

Asset Asset::of_surface(const Mesh& surface) {
    Asset a;
    MeshPart part;
    part.surface = surface;
    part.stored_vertices = part.primitive_vertices = surface.vertex_count();
    a.impl_->parts.push_back(std::move(part));
    a.impl_->mesh_data.emplace_back();
    a.impl_->surface_only = true;
    return a;
}

Asset Asset::read_memory(const void* data, std::size_t size) {
    if (!data && size) throw Error(Status::invalid_argument, "glTF bytes are null");
    Asset a;
    a.impl_->load(std::string(static_cast<const char*>(data), size), nullptr);
    return a;
}

namespace {
// A .glb's JSON chunk and BIN chunk (absent: empty), each checked against the
// container's length.
void split_glb(const std::string& bytes, std::string& json_text, std::string& bin) {
    if (bytes.size() < 12) bad("truncated .glb: " + std::to_string(bytes.size()) + " bytes, the header needs 12");
    std::uint32_t version, length;
    std::memcpy(&version, bytes.data() + 4, 4);
    std::memcpy(&length, bytes.data() + 8, 4);
    if (version != kGlbVersion) bad(".glb container version " + std::to_string(version) + " (only 2 is supported)");
    if (length > bytes.size())
        bad("truncated .glb: header says " + std::to_string(length) + " bytes, the data has " +
            std::to_string(bytes.size()));
    std::size_t pos = 12;
    int chunk = 0;
    while (pos < length) {
        if (pos + 8 > length) bad("truncated .glb: chunk " + std::to_string(chunk) + " header cut off");
        std::uint32_t clen, ctype;
        std::memcpy(&clen, bytes.data() + pos, 4);
        std::memcpy(&ctype, bytes.data() + pos + 4, 4);
        if (static_cast<std::uint64_t>(pos) + 8 + clen > length)
            bad("truncated .glb: chunk " + std::to_string(chunk) + " declares " + std::to_string(clen) +
                " bytes, only " + std::to_string(length - pos - 8) + " remain");
        if (chunk == 0) {
            if (ctype != kChunkJson) bad(".glb: the first chunk is not JSON");
            json_text = bytes.substr(pos + 8, clen);
        } else if (chunk == 1 && ctype == kChunkBin) {
            bin = bytes.substr(pos + 8, clen);
        }
        pos += 8 + clen;
        ++chunk;
    }
    if (chunk == 0) bad(".glb has no JSON chunk");
}

// The glTF JSON parsed (within the depth and size limits), a 2.x asset
// requiring no extension meshmark cannot read.
json parse_gltf_json(const std::string& json_text, const Limits& limits) {
    guard::json_text(json_text, limits.max_file_bytes, "max_file_bytes", limits.max_json_depth, "glTF JSON",
                     Status::invalid_mesh);
    json doc = json::parse(json_text, nullptr, false);
    if (doc.is_discarded()) {
        // parse again with exceptions to get the position of the error
        try {
            json tmp = json::parse(json_text);
            (void)tmp;
        } catch (const std::exception& e) {
            bad(std::string("glTF JSON does not parse: ") + e.what());
        }
        bad("glTF JSON does not parse");
    }
    if (!doc.is_object()) bad("glTF JSON is not an object");
    auto a = doc.find("asset");
    if (a == doc.end() || !a->is_object() || !a->contains("version")) bad("glTF JSON has no asset.version");
    std::string v = (*a)["version"].is_string() ? (*a)["version"].get<std::string>() : "";
    if (v.empty() || v[0] != '2') bad("glTF asset.version '" + guard::printable(v) + "' is not 2.x");
    auto it = doc.find("extensionsRequired");
    if (it != doc.end() && it->is_array()) {
        for (const auto& e : *it) {
            if (!e.is_string()) continue;
            std::string n = e.get<std::string>();
            if (n != "KHR_draco_mesh_compression" && n != "KHR_mesh_quantization" &&
                n != "EXT_meshopt_compression" && n != "EXT_mesh_gpu_instancing" &&
                n != "KHR_texture_transform" && n != "KHR_materials_unlit" && n.rfind("KHR_materials_", 0) != 0 &&
                n != "KHR_texture_basisu" && n != "EXT_texture_webp")
                bad("the asset requires extension " + guard::printable(n) + ", which meshmark cannot read");
        }
    }
    return doc;
}
}  // namespace

// Buffer i's bytes: the GLB BIN chunk, a data: URI, or a file beside the
// asset (inside its folder or allow_dir); sets its kind (see buffer_kind).
std::string Asset::Impl::read_buffer(std::size_t i, const json& b, bool glb, const std::string& bin,
                                     const std::string* base_dir, int& kind) {
    const std::string where = "buffer " + std::to_string(i);
    long long len = need_int(b, "byteLength", where);
    std::string data;
    auto uri = b.find("uri");
    if (uri == b.end()) {
        if (!glb || i != 0) bad(where + " has no uri (only the first buffer of a .glb may use the BIN chunk)");
        data = bin;
        kind = 0;
        if (data.size() < static_cast<std::size_t>(len))
            bad(where + " (GLB BIN chunk): byteLength " + std::to_string(len) + " but the chunk has " +
                std::to_string(bin.size()) + " bytes");
    } else {
        if (!uri->is_string()) bad(where + ": uri is not a string");
        std::string u = uri->get<std::string>();
        if (u.rfind("data:", 0) == 0) {
            std::size_t comma = u.find(',');
            if (comma == std::string::npos || u.substr(0, comma).find(";base64") == std::string::npos)
                bad(where + ": data URI is not base64");
            if (!base64_decode(u, comma + 1, data)) bad(where + ": data URI has invalid base64");
            kind = 1;
        } else {
            if (!base_dir) bad(where + ": external uri '" + u + "' cannot be resolved when reading from memory");
            if (u.find("://") != std::string::npos) bad(where + ": uri '" + u + "' is not a relative file");
            std::string path;
            try {
                path = resolve_resource(*base_dir, percent_decode(u), allow_dir);
                data = io::read_file(path);
            } catch (const Error& e) {
                bad(where + ": cannot read uri '" + u + "': " + e.what());
            }
            source_files.push_back(path);
            kind = 2;
        }
        if (data.size() < static_cast<std::size_t>(len))
            bad(where + " ('" + (kind == 1 ? std::string("data URI") : u) + "'): byteLength " +
                std::to_string(len) + " but it has " + std::to_string(data.size()) + " bytes");
    }
    data.resize(static_cast<std::size_t>(len));
    return data;
}

void Asset::Impl::read_buffers(bool glb, const std::string& bin, const std::string* base_dir, const Limits& limits) {
    if (doc.contains("buffers")) {
        if (!doc["buffers"].is_array()) bad("'buffers' is not an array");
        const json& bs = doc["buffers"];
        for (std::size_t i = 0; i < bs.size(); ++i) {
            std::string where = "buffer " + std::to_string(i);
            const json& b = bs[i];
            if (!b.is_object()) bad(where + " is not an object");
            long long len = need_int(b, "byteLength", where);
            guard::at_most(static_cast<std::uint64_t>(len), limits.max_file_bytes, "max_file_bytes", where + ": byteLength");
            if (b.find("uri") == b.end() && is_meshopt_fallback(b)) {
                // bytes only the compressed views describe: decoded below
                buffers.emplace_back();
                buffer_kind.push_back(3);
                continue;
            }
            int kind = 0;
            std::string data = read_buffer(i, b, glb, bin, base_dir, kind);
            buffers.push_back(std::move(data));
            buffer_kind.push_back(kind);
        }
    }
    file_buffers = buffers.size();
}

// Every buffer view within its buffer; compressed meshopt views decoded.
void Asset::Impl::check_views() {
    if (!doc.contains("bufferViews")) return;
    const json& vs = doc["bufferViews"];
    if (!vs.is_array()) bad("'bufferViews' is not an array");
    for (std::size_t i = 0; i < vs.size(); ++i) {
        std::string where = "bufferView " + std::to_string(i);
        const json& v = vs[i];
        if (!v.is_object()) bad(where + " is not an object");
        long long b = need_int(v, "buffer", where);
        long long off = get_int(v, "byteOffset", 0, where);
        long long len = need_int(v, "byteLength", where);
        if (b >= static_cast<long long>(file_buffers))
            bad(where + ": buffer " + std::to_string(b) + " does not exist (the asset has " +
                std::to_string(file_buffers) + ")");
        if (v.contains("extensions") && v["extensions"].is_object() &&
            v["extensions"].contains("EXT_meshopt_compression")) {
            decode_meshopt_view(static_cast<long long>(i), v, where);
            continue;
        }
        if (buffer_kind[static_cast<std::size_t>(b)] == 3)
            bad(where + ": buffer " + std::to_string(b) + " is an EXT_meshopt_compression fallback (no data) "
                "but the view is not compressed");
        std::uint64_t end = 0;
        if (!guard::add(static_cast<std::uint64_t>(off), static_cast<std::uint64_t>(len), end) ||
            end > buffers[static_cast<std::size_t>(b)].size())
            bad(where + ": bytes " + std::to_string(off) + " + " + std::to_string(len) +
                " are out of range of buffer " + std::to_string(b) + " (" +
                std::to_string(buffers[static_cast<std::size_t>(b)].size()) + " bytes)");
    }
}

void Asset::Impl::load(const std::string& bytes, const std::string* base_dir) {
    std::string json_text;
    std::string bin;
    const bool glb = bytes.size() >= 4 && bytes.compare(0, 4, kGlbMagic) == 0;
    if (glb) split_glb(bytes, json_text, bin);
    else json_text = bytes;
    const Limits limits = current_limits();
    doc = parse_gltf_json(json_text, limits);
    read_buffers(glb, bin, base_dir, limits);
    check_views();
    build();
}

// Decodes a compressed view into a buffer of our own, which layout() reads
// in place of the view's (fallback) bytes.
void Asset::Impl::decode_meshopt_view(long long index, const json& view, const std::string& where) {
    const json& ext = view["extensions"]["EXT_meshopt_compression"];
    std::string ew = where + " EXT_meshopt_compression";
    if (!ext.is_object()) bad(ew + " is not an object");
    long long b = need_int(ext, "buffer", ew);
    long long off = get_int(ext, "byteOffset", 0, ew);
    long long len = need_int(ext, "byteLength", ew);
    if (b >= static_cast<long long>(file_buffers) || buffer_kind[static_cast<std::size_t>(b)] == 3)
        bad(ew + ": buffer " + std::to_string(b) + " does not exist or has no data");
    const std::string& src = buffers[static_cast<std::size_t>(b)];
    std::uint64_t end = 0;
    if (off < 0 || len < 0 || !guard::add(static_cast<std::uint64_t>(off), static_cast<std::uint64_t>(len), end) ||
        end > src.size())
        bad(ew + ": bytes " + std::to_string(off) + " + " + std::to_string(len) + " are out of range of buffer " +
            std::to_string(b) + " (" + std::to_string(src.size()) + " bytes)");
    MeshoptSlot slot;
    slot.view = meshopt::decode(ext, src.substr(static_cast<std::size_t>(off), static_cast<std::size_t>(len)),
                                static_cast<std::size_t>(need_int(view, "byteLength", where)), where);
    slot.decoded_buffer = static_cast<int>(buffers.size());
    buffers.push_back(slot.view.decoded);
    buffer_kind.push_back(4);
    meshopt_views[index] = std::move(slot);
}

Layout Asset::Impl::layout(long long acc, const std::string& where) const {
    const json& a = array_at(doc, "accessors", acc, where);
    std::string aw = where + ": accessor " + std::to_string(acc);
    Layout L;
    L.ct = static_cast<int>(need_int(a, "componentType", aw));
    if (!component_size(L.ct)) bad(aw + ": componentType " + std::to_string(L.ct) + " is not a glTF type");
    if (!a.contains("type") || !a["type"].is_string()) bad(aw + ": missing 'type'");
    L.comps = type_components(a["type"].get<std::string>());
    if (!L.comps) bad(aw + ": type '" + guard::printable(a["type"].get<std::string>()) + "' is not a glTF type");
    L.normalized = a.contains("normalized") && a["normalized"].is_boolean() && a["normalized"].get<bool>();
    const long long count = need_int(a, "count", aw);
    {
        // the largest accessor a mesh within the limits needs: its triangles' indices
        const Limits limits = current_limits();
        std::uint64_t values = 0;
        if (!guard::mul(static_cast<std::uint64_t>(count), static_cast<std::uint64_t>(L.comps), values)) values = ~0ull;
        guard::at_most(values, 3 * limits.max_faces, "3 x max_faces", aw + ": count x components");
    }
    L.count = static_cast<std::size_t>(count);
    L.sparse = a.contains("sparse");
    std::size_t esize = static_cast<std::size_t>(component_size(L.ct) * L.comps);
    if (a.contains("bufferView")) {
        long long bv = get_int(a, "bufferView", 0, aw);
        const json& v = array_at(doc, "bufferViews", bv, aw);
        std::string vw = aw + " bufferView " + std::to_string(bv);
        L.has_view = true;
        L.buffer = static_cast<int>(need_int(v, "buffer", vw));
        std::size_t voff = static_cast<std::size_t>(get_int(v, "byteOffset", 0, vw));
        std::size_t vlen = static_cast<std::size_t>(need_int(v, "byteLength", vw));
        auto mo = meshopt_views.find(bv);
        if (mo != meshopt_views.end()) {  // read the decoded bytes
            L.buffer = mo->second.decoded_buffer;
            voff = 0;
        }
        std::size_t aoff = static_cast<std::size_t>(get_int(a, "byteOffset", 0, aw));
        L.stride = static_cast<std::size_t>(get_int(v, "byteStride", 0, vw));
        if (L.stride == 0) L.stride = esize;
        if (L.stride < esize) bad(vw + ": byteStride " + std::to_string(L.stride) + " is smaller than the element (" +
                                  std::to_string(esize) + " bytes)");
        std::uint64_t span = 0, need = 0;
        const bool fits = L.count == 0 || (guard::mul(L.stride, L.count - 1, span) && guard::add(span, aoff, need) &&
                                           guard::add(need, esize, need));
        if (!fits) bad(aw + ": byteOffset " + std::to_string(aoff) + " + byteStride " + std::to_string(L.stride) +
                       " x (count " + std::to_string(L.count) + " - 1) overflows");
        if (L.count == 0) need = 0;
        if (need > vlen) {
            std::ostringstream os;
            os << aw << " out of range of bufferView " << bv << " (" << L.count << " elements need " << need
               << " bytes from its start, the view has " << vlen << ")";
            bad(os.str());
        }
        L.offset = voff + aoff;
    }
    return L;
}

std::vector<double> Asset::Impl::read_accessor(long long acc, const std::string& where) const {
    Layout L = layout(acc, where);
    std::vector<double> out(L.count * static_cast<std::size_t>(L.comps), 0.0);
    int cs = component_size(L.ct);
    if (L.has_view) {
        const auto* base = reinterpret_cast<const unsigned char*>(buffers[static_cast<std::size_t>(L.buffer)].data());
        for (std::size_t i = 0; i < L.count; ++i)
            for (int c = 0; c < L.comps; ++c)
                out[i * L.comps + c] = read_component(base + L.offset + i * L.stride + c * cs, L.ct, L.normalized);
    }
    if (L.sparse) {
        std::string aw = where + ": accessor " + std::to_string(acc) + " sparse";
        const json& sp = doc["accessors"][static_cast<std::size_t>(acc)]["sparse"];
        std::size_t n = static_cast<std::size_t>(need_int(sp, "count", aw));
        if (n > L.count) bad(aw + ": count " + std::to_string(n) + " is more than the accessor's " + std::to_string(L.count));
        if (!sp.contains("indices") || !sp.contains("values")) bad(aw + ": missing indices or values");
        const json& si = sp["indices"];
        const json& sv = sp["values"];
        auto view_bytes = [&](const json& part, const char* what, std::size_t elem, std::size_t& off) -> const unsigned char* {
            long long bv = need_int(part, "bufferView", aw + " " + what);
            const json& v = array_at(doc, "bufferViews", bv, aw);
            std::size_t voff = static_cast<std::size_t>(get_int(v, "byteOffset", 0, aw));
            std::size_t vlen = static_cast<std::size_t>(need_int(v, "byteLength", aw));
            std::size_t poff = static_cast<std::size_t>(get_int(part, "byteOffset", 0, aw));
            std::uint64_t bytes = 0, end = 0;
            if (!guard::mul(elem, n, bytes) || !guard::add(bytes, poff, end) || end > vlen)
                bad(aw + " " + what + " out of range of bufferView " + std::to_string(bv));
            auto mo = meshopt_views.find(bv);
            if (mo != meshopt_views.end()) {
                off = poff;
                return reinterpret_cast<const unsigned char*>(buffers[static_cast<std::size_t>(mo->second.decoded_buffer)].data());
            }
            off = voff + poff;
            return reinterpret_cast<const unsigned char*>(
                buffers[static_cast<std::size_t>(need_int(v, "buffer", aw))].data());
        };
        int ict = static_cast<int>(need_int(si, "componentType", aw));
        if (ict != kUnsignedByte && ict != kUnsignedShort && ict != kUnsignedInt) bad(aw + ": bad index componentType");
        std::size_t ioff = 0, voff = 0;
        const unsigned char* ib = view_bytes(si, "indices", static_cast<std::size_t>(component_size(ict)), ioff);
        const unsigned char* vb = view_bytes(sv, "values", static_cast<std::size_t>(cs * L.comps), voff);
        for (std::size_t k = 0; k < n; ++k) {
            std::size_t idx = static_cast<std::size_t>(read_component(ib + ioff + k * component_size(ict), ict, false));
            if (idx >= L.count) bad(aw + ": index " + std::to_string(idx) + " out of range");
            for (int c = 0; c < L.comps; ++c)
                out[idx * L.comps + c] = read_component(vb + voff + (k * L.comps + c) * cs, L.ct, L.normalized);
        }
    }
    return out;
}

std::vector<std::uint32_t> Asset::Impl::read_indices(long long acc, const std::string& where) const {
    Layout L = layout(acc, where);
    std::string aw = where + ": indices accessor " + std::to_string(acc);
    if (L.comps != 1) bad(aw + " is not SCALAR");
    if (L.ct != kUnsignedByte && L.ct != kUnsignedShort && L.ct != kUnsignedInt) bad(aw + " componentType " + std::to_string(L.ct) + " is not an unsigned integer");
    if (L.normalized) bad(aw + " is normalized");
    std::vector<double> v = read_accessor(acc, where);
    std::vector<std::uint32_t> out(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) out[i] = static_cast<std::uint32_t>(v[i]);
    return out;
}

namespace {

// Triangles of a primitive from its index list (or 0..n-1).
std::vector<std::uint32_t> triangulate(int mode, const std::vector<std::uint32_t>& idx) {
    std::vector<std::uint32_t> t;
    std::size_t n = idx.size();
    if (mode == 4) {
        t.assign(idx.begin(), idx.begin() + static_cast<std::ptrdiff_t>(n - n % 3));
    } else if (mode == 5) {
        for (std::size_t i = 0; i + 2 < n; ++i) {
            if (i % 2 == 0) t.insert(t.end(), {idx[i], idx[i + 1], idx[i + 2]});
            else t.insert(t.end(), {idx[i + 1], idx[i], idx[i + 2]});
        }
    } else if (mode == 6) {
        for (std::size_t i = 1; i + 1 < n; ++i) t.insert(t.end(), {idx[i], idx[i + 1], idx[0]});
    }
    return t;
}

// Draco's decoder allocates from the counts in its own header (a 300-byte blob
// asked for 4 GB): they are read here first, as the bitstream lays them out
// (header; then for edgebreaker a traversal byte, in versions before 2.2 a
// 32-bit count; vertex and face counts as 32-bit words before version 2.0,
// varints since), and checked against the limits before the decoder runs.
class DracoCounts {
public:
    DracoCounts(const std::string& b, const std::string& where) : b_(b), where_(where) {}
    void check(const Limits& limits) {
        const int major = byte(5), minor = byte(6), method = byte(8);
        const bool v20 = major >= 2, v22 = major > 2 || (major == 2 && minor >= 2);
        if (byte(10) & 0x80) bad(where_ + ": Draco data with metadata is not read");
        at_ = 11;
        std::uint64_t vertices = 0, faces = 0;
        if (method == 1) {  // edgebreaker
            (void)byte(at_++);
            if (!v22) word32();
            vertices = v20 ? varint() : word32();
            faces = v20 ? varint() : word32();
        } else {  // sequential
            faces = v22 ? varint() : word32();
            vertices = v22 ? varint() : word32();
        }
        guard::at_most(vertices, limits.max_vertices, "max_vertices", where_ + ": the Draco header's vertex count");
        guard::at_most(faces, limits.max_faces, "max_faces", where_ + ": the Draco header's face count");
    }

private:
    int byte(std::size_t k) const {
        if (k >= b_.size()) bad(where_ + ": Draco data is truncated in its header");
        return static_cast<unsigned char>(b_[k]);
    }
    std::uint64_t word32() {
        std::uint64_t v = 0;
        for (int k = 0; k < 4; ++k) v |= static_cast<std::uint64_t>(byte(at_++)) << (8 * k);
        return v;
    }
    std::uint64_t varint() {
        std::uint64_t v = 0;
        for (int shift = 0; shift < 64; shift += 7) {
            const int c = byte(at_++);
            v |= static_cast<std::uint64_t>(c & 0x7f) << shift;
            if (!(c & 0x80)) return v;
        }
        bad(where_ + ": Draco header has a count longer than 64 bits");
    }
    const std::string& b_;
    const std::string& where_;
    std::size_t at_ = 0;
};

void decode_draco(DracoBlob& blob, const std::string& bytes) {
    draco::DecoderBuffer db;
    db.Init(bytes.data(), bytes.size());
    if (bytes.size() < 11 || bytes.compare(0, 5, "DRACO") != 0) bad(blob.where + ": Draco data has no DRACO header");
    blob.method = static_cast<unsigned char>(bytes[8]);
    auto type = draco::Decoder::GetEncodedGeometryType(&db);
    if (!type.ok()) bad(blob.where + ": Draco header: " + type.status().error_msg_string());
    if (type.value() != draco::TRIANGULAR_MESH) bad(blob.where + ": Draco data is a point cloud, not a mesh");
    DracoCounts(bytes, blob.where).check(current_limits());
    {
        draco::DecoderBuffer b2;
        b2.Init(bytes.data(), bytes.size());
        draco::Decoder d;
        auto r = d.DecodeMeshFromBuffer(&b2);
        if (!r.ok()) bad(blob.where + ": Draco decode failed: " + r.status().error_msg_string());
        blob.mesh = std::shared_ptr<const draco::Mesh>(std::move(r).value().release());
    }
    // a second decode that keeps the quantized values gives the quantization parameters
    draco::DecoderBuffer b3;
    b3.Init(bytes.data(), bytes.size());
    draco::Decoder d;
    for (auto t : {draco::GeometryAttribute::POSITION, draco::GeometryAttribute::NORMAL,
                   draco::GeometryAttribute::COLOR, draco::GeometryAttribute::TEX_COORD,
                   draco::GeometryAttribute::GENERIC})
        d.SetSkipAttributeTransform(t);
    auto r = d.DecodeMeshFromBuffer(&b3);
    blob.quant.assign(static_cast<std::size_t>(blob.mesh->num_attributes()), DracoAttQuant());
    if (r.ok()) {
        const draco::Mesh& q = *r.value();
        for (int i = 0; i < q.num_attributes() && i < blob.mesh->num_attributes(); ++i) {
            const draco::PointAttribute* att = q.attribute(i);
            const draco::AttributeTransformData* td = att->GetAttributeTransformData();
            if (!td) continue;
            DracoAttQuant& Q = blob.quant[static_cast<std::size_t>(i)];
            if (td->transform_type() == draco::ATTRIBUTE_QUANTIZATION_TRANSFORM) {
                draco::AttributeQuantizationTransform t;
                if (t.InitFromAttribute(*att)) {
                    Q.bits = t.quantization_bits();
                    Q.origin = t.min_values();
                    Q.range = t.range();
                }
            } else if (td->transform_type() == draco::ATTRIBUTE_OCTAHEDRON_TRANSFORM) {
                draco::AttributeOctahedronTransform t;
                if (t.InitFromAttribute(*att)) {
                    Q.bits = t.quantization_bits();
                    Q.octahedron = true;
                }
            }
        }
    }
    blob.pos_att = blob.mesh->GetNamedAttributeId(draco::GeometryAttribute::POSITION);
}

}  // namespace

// The Draco blob of bufferView bv: decoded the first time a primitive names
// it (held to the vertex and face limits), with the Source of its points.
int Asset::Impl::draco_blob(long long bv, const std::string& pw, SourceIndex& index) {
    auto found = index.blob_of_view.find(bv);
    if (found != index.blob_of_view.end()) return found->second;
    const json& v = array_at(doc, "bufferViews", bv, pw + " KHR_draco_mesh_compression");
    DracoBlob blob;
    blob.buffer_view = static_cast<int>(bv);
    blob.where = pw + " (Draco bufferView " + std::to_string(bv) + ")";
    std::size_t off = static_cast<std::size_t>(get_int(v, "byteOffset", 0, blob.where));
    std::size_t len = static_cast<std::size_t>(need_int(v, "byteLength", blob.where));
    const std::string& buf = buffers[static_cast<std::size_t>(need_int(v, "buffer", blob.where))];
    if (meshopt_views.count(bv))
        bad(blob.where + ": Draco data inside an EXT_meshopt_compression view is not supported");
    decode_draco(blob, buf.substr(off, len));
    if (blob.pos_att < 0) bad(blob.where + ": Draco data has no POSITION attribute");
    const Limits limits = current_limits();
    guard::at_most(blob.mesh->num_points(), limits.max_vertices, "max_vertices", blob.where + ": the vertex count");
    guard::at_most(blob.mesh->num_faces(), limits.max_faces, "max_faces", blob.where + ": the face count");
    const int bi = static_cast<int>(blobs.size());
    blobs.push_back(std::move(blob));
    index.blob_of_view[bv] = bi;
    Source s;
    s.draco = true;
    s.blob = bi;
    const draco::Mesh& dm = *blobs[static_cast<std::size_t>(bi)].mesh;
    const draco::PointAttribute* pa = dm.attribute(blobs[static_cast<std::size_t>(bi)].pos_att);
    s.count = dm.num_points();
    s.pos.resize(3 * s.count);
    for (std::uint32_t i = 0; i < s.count; ++i) {
        double v3[3] = {0, 0, 0};
        pa->ConvertValue<double>(pa->mapped_index(draco::PointIndex(i)), 3, v3);
        for (int c = 0; c < 3; ++c) s.pos[3 * i + c] = v3[c];
    }
    index.source_of_accessor[-1 - static_cast<long long>(bi)] = static_cast<int>(sources.size());
    sources.push_back(std::move(s));
    return bi;
}

// A Draco primitive: its source, triangles and attribute ids, checked
// against its accessors. Returns its vertex count.
std::size_t Asset::Impl::read_draco_primitive(const json& p, const json& dext, long long pos_acc, const std::string& pw,
                                              SourceIndex& index, Prim& prim, std::vector<std::uint32_t>& idx,
                                              MeshBuild& mb) {
    MeshPart& part = mb.part;
    const json& at = p["attributes"];
    draco = true;
    if (prim.mode != 4) bad(pw + ": KHR_draco_mesh_compression with mode " + std::to_string(prim.mode) +
                            " (Draco primitives must be TRIANGLES)");
    long long bv = need_int(dext, "bufferView", pw + " KHR_draco_mesh_compression");
    const int bi = draco_blob(bv, pw, index);
    DracoBlob& blob = blobs[static_cast<std::size_t>(bi)];
    prim.source = index.source_of_accessor[-1 - static_cast<long long>(bi)];
    const draco::Mesh& dm = *blob.mesh;
    const std::size_t nverts = dm.num_points();
    // the accessors must agree with the decoded data
    const json& a = array_at(doc, "accessors", pos_acc, pw + " POSITION");
    std::size_t acount = static_cast<std::size_t>(need_int(a, "count", pw + " POSITION accessor"));
    if (acount != nverts)
        bad(pw + ": POSITION accessor " + std::to_string(pos_acc) + " count " + std::to_string(acount) +
            " but the Draco data decodes to " + std::to_string(nverts) + " vertices");
    idx.resize(3 * static_cast<std::size_t>(dm.num_faces()));
    for (draco::FaceIndex f(0); f < dm.num_faces(); ++f)
        for (int k = 0; k < 3; ++k) idx[3 * f.value() + k] = dm.face(f)[k].value();
    if (dext.contains("attributes") && dext["attributes"].is_object()) {
        const json& da = dext["attributes"];
        auto att_id = [&](const char* name) -> int {
            if (!da.contains(name)) return -1;
            long long uid = get_int(da, name, 0, pw + " KHR_draco_mesh_compression");
            int id = dm.GetAttributeIdByUniqueId(static_cast<std::uint32_t>(uid));
            if (id < 0) bad(pw + ": Draco attribute id " + std::to_string(uid) + " for " + guard::printable(name) + " is not in the Draco data");
            return id;
        };
        prim.d_normal = att_id("NORMAL");
        prim.d_tangent = att_id("TANGENT");
        for (auto it = at.begin(); it != at.end(); ++it)
            if (!da.contains(it.key())) blob.keep_order = true;  // plain attribute alongside
        for (auto it = da.begin(); it != da.end(); ++it) (void)att_id(it.key().c_str());
    }
    if (p.contains("targets")) blob.keep_order = true;
    if (blob.method == 1) part.draco_edgebreaker = true;
    int qb = blob.quant[static_cast<std::size_t>(blob.pos_att)].bits;
    if (qb > 0 && (part.draco_position_bits == 0 || qb < part.draco_position_bits)) part.draco_position_bits = qb;
    if (blob.mesh->attribute(blob.pos_att)->num_components() != 3)
        bad(pw + ": Draco POSITION does not have 3 components");
    return nverts;
}

// A plain primitive: its POSITION source (read the first time), its indices,
// and its NORMAL and TANGENT accessors. Returns its vertex count.
std::size_t Asset::Impl::read_plain_primitive(const json& p, long long pos_acc, const std::string& pw, SourceIndex& index,
                                              Prim& prim, std::vector<std::uint32_t>& idx, MeshBuild& mb) {
    const json& at = p["attributes"];
    auto it = index.source_of_accessor.find(pos_acc);
    Layout L = layout(pos_acc, pw + " POSITION");
    if (L.comps != 3) bad(pw + ": POSITION accessor " + std::to_string(pos_acc) + " is not VEC3");
    if (L.ct != kFloat) mb.part.quantized = true;
    if (it == index.source_of_accessor.end()) {
        Source s;
        s.accessor = static_cast<int>(pos_acc);
        s.count = L.count;
        s.pos = read_accessor(pos_acc, pw + " POSITION");
        for (double v : s.pos)
            if (!std::isfinite(v)) bad(pw + ": POSITION accessor " + std::to_string(pos_acc) + " has a non-finite value");
        if (L.sparse) mb.unusable.push_back("POSITION accessor " + std::to_string(pos_acc) + " is sparse (writing sparse positions is not supported)");
        index.source_of_accessor[pos_acc] = static_cast<int>(sources.size());
        sources.push_back(std::move(s));
    }
    prim.source = index.source_of_accessor[pos_acc];
    const std::size_t nverts = L.count;
    if (p.contains("indices")) {
        idx = read_indices(get_int(p, "indices", 0, pw), pw);
    } else {
        idx.resize(nverts);
        for (std::size_t i = 0; i < nverts; ++i) idx[i] = static_cast<std::uint32_t>(i);
    }
    auto check_att = [&](const char* name, int want_comps) -> int {
        if (!at.contains(name)) return -1;
        long long a = get_int(at, name, 0, pw);
        Layout la = layout(a, pw + " " + name);
        if (la.count != nverts)
            bad(pw + ": " + name + " accessor " + std::to_string(a) + " has " + std::to_string(la.count) +
                " elements, POSITION has " + std::to_string(nverts));
        if (la.comps != want_comps) bad(pw + ": " + name + " accessor " + std::to_string(a) + " has the wrong type");
        if (la.sparse || !la.has_view) {
            mb.unusable.push_back(std::string(name) + " accessor " + std::to_string(a) + " is sparse or has no bufferView");
            return -1;
        }
        return static_cast<int>(a);
    };
    prim.normal = check_att("NORMAL", 3);
    prim.tangent = check_att("TANGENT", 4);
    return nverts;
}

// Primitive pi of mesh mi: noted (with why not, if it is no surface), and
// if it is a surface, read into prims with its triangles.
void Asset::Impl::read_primitive(const json& p, std::size_t mi, std::size_t pi, const std::string& mw,
                                 SourceIndex& index, MeshBuild& mb) {
    MeshPart& part = mb.part;
    std::string pw = mw + " primitive " + std::to_string(pi);
    if (!p.is_object() || !p.contains("attributes") || !p["attributes"].is_object())
        bad(pw + ": missing 'attributes'");
    const json& at = p["attributes"];
    PrimitiveInfo info;
    info.index = static_cast<int>(pi);
    info.mode = static_cast<int>(get_int(p, "mode", 4, pw));
    if (info.mode > 6) bad(pw + ": mode " + std::to_string(info.mode) + " is not a glTF primitive mode");
    const json* dext = nullptr;
    if (p.contains("extensions") && p["extensions"].is_object() &&
        p["extensions"].contains("KHR_draco_mesh_compression"))
        dext = &p["extensions"]["KHR_draco_mesh_compression"];
    info.draco = dext != nullptr;
    if (at.contains("JOINTS_0")) part.skinned = true;
    if (p.contains("targets")) part.morph_targets = true;
    if (!at.contains("POSITION")) {
        info.note = "no POSITION attribute";
        part.primitives.push_back(info);
        return;
    }
    long long pos_acc = get_int(at, "POSITION", 0, pw);
    if (info.mode < 4) {
        info.note = std::string("mode ") + std::to_string(info.mode) + " (" + mode_name(info.mode) +
                    ") is not a surface; not marked";
        part.primitives.push_back(info);
        return;
    }
    Prim prim;
    prim.mesh = static_cast<int>(mi);
    prim.index = static_cast<int>(pi);
    prim.mode = info.mode;
    std::vector<std::uint32_t> idx;
    const std::size_t nverts = dext ? read_draco_primitive(p, *dext, pos_acc, pw, index, prim, idx, mb)
                                    : read_plain_primitive(p, pos_acc, pw, index, prim, idx, mb);
    for (std::size_t k = 0; k < idx.size(); ++k) {
        if (idx[k] >= nverts) {
            std::ostringstream os;
            os << pw << ": index " << idx[k] << " at position " << k << " is out of range (the primitive has "
               << nverts << " vertices)";
            bad(os.str());
        }
    }
    prim.tris = triangulate(info.mode, idx);
    prim.used = true;
    info.used = true;
    info.vertices = nverts;
    info.triangles = prim.tris.size() / 3;
    if (info.draco) part.draco = true;
    part.primitive_vertices += nverts;
    Source& src = sources[static_cast<std::size_t>(prim.source)];
    if (src.owner_mesh < 0) src.owner_mesh = static_cast<int>(mi);
    else if (src.owner_mesh != static_cast<int>(mi)) {
        const MeshPart& other = parts[static_cast<std::size_t>(src.owner_mesh)];
        mb.unusable.push_back("its positions (" + std::string(src.draco ? "Draco data" : "accessor " + std::to_string(src.accessor)) +
                              ") are shared with mesh " + std::to_string(other.mesh_index) +
                              (other.name.empty() ? "" : " '" + guard::printable(other.name) + "'"));
    }
    MeshData& md = mb.md;
    if (std::find(md.sources.begin(), md.sources.end(), prim.source) == md.sources.end())
        md.sources.push_back(prim.source);
    md.prims.push_back(static_cast<int>(prims.size()));
    prims.push_back(std::move(prim));
    part.primitives.push_back(info);
}

// The mesh's welded surface, its map back to each primitive's stored
// vertices, and why it cannot be marked (if it cannot).
void Asset::Impl::assemble_surface(MeshBuild& mb) const {
    MeshPart& part = mb.part;
    MeshData& md = mb.md;
    weld_sources(sources, md, part);
    part.surface_vertex.assign(part.primitives.size(), std::vector<std::uint32_t>());
    for (int pi : md.prims) {
        const Prim& p = prims[static_cast<std::size_t>(pi)];
        std::size_t si = static_cast<std::size_t>(std::find(md.sources.begin(), md.sources.end(), p.source) - md.sources.begin());
        for (std::uint32_t v : p.tris) part.surface.faces.push_back(md.weld[si][v]);
        for (std::size_t k = 0; k < part.primitives.size(); ++k)
            if (part.primitives[k].index == p.index) part.surface_vertex[k] = md.weld[si];
    }
    if (md.prims.empty()) {
        std::string why = "no triangle primitives";
        for (const auto& pi : part.primitives)
            if (!pi.note.empty()) why += "; primitive " + std::to_string(pi.index) + ": " + pi.note;
        mb.unusable.insert(mb.unusable.begin(), why);
    } else if (part.surface.faces.empty()) {
        mb.unusable.insert(mb.unusable.begin(), "its primitives have no triangles");
    }
    for (std::size_t k = 0; k < mb.unusable.size(); ++k) part.unusable += (k ? "; " : "") + mb.unusable[k];
}

void Asset::Impl::build_mesh(std::size_t mi, SourceIndex& index) {
    const json& m = doc["meshes"][mi];
    MeshBuild mb;
    mb.part.mesh_index = static_cast<int>(mi);
    if (m.is_object() && m.contains("name") && m["name"].is_string()) mb.part.name = m["name"].get<std::string>();
    std::string mw = "mesh " + std::to_string(mi) + (mb.part.name.empty() ? "" : " '" + guard::printable(mb.part.name) + "'");
    if (!m.is_object() || !m.contains("primitives") || !m["primitives"].is_array())
        bad(mw + ": missing 'primitives'");
    const json& ps = m["primitives"];
    for (std::size_t pi = 0; pi < ps.size(); ++pi) read_primitive(ps[pi], mi, pi, mw, index, mb);
    assemble_surface(mb);
    parts.push_back(std::move(mb.part));
    mesh_data.push_back(std::move(mb.md));
}

// Where the default scene draws each mesh (gltf_scene.hpp).
void Asset::Impl::place_meshes() {
    auto inverse_bind = [&](std::size_t skin) {
        std::array<double, 16> m{{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}};
        const json& s = doc["skins"][skin];
        if (!s.contains("inverseBindMatrices")) return m;
        const std::string where = "skin " + std::to_string(skin) + " inverseBindMatrices";
        const std::vector<double> v = read_accessor(need_int(s, "inverseBindMatrices", where), where);
        if (v.size() < 16) bad(where + ": fewer than 16 numbers");
        std::copy(v.begin(), v.begin() + 16, m.begin());
        return m;
    };
    const std::vector<Placement> placed = mesh_placements(doc, parts.size(), inverse_bind);
    for (std::size_t k = 0; k < parts.size(); ++k) {
        parts[k].scene_linear = placed[k].linear;
        parts[k].scene_offset = placed[k].offset;
        parts[k].instances = placed[k].instances;
    }
}

void Asset::Impl::build() {
    if (!doc.contains("meshes")) return;
    if (!doc["meshes"].is_array()) bad("'meshes' is not an array");
    SourceIndex index;
    for (std::size_t mi = 0; mi < doc["meshes"].size(); ++mi) build_mesh(mi, index);
    place_meshes();
}

// ---------------------------------------------------------------- writing
namespace {


// Per-vertex angle-weighted normals of a source at positions P (3 per vertex).
void vertex_normals(const std::vector<const std::vector<std::uint32_t>*>& tri_lists, const std::vector<double>& P,
                    std::size_t count, const std::vector<char>& want, std::vector<V3>& out) {
    out.assign(count, V3{0, 0, 0});
    for (const auto* tris : tri_lists) {
        for (std::size_t f = 0; f + 2 < tris->size(); f += 3) {
            std::uint32_t a = (*tris)[f], b = (*tris)[f + 1], c = (*tris)[f + 2];
            if (!want[a] && !want[b] && !want[c]) continue;
            V3 pa{P[3 * a], P[3 * a + 1], P[3 * a + 2]};
            V3 pb{P[3 * b], P[3 * b + 1], P[3 * b + 2]};
            V3 pc{P[3 * c], P[3 * c + 1], P[3 * c + 2]};
            V3 n = cross(sub(pb, pa), sub(pc, pa));
            double ln = norm(n);
            if (ln == 0) continue;
            // angle-weighted unit face normals (an area-weighted sum would not
            // depend on the position of an interior vertex itself)
            const V3* corner[3] = {&pa, &pb, &pc};
            const std::uint32_t ids[3] = {a, b, c};
            for (int k = 0; k < 3; ++k) {
                V3 e1 = sub(*corner[(k + 1) % 3], *corner[k]), e2 = sub(*corner[(k + 2) % 3], *corner[k]);
                double l1 = norm(e1), l2 = norm(e2);
                if (l1 == 0 || l2 == 0) continue;
                double cosang = std::max(-1.0, std::min(1.0, dot(e1, e2) / (l1 * l2)));
                double ang = std::acos(cosang);
                for (int d = 0; d < 3; ++d) out[ids[k]][d] += ang * n[d] / ln;
            }
        }
    }
    for (auto& n : out) {
        double l = norm(n);
        if (l > 0) n = {n[0] / l, n[1] / l, n[2] / l};
    }
}

// Recomputes an accessor's min/max (if it declares them) from the written
// data, in the domain the input used: floats; raw integers; or, for
// normalized integers whose input bounds were normalized values, those.
void update_bounds(json& a, const Layout& L, const std::vector<std::string>& now,
                   const std::vector<std::string>& before, std::size_t count) {
    if (!(a.contains("min") || a.contains("max")) || count == 0 || !L.has_view) return;
    int cs = component_size(L.ct);
    const auto* base = reinterpret_cast<const unsigned char*>(now[static_cast<std::size_t>(L.buffer)].data());
    std::vector<double> lo(static_cast<std::size_t>(L.comps), std::numeric_limits<double>::infinity());
    std::vector<double> hi(static_cast<std::size_t>(L.comps), -std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < count; ++i)
        for (int c = 0; c < L.comps; ++c) {
            double raw = read_component(base + L.offset + i * L.stride + c * cs, L.ct, false);
            lo[static_cast<std::size_t>(c)] = std::min(lo[static_cast<std::size_t>(c)], raw);
            hi[static_cast<std::size_t>(c)] = std::max(hi[static_cast<std::size_t>(c)], raw);
        }
    bool norm_domain = false;
    if (L.ct != kFloat && L.normalized && a.contains("min") && a["min"].is_array() && !a["min"].empty() &&
        a["min"][0].is_number()) {
        const auto* ob = reinterpret_cast<const unsigned char*>(before[static_cast<std::size_t>(L.buffer)].data());
        double raw0 = std::numeric_limits<double>::infinity();
        for (std::size_t i = 0; i < count; ++i) raw0 = std::min(raw0, read_component(ob + L.offset + i * L.stride, L.ct, false));
        norm_domain = std::fabs(a["min"][0].get<double>() - raw0) > 0.5;
    }
    json mn = json::array(), mx = json::array();
    for (std::size_t c = 0; c < lo.size(); ++c) {
        if (L.ct == kFloat) {
            mn.push_back(lo[c]);
            mx.push_back(hi[c]);
        } else if (norm_domain) {
            unsigned char t[4];
            encode_component(t, L.ct, false, lo[c]);
            mn.push_back(read_component(t, L.ct, true));
            encode_component(t, L.ct, false, hi[c]);
            mx.push_back(read_component(t, L.ct, true));
        } else {
            mn.push_back(static_cast<long long>(lo[c]));
            mx.push_back(static_cast<long long>(hi[c]));
        }
    }
    if (a.contains("min")) a["min"] = mn;
    if (a.contains("max")) a["max"] = mx;
}

// Draco passes an explicit quantization origin and range through its string
// options (std::to_string: 6 decimals), so the encoder works on a grid that is
// off the input's by up to 1e-6. The quantized integers still come out the
// same (the offset is far below half a step), so writing the exact origin and
// range back into the encoded parameters makes every unmoved vertex decode to
// its input value bit for bit. The parameters are 3 floats, a float and the
// bit count, found by their (rounded) bytes; nothing is patched unless that
// sequence occurs exactly once.
void restore_exact_grid(std::string& bytes, const DracoAttQuant& Q) {
    auto rounded = [](float v) { return std::strtof(std::to_string(v).c_str(), nullptr); };
    std::string from, to;
    for (int c = 0; c < 3; ++c) {
        float r = rounded(Q.origin[static_cast<std::size_t>(c)]), e = Q.origin[static_cast<std::size_t>(c)];
        from.append(reinterpret_cast<const char*>(&r), 4);
        to.append(reinterpret_cast<const char*>(&e), 4);
    }
    float rr = rounded(Q.range), er = Q.range;
    from.append(reinterpret_cast<const char*>(&rr), 4);
    to.append(reinterpret_cast<const char*>(&er), 4);
    from.push_back(static_cast<char>(Q.bits));
    to.push_back(static_cast<char>(Q.bits));
    if (from == to) return;
    std::size_t k = bytes.find(from);
    if (k == std::string::npos || bytes.find(from, k + 1) != std::string::npos) return;
    bytes.replace(k, to.size(), to);
}

std::string draco_encode(const draco::Mesh& mesh, const DracoBlob& blob, const WriteOptions& opt,
                         const std::string& where) {
    draco::ExpertEncoder enc(mesh);
    const DracoAttQuant* explicit_q = nullptr;
    for (int i = 0; i < mesh.num_attributes(); ++i) {
        const DracoAttQuant& Q = blob.quant[static_cast<std::size_t>(i)];
        if (i == blob.pos_att) {
            if (opt.draco_qp > 0) {
                enc.SetAttributeQuantization(i, opt.draco_qp);
                continue;
            }
            if (Q.bits > 0 && !Q.origin.empty() && Q.origin.size() == 3) {
                // keep the input's grid if the new positions fit in it
                const draco::PointAttribute* pa = mesh.attribute(i);
                bool fits = true;
                for (draco::AttributeValueIndex v(0); v < static_cast<std::uint32_t>(pa->size()) && fits; ++v) {
                    float x[3];
                    pa->ConvertValue<float>(v, 3, x);
                    for (int c = 0; c < 3; ++c)
                        if (x[c] < Q.origin[static_cast<std::size_t>(c)] ||
                            x[c] > Q.origin[static_cast<std::size_t>(c)] + Q.range)
                            fits = false;
                }
                if (fits) {
                    enc.SetAttributeExplicitQuantization(i, Q.bits, 3, Q.origin.data(), Q.range);
                    explicit_q = &Q;
                } else {
                    enc.SetAttributeQuantization(i, Q.bits);
                }
                continue;
            }
        }
        if (Q.bits > 0) enc.SetAttributeQuantization(i, Q.bits);
    }
    // speed 0 (best compression): marked corpus Draco assets come out 0.1-16 %
    // larger than their inputs; at Draco's default speed 5 about 26 %
    enc.SetSpeedOptions(0, 0);
    enc.SetEncodingMethod(blob.keep_order ? draco::MESH_SEQUENTIAL_ENCODING
                                          : (blob.method == 0 ? draco::MESH_SEQUENTIAL_ENCODING
                                                              : draco::MESH_EDGEBREAKER_ENCODING));
    draco::EncoderBuffer out;
    draco::Status st = enc.EncodeToBuffer(&out);
    if (!st.ok()) throw Error(Status::internal, where + ": Draco encoding failed: " + st.error_msg_string());
    std::string bytes(out.data(), out.size());
    if (explicit_q) restore_exact_grid(bytes, *explicit_q);
    return bytes;
}

// A .glb has one BIN chunk, buffer 0: every buffer with bytes goes into it
// (8-byte aligned) and the views (and meshopt extensions) pointing into them
// are moved along; meshopt fallback buffers, which have no bytes, stay
// buffers of their own after it. Returns the chunk's bytes.
std::string merge_glb_buffers(json& doc, const std::vector<std::string>& buffers, const std::vector<char>& fallback) {
    std::string bin;
    std::vector<std::size_t> base(buffers.size(), 0), index(buffers.size(), 0);
    json merged = json::array();
    for (std::size_t b = 0; b < buffers.size(); ++b) {
        if (fallback[b]) continue;
        while (bin.size() % 8) bin.push_back('\0');
        base[b] = bin.size();
        bin += buffers[b];
        if (merged.empty()) merged.push_back(doc["buffers"][b]);
    }
    if (!merged.empty()) {
        merged[0].erase("uri");
        merged[0]["byteLength"] = bin.size();
    }
    for (std::size_t b = 0; b < buffers.size(); ++b)
        if (fallback[b]) {
            index[b] = merged.size();
            merged.push_back(doc["buffers"][b]);
        }
    auto move = [&](json& ref) {
        std::size_t b = ref["buffer"].get<std::size_t>();
        ref["buffer"] = index[b];
        std::size_t off = ref.value("byteOffset", 0ull) + base[b];
        if (off) ref["byteOffset"] = off;
    };
    if (doc.contains("bufferViews"))
        for (auto& v : doc["bufferViews"]) {
            move(v);
            if (v.contains("extensions") && v["extensions"].contains("EXT_meshopt_compression"))
                move(v["extensions"]["EXT_meshopt_compression"]);
        }
    if (!buffers.empty()) doc["buffers"] = merged;
    return bin;
}

std::unique_ptr<draco::Mesh> draco_decode_bytes(const std::string& bytes, const std::string& where) {
    draco::DecoderBuffer db;
    db.Init(bytes.data(), bytes.size());
    draco::Decoder d;
    auto r = d.DecodeMeshFromBuffer(&db);
    if (!r.ok()) throw Error(Status::internal, where + ": re-encoded Draco data does not decode: " + r.status().error_msg_string());
    return std::move(r).value();
}

// Sets per-point values of attribute att (num_components comps) with identity mapping.
void set_point_values(draco::PointAttribute* att, std::size_t num_points, const std::vector<float>& vals) {
    int nc = att->num_components();
    if (!att->is_mapping_identity() || att->size() != num_points) {
        att->Reset(num_points);
        att->SetIdentityMapping();
    }
    for (std::size_t i = 0; i < num_points; ++i)
        att->ConvertAndSetAttributeValue(draco::AttributeValueIndex(static_cast<std::uint32_t>(i)), nc, &vals[i * nc]);
}

std::vector<float> point_values(const draco::PointAttribute* att, std::size_t num_points) {
    int nc = att->num_components();
    std::vector<float> v(num_points * static_cast<std::size_t>(nc));
    for (std::size_t i = 0; i < num_points; ++i)
        att->ConvertValue<float>(att->mapped_index(draco::PointIndex(static_cast<std::uint32_t>(i))),
                                 static_cast<std::int8_t>(nc), &v[i * nc]);
    return v;
}

}  // namespace

// Compresses again each meshopt view a write changed and lays out anew
// each buffer holding such data (its regions in their order, 4-byte aligned);
// a buffer whose regions overlap keeps its layout and gets the new data
// appended. Then drops our decoded copies from the buffers to write.
void Asset::Impl::recompress_meshopt(json& out_doc, std::vector<std::string>& out_buffers) const {
    std::map<std::size_t, std::map<long long, std::string>> fresh;  // buffer -> view -> new compressed bytes
    for (const auto& kv : meshopt_views) {
        const MeshoptSlot& slot = kv.second;
        const std::string& now = out_buffers[static_cast<std::size_t>(slot.decoded_buffer)];
        if (now == slot.view.decoded) continue;
        const json& view = doc["bufferViews"][static_cast<std::size_t>(kv.first)];
        const json& ext = view["extensions"]["EXT_meshopt_compression"];
        fresh[ext["buffer"].get<std::size_t>()][kv.first] =
            meshopt::encode(slot.view, now, "bufferView " + std::to_string(kv.first));
        // a fallback with bytes (for readers without the extension) gets the same data
        std::size_t vb = view["buffer"].get<std::size_t>();
        if (!is_fallback(vb))
            out_buffers[vb].replace(view.value("byteOffset", 0ull), view["byteLength"].get<std::size_t>(), now);
    }
    for (auto& bf : fresh) relayout_meshopt_buffer(bf.first, bf.second, out_doc, out_buffers[bf.first]);
    out_buffers.resize(file_buffers);
}

void Asset::Impl::relayout_meshopt_buffer(std::size_t b, const std::map<long long, std::string>& fresh,
                                         json& out_doc, std::string& buf) const {
    struct Region {
        json* ref;                  // the view, or its meshopt extension
        std::size_t offset, length;
        const std::string* bytes;   // new bytes, or null: the old ones
    };
    std::vector<Region> regions;
    json& views = out_doc["bufferViews"];
    for (std::size_t i = 0; i < views.size(); ++i) {
        json& v = views[i];
        if (v["buffer"].get<std::size_t>() == b)  // the view's own bytes (a fallback with data, for meshopt views)
            regions.push_back({&v, static_cast<std::size_t>(v.value("byteOffset", 0ull)), v["byteLength"].get<std::size_t>(), nullptr});
        if (!meshopt_views.count(static_cast<long long>(i))) continue;
        json& ext = v["extensions"]["EXT_meshopt_compression"];
        if (ext["buffer"].get<std::size_t>() != b) continue;
        auto f = fresh.find(static_cast<long long>(i));
        regions.push_back({&ext, static_cast<std::size_t>(ext.value("byteOffset", 0ull)), ext["byteLength"].get<std::size_t>(),
                           f == fresh.end() ? nullptr : &f->second});
    }
    std::stable_sort(regions.begin(), regions.end(), [](const Region& x, const Region& y) { return x.offset < y.offset; });
    bool overlap = false;
    for (std::size_t k = 1; k < regions.size(); ++k)
        if (regions[k].offset < regions[k - 1].offset + regions[k - 1].length) overlap = true;
    std::string out = overlap ? buf : std::string();
    for (Region& r : regions) {
        if (overlap && !r.bytes) continue;
        while (out.size() % 4) out.push_back('\0');
        (*r.ref)["byteOffset"] = out.size();
        if (r.bytes) (*r.ref)["byteLength"] = r.bytes->size();
        out += r.bytes ? *r.bytes : buf.substr(r.offset, r.length);
    }
    buf = std::move(out);
    out_doc["buffers"][b]["byteLength"] = buf.size();
}

bool Asset::Impl::holds_meshopt_data(std::size_t b) const {
    for (const auto& kv : meshopt_views)
        if (doc["bufferViews"][static_cast<std::size_t>(kv.first)]["extensions"]["EXT_meshopt_compression"]["buffer"]
                .get<std::size_t>() == b)
            return true;
    return false;
}

// ---- writing: the stages of Impl::encode, in their order

void Asset::Impl::check_write(const std::vector<std::vector<double>>& positions, const WriteOptions& opt) const {
    if (surface_only) throw Error(Status::invalid_argument, "an asset made of a surface read from another format cannot be written as glTF");
    if (opt.draco_qp < 0 || opt.draco_qp > 30)
        throw Error(Status::invalid_argument, "draco_qp " + std::to_string(opt.draco_qp) + " is outside 1..30");
    if (positions.size() > parts.size())
        throw Error(Status::invalid_argument, "positions given for " + std::to_string(positions.size()) +
                                                  " meshes, the asset has " + std::to_string(parts.size()));
    for (std::size_t k = 0; k < positions.size(); ++k) {
        if (positions[k].empty()) continue;
        const MeshPart& part = parts[k];
        if (!part.unusable.empty())
            throw Error(Status::invalid_argument, "mesh " + std::to_string(k) + " cannot be written: " + part.unusable);
        if (positions[k].size() != part.surface.positions.size())
            throw Error(Status::invalid_argument, "mesh " + std::to_string(k) + ": " + std::to_string(positions[k].size()) +
                                                      " coordinates given, the surface has " +
                                                      std::to_string(part.surface.positions.size()));
        for (double v : positions[k])
            if (!std::isfinite(v)) throw Error(Status::invalid_argument, "mesh " + std::to_string(k) + ": non-finite position");
    }
}

// Every stored copy of a welded vertex gets its new position.
void Asset::Impl::map_to_stored(const std::vector<std::vector<double>>& positions, Work& w) const {
    w.newpos.assign(sources.size(), {});
    w.moved.assign(sources.size(), {});
    for (std::size_t k = 0; k < positions.size(); ++k) {
        if (positions[k].empty()) continue;
        const MeshData& md = mesh_data[k];
        for (std::size_t si = 0; si < md.sources.size(); ++si) {
            int s = md.sources[si];
            const Source& src = sources[static_cast<std::size_t>(s)];
            std::vector<double>& np = w.newpos[static_cast<std::size_t>(s)];
            np.resize(3 * src.count);
            for (std::size_t i = 0; i < src.count; ++i)
                for (int c = 0; c < 3; ++c) np[3 * i + c] = positions[k][3 * md.weld[si][i] + c];
        }
    }
}

// Plain POSITION accessors written in place; the moved vertices noted, and
// their new positions taken as stored (what a reader will see).
void Asset::Impl::write_plain_positions(Work& w) const {
    for (std::size_t s = 0; s < sources.size(); ++s) {
        const Source& src = sources[s];
        if (w.newpos[s].empty() || src.draco) continue;
        Layout L = layout(src.accessor, "POSITION");
        int cs = component_size(L.ct);
        auto* base = reinterpret_cast<unsigned char*>(&w.buffers[static_cast<std::size_t>(L.buffer)][0]);
        w.moved[s].assign(src.count, 0);
        std::vector<double> stored(3 * src.count);
        for (std::size_t i = 0; i < src.count; ++i) {
            for (int c = 0; c < 3; ++c) {
                unsigned char* p = base + L.offset + i * L.stride + c * cs;
                unsigned char tmp[4];
                encode_component(tmp, L.ct, L.normalized, w.newpos[s][3 * i + c]);
                if (std::memcmp(tmp, p, static_cast<std::size_t>(cs)) != 0) {
                    std::memcpy(p, tmp, static_cast<std::size_t>(cs));
                    w.moved[s][i] = 1;
                }
                stored[3 * i + c] = read_component(p, L.ct, L.normalized);
            }
            if (w.moved[s][i]) ++w.stats.positions_written;
        }
        w.newpos[s] = stored;
        update_bounds(w.doc["accessors"][static_cast<std::size_t>(src.accessor)], L, w.buffers, buffers, src.count);
    }
}

// The triangle lists of the used primitives drawn from source s.
std::vector<const std::vector<std::uint32_t>*> Asset::Impl::source_triangles(int s) const {
    std::vector<const std::vector<std::uint32_t>*> lists;
    for (const Prim& p : prims)
        if (p.used && p.source == s) lists.push_back(&p.tris);
    return lists;
}

// Normals or tangents of a plain accessor rotated, at the moved vertices of
// source s, as their surface turned (n_old to n_new), their length kept.
// Returns how many vertices' values changed.
std::size_t Asset::Impl::rotate_plain_accessor(Work& w, int acc, std::size_t s, const std::vector<V3>& n_old,
                                               const std::vector<V3>& n_new) const {
    Layout L = layout(acc, "NORMAL/TANGENT");
    int cs = component_size(L.ct);
    auto* base = reinterpret_cast<unsigned char*>(&w.buffers[static_cast<std::size_t>(L.buffer)][0]);
    std::size_t changed_count = 0;
    for (std::size_t i = 0; i < sources[s].count && i < L.count; ++i) {
        if (!w.moved[s][i] || norm(n_old[i]) == 0 || norm(n_new[i]) == 0) continue;
        unsigned char* e = base + L.offset + i * L.stride;
        V3 v{read_component(e, L.ct, L.normalized), read_component(e + cs, L.ct, L.normalized),
             read_component(e + 2 * cs, L.ct, L.normalized)};
        V3 r = rotate(n_old[i], n_new[i], v);
        double l = norm(r), l0 = norm(v);
        if (l > 0 && l0 > 0)
            for (int c = 0; c < 3; ++c) r[c] *= l0 / l;  // keep the stored length (unit for glTF)
        bool changed = false;
        for (int c = 0; c < 3; ++c) {
            unsigned char tmp[4];
            encode_component(tmp, L.ct, L.normalized, r[c]);
            if (std::memcmp(tmp, e + c * cs, static_cast<std::size_t>(cs)) != 0) {
                std::memcpy(e + c * cs, tmp, static_cast<std::size_t>(cs));
                changed = true;
            }
        }
        if (changed) ++changed_count;
    }
    update_bounds(w.doc["accessors"][static_cast<std::size_t>(acc)], L, w.buffers, buffers, L.count);
    return changed_count;
}

// Normals and tangents of moved plain vertices turn with their surface.
void Asset::Impl::rotate_plain_normals(Work& w) const {
    for (std::size_t s = 0; s < sources.size(); ++s) {
        const Source& src = sources[s];
        if (src.draco || w.moved[s].empty()) continue;
        const auto lists = source_triangles(static_cast<int>(s));
        std::vector<V3> n_old, n_new;
        vertex_normals(lists, src.pos, src.count, w.moved[s], n_old);
        vertex_normals(lists, w.newpos[s], src.count, w.moved[s], n_new);
        std::set<int> done;
        for (const Prim& p : prims) {
            if (!p.used || p.source != static_cast<int>(s)) continue;
            for (int which = 0; which < 2; ++which) {
                int acc = which == 0 ? p.normal : p.tangent;
                if (acc < 0 || done.count(acc)) continue;
                done.insert(acc);
                const std::size_t n = rotate_plain_accessor(w, acc, s, n_old, n_new);
                (which == 0 ? w.stats.normals_updated : w.stats.tangents_updated) += n;
            }
        }
    }
}

int Asset::Impl::source_of_blob(std::size_t b) const {
    int s = -1;
    for (std::size_t k = 0; k < sources.size(); ++k)
        if (sources[k].draco && sources[k].blob == static_cast<int>(b)) s = static_cast<int>(k);
    return s;
}

namespace {
// A position snapped onto a Draco grid as Draco's quantizer and dequantizer
// do, after clamping into its box, so that "moved" means moved in the output.
float onto_draco_grid(float x, const DracoAttQuant& Q, int c) {
    float lo = Q.origin[static_cast<std::size_t>(c)], hi = Q.origin[static_cast<std::size_t>(c)] + Q.range;
    x = std::min(hi, std::max(lo, x));
    float maxq = static_cast<float>((1u << Q.bits) - 1);
    float inv_delta = maxq / Q.range, delta = Q.range / maxq;
    float v = (x - lo) * inv_delta;
    std::int32_t q = static_cast<std::int32_t>(std::floor(v + 0.5f));
    return static_cast<float>(q) * delta + lo;
}
}  // namespace

// The new positions of Draco source s set on its decoded mesh. The input's
// quantization box is kept: positions the mark pushed outside it are clamped
// onto it, so that the whole mesh stays on the input's grid (a new box would
// move every vertex).
void Asset::Impl::move_draco_positions(const DracoBlob& blob, int s, draco::Mesh& mesh, const WriteOptions& opt,
                                       Work& w) const {
    const Source& src = sources[static_cast<std::size_t>(s)];
    std::vector<double>& P = w.newpos[static_cast<std::size_t>(s)];
    std::vector<char>& moved = w.moved[static_cast<std::size_t>(s)];
    const std::size_t np = mesh.num_points();
    std::vector<float> pv(3 * np);
    moved.assign(np, 0);
    const DracoAttQuant& Q = blob.quant[static_cast<std::size_t>(blob.pos_att)];
    bool clamp = opt.draco_qp == 0 && !opt.no_draco && Q.bits > 0 && Q.origin.size() == 3;
    for (std::size_t i = 0; i < np; ++i) {
        for (int c = 0; c < 3; ++c) {
            pv[3 * i + c] = static_cast<float>(P[3 * i + c]);
            if (clamp) pv[3 * i + c] = onto_draco_grid(pv[3 * i + c], Q, c);
            if (pv[3 * i + c] != static_cast<float>(src.pos[3 * i + c])) moved[i] = 1;
            P[3 * i + c] = pv[3 * i + c];
        }
        if (moved[i]) ++w.stats.positions_written;
    }
    set_point_values(mesh.attribute(blob.pos_att), np, pv);
}

// Normals and tangents of the moved points of Draco source s turn with
// their surface, their length kept.
void Asset::Impl::rotate_draco_normals(int s, draco::Mesh& mesh, Work& w) const {
    const Source& src = sources[static_cast<std::size_t>(s)];
    const std::vector<char>& moved = w.moved[static_cast<std::size_t>(s)];
    const std::size_t np = mesh.num_points();
    std::set<int> natts, tatts;
    for (const Prim& p : prims)
        if (p.used && p.source == s) {
            if (p.d_normal >= 0) natts.insert(p.d_normal);
            if (p.d_tangent >= 0) tatts.insert(p.d_tangent);
        }
    const auto lists = source_triangles(s);
    std::vector<V3> n_old, n_new;
    vertex_normals(lists, src.pos, np, moved, n_old);
    vertex_normals(lists, w.newpos[static_cast<std::size_t>(s)], np, moved, n_new);
    for (int which = 0; which < 2; ++which) {
        for (int att_id : which == 0 ? natts : tatts) {
            draco::PointAttribute* att = mesh.attribute(att_id);
            if (att->num_components() < 3) continue;
            std::vector<float> vals = point_values(att, np);
            int nc = att->num_components();
            bool any = false;
            for (std::size_t i = 0; i < np; ++i) {
                if (!moved[i] || norm(n_old[i]) == 0 || norm(n_new[i]) == 0) continue;
                V3 v{vals[i * nc], vals[i * nc + 1], vals[i * nc + 2]};
                V3 r = rotate(n_old[i], n_new[i], v);
                double l = norm(r), l0 = norm(v);
                if (l > 0 && l0 > 0)
                    for (int c = 0; c < 3; ++c) r[c] *= l0 / l;
                for (int c = 0; c < 3; ++c) vals[i * nc + c] = static_cast<float>(r[c]);
                ++(which == 0 ? w.stats.normals_updated : w.stats.tangents_updated);
                any = true;
            }
            if (any) set_point_values(att, np, vals);
        }
    }
}

namespace {
// An accessor's min/max from the bytes written for it (POSITION needs them;
// the others keep theirs only if they had them).
void set_written_bounds(json& ja, const std::string& bytes, std::size_t np, int comps, int ct) {
    int cs = component_size(ct);
    std::vector<double> lo(static_cast<std::size_t>(comps), std::numeric_limits<double>::infinity());
    std::vector<double> hi(static_cast<std::size_t>(comps), -std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < np; ++i)
        for (int c = 0; c < comps; ++c) {
            double v = read_component(reinterpret_cast<const unsigned char*>(&bytes[(i * comps + c) * cs]), ct, false);
            lo[static_cast<std::size_t>(c)] = std::min(lo[static_cast<std::size_t>(c)], v);
            hi[static_cast<std::size_t>(c)] = std::max(hi[static_cast<std::size_t>(c)], v);
        }
    json mn = json::array(), mx = json::array();
    for (int c = 0; c < comps && np > 0; ++c) {
        if (ct == kFloat) {
            mn.push_back(lo[static_cast<std::size_t>(c)]);
            mx.push_back(hi[static_cast<std::size_t>(c)]);
        } else {
            mn.push_back(static_cast<long long>(lo[static_cast<std::size_t>(c)]));
            mx.push_back(static_cast<long long>(hi[static_cast<std::size_t>(c)]));
        }
    }
    if (np > 0) {
        ja["min"] = mn;
        ja["max"] = mx;
    }
}

// A new buffer view for bytes, appended after the document's views.
int add_view(Work& w, const std::string& bytes, int target) {
    int vi = static_cast<int>(w.doc["bufferViews"].size() + w.new_views.size());
    w.new_views.push_back({vi, bytes});
    w.new_view_target[vi] = target;
    return vi;
}
}  // namespace

// One attribute of a decoded Draco primitive written as a plain accessor.
void Asset::Impl::write_plain_attribute(const draco::Mesh& mesh, int att_id, long long acc, bool is_position,
                                        Work& w) const {
    const std::size_t np = mesh.num_points();
    const draco::PointAttribute* att = mesh.attribute(att_id);
    json& ja = w.doc["accessors"][static_cast<std::size_t>(acc)];
    int ct = ja["componentType"].get<int>();
    int comps = type_components(ja["type"].get<std::string>());
    bool normalized = ja.value("normalized", false);
    int cs = component_size(ct);
    std::string bytes(np * comps * cs, '\0');
    std::vector<double> vals(static_cast<std::size_t>(att->num_components()));
    for (std::size_t i = 0; i < np; ++i) {
        att->ConvertValue<double>(att->mapped_index(draco::PointIndex(static_cast<std::uint32_t>(i))),
                                  static_cast<std::int8_t>(att->num_components()), vals.data());
        for (int c = 0; c < comps; ++c) {
            double v = c < att->num_components() ? vals[static_cast<std::size_t>(c)] : 0.0;
            if (normalized && att->data_type() != draco::DT_FLOAT32 && att->data_type() != draco::DT_FLOAT64)
                encode_component(reinterpret_cast<unsigned char*>(&bytes[(i * comps + c) * cs]), ct, false, v);
            else
                encode_component(reinterpret_cast<unsigned char*>(&bytes[(i * comps + c) * cs]), ct, normalized, v);
        }
    }
    ja["bufferView"] = add_view(w, bytes, kArrayBuffer);
    ja["count"] = np;
    ja.erase("byteOffset");
    if (is_position || ja.contains("min") || ja.contains("max")) set_written_bounds(ja, bytes, np, comps, ct);
}

// The indices of a decoded Draco primitive written as a plain accessor, of
// a component type wide enough for its points.
void Asset::Impl::write_plain_indices(const draco::Mesh& mesh, long long acc, Work& w) const {
    const std::size_t np = mesh.num_points();
    json& ja = w.doc["accessors"][static_cast<std::size_t>(acc)];
    int ct = ja["componentType"].get<int>();
    if (np > 65535 && ct != kUnsignedInt) ct = kUnsignedInt;
    if (np > 255 && ct == kUnsignedByte) ct = kUnsignedShort;
    ja["componentType"] = ct;
    int cs = component_size(ct);
    std::size_t nf = mesh.num_faces();
    std::string bytes(nf * 3 * cs, '\0');
    for (draco::FaceIndex f(0); f < mesh.num_faces(); ++f)
        for (int k = 0; k < 3; ++k)
            encode_component(reinterpret_cast<unsigned char*>(&bytes[(f.value() * 3 + k) * cs]), ct, false,
                             mesh.face(f)[k].value());
    ja["bufferView"] = add_view(w, bytes, kElementArrayBuffer);
    ja["count"] = nf * 3;
    if (ja.contains("min") || ja.contains("max")) {
        std::uint32_t lo = 0xffffffffu, hi = 0;
        for (draco::FaceIndex f(0); f < mesh.num_faces(); ++f)
            for (int k = 0; k < 3; ++k) {
                lo = std::min(lo, mesh.face(f)[k].value());
                hi = std::max(hi, mesh.face(f)[k].value());
            }
        if (nf > 0) {
            ja["min"] = json::array({lo});
            ja["max"] = json::array({hi});
        }
    }
    ja.erase("byteOffset");
}

// The primitives of Draco source s written as plain accessors (every
// attribute, and the indices), their extension removed.
void Asset::Impl::decompress_draco(const DracoBlob& blob, int s, const draco::Mesh& mesh, Work& w) const {
    w.decompress_views.push_back(blob.buffer_view);
    for (const Prim& p : prims) {
        if (!p.used || p.source != s) continue;
        json& jp = w.doc["meshes"][static_cast<std::size_t>(p.mesh)]["primitives"][static_cast<std::size_t>(p.index)];
        const json& dext = jp["extensions"]["KHR_draco_mesh_compression"];
        for (auto it = dext["attributes"].begin(); it != dext["attributes"].end(); ++it) {
            if (!jp["attributes"].contains(it.key())) continue;
            long long acc = jp["attributes"][it.key()].get<long long>();
            int att_id = mesh.GetAttributeIdByUniqueId(it.value().get<std::uint32_t>());
            write_plain_attribute(mesh, att_id, acc, it.key() == "POSITION", w);
        }
        if (jp.contains("indices")) write_plain_indices(mesh, jp["indices"].get<long long>(), w);
        jp["extensions"].erase("KHR_draco_mesh_compression");
        if (jp["extensions"].empty()) jp.erase("extensions");
    }
    ++w.stats.draco_decompressed;
}

// Draco source s encoded again in place of its view, checked by decoding it,
// and its primitives' accessor counts and POSITION bounds updated.
void Asset::Impl::reencode_draco(const DracoBlob& blob, int s, const draco::Mesh& mesh, const WriteOptions& opt,
                                 Work& w) const {
    std::string bytes = draco_encode(mesh, blob, opt, blob.where);
    std::unique_ptr<draco::Mesh> check = draco_decode_bytes(bytes, blob.where);
    if (check->num_faces() != mesh.num_faces())
        throw Error(Status::internal, blob.where + ": re-encoded Draco data has " + std::to_string(check->num_faces()) +
                                          " faces instead of " + std::to_string(mesh.num_faces()));
    if (blob.keep_order && check->num_points() != mesh.num_points())
        throw Error(Status::internal, blob.where + ": re-encoding changed the point count of an order-dependent primitive");
    w.view_replace[blob.buffer_view] = bytes;
    ++w.stats.draco_reencoded;
    std::size_t cnp = check->num_points();
    int cpos = check->GetNamedAttributeId(draco::GeometryAttribute::POSITION);
    std::array<double, 3> lo{}, hi{};
    for (int c = 0; c < 3; ++c) { lo[c] = std::numeric_limits<double>::infinity(); hi[c] = -lo[c]; }
    const draco::PointAttribute* pa = check->attribute(cpos);
    for (std::size_t i = 0; i < cnp; ++i) {
        float x[3];
        pa->ConvertValue<float>(pa->mapped_index(draco::PointIndex(static_cast<std::uint32_t>(i))), 3, x);
        for (int c = 0; c < 3; ++c) { lo[c] = std::min(lo[c], static_cast<double>(x[c])); hi[c] = std::max(hi[c], static_cast<double>(x[c])); }
    }
    for (const Prim& p : prims) {
        if (!p.used || p.source != s) continue;
        json& jp = w.doc["meshes"][static_cast<std::size_t>(p.mesh)]["primitives"][static_cast<std::size_t>(p.index)];
        const json& dext = jp["extensions"]["KHR_draco_mesh_compression"];
        for (auto it = jp["attributes"].begin(); it != jp["attributes"].end(); ++it) {
            if (!dext.contains("attributes") || !dext["attributes"].contains(it.key())) continue;
            json& ja = w.doc["accessors"][it.value().get<std::size_t>()];
            ja["count"] = cnp;
            if (it.key() == "POSITION" && (ja.contains("min") || ja.contains("max"))) {
                ja["min"] = json::array({lo[0], lo[1], lo[2]});
                ja["max"] = json::array({hi[0], hi[1], hi[2]});
            }
        }
    }
}

namespace {
// Once no primitive uses Draco any more, the extension leaves the asset's lists.
void drop_unused_draco_extension(json& doc) {
    for (const auto& m : doc["meshes"])
        for (const auto& p : m["primitives"])
            if (p.contains("extensions") && p["extensions"].contains("KHR_draco_mesh_compression")) return;
    for (const char* key : {"extensionsUsed", "extensionsRequired"}) {
        if (!doc.contains(key)) continue;
        json arr = json::array();
        for (const auto& e : doc[key])
            if (!(e.is_string() && e.get<std::string>() == "KHR_draco_mesh_compression")) arr.push_back(e);
        if (arr.empty()) doc.erase(key);
        else doc[key] = arr;
    }
}
}  // namespace

// Each Draco primitive's data: with new positions (normals and tangents
// turned), or at another quantization, encoded again; or written plain.
void Asset::Impl::write_draco(const WriteOptions& opt, Work& w) const {
    for (std::size_t b = 0; b < blobs.size(); ++b) {
        const DracoBlob& blob = blobs[b];
        const int s = source_of_blob(b);
        const bool changed = s >= 0 && !w.newpos[static_cast<std::size_t>(s)].empty();
        if (!changed && opt.draco_qp == 0 && !opt.no_draco) continue;
        draco::Mesh mesh;
        mesh.Copy(*blob.mesh);
        if (changed) {
            move_draco_positions(blob, s, mesh, opt, w);
            rotate_draco_normals(s, mesh, w);
        }
        if (opt.no_draco) decompress_draco(blob, s, mesh, w);
        else reencode_draco(blob, s, mesh, opt, w);
    }
    if (opt.no_draco && !w.decompress_views.empty()) drop_unused_draco_extension(w.doc);
}

// Buffer b laid out anew: its views in offset order (new views last), each
// 8-byte aligned, their offsets and lengths updated; a buffer whose views
// overlap, or that holds compressed meshopt data (addressed by the views'
// extensions), keeps its layout and gets the replaced views appended.
std::string Asset::Impl::lay_out_buffer(std::size_t b, const std::set<int>& drop_views, Work& w) const {
    json& views = w.doc["bufferViews"];
    const int input_views = doc.contains("bufferViews") ? static_cast<int>(doc["bufferViews"].size()) : 0;
    std::vector<int> vs;
    for (std::size_t i = 0; i < views.size(); ++i)
        if (views[i]["buffer"].get<std::size_t>() == b && !drop_views.count(static_cast<int>(i))) vs.push_back(static_cast<int>(i));
    std::stable_sort(vs.begin(), vs.end(), [&](int x, int y) {
        bool nx = w.view_replace.count(x) && x >= input_views;
        bool ny = w.view_replace.count(y) && y >= input_views;
        if (nx != ny) return ny;  // new views last
        return views[static_cast<std::size_t>(x)].value("byteOffset", 0ull) < views[static_cast<std::size_t>(y)].value("byteOffset", 0ull);
    });
    bool overlap = holds_meshopt_data(b);
    std::size_t end = 0;
    for (int i : vs) {
        if (i >= input_views) continue;
        std::size_t off = views[static_cast<std::size_t>(i)].value("byteOffset", 0ull);
        if (off < end) overlap = true;
        end = std::max(end, off + views[static_cast<std::size_t>(i)]["byteLength"].get<std::size_t>());
    }
    std::string o;
    if (overlap) o = w.buffers[b];  // keep the old layout, append the replaced views
    for (int i : vs) {
        json& v = views[static_cast<std::size_t>(i)];
        bool repl = w.view_replace.count(i) > 0;
        if (overlap && !repl) continue;
        std::string bytes = repl ? w.view_replace[i]
                                 : w.buffers[b].substr(v.value("byteOffset", 0ull), v["byteLength"].get<std::size_t>());
        while (o.size() % 8) o.push_back('\0');
        if (o.size() == 0) v.erase("byteOffset");
        else v["byteOffset"] = o.size();
        v["byteLength"] = bytes.size();
        o += bytes;
    }
    w.doc["buffers"][b]["byteLength"] = o.size();
    return o;
}

namespace {
// The dropped views removed, and every reference to a view renumbered.
void drop_views_and_renumber(json& doc, const std::set<int>& drop_views) {
    json& views = doc["bufferViews"];
    std::vector<long long> renum(views.size(), -1);
    json nv = json::array();
    for (std::size_t i = 0; i < views.size(); ++i)
        if (!drop_views.count(static_cast<int>(i))) {
            renum[i] = static_cast<long long>(nv.size());
            nv.push_back(views[i]);
        }
    views = nv;
    auto fix = [&](json& obj) {
        if (obj.is_object() && obj.contains("bufferView") && obj["bufferView"].is_number_integer())
            obj["bufferView"] = renum[obj["bufferView"].get<std::size_t>()];
    };
    if (doc.contains("accessors"))
        for (auto& a : doc["accessors"]) {
            fix(a);
            if (a.contains("sparse")) { fix(a["sparse"]["indices"]); fix(a["sparse"]["values"]); }
        }
    if (doc.contains("images"))
        for (auto& im : doc["images"]) fix(im);
    for (auto& m : doc["meshes"])
        for (auto& p : m["primitives"])
            if (p.contains("extensions") && p["extensions"].contains("KHR_draco_mesh_compression"))
                fix(p["extensions"]["KHR_draco_mesh_compression"]);
}
}  // namespace

// The new views appended to buffer 0 (made if the asset had none), and
// every buffer whose views changed laid out anew.
void Asset::Impl::lay_out_buffers(Work& w) const {
    json& views = w.doc["bufferViews"];
    std::set<int> drop_views(w.decompress_views.begin(), w.decompress_views.end());
    std::size_t nbuf = w.buffers.size();
    if (!w.new_views.empty() && nbuf == 0) {
        w.buffers.emplace_back();
        w.doc["buffers"] = json::array({json::object({{"byteLength", 0}})});
        nbuf = 1;
    }
    for (auto& nv : w.new_views) {
        json v = json::object({{"buffer", 0}, {"byteLength", nv.second.size()}});
        if (w.new_view_target.count(nv.first)) v["target"] = w.new_view_target[nv.first];
        views.push_back(v);
        w.view_replace[nv.first] = nv.second;
    }
    if (w.view_replace.empty() && drop_views.empty()) return;
    std::vector<std::string> out(nbuf);
    for (std::size_t b = 0; b < nbuf; ++b)
        if (!is_fallback(b)) out[b] = lay_out_buffer(b, drop_views, w);  // a fallback has no bytes of its own
    w.buffers = std::move(out);
    if (!drop_views.empty()) drop_views_and_renumber(w.doc, drop_views);
}

// A .glb: the JSON chunk, then (if any buffer has bytes) the BIN chunk,
// each padded to 4 bytes.
std::string Asset::Impl::serialise_glb(Work& w) const {
    std::vector<char> fallback(w.buffers.size());
    for (std::size_t b = 0; b < w.buffers.size(); ++b) fallback[b] = is_fallback(b);
    std::string bin = merge_glb_buffers(w.doc, w.buffers, fallback);
    bool bin_chunk = std::count(fallback.begin(), fallback.end(), 0) > 0;
    std::string js = w.doc.dump();
    while (js.size() % 4) js.push_back(' ');
    while (bin.size() % 4) bin.push_back('\0');
    std::uint32_t total = static_cast<std::uint32_t>(12 + 8 + js.size() + (bin_chunk ? 8 + bin.size() : 0));
    std::string out;
    out.reserve(total);
    auto u32 = [&](std::uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
    out += kGlbMagic;
    u32(kGlbVersion);
    u32(total);
    u32(static_cast<std::uint32_t>(js.size()));
    u32(kChunkJson);
    out += js;
    if (bin_chunk) {
        u32(static_cast<std::uint32_t>(bin.size()));
        u32(kChunkBin);
        out += bin;
    }
    return out;
}

// A .gltf: each buffer a data: URI, or (given external_stem) the buffers
// that were external files written beside it as side files.
std::string Asset::Impl::serialise_gltf(Work& w, const std::string* external_stem,
                                        std::vector<std::pair<std::string, std::string>>* side_files) const {
    json& jb = w.doc["buffers"];
    std::size_t nexternal = 0;
    for (std::size_t b = 0; b < w.buffers.size(); ++b)
        if (external_stem && b < buffer_kind.size() && buffer_kind[b] == 2) ++nexternal;
    std::size_t ext_i = 0;
    for (std::size_t b = 0; b < w.buffers.size(); ++b) {
        if (is_fallback(b)) continue;  // stays without bytes or uri
        jb[b]["byteLength"] = w.buffers[b].size();
        if (external_stem && b < buffer_kind.size() && buffer_kind[b] == 2) {
            std::string name = *external_stem + (nexternal > 1 ? "_" + std::to_string(ext_i) : "") + ".bin";
            ++ext_i;
            std::size_t k = name.find_last_of('/');
            jb[b]["uri"] = k == std::string::npos ? name : name.substr(k + 1);
            side_files->push_back({name, w.buffers[b]});
        } else {
            jb[b]["uri"] = "data:application/octet-stream;base64," + base64_encode(w.buffers[b]);
        }
    }
    return w.doc.dump(2);
}

std::string Asset::Impl::encode(const std::vector<std::vector<double>>& positions, Format format,
                                const WriteOptions& opt, WriteStats* stats_out,
                                const std::string* external_stem,
                                std::vector<std::pair<std::string, std::string>>* side_files) const {
    check_write(positions, opt);
    Work w;
    w.doc = doc;
    w.buffers = buffers;
    map_to_stored(positions, w);
    write_plain_positions(w);
    rotate_plain_normals(w);
    write_draco(opt, w);
    recompress_meshopt(w.doc, w.buffers);
    lay_out_buffers(w);
    if (stats_out) *stats_out = w.stats;
    return format == Format::glb ? serialise_glb(w) : serialise_gltf(w, external_stem, side_files);
}

std::string Asset::encode(const std::vector<std::vector<double>>& positions, Format format,
                          const WriteOptions& options, WriteStats* stats) const {
    return impl_->encode(positions, format, options, stats, nullptr, nullptr);
}

std::vector<std::pair<std::string, std::string>> Asset::encode_files(
    const std::string& path, const std::vector<std::vector<double>>& positions, const WriteOptions& options,
    WriteStats* stats) const {
    Format f = format_for(path);
    std::vector<std::pair<std::string, std::string>> files;
    std::string stem = dirname_of(path) + stem_of(path);
    std::string bytes = impl_->encode(positions, f, options, stats, f == Format::gltf ? &stem : nullptr, &files);
    files.emplace_back(path, std::move(bytes));
    return files;
}

void Asset::write_file(const std::string& path, const std::vector<std::vector<double>>& positions,
                       const WriteOptions& options, WriteStats* stats) const {
    io::OutputSet out(options.overwrite);
    for (const std::string& s : source_files()) out.protect(s);
    for (const auto& file : encode_files(path, positions, options, stats)) out.stage(file.first, file.second);
    out.publish();
}

}  // namespace gltf
}  // namespace meshmark
