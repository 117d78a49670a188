// Record format 6's commitment and derived keys (commitment.hpp,
// docs/claims.md): exact encodings hashed with SHA-512 (libsodium).
#include "commitment.hpp"

#include <cmath>
#include <cstring>
#include <limits>

#include "global_layer.hpp"

namespace meshmark {
namespace detail {
namespace {

[[noreturn]] void bad_record(const std::string& what) { throw Error(Status::invalid_record, "record: " + what); }

// An exact, canonical byte encoding: integers and IEEE-754 bit patterns as
// 8 bytes little-endian, so that every build (native, WASM) hashes alike.
class Encoder {
public:
    explicit Encoder(const char* tag) { text(tag); }
    void u64(std::uint64_t v) {
        for (int k = 0; k < 8; ++k) bytes_.push_back(static_cast<char>((v >> (8 * k)) & 0xff));
    }
    void f64(double v) {
        std::uint64_t bits = 0;
        std::memcpy(&bits, &v, sizeof bits);
        u64(bits);
    }
    void f64s(const double* v, std::size_t n) {
        u64(n);
        for (std::size_t i = 0; i < n; ++i) f64(v[i]);
    }
    void text(const std::string& s) {
        u64(s.size());
        bytes_ += s;
    }
    void raw(const std::uint8_t* p, std::size_t n) { bytes_.append(reinterpret_cast<const char*>(p), n); }
    crypto::Digest digest() const { return crypto::sha512(bytes_); }

private:
    std::string bytes_;
};

std::uint64_t first_u64(const crypto::Digest& d) {
    std::uint64_t v = 0;
    for (int k = 7; k >= 0; --k) v = (v << 8) | d[k];
    return v;
}

KeyRoot root_of(const crypto::Digest& d) {
    KeyRoot r;
    std::memcpy(r.data(), d.data(), r.size());
    return r;
}

void encode_params(Encoder& e, const Params& p) {
    // alpha_detect is left out: no reader reads it (the threshold is the detector's).
    for (double v : {p.sigma, p.growing_fraction, p.min_patch, p.h, p.alpha, p.beta, p.min_psnr}) e.f64(v);
    e.u64(static_cast<std::uint64_t>(static_cast<std::int64_t>(p.max_iterations)));
    e.u64(p.deformation == Deformation::joint ? 1 : 0);
}

// Each value as the record file keeps it: a distance that is not finite
// (unreachable, or inf / inf between components) reads back as +inf, a
// clearance that is not in [0, 1] is not written and reads back as -1.
void encode_patch(Encoder& e, const RecordPatch& p) {
    e.f64(p.salient);
    e.f64(p.area);
    e.u64(3);
    for (double d : p.dist) e.f64(std::isfinite(d) ? d : std::numeric_limits<double>::infinity());
    e.f64s(p.centre, 3);
    e.f64(p.radius);
    e.f64(p.window_area);
    e.f64(p.boundary_clearance >= 0 ? p.boundary_clearance : -1.0);
    e.u64(static_cast<std::uint64_t>(static_cast<std::int64_t>(p.centre_vertex)));
}

}  // namespace

std::string original_digest(const Surface& s) {
    Encoder e("meshmark-original-6");
    e.u64(s.input_vertex_count);
    e.u64(s.input_face_count);
    e.u64(s.P.size());
    for (const Vec3& p : s.P) {
        e.f64(p.x);
        e.f64(p.y);
        e.f64(p.z);
    }
    e.u64(s.T.size());
    for (const auto& t : s.T)
        for (std::uint32_t v : t) e.u64(v);
    const crypto::Digest d = e.digest();
    return crypto::to_hex(d.data(), d.size());
}

crypto::Digest original_commitment(const Record& r) {
    Encoder e("meshmark-commitment-original-6");
    e.text(r.original);
    const GlobalLayer& g = r.global;
    e.u64(g.present() ? 1 : 0);
    if (g.present()) {
        e.f64s(g.edges.data(), g.edges.size());
        e.f64s(g.stats.data(), g.stats.size());
        e.f64s(g.centre, 3);
        e.f64(g.radius);
    }
    return e.digest();
}

std::string key_proof_message(const crypto::Digest& original) {
    return "meshmark-key-proof-6\n" + crypto::to_hex(original.data(), original.size());
}

KeyRoot key_root_of_proof(const std::string& proof_hex) {
    std::uint8_t sig[64];
    if (!crypto::from_hex(proof_hex, sig, sizeof sig)) bad_record("'key_proof' must be 128 hex digits");
    Encoder e("meshmark-key-6/proof");
    e.raw(sig, sizeof sig);
    return root_of(e.digest());
}

KeyRoot key_root_of_seed(std::uint64_t seed, const crypto::Digest& original) {
    Encoder e("meshmark-key-6/seed");
    e.u64(seed);
    e.raw(original.data(), original.size());
    return root_of(e.digest());
}

KeyRoot key_root(const Record& r) {
    const crypto::Digest c = original_commitment(r);
    if (r.key_proof.empty()) return key_root_of_seed(r.seed, c);
    if (r.signer_key.empty()) bad_record("'key_proof' needs the record's signature (the key that made the proof)");
    if (!crypto::verify(r.signer_key, r.key_proof, key_proof_message(c)))
        bad_record("'key_proof' does not verify with the signer's key: 'original' or the global layer's measurements "
                   "were changed after embedding");
    return key_root_of_proof(r.key_proof);
}

crypto::Digest patch_commitment(const Record& r) {
    Encoder e("meshmark-commitment-patches-6");
    encode_params(e, r.params);
    for (double v : {r.diag_over_sqrt_area, r.anchor_length, r.surface_area, r.threshold}) e.f64(v);
    for (int a : r.anchors) e.u64(static_cast<std::uint64_t>(static_cast<std::int64_t>(a)));
    e.u64(r.vertex_count);
    e.u64(r.welded_vertex_count);
    e.u64(r.face_count);
    e.u64(r.patches.size());
    for (const RecordPatch& p : r.patches) encode_patch(e, p);
    return e.digest();
}

std::uint64_t global_key(const KeyRoot& root) {
    Encoder e("meshmark-global-key-6");
    e.raw(root.data(), root.size());
    return first_u64(e.digest());
}

std::uint64_t payload_key(const KeyRoot& root) {
    Encoder e("meshmark-payload-key-6");
    e.raw(root.data(), root.size());
    return first_u64(e.digest());
}

std::uint64_t patch_key(const KeyRoot& root, const crypto::Digest& patches) {
    Encoder e("meshmark-patch-key-6");
    e.raw(root.data(), root.size());
    e.raw(patches.data(), patches.size());
    return first_u64(e.digest());
}

// The global layer's carriers keyed by `seed` (global_layer.hpp): which code
// bit each carries (a keyed shuffle of 0, 1, ... mod code_length) and its mask.
void key_carriers(std::uint64_t seed, int carriers, int code_length, GlobalLayer& g) {
    std::uint64_t st = seed ^ 0x676c6f62616c6c79ull;  // "globally"
    g.code_bit.resize(carriers);
    for (int j = 0; j < carriers; ++j) g.code_bit[j] = j % code_length;
    for (int j = carriers - 1; j > 0; --j) {
        const int r = static_cast<int>(splitmix64(st) % static_cast<std::uint64_t>(j + 1));
        std::swap(g.code_bit[j], g.code_bit[r]);
    }
    g.mask.assign(carriers, '0');
    for (int j = 0; j < carriers; ++j) g.mask[j] = (splitmix64(st) >> 63) ? '1' : '0';
}

// Uniform among the patterns whose count of ones is in pattern_ones_range
// (iid keyed bits, drawn again until the count is in range; integers only,
// so every build draws the same). Exactly balanced patterns are too few at
// 12 carriers: another key read in full would agree in all 12 with
// probability 1/924 > 1e-3 (docs/method.md §6).
std::string balanced_pattern(std::uint64_t key, int n) {
    std::uint64_t st = key ^ 0x62616c616e636564ull;  // "balanced"
    int lo = 0, hi = 0;
    pattern_ones_range(n, &lo, &hi);
    std::string e(n, '0');
    for (;;) {
        int ones = 0;
        for (int i = 0; i < n; ++i) {
            const bool one = (splitmix64(st) >> 63) != 0;
            e[i] = one ? '1' : '0';
            ones += one;
        }
        if (ones >= lo && ones <= hi) return e;
    }
}

void check_derived_keys(const Record& r) {
    if (r.patches.empty()) bad_record("no patches");
    const KeyRoot root = key_root(r);
    const char* why = " disagrees with the key derived from the record's commitment (a measured value, the seed or "
                      "the key proof was changed after embedding)";
    if (r.global.present()) {
        GlobalLayer g;
        key_carriers(global_key(root), static_cast<int>(r.global.carriers()), static_cast<int>(r.bits.size()), g);
        if (g.mask != r.global.mask) bad_record(std::string("global.mask") + why);
        if (g.code_bit != r.global.code_bit) bad_record(std::string("global.code_bits") + why);
    }
    const int m = static_cast<int>(r.patches.size());
    const std::string E = balanced_pattern(patch_key(root, patch_commitment(r)), m);
    const std::string code = r.codeword();
    if (r.mask.size() != r.patches.size()) bad_record("the mask must have one bit per patch");
    for (int i = 0; i < m; ++i) {
        const RecordPatch& p = r.patches[i];
        const std::string where = "patch " + std::to_string(i) + ": ";
        if (p.embedded != E[i] - '0') bad_record(where + "'embedded'" + why);
        if (p.payload_bit < 0 || p.payload_bit >= static_cast<int>(code.size()) ||
            ((code[p.payload_bit] - '0') ^ (r.mask[i] - '0')) != p.embedded)
            bad_record(where + "'mask'" + why);
    }
}

}  // namespace detail
}  // namespace meshmark
