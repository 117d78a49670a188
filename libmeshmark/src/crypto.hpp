// The cryptographic primitives records use (libsodium): Ed25519 detached
// signatures and SHA-512, with keys and signatures as lowercase hex.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "meshmark/signing.hpp"

namespace meshmark {
namespace crypto {

using Digest = std::array<std::uint8_t, 64>;

Digest sha512(const std::string& bytes);

// The signature (128 hex digits) of `message` by `key`.
std::string sign(const SigningKey& key, const std::string& message);
// Whether `signature_hex` is a valid signature of `message` by the key
// `public_key_hex`; false for malformed hex too.
bool verify(const std::string& public_key_hex, const std::string& signature_hex, const std::string& message);

std::string to_hex(const std::uint8_t* bytes, std::size_t n);
// Decodes exactly n bytes of hex (either case); false if `hex` is anything else.
bool from_hex(const std::string& hex, std::uint8_t* out, std::size_t n);

}  // namespace crypto
}  // namespace meshmark
