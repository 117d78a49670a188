// The payload's parity code: which checks the extra carriers carry, and the
// soft maximum-likelihood decoding of a reading (docs/method.md §6).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <mutex>
#include <utility>
#include <string>
#include <vector>

#include "internal.hpp"

namespace meshmark {
namespace detail {

namespace {

int popcount32(std::uint32_t x) {  // SWAR: the same count everywhere, in constant time
    x = x - ((x >> 1) & 0x55555555u);
    x = (x & 0x33333333u) + ((x >> 2) & 0x33333333u);
    x = (x + (x >> 4)) & 0x0f0f0f0fu;
    return static_cast<int>((x * 0x01010101u) >> 24);
}

// Column b of the checks (bit k set: check k adds payload bit b).
std::vector<std::uint32_t> columns_of(const std::vector<std::string>& parity, int nb) {
    std::vector<std::uint32_t> col(static_cast<std::size_t>(nb), 0);
    for (std::size_t k = 0; k < parity.size(); ++k)
        for (int b = 0; b < nb; ++b)
            if (parity[k][static_cast<std::size_t>(b)] == '1') col[static_cast<std::size_t>(b)] |= 1u << k;
    return col;
}

// Minimum distance of the code with these columns, and how many codewords have it.
std::pair<int, long long> distance_of(const std::vector<std::uint32_t>& col) {
    const int nb = static_cast<int>(col.size());
    std::vector<std::uint32_t> syn(std::size_t{1} << nb, 0);
    int d = std::numeric_limits<int>::max();
    long long a = 0;
    for (int b = 0; b < nb; ++b) {
        const std::size_t half = std::size_t{1} << b;
        for (std::size_t u = 0; u < half; ++u) {
            syn[half + u] = syn[u] ^ col[static_cast<std::size_t>(b)];
            const int w = popcount32(static_cast<std::uint32_t>(half + u)) + popcount32(syn[half + u]);
            if (w < d) { d = w; a = 1; }
            else if (w == d) ++a;
        }
    }
    return {d, a};
}

std::vector<std::uint32_t> greedy_columns(int nb, int r);

}  // namespace

std::vector<std::string> parity_rows(int nb, int r) {
    if (r <= 0 || nb <= 0 || nb > kMaxCodedBits) return {};
    r = std::min(r, kMaxChecks);
    // A pure function of (nb, r), asked for at every attempt of an embedding
    // (tens of milliseconds at 12 bits): made once per process.
    static std::mutex lock;
    static std::map<std::pair<int, int>, std::vector<std::string>> made;
    {
        std::lock_guard<std::mutex> g(lock);
        auto it = made.find({nb, r});
        if (it != made.end()) return it->second;
    }
    std::vector<std::uint32_t> col = greedy_columns(nb, r);
    // The code of one check fewer, extended by the parity of all its bits,
    // where that is better (greedily, 12 bits and 12 checks reach distance 6;
    // extending the 11 checks' Golay code gives 8).
    if (r >= 2) {
        std::vector<std::uint32_t> ext = greedy_columns(nb, r - 1);
        for (std::uint32_t& c : ext)
            if (popcount32(c) % 2 == 0) c |= 1u << (r - 1);  // the overall parity counts the bit and its checks
        const auto dg = distance_of(col), de = distance_of(ext);
        if (de.first > dg.first || (de.first == dg.first && de.second < dg.second)) col = ext;
    }
    std::vector<std::string> rows(static_cast<std::size_t>(r), std::string(static_cast<std::size_t>(nb), '0'));
    for (int k = 0; k < r; ++k)
        for (int b = 0; b < nb; ++b)
            if (col[static_cast<std::size_t>(b)] >> k & 1u) rows[static_cast<std::size_t>(k)][static_cast<std::size_t>(b)] = '1';
    std::lock_guard<std::mutex> g(lock);
    made.emplace(std::make_pair(nb, r), rows);
    return rows;
}

namespace {

// Columns chosen one payload bit at a time, each the candidate that keeps
// the largest minimum distance, then the fewest codewords at it.
std::vector<std::uint32_t> greedy_columns(int nb, int r) {
    // Candidate columns: every nonzero r-bit value (r <= kMaxChecks), heavier
    // first, then by value.
    std::vector<std::uint32_t> cand;
    for (std::uint32_t c = 1; c < (1u << r); ++c) cand.push_back(c);
    std::stable_sort(cand.begin(), cand.end(),
                     [](std::uint32_t a, std::uint32_t b) { return popcount32(a) > popcount32(b); });
    // At most 2^22 weight counts per payload bit: 1023 candidates for 12 bits, 64 for 16.
    cand.resize(std::min(cand.size(), std::max<std::size_t>(64, (std::size_t{1} << 22 >> nb) - 1)));
    // syn[u]: the checks' values for the payload u over the bits chosen so far.
    std::vector<std::uint32_t> syn(1, 0);
    std::vector<std::uint32_t> col;
    int d_old = std::numeric_limits<int>::max();  // the code so far (no nonzero codeword yet)
    long long a_old = 0;
    for (int b = 0; b < nb; ++b) {
        int best_d = -1;
        long long best_a = 0;
        std::uint32_t best_c = cand.front();
        for (std::uint32_t c : cand) {
            // The new codewords are the old payloads with bit b added.
            int d = d_old;
            long long a = a_old;
            for (std::size_t u = 0; u < syn.size(); ++u) {
                const int w = popcount32(static_cast<std::uint32_t>(u)) + 1 + popcount32(syn[u] ^ c);
                if (w < d) { d = w; a = 1; }
                else if (w == d) ++a;
                // d only falls and a only grows: this candidate can no longer win
                if (d < best_d || (d == best_d && a >= best_a)) break;
            }
            if (d > best_d || (d == best_d && a < best_a)) { best_d = d; best_a = a; best_c = c; }
        }
        col.push_back(best_c);
        d_old = best_d;
        a_old = best_a;
        const std::size_t n = syn.size();
        syn.resize(2 * n);
        for (std::size_t u = 0; u < n; ++u) syn[n + u] = syn[u] ^ best_c;
    }
    return col;
}

}  // namespace

std::int64_t vote_weight(double conf) {
    if (!(conf > 0)) return 0;
    return static_cast<std::int64_t>(std::llround(std::min(conf, 0.5) * 1099511627776.0));  // 2^40
}

std::string decode_payload(int nb, const std::vector<std::string>& parity, const std::vector<CodeVote>& votes,
                           const std::vector<CodeVote>& fallback) {
    if (nb <= 0 || nb > kMaxCodedBits) throw Error(Status::internal, "decode_payload: payload size out of range");
    const std::vector<std::uint32_t> col = columns_of(parity, nb);
    const std::size_t N = std::size_t{1} << nb;
    auto value = [&](std::uint32_t u, std::uint32_t s, int code_bit) -> int {
        return code_bit < nb ? static_cast<int>(u >> code_bit & 1u) : static_cast<int>(s >> (code_bit - nb) & 1u);
    };
    // syn for every payload, built bit by bit.
    std::vector<std::uint32_t> syn(N, 0);
    for (int b = 0; b < nb; ++b) {
        const std::size_t half = std::size_t{1} << b;
        for (std::size_t u = 0; u < half; ++u) syn[half + u] = syn[u] ^ col[static_cast<std::size_t>(b)];
    }
    auto score = [&](const std::vector<CodeVote>& vs, std::uint32_t u) {
        std::int64_t t = 0;
        for (const CodeVote& v : vs) t += value(u, syn[u], v.code_bit) == v.bit ? v.weight : -v.weight;
        return t;
    };
    std::vector<std::uint32_t> best;
    std::int64_t top = std::numeric_limits<std::int64_t>::min();
    for (std::uint32_t u = 0; u < N; ++u) {
        const std::int64_t t = score(votes, u);
        if (t > top) { top = t; best.assign(1, u); }
        else if (t == top) best.push_back(u);
    }
    if (best.size() > 1 && !fallback.empty()) {
        std::vector<std::uint32_t> kept;
        std::int64_t top2 = std::numeric_limits<std::int64_t>::min();
        for (std::uint32_t u : best) {
            const std::int64_t t = score(fallback, u);
            if (t > top2) { top2 = t; kept.assign(1, u); }
            else if (t == top2) kept.push_back(u);
        }
        best = std::move(kept);
    }
    std::string bits(static_cast<std::size_t>(nb), '?');
    for (int b = 0; b < nb; ++b) {
        const int first = static_cast<int>(best.front() >> b & 1u);
        bool agree = true;
        for (std::uint32_t u : best)
            if (static_cast<int>(u >> b & 1u) != first) { agree = false; break; }
        if (agree) bits[static_cast<std::size_t>(b)] = static_cast<char>('0' + first);
    }
    return bits;
}

}  // namespace detail
}  // namespace meshmark
