// Ed25519 keys and signatures for records (docs/claims.md), through libsodium.
#include <sodium.h>

#include <cstring>
#include <mutex>
#include <sstream>

#include "crypto.hpp"
#include "internal.hpp"

namespace meshmark {
namespace {

constexpr const char* kSecretTag = "meshmark-secret-key";
constexpr const char* kPublicTag = "meshmark-public-key";
constexpr const char* kAlgorithm = "ed25519";

// libsodium's one-time set-up (thread-safe, idempotent); needed before its
// random source is used.
void init_sodium() {
    static std::once_flag once;
    std::call_once(once, [] {
        if (sodium_init() < 0) throw Error(Status::internal, "libsodium could not be initialised");
    });
}

[[noreturn]] void bad_key(const std::string& what) { throw Error(Status::invalid_argument, "key: " + what); }

// The 64 hex digits of a key file "<tag> ed25519 <hex>" (one line, trailing
// white space allowed).
std::string key_hex_of(const std::string& text, const char* tag) {
    if (text.size() > 1024) bad_key("the file is too long for a key file");
    std::istringstream in(text);
    std::string t, algorithm, hex, extra;
    in >> t >> algorithm >> hex;
    if (t != tag) bad_key(std::string("not a ") + tag + " file (it must start with '" + tag + "')");
    if (algorithm != kAlgorithm) bad_key("the algorithm must be ed25519");
    if (in >> extra) bad_key("unexpected text after the key");
    std::uint8_t bytes[32];
    if (!crypto::from_hex(hex, bytes, sizeof bytes)) bad_key("the key must be 64 hex digits");
    return crypto::to_hex(bytes, sizeof bytes);
}

SigningKey key_of_seed(const std::uint8_t* seed) {
    SigningKey k;
    std::uint8_t sk[crypto_sign_ed25519_SECRETKEYBYTES];
    std::memcpy(k.seed.data(), seed, k.seed.size());
    crypto_sign_ed25519_seed_keypair(k.public_key.data(), sk, k.seed.data());
    sodium_memzero(sk, sizeof sk);
    return k;
}

}  // namespace

namespace crypto {

Digest sha512(const std::string& bytes) {
    Digest d;
    crypto_hash_sha512(d.data(), reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size());
    return d;
}

std::string sign(const SigningKey& key, const std::string& message) {
    std::uint8_t sk[crypto_sign_ed25519_SECRETKEYBYTES];
    std::uint8_t pk[crypto_sign_ed25519_PUBLICKEYBYTES];
    crypto_sign_ed25519_seed_keypair(pk, sk, key.seed.data());
    std::uint8_t sig[crypto_sign_ed25519_BYTES];
    crypto_sign_ed25519_detached(sig, nullptr, reinterpret_cast<const unsigned char*>(message.data()), message.size(), sk);
    sodium_memzero(sk, sizeof sk);
    return to_hex(sig, sizeof sig);
}

bool verify(const std::string& public_key_hex, const std::string& signature_hex, const std::string& message) {
    std::uint8_t pk[crypto_sign_ed25519_PUBLICKEYBYTES];
    std::uint8_t sig[crypto_sign_ed25519_BYTES];
    if (!from_hex(public_key_hex, pk, sizeof pk) || !from_hex(signature_hex, sig, sizeof sig)) return false;
    return crypto_sign_ed25519_verify_detached(sig, reinterpret_cast<const unsigned char*>(message.data()),
                                               message.size(), pk) == 0;
}

std::string to_hex(const std::uint8_t* bytes, std::size_t n) {
    static const char* digits = "0123456789abcdef";
    std::string s(2 * n, '0');
    for (std::size_t i = 0; i < n; ++i) {
        s[2 * i] = digits[bytes[i] >> 4];
        s[2 * i + 1] = digits[bytes[i] & 15];
    }
    return s;
}

bool from_hex(const std::string& hex, std::uint8_t* out, std::size_t n) {
    if (hex.size() != 2 * n) return false;
    auto nibble = [](char c) -> int {
        if (c >= '0' && c <= '9') return c - '0';
        if (c >= 'a' && c <= 'f') return c - 'a' + 10;
        if (c >= 'A' && c <= 'F') return c - 'A' + 10;
        return -1;
    };
    for (std::size_t i = 0; i < n; ++i) {
        const int hi = nibble(hex[2 * i]), lo = nibble(hex[2 * i + 1]);
        if (hi < 0 || lo < 0) return false;
        out[i] = static_cast<std::uint8_t>(16 * hi + lo);
    }
    return true;
}

}  // namespace crypto

SigningKey generate_signing_key() {
    init_sodium();
    std::uint8_t seed[32];
    randombytes_buf(seed, sizeof seed);
    SigningKey k = key_of_seed(seed);
    sodium_memzero(seed, sizeof seed);
    return k;
}

std::string secret_key_text(const SigningKey& key) {
    return std::string(kSecretTag) + " " + kAlgorithm + " " + crypto::to_hex(key.seed.data(), key.seed.size()) + "\n";
}

std::string public_key_text(const SigningKey& key) {
    return std::string(kPublicTag) + " " + kAlgorithm + " " + crypto::to_hex(key.public_key.data(), key.public_key.size()) +
           "\n";
}

SigningKey signing_key_from_text(const std::string& text) {
    const std::string hex = key_hex_of(text, kSecretTag);
    std::uint8_t seed[32];
    crypto::from_hex(hex, seed, sizeof seed);
    SigningKey k = key_of_seed(seed);
    sodium_memzero(seed, sizeof seed);
    return k;
}

std::string public_key_from_text(const std::string& text) { return key_hex_of(text, kPublicTag); }

std::string public_key_hex(const SigningKey& key) { return crypto::to_hex(key.public_key.data(), key.public_key.size()); }

std::string key_fingerprint(const std::string& public_key_hex) {
    std::uint8_t pk[32];
    if (!crypto::from_hex(public_key_hex, pk, sizeof pk)) bad_key("a public key must be 64 hex digits");
    const crypto::Digest d = crypto::sha512(std::string(reinterpret_cast<const char*>(pk), sizeof pk));
    return std::string(kAlgorithm) + ":" + crypto::to_hex(d.data(), 8);
}

}  // namespace meshmark
