// Which code bit each carrier takes (docs/method.md §6, "where the code bits
// go"): the payload bits and the parity checks are dealt out over the
// carriers so that a plane cut, which takes a run of neighbouring carriers,
// leaves as few payload bits undecided as the code allows.
#include <algorithm>
#include <array>
#include <cstdint>
#include <numeric>

#include "internal.hpp"
#include "tuning.hpp"

namespace meshmark {
namespace detail {
namespace {

// A bound on the swap search's rounds (each lowers the loss; a cost bound, not a measurement).
constexpr int kMaxPasses = 64;

// Which carriers one cut leaves unread, one flag per carrier.
using CutSet = std::vector<std::uint8_t>;

int gcd(int a, int b) { return b == 0 ? (a < 0 ? -a : a) : gcd(b, a % b); }

// The 98 directions of the primitive integer vectors with coordinates from
// -2 to 2: integers, so every build computes the same heights.
std::vector<Vec3> cut_directions() {
    std::vector<Vec3> out;
    for (int x = -2; x <= 2; ++x)
        for (int y = -2; y <= 2; ++y)
            for (int z = -2; z <= 2; ++z)
                if (gcd(gcd(x, y), z) == 1) out.emplace_back(x, y, z);
    return out;
}

// For each direction and each share of the area in tuning::kPlacementCuts,
// the carriers that a plane cut removing that share from that side leaves
// unread: those whose centre is cut away or within kMinClearance radii of
// the cut (the detector leaves those unread, docs/method.md §5).
std::vector<CutSet> simulated_cuts(const Surface& s, const Metrics& m, const std::vector<Vec3>& centre,
                                   const std::vector<double>& radius) {
    const std::size_t n = centre.size();
    std::vector<std::uint32_t> order(s.n());
    std::vector<double> height(s.n());
    std::vector<CutSet> cuts;
    for (const Vec3& d : cut_directions()) {
        const double len = d.norm();
        for (std::size_t v = 0; v < s.n(); ++v) height[v] = s.P[v].dot(d);
        std::iota(order.begin(), order.end(), 0u);
        std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
            return height[a] != height[b] ? height[a] > height[b] : a < b;
        });
        for (double share : tuning::kPlacementCuts) {
            // the height above which that share of the vertex area lies
            const double want = share * m.area;
            double sum = 0, level = height[order.back()];
            for (std::uint32_t v : order) {
                sum += m.vertex_area[v];
                if (sum >= want) { level = height[v]; break; }
            }
            CutSet cut(n, 0);
            for (std::size_t i = 0; i < n; ++i)
                cut[i] = centre[i].dot(d) >= level - tuning::kMinClearance * radius[i] * len;
            cuts.push_back(std::move(cut));
        }
    }
    return cuts;
}

// The column of code position j in the generator matrix: a payload bit's own
// bit, or a parity check's row, as a mask over the payload bits.
std::uint32_t code_column(int j, int nb, const std::vector<std::string>& parity) {
    if (j < nb) return 1u << j;
    std::uint32_t c = 0;
    const std::string& row = parity[static_cast<std::size_t>(j - nb)];
    for (int b = 0; b < nb; ++b)
        if (row[static_cast<std::size_t>(b)] == '1') c |= 1u << b;
    return c;
}

// The payload bits that the carriers a cut leaves cannot decide: those
// outside the span (over GF(2)) of the read carriers' columns.
int undecided_bits(const std::vector<std::uint32_t>& column, const std::vector<int>& code_of, const CutSet& cut,
                   int nb) {
    std::array<std::uint32_t, 32> pivot{};  // pivot[k]: a basis vector whose top bit is k, or 0
    auto reduce = [&](std::uint32_t v) {
        for (int k = nb - 1; k >= 0 && v; --k)
            if ((v >> k & 1u) && pivot[k]) v ^= pivot[k];
        return v;
    };
    for (std::size_t i = 0; i < cut.size(); ++i) {
        if (cut[i]) continue;
        const std::uint32_t v = reduce(column[static_cast<std::size_t>(code_of[i])]);
        if (!v) continue;
        int top = nb - 1;
        while (!(v >> top & 1u)) --top;
        pivot[top] = v;
    }
    int undecided = 0;
    for (int b = 0; b < nb; ++b) undecided += reduce(1u << b) != 0;
    return undecided;
}

// Cuts that leave some payload bit undecided, then undecided bits in all.
struct Loss {
    int cuts = 0, bits = 0;
    bool operator<(const Loss& o) const { return cuts != o.cuts ? cuts < o.cuts : bits < o.bits; }
};

}  // namespace

std::vector<int> place_code_bits(const Surface& s, const Metrics& m, const std::vector<Vec3>& centre,
                                 const std::vector<double>& radius, int nb, const std::vector<std::string>& parity) {
    const int n = static_cast<int>(centre.size());
    std::vector<int> code_of(static_cast<std::size_t>(n));
    std::iota(code_of.begin(), code_of.end(), 0);
    if (parity.empty() || n != nb + static_cast<int>(parity.size())) return code_of;
    std::vector<std::uint32_t> column(static_cast<std::size_t>(n));
    for (int j = 0; j < n; ++j) column[static_cast<std::size_t>(j)] = code_column(j, nb, parity);
    const std::vector<CutSet> cuts = simulated_cuts(s, m, centre, radius);
    std::vector<int> lost(cuts.size());
    Loss total;
    for (std::size_t c = 0; c < cuts.size(); ++c) {
        lost[c] = undecided_bits(column, code_of, cuts[c], nb);
        total.cuts += lost[c] > 0;
        total.bits += lost[c];
    }
    // Swaps of two carriers' code bits, the best first (ties: the first
    // pair), while one lowers the loss; a swap changes only the cuts that
    // take exactly one of the two.
    for (int pass = 0; pass < kMaxPasses; ++pass) {
        Loss best = total;
        int bx = -1, by = -1;
        for (int x = 0; x < n; ++x)
            for (int y = x + 1; y < n; ++y) {
                std::swap(code_of[x], code_of[y]);
                Loss l = total;
                for (std::size_t c = 0; c < cuts.size(); ++c) {
                    if (cuts[c][x] == cuts[c][y]) continue;
                    const int now = undecided_bits(column, code_of, cuts[c], nb);
                    l.cuts += (now > 0) - (lost[c] > 0);
                    l.bits += now - lost[c];
                }
                std::swap(code_of[x], code_of[y]);
                if (l < best) { best = l; bx = x; by = y; }
            }
        if (bx < 0) break;
        std::swap(code_of[bx], code_of[by]);
        for (std::size_t c = 0; c < cuts.size(); ++c) lost[c] = undecided_bits(column, code_of, cuts[c], nb);
        total = best;
    }
    return code_of;
}

}  // namespace detail
}  // namespace meshmark
