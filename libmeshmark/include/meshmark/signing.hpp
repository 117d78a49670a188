// Ed25519 keys for signed records (docs/claims.md), through libsodium.
//
// A secret key file holds the key's 32-byte seed, a public key file its
// 32-byte public key, each as one line of text:
//   meshmark-secret-key ed25519 <64 hex digits>
//   meshmark-public-key ed25519 <64 hex digits>
// A key's fingerprint, which readers report, is "ed25519:" and the first
// 16 hex digits of the SHA-512 of its public key.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "meshmark/meshmark.hpp"

namespace meshmark {

// A fresh key from the system's random source.
MESHMARK_CXX_API SigningKey generate_signing_key();

// The two key files' text.
MESHMARK_CXX_API std::string secret_key_text(const SigningKey& key);
MESHMARK_CXX_API std::string public_key_text(const SigningKey& key);

// The key's public half as 64 hex digits (as records and key files write it).
MESHMARK_CXX_API std::string public_key_hex(const SigningKey& key);

// Parses a secret key file's text; Error(invalid_argument) naming what is wrong.
MESHMARK_CXX_API SigningKey signing_key_from_text(const std::string& text);
// Parses a public key file's text into the key's 64 hex digits.
MESHMARK_CXX_API std::string public_key_from_text(const std::string& text);

// "ed25519:" + 16 hex digits, of a public key given as 64 hex digits.
MESHMARK_CXX_API std::string key_fingerprint(const std::string& public_key_hex);

}  // namespace meshmark
