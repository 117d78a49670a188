// Record format 6's derived keys (docs/claims.md, "a record that cannot be
// fitted"): what a record may choose is derived from a commitment to what was
// measured on the original before anything was embedded, so that editing a
// measured value draws a new keyed pattern instead of explaining a mesh.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "crypto.hpp"
#include "internal.hpp"

namespace meshmark {
namespace detail {

// The key every keyed choice of a record is drawn from (32 bytes).
using KeyRoot = std::array<std::uint8_t, 32>;

// SHA-512 (hex) of the welded geometry of the original: the input counts,
// the surface positions (exact IEEE-754 bits) and its triangles.
std::string original_digest(const Surface& s);

// The commitment to the original: the tag, Record::original and, when the
// record has a global layer, the global measurements made on the original
// before it was marked (edges, stats, centre, radius).
crypto::Digest original_commitment(const Record& r);

// The message a key proof signs: a domain tag and the original's commitment.
std::string key_proof_message(const crypto::Digest& original);

// The key root of record r: with r.key_proof, the hash of that proof (an
// Ed25519 signature of key_proof_message by r.signer_key, checked here);
// without, the hash of r.seed and the original's commitment. Throws
// Error(invalid_record) for a proof that does not verify.
KeyRoot key_root(const Record& r);
// The same from a key proof's bytes (hex) or a seed, for the embedder.
KeyRoot key_root_of_proof(const std::string& proof_hex);
KeyRoot key_root_of_seed(std::uint64_t seed, const crypto::Digest& original);

// The commitment to the patches' measured fields: the parameters, the
// reference figures, the anchors, the mesh counts and, per patch, salient,
// area, dist, centre, radius, window_area, boundary_clearance and
// centre_vertex (never what the embedder computes after it draws the key:
// gain, salient_marked, shape, embedded, payload_bit, mask).
crypto::Digest patch_commitment(const Record& r);

// 64-bit keys drawn from the root: the global layer's carriers, the random
// payload, and the patches' pattern (also from their commitment).
std::uint64_t global_key(const KeyRoot& root);
std::uint64_t payload_key(const KeyRoot& root);
std::uint64_t patch_key(const KeyRoot& root, const crypto::Digest& patches);

// The carriers' keyed pattern: nearly balanced, uniform among such patterns.
std::string balanced_pattern(std::uint64_t key, int n);

// Refuses (Error(invalid_record), one line naming the field) a record whose
// stored keyed fields (patches' embedded, global mask and code_bits) are not
// the ones derived from its commitment.
void check_derived_keys(const Record& r);

}  // namespace detail
}  // namespace meshmark
