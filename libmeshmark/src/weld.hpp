// The one exact weld: stored vertices at the same position become one vertex
// of the surface. The surface builder, the glTF reader and the glTF checks all
// weld through it, so that they agree on which vertices are one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace meshmark {
namespace detail {

struct Weld {
    std::vector<std::uint32_t> welded_of;  // stored vertex -> welded vertex
    std::vector<std::uint32_t> first_of;   // welded vertex -> its first stored copy
};

// positions: count * 3 doubles (the surface refuses non-finite ones later).
// Welded vertices are numbered in the order of their first stored copy; 0 and
// -0 are the same coordinate.
Weld weld_exact(const double* positions, std::size_t count);

// Every -0 coordinate made 0: the glTF surfaces are welded with their zeros
// unsigned, so that a welded position does not depend on which copy came first.
void unsign_zeros(std::vector<double>& positions);

}  // namespace detail
}  // namespace meshmark
