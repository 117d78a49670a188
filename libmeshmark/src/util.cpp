// Small shared utilities: PRNG, CRC-32, binomial tail, PSNR, status names.
#include <cmath>
#include <limits>

#include "internal.hpp"

namespace meshmark {

const char* status_name(Status s) noexcept {
    switch (s) {
        case Status::ok: return "ok";
        case Status::invalid_argument: return "invalid argument";
        case Status::invalid_mesh: return "invalid mesh";
        case Status::invalid_record: return "invalid record";
        case Status::capacity: return "not enough capacity";
        case Status::io_error: return "I/O error";
        case Status::not_detected: return "watermark not detected";
        case Status::internal: return "internal error";
    }
    return "unknown";
}

namespace detail {

std::uint64_t splitmix64(std::uint64_t& state) {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

namespace {
// The CRC-32 (IEEE, reflected) table, built at compile time: nothing is
// written when threads first compute a checksum.
struct CrcTable {
    std::uint32_t entry[256] = {};
    constexpr CrcTable() {
        for (std::uint32_t i = 0; i < 256; ++i) {
            std::uint32_t c = i;
            for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
            entry[i] = c;
        }
    }
};
constexpr CrcTable kCrcTable;
static_assert(kCrcTable.entry[1] == 0x77073096u, "CRC-32 table");

// log Gamma(x) without touching the global `signgam` std::lgamma sets (a
// data race when threads run detection at once). glibc's lgamma_r is the same
// computation as its lgamma, so results do not change; elsewhere (the
// single-threaded WebAssembly build) std::lgamma is used.
double log_gamma(double x) {
#ifdef __GLIBC__
    int sign = 0;
    return lgamma_r(x, &sign);
#else
    return std::lgamma(x);
#endif
}
}  // namespace

std::uint32_t crc32(const std::string& bytes) {
    std::uint32_t c = 0xffffffffu;
    for (unsigned char ch : bytes) c = kCrcTable.entry[(c ^ ch) & 0xff] ^ (c >> 8);
    return c ^ 0xffffffffu;
}

double binomial_tail_half(int n, int k) {
    if (k <= 0) return 1.0;
    if (k > n) return 0.0;
    // sum_{i>=k} C(n,i) / 2^n, in log space for large n
    double total = 0;
    for (int i = k; i <= n; ++i) {
        double lc = log_gamma(n + 1.0) - log_gamma(i + 1.0) - log_gamma(n - i + 1.0);
        total += std::exp(lc - n * std::log(2.0));
    }
    return std::min(1.0, total);
}

namespace {
double log_choose(int n, int k) {
    return log_gamma(n + 1.0) - log_gamma(k + 1.0) - log_gamma(n - k + 1.0);
}
}  // namespace

double balanced_tail(int n, int n1, int r, int w, int c) {
    // Y: the pattern's ones among the r read carriers, hypergeometric (n, n1, r);
    // X: those of them on a reading of one, hypergeometric (r, w, Y). The
    // agreements are X + (r - w) - (Y - X).
    if (c <= 0) return 1.0;
    if (r <= 0 || n <= 0) return 0.0;
    double total = 0;
    const double lnr = log_choose(n, r);
    for (int y = std::max(0, r - (n - n1)); y <= std::min(r, n1); ++y) {
        const double py = std::exp(log_choose(n1, y) + log_choose(n - n1, r - y) - lnr);
        const double lry = log_choose(r, y);
        for (int x = std::max(0, y - (r - w)); x <= std::min(w, y); ++x)
            if (2 * x + r - w - y >= c) total += py * std::exp(log_choose(w, x) + log_choose(r - w, y - x) - lry);
    }
    return std::min(1.0, total);
}

void pattern_ones_range(int n, int* lo, int* hi) {
    const int d = std::max(1, n / 6);
    *lo = std::max(0, n / 2 - d);
    *hi = std::min(n, (n + 1) / 2 + d);
}

double pattern_tail(int n, int r, int w, int c) {
    int lo = 0, hi = 0;
    pattern_ones_range(n, &lo, &hi);
    // weights C(n, k) / sum, in logs
    double top = -1e300;
    for (int k = lo; k <= hi; ++k) top = std::max(top, log_choose(n, k));
    double z = 0, total = 0;
    for (int k = lo; k <= hi; ++k) {
        const double wk = std::exp(log_choose(n, k) - top);
        z += wk;
        total += wk * balanced_tail(n, k, r, w, c);
    }
    return z > 0 ? std::min(1.0, total / z) : 1.0;
}

double psnr_positions(const std::vector<Vec3>& a, const std::vector<Vec3>& b, double diag) {
    double se = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        Vec3 d = a[i] - b[i];
        se += d.dot(d);
    }
    if (se == 0) return std::numeric_limits<double>::infinity();
    double rmse = std::sqrt(se / static_cast<double>(a.size()));
    return 20.0 * std::log10(diag / rmse);
}

}  // namespace detail

double psnr(const MeshView& original, const double* other) {
    if (!original.positions || !other || original.vertex_count == 0)
        throw Error(Status::invalid_argument, "psnr: empty mesh");
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    double se = 0;
    for (std::size_t i = 0; i < original.vertex_count; ++i) {
        for (int k = 0; k < 3; ++k) {
            double v = original.positions[3 * i + k];
            lo[k] = std::min(lo[k], v);
            hi[k] = std::max(hi[k], v);
            double d = v - other[3 * i + k];
            se += d * d;
        }
    }
    double diag = std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                            (hi[2] - lo[2]) * (hi[2] - lo[2]));
    if (se == 0) return std::numeric_limits<double>::infinity();
    return 20.0 * std::log10(diag / std::sqrt(se / static_cast<double>(original.vertex_count)));
}

}  // namespace meshmark
