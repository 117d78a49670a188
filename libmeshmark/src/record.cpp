// The record: what detection and recovery need besides the suspect mesh.
// Format in docs/record-format.md. A CRC-32 over the canonical serialisation
// (compact JSON, keys sorted, the checksum field removed) rejects damaged
// records instead of misreading them.
#include <cmath>
#include <cstdio>
#include <sstream>

#include <nlohmann/json.hpp>

#include "commitment.hpp"
#include "crypto.hpp"
#include "input_guard.hpp"
#include "internal.hpp"

namespace meshmark {

using nlohmann::json;

namespace {

[[noreturn]] void bad_record(const std::string& what) { throw Error(Status::invalid_record, "record: " + what); }

// JSON has no infinity: unreachable distances are written as -1.
double enc(double v) { return std::isfinite(v) ? v : -1.0; }
double dec(double v) { return v < 0 ? std::numeric_limits<double>::infinity() : v; }

json params_json(const Params& p) {
    return json{{"sigma", p.sigma},       {"growing_fraction", p.growing_fraction},
                {"min_patch", p.min_patch}, {"h", p.h},
                {"alpha", p.alpha},       {"beta", p.beta},
                {"max_iterations", p.max_iterations}, {"min_psnr", p.min_psnr},
                {"alpha_detect", p.alpha_detect},
                {"deformation", p.deformation == Deformation::joint ? "joint" : "superposed"}};
}

template <class T>
T get(const json& j, const char* key, const char* where) {
    auto it = j.find(key);
    if (it == j.end()) bad_record(std::string("missing field '") + key + "' in " + where);
    try {
        return it->get<T>();
    } catch (const std::exception&) {
        bad_record(std::string("field '") + key + "' in " + where + " has the wrong type");
    }
}

double get_num(const json& j, const char* key, const char* where) {
    auto it = j.find(key);
    if (it == j.end()) bad_record(std::string("missing field '") + key + "' in " + where);
    if (!it->is_number()) bad_record(std::string("field '") + key + "' in " + where + " is not a number");
    double v = it->get<double>();
    if (!std::isfinite(v)) bad_record(std::string("field '") + key + "' in " + where + " is not finite");
    return v;
}

std::string hex32(std::uint32_t v) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%08x", v);
    return buf;
}

json global_json(const GlobalLayer& g);

json body_json(const Record& r) {
    json patches = json::array();
    for (auto& p : r.patches) {
        patches.push_back(json{{"salient", p.salient},
                               {"salient_marked", p.salient_marked},
                               {"gain", p.gain},
                               {"area", p.area},
                               {"dist", json::array({enc(p.dist[0]), enc(p.dist[1]), enc(p.dist[2])})},
                               {"centre", json::array({p.centre[0], p.centre[1], p.centre[2]})},
                               {"radius", p.radius},
                               {"window_area", p.window_area},
                               {"centre_vertex", p.centre_vertex},
                               {"payload_bit", p.payload_bit},
                               {"embedded", p.embedded}});
        if (p.boundary_clearance >= 0) patches.back()["boundary_clearance"] = p.boundary_clearance;
        if (p.shape_hops > 0) {
            json sums = json::array();
            for (double x : p.shape_sums) sums.push_back(x);
            patches.back()["shape"] = json{{"hops", p.shape_hops}, {"count", p.shape_count}, {"sums", sums}};
        }
    }
    json body{{"format", "meshmark-record"},
              {"format_version", 6},
              {"library_version", MESHMARK_VERSION_STRING},
              {"params", params_json(r.params)},
              {"bits", r.bits},
              {"mask", r.mask},
              {"seed", std::to_string(r.seed)},
              {"anchors", json::array({r.anchors[0], r.anchors[1], r.anchors[2]})},
              {"reference", json{{"diag_over_sqrt_area", r.diag_over_sqrt_area},
                                 {"anchor_length", r.anchor_length},
                                 {"surface_area", r.surface_area},
                                 {"threshold", r.threshold}}},
              {"mesh", r.welded_vertex_count > 0 ? json{{"vertices", r.vertex_count}, {"faces", r.face_count},
                                                        {"welded_vertices", r.welded_vertex_count}}
                                                  : json{{"vertices", r.vertex_count}, {"faces", r.face_count}}},
              {"psnr", std::isfinite(r.psnr) ? r.psnr : 999.0},
              {"patches", patches}};
    if (!r.parity.empty()) body["parity"] = r.parity;
    body["original"] = r.original;
    if (!r.key_proof.empty()) body["key_proof"] = r.key_proof;
    if (r.global.present()) body["global"] = global_json(r.global);
    return body;
}

// The global layer (docs/record-format.md, "global"): written only when present.
json global_json(const GlobalLayer& g) {
    json j{{"edges", g.edges},
                {"stats", g.stats},
                {"amplitude", g.amplitude},
                {"centre", json::array({g.centre[0], g.centre[1], g.centre[2]})},
                {"radius", g.radius},
                {"target", g.target},
                {"mask", g.mask},
                {"code_bits", g.code_bit}};
    if (!g.correction.empty()) j["correction"] = g.correction;
    return j;
}

std::vector<double> get_numbers(const json& j, const char* key, std::size_t count, const char* where) {
    auto it = j.find(key);
    if (it == j.end() || !it->is_array() || it->size() != count)
        bad_record(std::string("'") + key + "' in " + where + " must hold " + std::to_string(count) + " numbers");
    std::vector<double> v;
    for (const json& x : *it) {
        if (!x.is_number() || !std::isfinite(x.get<double>()))
            bad_record(std::string("'") + key + "' in " + where + " must hold finite numbers");
        v.push_back(x.get<double>());
    }
    return v;
}

GlobalLayer parse_global(const json& g, std::size_t code_length) {
    const char* where = "global";
    if (!g.is_object()) bad_record("'global' is not an object");
    GlobalLayer out;
    const std::string mask = get<std::string>(g, "mask", where);
    const std::size_t carriers = mask.size();
    if (carriers < 1 || carriers > 1024) bad_record("global: 'mask' must have 1 to 1024 carriers");
    for (char c : mask)
        if (c != '0' && c != '1') bad_record("global: 'mask' must be a string of '0' and '1'");
    out.mask = mask;
    out.edges = get_numbers(g, "edges", 2 * carriers + 1, where);
    out.stats = get_numbers(g, "stats", 2 * carriers, where);
    out.amplitude = get_numbers(g, "amplitude", 2 * carriers, where);
    for (std::size_t k = 0; k + 1 < out.edges.size(); ++k)
        if (!(out.edges[k + 1] > out.edges[k]) || !(out.edges[k] >= 0)) bad_record("global: 'edges' must increase from 0 or more");
    if (g.contains("correction")) out.correction = get_numbers(g, "correction", 2 * carriers, where);
    for (const std::vector<double>* v : {&out.amplitude, &out.correction})
        for (double a : *v)
            if (!(std::fabs(a) < 0.5)) bad_record("global: 'amplitude' and 'correction' must be below 0.5 in magnitude");
    const std::vector<double> c = get_numbers(g, "centre", 3, where);
    for (int k = 0; k < 3; ++k) out.centre[k] = c[k];
    out.radius = get_num(g, "radius", where);
    out.target = get_num(g, "target", where);
    if (!(out.radius > 0) || !(out.target > 0)) bad_record("global: 'radius' and 'target' must be positive");
    auto cb = g.find("code_bits");
    if (cb == g.end() || !cb->is_array() || cb->size() != carriers)
        bad_record("global: 'code_bits' must hold one index per carrier");
    for (const json& x : *cb) {
        if (!x.is_number_integer() || x.get<long long>() < 0 || x.get<long long>() >= static_cast<long long>(code_length))
            bad_record("global: 'code_bits' must index the payload and its parity checks (0 to " +
                       std::to_string(code_length - 1) + ")");
        out.code_bit.push_back(static_cast<int>(x.get<long long>()));
    }
    return out;
}

}  // namespace

std::string Record::codeword() const {
    std::string c = bits;
    for (const std::string& row : parity) {
        int v = 0;
        for (std::size_t b = 0; b < row.size() && b < bits.size(); ++b) v ^= (row[b] == '1') & (bits[b] == '1');
        c.push_back(static_cast<char>('0' + v));
    }
    return c;
}

namespace {
// What a signature signs: a fixed prefix and the canonical body (compact
// JSON, keys sorted, without the signature and the checksum).
std::string signed_message(const json& body) { return "meshmark-record-signature\n" + body.dump(); }

json signature_json(const Record& r) {
    return json{{"algorithm", "ed25519"}, {"public_key", r.signer_key}, {"value", r.signature}};
}

// The signature of a record read (its body without signature and checksum):
// checked, and kept in r; a record without one is unsigned.
void read_signature(const json& body_with_signature, Record& r) {
    auto it = body_with_signature.find("signature");
    if (it == body_with_signature.end()) return;
    const json& s = *it;
    if (!s.is_object()) bad_record("'signature' is not an object");
    if (get<std::string>(s, "algorithm", "signature") != "ed25519") bad_record("signature: the algorithm must be \"ed25519\"");
    const std::string key = get<std::string>(s, "public_key", "signature");
    const std::string value = get<std::string>(s, "value", "signature");
    std::uint8_t k[32], v[64];
    if (!crypto::from_hex(key, k, sizeof k)) bad_record("signature: 'public_key' must be 64 hex digits");
    if (!crypto::from_hex(value, v, sizeof v)) bad_record("signature: 'value' must be 128 hex digits");
    json body = body_with_signature;
    body.erase("signature");
    if (!crypto::verify(key, value, signed_message(body)))
        bad_record("the signature does not verify (signer " + key_fingerprint(key) +
                   "): the record was changed after it was signed");
    r.signer_key = crypto::to_hex(k, sizeof k);
    r.signature = crypto::to_hex(v, sizeof v);
}
}  // namespace

void Record::sign(const SigningKey& key) {
    signer_key = crypto::to_hex(key.public_key.data(), key.public_key.size());
    signature = crypto::sign(key, signed_message(body_json(*this)));
}

std::string Record::signer() const { return signer_key.empty() ? "unsigned" : key_fingerprint(signer_key); }

std::string Record::to_json() const {
    json j = body_json(*this);
    if (!signer_key.empty()) j["signature"] = signature_json(*this);
    j["checksum"] = "crc32:" + hex32(detail::crc32(j.dump()));
    return j.dump(1) + "\n";
}

namespace {
// The member key of j, which must be an object: a missing or mistyped
// section names itself instead of surfacing as the JSON library's error.
const json& section(const json& j, const char* key) {
    auto it = j.find(key);
    if (it == j.end()) bad_record(std::string("missing field '") + key + "'");
    return *it;
}

const json& object_section(const json& j, const char* key) {
    const json& s = section(j, key);
    if (!s.is_object()) bad_record(std::string("'") + key + "' is not an object");
    return s;
}

// The record's JSON parsed and checked: the format, a version this library
// reads (version) and the checksum over the rest (the body without it).
json checked_record_json(const std::string& text, int& version, json& body) {
    const Limits limits = current_limits();
    guard::json_text(text, limits.max_record_bytes, "max_record_bytes", limits.max_json_depth, "record",
                     Status::invalid_record);
    json j;
    try {
        j = json::parse(text);
    } catch (const json::exception& e) {  // a syntax error, or a number beyond double (out_of_range 406)
        bad_record(std::string("not valid JSON (") + e.what() + ")");
    }
    if (!j.is_object()) bad_record("not a JSON object");
    auto fmt = j.find("format");
    if (fmt == j.end() || !fmt->is_string() || fmt->get<std::string>() != "meshmark-record")
        bad_record("not a meshmark record (field 'format' is not \"meshmark-record\")");
    version = get<int>(j, "format_version", "the record");
    // Records before format 6 chose their keyed pattern freely, so they can be
    // fitted to any mesh (docs/claims.md): none is read.
    if (version >= 1 && version < 6)
        bad_record("format_version " + std::to_string(version) +
                   " was made before format 6: embed again (older records are not bound to their original)");
    if (version != 6) bad_record("format_version " + std::to_string(version) + " is not supported (this library reads 6)");
    auto cs = j.find("checksum");
    if (cs == j.end() || !cs->is_string()) bad_record("missing checksum");
    std::string claimed = cs->get<std::string>();
    body = j;
    body.erase("checksum");
    std::string computed = "crc32:" + hex32(detail::crc32(body.dump()));
    if (claimed != computed)
        bad_record("checksum mismatch (the file says " + claimed + ", its content gives " + computed +
                   "): the record is damaged or was edited");
    return j;
}

// The embedding's parameters (alpha_detect is not read: the decision's
// threshold is the detector's, so a record cannot choose it).
void read_params(const json& j, Params& params) {
    const json& p = object_section(j, "params");
    params.sigma = get_num(p, "sigma", "params");
    params.growing_fraction = get_num(p, "growing_fraction", "params");
    params.min_patch = get_num(p, "min_patch", "params");
    params.h = get_num(p, "h", "params");
    params.alpha = get_num(p, "alpha", "params");
    params.beta = get_num(p, "beta", "params");
    params.max_iterations = static_cast<int>(get_num(p, "max_iterations", "params"));
    params.min_psnr = get_num(p, "min_psnr", "params");
    // Optional (records before 2026-12-15 lack it; they were embedded jointly).
    params.deformation = Deformation::joint;
    if (p.contains("deformation")) {
        const std::string d = get<std::string>(p, "deformation", "params");
        if (d == "superposed") params.deformation = Deformation::superposed;
        else if (d != "joint") bad_record("params.deformation must be \"superposed\" or \"joint\", not \"" + d + "\"");
    }
    if (!(params.sigma > 0) || !(params.h > 0) || !(params.growing_fraction > 0 && params.growing_fraction <= 1))
        bad_record("parameters out of range");
}

// The payload, the keyed mask, the seed and (optional) the parity checks
// the carriers beyond one per payload bit carry (docs/method.md §6).
void read_payload(const json& j, Record& r) {
    r.bits = get<std::string>(j, "bits", "the record");
    r.mask = get<std::string>(j, "mask", "the record");
    try {
        r.seed = std::stoull(get<std::string>(j, "seed", "the record"));
    } catch (const Error&) {
        throw;
    } catch (const std::exception&) {
        bad_record("field 'seed' is not an unsigned integer");
    }
    for (char c : r.bits + r.mask)
        if (c != '0' && c != '1') bad_record("bits and mask must be strings of '0' and '1'");
    if (r.bits.empty()) bad_record("no bits");
    auto par = j.find("parity");
    if (par != j.end()) {
        if (!par->is_array() || par->empty()) bad_record("'parity' must be a non-empty array");
        if (r.bits.size() > static_cast<std::size_t>(detail::kMaxCodedBits))
            bad_record("has parity checks over " + std::to_string(r.bits.size()) + " bits (at most " +
                       std::to_string(detail::kMaxCodedBits) + ")");
        if (par->size() > static_cast<std::size_t>(detail::kMaxChecks))
            bad_record("has " + std::to_string(par->size()) + " parity checks (at most " +
                       std::to_string(detail::kMaxChecks) + ")");
        for (std::size_t k = 0; k < par->size(); ++k) {
            const json& row = (*par)[k];
            std::string text = row.is_string() ? row.get<std::string>() : std::string();
            bool ok = text.size() == r.bits.size() && text.find('1') != std::string::npos;
            for (char c : text) ok = ok && (c == '0' || c == '1');
            if (!ok)
                bad_record("parity check " + std::to_string(k) + " must be a string of " + std::to_string(r.bits.size()) +
                           " '0'/'1' characters with at least one '1'");
            r.parity.push_back(text);
        }
    }
}

// What binds the record to its original (docs/claims.md): the hash of the
// original's welded geometry and, in records embed signed, the key proof.
void read_commitment(const json& j, Record& r) {
    std::uint8_t bytes[64];
    r.original = get<std::string>(j, "original", "the record");
    if (!crypto::from_hex(r.original, bytes, sizeof bytes)) bad_record("'original' must be 128 hex digits");
    r.original = crypto::to_hex(bytes, sizeof bytes);
    if (j.contains("key_proof")) {
        r.key_proof = get<std::string>(j, "key_proof", "the record");
        if (!crypto::from_hex(r.key_proof, bytes, sizeof bytes)) bad_record("'key_proof' must be 128 hex digits");
        r.key_proof = crypto::to_hex(bytes, sizeof bytes);
    }
}

// The anchors, the original's reference figures and its mesh counts.
void read_reference(const json& j, Record& r) {
    const json& a = section(j, "anchors");
    if (!a.is_array() || a.size() != 3) bad_record("'anchors' must be an array of 3 indices");
    for (int k = 0; k < 3; ++k) {
        if (!a[k].is_number_integer()) bad_record("anchor index is not an integer");
        r.anchors[k] = a[k].get<int>();
    }
    const json& ref = object_section(j, "reference");
    r.diag_over_sqrt_area = get_num(ref, "diag_over_sqrt_area", "reference");
    r.anchor_length = get_num(ref, "anchor_length", "reference");
    r.surface_area = get_num(ref, "surface_area", "reference");
    r.threshold = get_num(ref, "threshold", "reference");
    if (!(r.threshold >= 0)) bad_record("reference.threshold must not be negative");
    if (!(r.diag_over_sqrt_area > 0)) bad_record("reference.diag_over_sqrt_area must be positive");
    if (!(r.surface_area > 0)) bad_record("reference.surface_area must be positive");
    const json& mesh = object_section(j, "mesh");
    r.vertex_count = get<std::size_t>(mesh, "vertices", "mesh");
    r.face_count = get<std::size_t>(mesh, "faces", "mesh");
    // Optional (records before 2026-12-15 lack it): the welded surface's
    // vertex count, which the vertex-order hints' indices refer to.
    if (mesh.contains("welded_vertices")) r.welded_vertex_count = get<std::size_t>(mesh, "welded_vertices", "mesh");
    r.psnr = get_num(j, "psnr", "the record");
}

// A window's shape (docs/method.md §5, "a window's shape").
void read_shape(const json& q, const std::string& where, RecordPatch& rp) {
    const json& sh = section(q, "shape");
    if (!sh.is_object()) bad_record(where + ": 'shape' must be an object");
    auto hops = sh.find("hops");
    auto count = sh.find("count");
    auto sums = sh.find("sums");
    if (hops == sh.end() || !hops->is_number_integer() || hops->get<long long>() < 1 || hops->get<long long>() > 64)
        bad_record(where + ": shape 'hops' must be an integer from 1 to 64");
    if (count == sh.end() || !count->is_number_integer() || count->get<long long>() < 2 ||
        count->get<long long>() > 0xffffffffLL)
        bad_record(where + ": shape 'count' must be a vertex count of at least 2");
    if (sums == sh.end() || !sums->is_array() || sums->size() != RecordPatch::kShapeSums)
        bad_record(where + ": shape 'sums' must hold " + std::to_string(RecordPatch::kShapeSums) + " numbers");
    for (int k = 0; k < RecordPatch::kShapeSums; ++k) {
        if (!(*sums)[k].is_number() || !std::isfinite((*sums)[k].get<double>()))
            bad_record(where + ": shape 'sums' must hold finite numbers");
        rp.shape_sums[k] = (*sums)[k].get<double>();
    }
    rp.shape_hops = static_cast<int>(hops->get<long long>());
    rp.shape_count = static_cast<long>(count->get<long long>());
}

// Patch i of the record, checked against the code (r's bits, parity and mask).
RecordPatch read_patch(const json& q, std::size_t i, const Record& r, const std::string& code) {
    std::string where = "patch " + std::to_string(i);
    if (!q.is_object()) bad_record(where + " is not an object");
    RecordPatch rp;
    rp.salient = get_num(q, "salient", where.c_str());
    rp.salient_marked = get_num(q, "salient_marked", where.c_str());
    rp.gain = get_num(q, "gain", where.c_str());
    rp.area = get_num(q, "area", where.c_str());
    const json& d = section(q, "dist");
    if (!d.is_array() || d.size() != 3) bad_record(where + ": 'dist' must hold 3 numbers");
    for (int k = 0; k < 3; ++k) {
        if (!d[k].is_number()) bad_record(where + ": 'dist' must hold 3 numbers");
        rp.dist[k] = dec(d[k].get<double>());
    }
    const json& c = section(q, "centre");
    if (!c.is_array() || c.size() != 3) bad_record(where + ": 'centre' must hold 3 numbers");
    for (int k = 0; k < 3; ++k) {
        if (!c[k].is_number() || !std::isfinite(c[k].get<double>())) bad_record(where + ": 'centre' must hold 3 finite numbers");
        rp.centre[k] = c[k].get<double>();
    }
    rp.radius = get_num(q, "radius", where.c_str());
    if (!(rp.radius > 0)) bad_record(where + ": radius must be positive");
    rp.window_area = get_num(q, "window_area", where.c_str());
    if (!(rp.window_area > 0)) bad_record(where + ": window_area must be positive");
    if (q.contains("boundary_clearance")) {  // optional: written since 2026-12-15
        rp.boundary_clearance = get_num(q, "boundary_clearance", where.c_str());
        if (!(rp.boundary_clearance >= 0 && rp.boundary_clearance <= 1))
            bad_record(where + ": boundary_clearance must be between 0 and 1");
    }
    if (q.contains("shape")) read_shape(q, where, rp);  // optional: written since 2026-12-15
    auto cv = q.find("centre_vertex");
    if (cv == q.end() || !cv->is_number_integer() || cv->get<long long>() < -1 || cv->get<long long>() > 0xffffffffLL)
        bad_record(where + ": 'centre_vertex' must be a vertex index or -1");
    rp.centre_vertex = static_cast<long>(cv->get<long long>());
    rp.embedded = get<int>(q, "embedded", where.c_str());
    if (rp.embedded != 0 && rp.embedded != 1) bad_record(where + ": 'embedded' must be 0 or 1");
    if (!(rp.salient > 0)) bad_record(where + ": salient value must be positive");
    auto pb = q.find("payload_bit");
    if (pb == q.end() || !pb->is_number_integer() || pb->get<long long>() < 0 ||
        pb->get<long long>() >= static_cast<long long>(code.size()))
        bad_record(where + ": 'payload_bit' must index the " + (r.parity.empty() ? "payload" : "payload and its parity checks") +
                   " (0 to " + std::to_string(code.size() - 1) + ")");
    rp.payload_bit = static_cast<int>(pb->get<long long>());
    int expect = (code[rp.payload_bit] - '0') ^ (r.mask[i] - '0');
    if (expect != rp.embedded) bad_record(where + ": 'embedded' disagrees with the code bit xor mask");
    return rp;
}

}  // namespace

Record Record::from_json(const std::string& text) {
    const Limits limits = current_limits();
    int version = 0;
    json body;
    const json j = checked_record_json(text, version, body);
    Record r;
    r.format_version = version;
    read_signature(body, r);
    read_params(j, r.params);
    read_payload(j, r);
    const std::string code = r.codeword();
    read_reference(j, r);
    const json& ps = section(j, "patches");
    if (!ps.is_array()) bad_record("'patches' is not an array");
    guard::at_most(ps.size(), limits.max_record_patches, "max_record_patches", "record: its patch count",
                   Status::invalid_record);
    if (ps.size() < r.bits.size())
        bad_record("has " + std::to_string(ps.size()) + " patches for " + std::to_string(r.bits.size()) + " bits");
    if (r.mask.size() != ps.size())
        bad_record("has a mask of " + std::to_string(r.mask.size()) + " for " + std::to_string(ps.size()) + " patches");
    std::vector<int> carried(r.bits.size(), 0);
    for (std::size_t i = 0; i < ps.size(); ++i) {
        r.patches.push_back(read_patch(ps[i], i, r, code));
        const int b = r.patches.back().payload_bit;
        if (b < static_cast<int>(r.bits.size())) ++carried[b];
    }
    for (std::size_t b = 0; b < carried.size(); ++b)
        if (!carried[b]) bad_record("payload bit " + std::to_string(b) + " has no patch carrying it");
    for (int k = 0; k < 3; ++k)
        if (r.anchors[k] < 0 || r.anchors[k] >= static_cast<int>(r.patches.size()))
            bad_record("anchor index out of range");
    // Optional: records without the global layer read as before.
    if (j.contains("global")) r.global = parse_global(j.at("global"), code.size());
    read_commitment(j, r);
    detail::check_derived_keys(r);
    return r;
}

std::string Report::to_json() const {
    json pp = json::array();
    for (auto& p : per_patch) {
        pp.push_back(json{{"index", p.record_index},
                          {"found_patch", p.found_patch},
                          {"salient_record", p.salient_record},
                          {"salient_found", p.salient_found},
                          {"relative_change", p.relative_change},
                          {"match_cost", p.match_cost},
                          {"located", p.located},
                          {"payload_bit", p.payload_bit},
                          {"bit", std::string(1, p.bit)},
                          {"expected", std::string(1, p.expected)},
                          {"shape_change", p.shape_change}});
    }
    json j{{"detected", detected}, {"verdict", verdict}, {"bits", bits},         {"expected_bits", expected_bits},
           {"ber", ber},           {"ber_read", ber_read}, {"p_value", p_value},
           {"patches", patches},   {"matched", matched},   {"located", located},
           {"registered", registered}, {"offset", offset},
           {"carrier_bits", carrier_bits}, {"carriers_read", carriers_read}, {"carriers_correct", carriers_correct},
           {"hinted", hinted},     {"reshaped", reshaped},
           {"local_p_value", local_p_value},
           {"signer", signer},
           {"per_patch", pp}};
    if (global_layer)
        j["global"] = json{{"p_value", global_p_value},
                           {"intact", global_intact},
                           {"area_shift", global_area_shift},
                           {"carrier_bits", global_carrier_bits},
                           {"carriers", global_carrier_bits.size()},
                           {"carriers_read", global_carriers_read},
                           {"carriers_correct", global_carriers_correct}};
    return j.dump();
}

}  // namespace meshmark
