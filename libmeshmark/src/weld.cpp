// The exact weld (weld.hpp): a sort of the vertices by (x, y, z, index), then
// each run of equal positions merged into its first copy.
#include "weld.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace meshmark {
namespace detail {

namespace {
// A total order on coordinates (NaN after every number, all NaNs one value),
// so that the sort stays well defined on a reader's unchecked input.
bool before(double x, double y) { return !std::isnan(x) && (std::isnan(y) || x < y); }
bool same(double x, double y) { return x == y || (std::isnan(x) && std::isnan(y)); }

bool same_position(const double* p, std::uint32_t a, std::uint32_t b) {
    return same(p[3 * a], p[3 * b]) && same(p[3 * a + 1], p[3 * b + 1]) && same(p[3 * a + 2], p[3 * b + 2]);
}

// The vertices in (x, y, z) order, the index breaking ties, so that each run
// of one position starts with its first copy.
std::vector<std::uint32_t> position_order(const double* p, std::size_t count) {
    std::vector<std::uint32_t> order(count);
    std::iota(order.begin(), order.end(), 0u);
    std::sort(order.begin(), order.end(), [p](std::uint32_t a, std::uint32_t b) {
        for (int k = 0; k < 3; ++k) {
            if (before(p[3 * a + k], p[3 * b + k])) return true;
            if (before(p[3 * b + k], p[3 * a + k])) return false;
        }
        return a < b;
    });
    return order;
}
}  // namespace

Weld weld_exact(const double* positions, std::size_t count) {
    const std::vector<std::uint32_t> order = position_order(positions, count);
    std::vector<std::uint32_t> first(count);  // stored vertex -> the first copy of its position
    for (std::size_t i = 0; i < count;) {
        std::size_t j = i + 1;
        while (j < count && same_position(positions, order[j], order[i])) ++j;
        for (std::size_t k = i; k < j; ++k) first[order[k]] = order[i];
        i = j;
    }
    Weld w;
    w.welded_of.resize(count);
    for (std::size_t i = 0; i < count; ++i) {
        if (first[i] == i) {  // a first copy opens the next welded vertex
            w.welded_of[i] = static_cast<std::uint32_t>(w.first_of.size());
            w.first_of.push_back(static_cast<std::uint32_t>(i));
        } else {
            w.welded_of[i] = w.welded_of[first[i]];
        }
    }
    return w;
}

void unsign_zeros(std::vector<double>& positions) {
    for (double& x : positions)
        if (x == 0) x = 0.0;
}

}  // namespace detail
}  // namespace meshmark
