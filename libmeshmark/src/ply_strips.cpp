// PLY triangle strips (see ply_strips.hpp). A small reader of its own: the
// header, then every element in order (ascii tokens or binary records of
// either endianness), keeping where each vertex's x, y, z are in the file so
// that writing replaces exactly those bytes.
#include "ply_strips.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>

#include "input_guard.hpp"
#include "meshmark/io.hpp"
#include "meshmark/meshmark.hpp"

namespace meshmark {
namespace io {
namespace ply {

namespace {

int size_of(Type t) {
    switch (t) {
        case Type::i8: case Type::u8: return 1;
        case Type::i16: case Type::u16: return 2;
        case Type::i32: case Type::u32: case Type::f32: return 4;
        case Type::f64: return 8;
    }
    return 0;
}

bool is_float(Type t) { return t == Type::f32 || t == Type::f64; }
bool is_unsigned(Type t) { return t == Type::u8 || t == Type::u16 || t == Type::u32; }

const char* type_name(Type t) {
    switch (t) {
        case Type::i8: return "char";
        case Type::u8: return "uchar";
        case Type::i16: return "short";
        case Type::u16: return "ushort";
        case Type::i32: return "int";
        case Type::u32: return "uint";
        case Type::f32: return "float";
        case Type::f64: return "double";
    }
    return "?";
}

bool parse_type(const std::string& s, Type& t) {
    static const struct { const char* name; Type t; } names[] = {
        {"char", Type::i8},    {"int8", Type::i8},     {"uchar", Type::u8},    {"uint8", Type::u8},
        {"short", Type::i16},  {"int16", Type::i16},   {"ushort", Type::u16},  {"uint16", Type::u16},
        {"int", Type::i32},    {"int32", Type::i32},   {"uint", Type::u32},    {"uint32", Type::u32},
        {"float", Type::f32},  {"float32", Type::f32}, {"double", Type::f64},  {"float64", Type::f64}};
    for (const auto& n : names)
        if (s == n.name) { t = n.t; return true; }
    return false;
}

double max_unsigned(Type t) {
    return t == Type::u8 ? 255.0 : t == Type::u16 ? 65535.0 : 4294967295.0;
}

double max_signed(Type t) {
    return t == Type::i8 ? 127.0 : t == Type::i16 ? 32767.0 : 2147483647.0;
}

bool host_little() {
    const std::uint16_t one = 1;
    std::uint8_t b;
    std::memcpy(&b, &one, 1);
    return b == 1;
}

struct Prop {
    std::string name;
    bool list = false;
    Type count_type = Type::u8;
    Type type = Type::f32;
};

struct Elem {
    std::string name;
    std::uint64_t count = 0;
    std::vector<Prop> props;
};

[[noreturn]] void fail(const std::string& path, const std::string& what) {
    throw Error(Status::invalid_mesh, path + ": " + what);
}

std::vector<std::string> words(const std::string& line) {
    std::vector<std::string> w;
    std::size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
        std::size_t j = i;
        while (j < line.size() && !std::isspace(static_cast<unsigned char>(line[j]))) ++j;
        if (j > i) w.push_back(line.substr(i, j - i));
        i = j;
    }
    return w;
}

// Which value is being read, for messages (built only when one is needed).
struct Where {
    const std::string& elem;
    std::uint64_t index;
    const std::string& prop;
    std::string str() const { return elem + " " + std::to_string(index) + " (property " + prop + ")"; }
};

// The data after the header, read value by value.
class Cursor {
public:
    Cursor(const StripFile& f, std::size_t pos) : f_(f), s_(f.bytes), pos_(pos) {
        swap_ = f.format != StripFile::Format::ascii &&
                ((f.format == StripFile::Format::binary_le) != host_little());
    }
    bool ascii() const { return f_.format == StripFile::Format::ascii; }
    std::size_t pos() const { return pos_; }
    std::size_t remaining() const { return s_.size() - pos_; }

    // The next value as a double; at/len: where it is (ascii: the token).
    double value(Type t, const Where& where, std::uint64_t* at = nullptr, std::uint32_t* len = nullptr) {
        return ascii() ? ascii_value(t, where, at, len) : binary_value(t, where, at);
    }

    [[noreturn]] void truncated(const std::string& where) const {
        fail(f_.path, "file is truncated: the data ends in " + where);
    }
    std::string line_of(std::size_t at) const {
        return "line " + std::to_string(1 + std::count(s_.begin(), s_.begin() + static_cast<std::ptrdiff_t>(at), '\n'));
    }

private:
    double binary_value(Type t, const Where& where, std::uint64_t* at) {
        const int n = size_of(t);
        if (remaining() < static_cast<std::size_t>(n)) truncated(where.str());
        unsigned char b[8];
        std::memcpy(b, s_.data() + pos_, n);
        if (swap_) std::reverse(b, b + n);
        if (at) *at = pos_;
        pos_ += n;
        switch (t) {
            case Type::i8: { std::int8_t v; std::memcpy(&v, b, 1); return v; }
            case Type::u8: return b[0];
            case Type::i16: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
            case Type::u16: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
            case Type::i32: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
            case Type::u32: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
            case Type::f32: { float v; std::memcpy(&v, b, 4); return v; }
            case Type::f64: { double v; std::memcpy(&v, b, 8); return v; }
        }
        return 0;
    }

    double ascii_value(Type t, const Where& where, std::uint64_t* at, std::uint32_t* len) {
        while (pos_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[pos_]))) ++pos_;
        if (pos_ >= s_.size()) truncated(where.str());
        std::size_t end = pos_;
        while (end < s_.size() && !std::isspace(static_cast<unsigned char>(s_[end]))) ++end;
        const std::string tok = s_.substr(pos_, end - pos_);
        char* e = nullptr;
        double v;
        if (is_float(t)) {
            v = std::strtod(tok.c_str(), &e);
            if (t == Type::f32) v = static_cast<float>(v);  // what a float property holds
        } else {
            v = static_cast<double>(std::strtoll(tok.c_str(), &e, 10));
        }
        if (e == tok.c_str() || *e)
            fail(f_.path, line_of(pos_) + ": '" + tok.substr(0, 40) + "' is not " + (is_float(t) ? "a number" : "an integer") +
                              " (" + type_name(t) + " in " + where.str() + ")");
        if (at) *at = pos_;
        if (len) *len = static_cast<std::uint32_t>(end - pos_);
        pos_ = end;
        return v;
    }

    const StripFile& f_;
    const std::string& s_;
    std::size_t pos_;
    bool swap_ = false;
};

bool is_index_list(const Prop& p) {
    return p.list && (p.name == "vertex_indices" || p.name == "vertex_index");
}


// A number from the file as it was read, for an error message (never cast:
// 9e18, 7e83 and NaN do not fit an integer).
std::string as_read(double v) {
    char text[32];
    std::snprintf(text, sizeof text, "%.17g", v);
    return text;
}

// The header: the format (into f), the elements with their properties, and
// where the data starts (data). Counts are checked against the limits.
std::vector<Elem> read_header(StripFile& f, const Limits& limits, std::size_t& data) {
    const std::string& path = f.path;
    const std::string& s = f.bytes;
    std::vector<Elem> elems;
    std::size_t pos = 0;
    int lineno = 0;
    bool have_format = false;
    while (pos < s.size()) {
        std::size_t nl = s.find('\n', pos);
        if (nl == std::string::npos) break;
        std::string line = s.substr(pos, nl - pos);
        pos = nl + 1;
        ++lineno;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        std::vector<std::string> w = words(line);
        auto bad = [&](const std::string& what) { fail(path, "PLY header line " + std::to_string(lineno) + ": " + what); };
        if (lineno == 1) {
            if (w.size() != 1 || w[0] != "ply") bad("does not start with 'ply'");
            continue;
        }
        if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
        if (w[0] == "format") {
            if (w.size() != 3 || std::strtod(w[2].c_str(), nullptr) != 1.0 || w[2].find_first_not_of("0123456789.") != std::string::npos)
                bad("the format line must be 'format ascii|binary_little_endian|binary_big_endian 1.0'");
            if (w[1] == "ascii") f.format = StripFile::Format::ascii;
            else if (w[1] == "binary_little_endian") f.format = StripFile::Format::binary_le;
            else if (w[1] == "binary_big_endian") f.format = StripFile::Format::binary_be;
            else bad("unknown format '" + guard::printable(w[1]) + "'");
            have_format = true;
        } else if (w[0] == "element") {
            if (w.size() != 3) bad("element line needs a name and a count");
            char* e = nullptr;
            errno = 0;
            long long n = std::strtoll(w[2].c_str(), &e, 10);
            if (*e || n < 0 || errno == ERANGE) bad("element " + guard::printable(w[1]) + " has an invalid count '" + guard::printable(w[2]) + "'");
            if (w[1] == "vertex") guard::at_most(static_cast<std::uint64_t>(n), limits.max_vertices, "max_vertices", path + ": the PLY header's vertex count");
            if (w[1] == "face" || w[1] == "tristrips") {
                guard::at_most(static_cast<std::uint64_t>(n), limits.max_faces, "max_faces", path + ": the PLY header's " + w[1] + " count");
                f.has_tristrips |= w[1] == "tristrips";
                f.faces_first |= std::none_of(elems.begin(), elems.end(), [](const Elem& x) { return x.name == "vertex"; });
            }
            elems.push_back(Elem{w[1], static_cast<std::uint64_t>(n), {}});
        } else if (w[0] == "property") {
            if (elems.empty()) bad("property before any element");
            Prop p;
            if (w.size() == 5 && w[1] == "list") {
                p.list = true;
                if (!parse_type(w[2], p.count_type) || is_float(p.count_type)) bad("invalid list count type '" + guard::printable(w[2].substr(0, 40)) + "'");
                if (!parse_type(w[3], p.type)) bad("unknown type '" + guard::printable(w[3].substr(0, 40)) + "'");
                p.name = w[4];
            } else if (w.size() == 3) {
                if (!parse_type(w[1], p.type)) bad("unknown type '" + guard::printable(w[1].substr(0, 40)) + "'");
                p.name = w[2];
            } else {
                bad("malformed property line '" + guard::printable(line.substr(0, 80)) + "'");
            }
            elems.back().props.push_back(p);
        } else if (w[0] == "end_header") {
            if (!have_format) fail(path, "PLY header has no format line");
            data = pos;
            return elems;
        } else {
            bad("unknown keyword '" + guard::printable(w[0].substr(0, 40)) + "'");
        }
    }
    fail(path, "PLY header is truncated (no end_header)");
}

// The element data as read: the vertex count, each face's index list and
// its size, each strip's values (-1 restarts) with the element number of each.
struct RawLists {
    std::uint64_t nv = 0;
    std::vector<double> strip_idx, face_idx;
    std::vector<std::size_t> strip_elem;
    std::vector<std::uint32_t> face_sizes;
};

// The data of every element: the vertices' positions and where each
// coordinate is stored into f, the face and strip lists into raw.
void read_data(StripFile& f, const std::vector<Elem>& elems, std::size_t data, const Limits& limits, RawLists& raw) {
    const std::string& path = f.path;
    Cursor c(f, data);
    bool have_vertices = false;
    std::uint64_t& nv = raw.nv;
    std::vector<double>& strip_idx = raw.strip_idx;
    std::vector<double>& face_idx = raw.face_idx;
    std::vector<std::size_t>& strip_elem = raw.strip_elem;
    std::vector<std::uint32_t>& face_sizes = raw.face_sizes;
    for (const Elem& el : elems) {
        const bool vertex = el.name == "vertex", strips = el.name == "tristrips", faces = el.name == "face";
        int xyz_prop[3] = {-1, -1, -1};
        const Prop* list = nullptr;
        if (vertex) {
            if (have_vertices) fail(path, "PLY header declares two vertex elements");
            have_vertices = true;
            nv = el.count;
            for (std::size_t k = 0; k < el.props.size(); ++k) {
                const Prop& p = el.props[k];
                int which = p.name == "x" ? 0 : p.name == "y" ? 1 : p.name == "z" ? 2 : -1;
                if (which >= 0 && !p.list) { xyz_prop[which] = static_cast<int>(k); f.xyz_type[which] = p.type; }
            }
            for (int k = 0; k < 3; ++k)
                if (xyz_prop[k] < 0) fail(path, std::string("the vertex element has no scalar property ") + "xyz"[k]);
            // ascii: 2 characters per value at least; binary: the record size
            std::size_t min_record = 0;
            for (const Prop& p : el.props) min_record += c.ascii() ? 2 : static_cast<std::size_t>(p.list ? size_of(p.count_type) : size_of(p.type));
            if (min_record && el.count > (c.remaining() + 1) / min_record)
                c.truncated("the vertex element (" + std::to_string(el.count) + " vertices declared, " +
                            std::to_string(c.remaining()) + " bytes left)");
            f.positions.resize(3 * el.count);
            f.xyz_at.resize(3 * el.count);
            if (c.ascii()) f.xyz_len.resize(3 * el.count);
        } else if (strips || faces) {
            for (const Prop& p : el.props)
                if (is_index_list(p)) { list = &p; break; }
            if (!list) {
                int lists = 0;
                for (const Prop& p : el.props) lists += p.list;
                if (lists == 1)
                    for (const Prop& p : el.props)
                        if (p.list) list = &p;
            }
            if (!list) fail(path, "the " + el.name + " element has no vertex_indices list property");
            if (is_float(list->type)) fail(path, "the " + el.name + " element's vertex indices are of a floating-point type");
        }
        for (std::uint64_t i = 0; !el.props.empty() && i < el.count; ++i) {
            for (std::size_t k = 0; k < el.props.size(); ++k) {
                const Prop& p = el.props[k];
                const Where where{el.name, i, p.name};
                if (!p.list) {
                    std::uint64_t at = 0;
                    std::uint32_t len = 0;
                    double v = c.value(p.type, where, &at, &len);
                    if (vertex) {
                        for (int q = 0; q < 3; ++q)
                            if (xyz_prop[q] == static_cast<int>(k)) {
                                if (!std::isfinite(v)) fail(path, "vertex " + std::to_string(i) + " has a non-finite coordinate");
                                f.positions[3 * i + q] = v;
                                f.xyz_at[3 * i + q] = at;
                                if (c.ascii()) f.xyz_len[3 * i + q] = len;
                            }
                    }
                    continue;
                }
                double n = c.value(p.count_type, where);
                if (n < 0 || n != std::floor(n) || (is_unsigned(p.count_type) && n > max_unsigned(p.count_type)) ||
                    (!is_unsigned(p.count_type) && n > max_signed(p.count_type)))
                    fail(path, where.str() + ": invalid list length " + as_read(n) +
                                   " for its count type " + type_name(p.count_type));
                const std::uint64_t count = static_cast<std::uint64_t>(n);
                if (&p == list && faces)
                    guard::at_most(count, limits.max_polygon_vertices, "max_polygon_vertices",
                                   path + ": " + where.str() + ": the face's vertex count");
                const std::size_t per = c.ascii() ? 2 : static_cast<std::size_t>(size_of(p.type));
                if (count > c.remaining() / per)
                    c.truncated(where.str() + ": a list of " + std::to_string(count) + " values is declared (" +
                                (c.ascii() ? "at least " + std::to_string(2 * count) + " characters"
                                           : std::to_string(count * per) + " bytes") +
                                "), " + std::to_string(c.remaining()) + " are left");
                const bool keep = &p == list;
                if (keep && strips) { strip_idx.reserve(strip_idx.size() + count + 1); }
                for (std::uint64_t j = 0; j < count; ++j) {
                    double v = c.value(p.type, where);
                    if (!keep) continue;
                    if (is_unsigned(p.type) && v == max_unsigned(p.type)) v = -1;  // restart in an unsigned list
                    if (strips) { strip_idx.push_back(v); strip_elem.push_back(static_cast<std::size_t>(i)); }
                    else face_idx.push_back(v);
                }
                if (keep && strips) { strip_idx.push_back(-1); strip_elem.push_back(static_cast<std::size_t>(i)); }  // elements do not share a strip
                if (keep && faces) face_sizes.push_back(static_cast<std::uint32_t>(count));
            }
        }
    }
    if (!have_vertices) fail(path, "PLY header declares no vertex element");
    if (nv == 0) fail(path, "no vertices");
    if (nv > std::numeric_limits<std::uint32_t>::max()) fail(path, "too many vertices");
}

// A list value as a vertex index, refused where out of range.
std::uint32_t vertex_index(const std::string& path, double v, std::uint64_t nv, const std::string& where) {
    if (!(v >= 0 && v < static_cast<double>(nv)))  // NaN included
        fail(path, where + " refers to vertex " + as_read(v) + ", out of range (" + std::to_string(nv) + " vertices)");
    return static_cast<std::uint32_t>(v);
}

// The faces, fan-triangulated.
void triangulate_faces(StripFile& f, const RawLists& raw, const Limits& limits) {
    const std::string& path = f.path;
    std::size_t at = 0;
    for (std::size_t q = 0; q < raw.face_sizes.size(); ++q) {
        const std::uint32_t n = raw.face_sizes[q];
        if (n < 3) fail(path, "face " + std::to_string(q) + " has fewer than 3 vertices");
        const std::string where = "face " + std::to_string(q);
        std::uint32_t v0 = vertex_index(path, raw.face_idx[at], raw.nv, where);
        for (std::uint32_t k = 1; k + 1 < n; ++k) {
            const std::uint32_t b = vertex_index(path, raw.face_idx[at + k], raw.nv, where);
            const std::uint32_t c = vertex_index(path, raw.face_idx[at + k + 1], raw.nv, where);
            f.triangles.insert(f.triangles.end(), {v0, b, c});
            guard::at_most(f.triangles.size() / 3, limits.max_faces, "max_faces", path + ": the triangle count");
        }
        at += n;
    }
}

// The triangle strips, each element's list a strip of its own (restarts at
// -1), odd triangles wound the other way; degenerate ones counted.
void triangulate_strips(StripFile& f, const RawLists& raw) {
    const std::string& path = f.path;
    std::uint32_t s0 = 0, s1 = 0;
    std::size_t in_strip = 0, entry = 0, last_elem = static_cast<std::size_t>(-1);
    for (std::size_t k = 0; k < raw.strip_idx.size(); ++k) {
        if (raw.strip_elem[k] != last_elem) { last_elem = raw.strip_elem[k]; entry = 0; }
        const double v = raw.strip_idx[k];
        if (v == -1) {
            in_strip = 0;
            ++entry;
            continue;
        }
        const std::uint32_t i = vertex_index(path, v, raw.nv, "tristrips " + std::to_string(raw.strip_elem[k]) + ", entry " + std::to_string(entry));
        ++entry;
        if (in_strip == 0) ++f.strips;
        if (in_strip >= 2) {
            std::uint32_t a = s0, b = s1;
            if ((in_strip - 2) % 2 == 1) std::swap(a, b);  // odd triangles of a strip are wound the other way
            if (a == b || b == i || a == i) ++f.degenerate;
            else f.triangles.insert(f.triangles.end(), {a, b, i});
        }
        s0 = s1;
        s1 = i;
        ++in_strip;
    }
}

}  // namespace

StripFile read(const std::string& path, std::string bytes, const Limits& limits) {
    StripFile f;
    f.path = path;
    f.bytes = std::move(bytes);
    std::size_t data = 0;
    const std::vector<Elem> elems = read_header(f, limits, data);
    RawLists raw;
    read_data(f, elems, data, limits, raw);
    triangulate_faces(f, raw, limits);
    triangulate_strips(f, raw);
    if (f.triangles.empty()) fail(path, "no faces (the triangle strips hold no non-degenerate triangle)");
    guard::at_most(f.triangles.size() / 3, limits.max_faces, "max_faces", path + ": the triangle count");
    return f;
}

std::string rewrite(const StripFile& f, const double* positions) {
    const std::size_t nv = f.positions.size() / 3;
    for (int k = 0; k < 3; ++k)
        if (!is_float(f.xyz_type[k]))
            throw Error(Status::invalid_argument,
                        f.path + ": its PLY vertex coordinates are of type " + type_name(f.xyz_type[k]) +
                            ", which cannot hold the new positions: write another format (.obj, .off, .stl)");
    if (f.format != StripFile::Format::ascii) {
        std::string out = f.bytes;
        const bool swap = (f.format == StripFile::Format::binary_le) != host_little();
        for (std::size_t i = 0; i < 3 * nv; ++i) {
            unsigned char b[8];
            const int k = static_cast<int>(i % 3);
            int n;
            if (f.xyz_type[k] == Type::f32) {
                float v = static_cast<float>(positions[i]);
                std::memcpy(b, &v, 4);
                n = 4;
            } else {
                std::memcpy(b, &positions[i], 8);
                n = 8;
            }
            if (swap) std::reverse(b, b + n);
            std::memcpy(&out[f.xyz_at[i]], b, n);
        }
        return out;
    }
    std::string out;
    out.reserve(f.bytes.size() + f.bytes.size() / 4);
    std::size_t copied = 0;
    char buf[64];
    for (std::size_t v = 0; v < nv; ++v) {
        int order[3] = {0, 1, 2};  // the coordinates in the order the file has them
        std::sort(order, order + 3, [&](int a, int b) { return f.xyz_at[3 * v + a] < f.xyz_at[3 * v + b]; });
        for (int q : order) {
            const std::size_t i = 3 * v + q;
            out.append(f.bytes, copied, f.xyz_at[i] - copied);
            if (f.xyz_type[q] == Type::f32) std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(static_cast<float>(positions[i])));
            else std::snprintf(buf, sizeof buf, "%.17g", positions[i]);
            out += buf;
            copied = f.xyz_at[i] + f.xyz_len[i];
        }
    }
    out.append(f.bytes, copied, std::string::npos);
    return out;
}

}  // namespace ply
}  // namespace io
}  // namespace meshmark
