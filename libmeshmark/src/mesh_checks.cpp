// Checks of OBJ, OFF and STL files before OpenMesh reads them (mesh_checks.hpp).
#include "mesh_checks.hpp"

#include <cerrno>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <vector>

#include "input_guard.hpp"

namespace meshmark {
namespace io {

namespace {

// The lines of a text, one at a time, without copying it.
// The blanks OpenMesh's OBJ reader skips between words (a stream's whitespace).
bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

class Lines {
public:
    explicit Lines(const std::string& text) : s_(text) {}
    bool next(std::string& line) {
        if (pos_ >= s_.size()) return false;
        std::size_t end = s_.find('\n', pos_);
        if (end == std::string::npos) end = s_.size();
        // leading " \t\r" skipped as OpenMesh's OBJ reader trims them (" v 1 2 3" is a vertex)
        std::size_t first = pos_;
        while (first < end && (s_[first] == ' ' || s_[first] == '\t' || s_[first] == '\r')) ++first;
        line.assign(s_, first, end - first);
        if (!line.empty() && line.back() == '\r') line.pop_back();
        start_ = first;
        pos_ = end + 1;
        ++number_;
        return true;
    }
    long number() const { return number_; }
    std::size_t start() const { return start_; }  // offset of the current line

private:
    const std::string& s_;
    std::size_t pos_ = 0, start_ = 0;
    long number_ = 0;
};

std::vector<std::string> tokens(const std::string& line) {
    std::vector<std::string> out;
    std::size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && is_blank(line[i])) ++i;
        std::size_t j = i;
        while (j < line.size() && !is_blank(line[j])) ++j;
        if (j > i) out.push_back(line.substr(i, j - i));
        i = j;
    }
    return out;
}

// A whole token as an integer.
bool to_long(const std::string& tok, long long& v) {
    char* end = nullptr;
    errno = 0;
    v = std::strtoll(tok.c_str(), &end, 10);
    return end != tok.c_str() && *end == '\0' && errno == 0;
}

// The leading number of a token (an OBJ index "12/4/7" reads 12).
bool leading_long(const std::string& tok, long long& v) {
    char* end = nullptr;
    errno = 0;
    v = std::strtoll(tok.c_str(), &end, 10);
    return end != tok.c_str() && errno == 0 && (*end == '\0' || *end == '/');
}

}  // namespace

namespace {
// Reads n numbers of an OBJ line from c as OpenMesh's stream reads floats: each
// a whole decimal word (no hex, no trailing letters, finite, within float range),
// so that OpenMesh reads every line we counted. Moves c past them; returns "" or why not.
std::string obj_numbers(const char*& c, int n, double lo = -FLT_MAX, double hi = FLT_MAX) {
    for (int k = 0; k < n; ++k) {
        while (is_blank(*c)) ++c;
        const char* word = c;
        while (*c && !is_blank(*c)) ++c;
        if (word == c) return "has fewer than " + std::to_string(n) + " numbers";
        const std::string w(word, c);
        char* end = nullptr;
        const double d = std::strtod(w.c_str(), &end);
        if (*end || w.find_first_of("xX") != std::string::npos)
            return "has '" + guard::printable(w.substr(0, 40)) + "', which is not a decimal number";
        if (!std::isfinite(d)) return "has a non-finite number '" + guard::printable(w.substr(0, 40)) + "'";
        if (!(d >= lo && d <= hi)) {
            char range[64];
            std::snprintf(range, sizeof range, "[%g, %g]", lo, hi);
            return "has " + guard::printable(w.substr(0, 40)) + ", outside " + range + " (OpenMesh reads floats)";
        }
    }
    return "";
}

// OpenMesh reads the words after a vertex's x y z as a colour in [0, 1] and
// casts it to 8 bits, which is undefined outside that range: a tail with any
// other word is blanked in OpenMesh's copy (the vertex then has no colour; the
// document keeps its own text). tail points into the line, at offset in out.
void blank_bad_colour(std::string& out, std::size_t offset, const char* tail) {
    int words = 0;
    for (const char* c = tail; *c;) {
        while (is_blank(*c)) ++c;
        if (*c) { ++words; while (*c && !is_blank(*c)) ++c; }
    }
    const char* c = tail;
    if (obj_numbers(c, words, 0.0, 1.0).empty()) return;
    for (std::size_t k = offset; k < out.size() && out[k] != '\n'; ++k) out[k] = ' ';  // a '\r' inside is a blank to OpenMesh
}
}  // namespace

std::string checked_obj(const std::string& path, const std::string& text, const Limits& limits) {
    std::string out = text;
    Lines lines(text);
    std::string line;
    std::uint64_t nv = 0, triangles = 0;
    auto bad = [&](const std::string& what) {
        throw Error(Status::invalid_mesh, path + ":" + std::to_string(lines.number()) + ": " + what);
    };
    while (lines.next(line)) {
        if (line.size() < 2 || is_blank(line[0])) continue;  // OpenMesh skips a line that starts with \f or \v
        std::size_t kw = 0;  // the keyword: the first word, as OpenMesh reads it
        while (kw < line.size() && !is_blank(line[kw])) ++kw;
        const std::string keyword = line.substr(0, kw);
        if (keyword == "mtllib") {
            std::memset(&out[lines.start()], ' ', line.size());  // same lines, no material library
            out[lines.start()] = '#';
            continue;
        }
        const bool face = keyword == "f";
        if (keyword == "vc") {  // OpenMesh's own vertex-colour line: the same 8-bit cast
            blank_bad_colour(out, lines.start(), line.c_str() + kw);
            continue;
        }
        if (keyword == "vt" || keyword == "vn") {
            const char* c = line.c_str() + kw;
            const std::string why = obj_numbers(c, keyword == "vt" ? 2 : 3);
            if (!why.empty()) bad((keyword == "vt" ? "texture coordinate " : "normal ") + why);
        } else if (keyword == "v") {
            const char* c = line.c_str() + kw;
            const std::string why = obj_numbers(c, 3);
            if (!why.empty()) bad("vertex " + std::to_string(nv) + " " + why);
            blank_bad_colour(out, lines.start() + static_cast<std::size_t>(c - line.c_str()), c);
            ++nv;
            guard::at_most(nv, limits.max_vertices, "max_vertices", path + ":" + std::to_string(lines.number()) + ": the vertex count");
        } else if (face) {
            std::vector<std::string> toks = tokens(line.substr(kw));
            guard::at_most(toks.size(), limits.max_polygon_vertices, "max_polygon_vertices",
                           path + ":" + std::to_string(lines.number()) + ": the face's vertex count");
            if (toks.size() < 3) bad("face has fewer than 3 vertices");
            for (const std::string& tok : toks) {
                long long idx = 0;
                if (!leading_long(tok, idx)) bad("face has a non-numeric vertex index '" + guard::printable(tok.substr(0, 40)) + "'");
                long long resolved = idx < 0 ? static_cast<long long>(nv) + idx : idx - 1;
                if (idx == 0 || resolved < 0 || resolved >= static_cast<long long>(nv))
                    bad("face refers to vertex " + std::to_string(idx) + " but only " + std::to_string(nv) + " vertices precede it");
            }
            triangles += toks.size() - 2;
            guard::at_most(triangles, limits.max_faces, "max_faces", path + ":" + std::to_string(lines.number()) + ": the triangle count");
        }
    }
    return out;
}

namespace {
// The vertices of an OFF file (with normals for the N variants).
void read_off_vertices(long long nv, bool with_normals, OffFile& off,
                       const std::function<bool(std::vector<std::string>&)>& next_tokens,
                       const std::function<void(const std::string&)>& bad) {
    std::vector<std::string> toks;
    const std::size_t needed = with_normals ? 6 : 3;
    off.positions.reserve(3 * static_cast<std::size_t>(nv));
    for (long long v = 0; v < nv; ++v) {
        if (!next_tokens(toks)) bad("file is truncated: " + std::to_string(v) + " of " + std::to_string(nv) + " vertices");
        if (toks.size() < 3) bad("vertex " + std::to_string(v) + " has fewer than 3 coordinates");
        if (toks.size() < needed) bad("vertex " + std::to_string(v) + " has no normal (the header says NOFF)");
        for (std::size_t k = 0; k < needed; ++k) {
            char* end = nullptr;
            const char* tok = toks[k].c_str();
            double d = std::strtod(tok, &end);
            if (*end != '\0') bad("vertex " + std::to_string(v) + " has a coordinate that is not a number");
            if (!std::isfinite(d)) bad("vertex " + std::to_string(v) + " has a non-finite coordinate");
            // single precision, as OpenMesh reads OFF
            (k < 3 ? off.positions : off.normals).push_back(std::strtof(tok, nullptr));
        }
    }
}

// The faces of an OFF file: each a count, then that many vertex indices.
void read_off_faces(long long nv, long long nf, const std::string& path, const Limits& limits, OffFile& off,
                    const std::function<bool(std::vector<std::string>&)>& next_tokens,
                    const std::function<void(const std::string&)>& bad, const std::function<long()>& line_number) {
    std::vector<std::string> toks;
    std::uint64_t triangles = 0;
    for (long long q = 0; q < nf; ++q) {
        if (!next_tokens(toks)) bad("file is truncated: " + std::to_string(q) + " of " + std::to_string(nf) + " faces");
        long long n = 0;
        if (!to_long(toks[0], n) || n < 3) bad("face " + std::to_string(q) + " does not start with a corner count of 3 or more");
        guard::at_most(static_cast<std::uint64_t>(n), limits.max_polygon_vertices, "max_polygon_vertices",
                       path + ":" + std::to_string(line_number()) + ": face " + std::to_string(q) + "'s vertex count");
        if (toks.size() < static_cast<std::size_t>(n) + 1) bad("face " + std::to_string(q) + " has fewer indices than its count");
        for (long long k = 1; k <= n; ++k) {
            long long idx = 0;
            if (!to_long(toks[static_cast<std::size_t>(k)], idx) || idx < 0 || idx >= nv)
                bad("face " + std::to_string(q) + " refers to vertex '" + guard::printable(toks[static_cast<std::size_t>(k)].substr(0, 40)) +
                    "' of " + std::to_string(nv));
            off.corners.push_back(static_cast<std::uint32_t>(idx));
        }
        off.sizes.push_back(static_cast<std::uint32_t>(n));
        triangles += static_cast<std::uint64_t>(n) - 2;
        guard::at_most(triangles, limits.max_faces, "max_faces", path + ": the triangle count");
    }
}
}  // namespace

OffFile read_off(const std::string& path, const std::string& text, const Limits& limits) {
    Lines lines(text);
    std::string line;
    auto bad = [&](const std::string& what) {
        throw Error(Status::invalid_mesh, path + ":" + std::to_string(lines.number()) + ": " + what);
    };
    // The next line holding something other than a comment, as tokens.
    auto next_tokens = [&](std::vector<std::string>& toks) {
        while (lines.next(line)) {
            std::size_t hash = line.find('#');
            if (hash != std::string::npos) line.erase(hash);
            toks = tokens(line);
            if (!toks.empty()) return true;
        }
        return false;
    };
    std::vector<std::string> toks;
    if (!next_tokens(toks)) bad("OFF file has no header");
    std::size_t first = 0;
    bool with_normals = false;
    const std::string& key = toks[0];
    if (key.size() >= 3 && key.compare(key.size() - 3, 3, "OFF") == 0) {
        const std::string prefix = key.substr(0, key.size() - 3);
        for (const char* allowed : {"", "C", "N", "NC", "CN", "ST", "STC", "STN", "STNC", "STCN"}) {
            if (prefix == allowed) { first = 1; break; }
        }
        if (first == 0) bad("OFF variant '" + guard::printable(key.substr(0, 40)) + "' is not supported (4D and nD OFF are not meshes of 3D points)");
        if (toks.size() > 1 && toks[1] == "BINARY") bad("binary OFF is not supported");
        with_normals = prefix.find('N') != std::string::npos;
    }
    std::vector<std::string> counts(toks.begin() + static_cast<std::ptrdiff_t>(first), toks.end());
    if (counts.empty() && !next_tokens(counts)) bad("OFF header is incomplete (no vertex and face counts)");
    long long nv = 0, nf = 0;
    if (counts.size() < 2 || !to_long(counts[0], nv) || !to_long(counts[1], nf)) bad("OFF header has no vertex and face counts");
    if (nv <= 0 || nf < 0) bad("OFF header has invalid counts");
    guard::at_most(static_cast<std::uint64_t>(nv), limits.max_vertices, "max_vertices", path + ": the OFF header's vertex count");
    guard::at_most(static_cast<std::uint64_t>(nf), limits.max_faces, "max_faces", path + ": the OFF header's face count");
    OffFile off;
    read_off_vertices(nv, with_normals, off, next_tokens, bad);
    read_off_faces(nv, nf, path, limits, off, next_tokens, bad, [&] { return lines.number(); });
    return off;
}

namespace {
// Every "vertex x y z" line of an ASCII STL holds three finite numbers
// (OpenMesh's reader would take a "nan" as 0 and go on).
void check_ascii_stl_vertices(const std::string& path, const std::string& text) {
    Lines lines(text);
    std::string line;
    while (lines.next(line)) {
        std::size_t at = line.find_first_not_of(" \t");
        if (at == std::string::npos || line.compare(at, 6, "vertex") != 0) continue;
        const char* c = line.c_str() + at + 6;
        for (int k = 0; k < 3; ++k) {
            char* end = nullptr;
            double d = std::strtod(c, &end);
            if (end == c || !std::isfinite(d))
                throw Error(Status::invalid_mesh, path + ":" + std::to_string(lines.number()) +
                                                      ": a vertex has a non-finite or missing coordinate");
            c = end;
        }
    }
}

// Every coordinate of a binary STL's facets is finite (OpenMesh's reader
// merges a NaN vertex with an arbitrary other one).
void check_binary_stl_vertices(const std::string& path, const std::string& bytes, std::uint32_t count) {
    for (std::uint32_t f = 0; f < count; ++f) {
        for (int k = 0; k < 9; ++k) {
            float x = 0;
            std::memcpy(&x, bytes.data() + 84 + 50ull * f + 12 + 4 * k, 4);
            if (!std::isfinite(x))
                throw Error(Status::invalid_mesh, path + ": facet " + std::to_string(f) + " vertex " +
                                                      std::to_string(k / 3) + " has a non-finite coordinate");
        }
    }
}
}  // namespace

void check_stl(const std::string& path, const std::string& bytes, const Limits& limits) {
    const bool ascii = bytes.compare(0, 5, "solid") == 0 && bytes.find("facet", 0) != std::string::npos &&
                       bytes.size() >= 84 && bytes.find('\0', 0) == std::string::npos;
    if (ascii) {
        std::uint64_t facets = 0;
        for (std::size_t at = bytes.find("facet"); at != std::string::npos; at = bytes.find("facet", at + 5))
            if (bytes.compare(at >= 3 ? at - 3 : at, 3, "end") != 0) ++facets;
        guard::at_most(facets, limits.max_faces, "max_faces", path + ": the STL's facet count");
        check_ascii_stl_vertices(path, bytes);
        return;
    }
    if (bytes.size() < 84) throw Error(Status::invalid_mesh, path + ": binary STL of " + std::to_string(bytes.size()) + " bytes is shorter than its 84-byte header");
    std::uint32_t count = 0;
    std::memcpy(&count, bytes.data() + 80, 4);
    guard::at_most(count, limits.max_faces, "max_faces", path + ": the STL header's facet count");
    const std::uint64_t need = 84 + 50ull * count;
    if (bytes.size() < need)
        throw Error(Status::invalid_mesh, path + ": file is truncated: its STL header declares " + std::to_string(count) +
                                              " facets (" + std::to_string(need) + " bytes), the file has " +
                                              std::to_string(bytes.size()));
    if (bytes.size() == need) check_binary_stl_vertices(path, bytes, count);
}

}  // namespace io
}  // namespace meshmark
