// Checks every reader makes on numbers taken from a file before it uses them:
// overflow-safe sums and products, the process-wide limits, and the nesting
// depth of JSON text (the JSON parser recurses, so deep nesting is refused
// before parsing).
#pragma once

#include <cstdint>
#include <string>

#include "meshmark/limits.hpp"
#include "meshmark/meshmark.hpp"

namespace meshmark {
namespace guard {

// a + b and a * b, or false where the result does not fit in 64 bits.
inline bool add(std::uint64_t a, std::uint64_t b, std::uint64_t& out) { return !__builtin_add_overflow(a, b, &out); }
inline bool mul(std::uint64_t a, std::uint64_t b, std::uint64_t& out) { return !__builtin_mul_overflow(a, b, &out); }

// Throws Error(status, "<what> (<value>) is over the limit of <limit> (<limit_name>)")
// if value > limit.
void at_most(std::uint64_t value, std::uint64_t limit, const char* limit_name, const std::string& what,
             Status status = Status::invalid_mesh);

// The byte offset in text where arrays and objects nest deeper than
// max_depth, or std::string::npos if they never do (strings are skipped).
std::size_t json_too_deep(const std::string& text, std::uint32_t max_depth);

// Throws Error(status, what + ": ...") if text is longer than max_bytes (the
// limit called bytes_limit_name) or nests deeper than max_depth.
void json_text(const std::string& text, std::uint64_t max_bytes, const char* bytes_limit_name, std::uint32_t max_depth,
               const std::string& what, Status status);

// text with every control character, and every byte of a non-UTF-8
// sequence, written as \xHH (\n as \n), so a name from a file cannot break
// a one-line message.
std::string printable(const std::string& text);

}  // namespace guard
}  // namespace meshmark
