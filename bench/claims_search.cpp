// meshmark-claims: what the search attack on a format 6 record costs
// (docs/claims.md, "What a detection proves"). A forger marks a stranger's
// mesh, fits the record's salient values to the untouched mesh (forgery 2)
// and then, since the keyed pattern is derived from what he fitted,
// perturbs one fitted value by a few units in the last place per try until
// the derived pattern happens to read on the stranger's mesh. The reading
// is made once (it does not depend on the key); each try is a commitment,
// a derivation and the exact p-value. Prints the cost of a try, how many
// tries reached each threshold, and checks the first success with detect.
// Also times one Argon2id derivation (libsodium's interactive limits),
// the cost a memory-hard step would add to every try and every reader.
//   meshmark-claims [TRIES]        (default 100000; seeds fixed)
#include <sodium.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "commitment.hpp"
#include "fixtures.hpp"
#include "internal.hpp"

using namespace meshmark;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The forger's record made consistent with the pattern derived from it.
void make_consistent(Record& r) {
    const std::string E = detail::balanced_pattern(detail::patch_key(detail::key_root(r), detail::patch_commitment(r)),
                                                   static_cast<int>(r.patches.size()));
    const std::string code = r.codeword();
    for (std::size_t i = 0; i < r.patches.size(); ++i) {
        r.patches[i].embedded = E[i] - '0';
        r.mask[i] = static_cast<char>('0' + ((code[r.patches[i].payload_bit] - '0') ^ (E[i] - '0')));
    }
}

}  // namespace

int main(int argc, char** argv) {
    const long tries = argc > 1 ? std::atol(argv[1]) : 100000;
    const Mesh stranger = fixtures::bumpy_sphere(5, 16);
    EmbedOptions o;
    o.seed = 11;
    o.bits = "101100111000";
    Record fitted = embed(stranger, o).record;
    for (RecordPatch& p : fitted.patches)
        if (p.embedded == 1) p.salient /= 1 + fitted.params.h;
    make_consistent(fitted);
    // The reading of the stranger's mesh: each carrier's physical level
    // (its bit xor its mask bit), the same for every pattern.
    const Report base = detect(stranger, fitted);
    std::string level(fitted.patches.size(), '?');
    int read = 0, ones = 0;
    for (std::size_t i = 0; i < level.size(); ++i) {
        const char b = base.carrier_bits[i];
        if (b == '?') continue;
        level[i] = static_cast<char>('0' + ((b - '0') ^ (fitted.mask[i] - '0')));
        ++read;
        ones += level[i] - '0';
    }
    const int n = static_cast<int>(level.size());
    std::printf("stranger's mesh: %d of %d carriers read (%d raised); fitted record p-value %.3g, %s\n", read, n, ones,
                base.p_value, base.detected ? "DETECTED" : "not detected");
    long hits3 = 0, hits6 = 0, first = -1;
    double best = 1;
    Record t = fitted;
    const double s0 = fitted.patches[0].salient;
    const auto t0 = std::chrono::steady_clock::now();
    for (long k = 1; k <= tries; ++k) {
        t.patches[0].salient = std::nextafter(s0, 2 * s0) + static_cast<double>(k) * (s0 * 1e-15);
        const std::string E = detail::balanced_pattern(detail::patch_key(detail::key_root(t), detail::patch_commitment(t)), n);
        int agree = 0;
        for (int i = 0; i < n; ++i) agree += level[i] != '?' && level[i] == E[i];
        const double p = detail::pattern_tail(n, read, ones, agree);
        best = std::min(best, p);
        if (p <= 1e-3 && ++hits3 == 1) first = k;
        if (p <= 1e-6) ++hits6;
    }
    const double per_try = seconds_since(t0) / static_cast<double>(tries);
    std::printf("%ld tries, %.1f us per try: %ld reach p <= 1e-3 (%.2g per try), %ld reach p <= 1e-6; smallest p %.3g\n",
                tries, per_try * 1e6, hits3, static_cast<double>(hits3) / tries, hits6, best);
    if (first > 0) {
        t.patches[0].salient = std::nextafter(s0, 2 * s0) + static_cast<double>(first) * (s0 * 1e-15);
        make_consistent(t);
        const Report won = detect(stranger, Record::from_json(t.to_json()));
        std::printf("try %ld checked by detect: p-value %.3g, %s\n", first, won.p_value,
                    won.detected ? "watermark DETECTED on the stranger's mesh" : "not detected");
    }
    if (sodium_init() < 0) return 1;
    unsigned char out[32], salt[crypto_pwhash_SALTBYTES] = {0};
    const std::string pass(64, 'k');
    const auto t1 = std::chrono::steady_clock::now();
    if (crypto_pwhash(out, sizeof out, pass.data(), pass.size(), salt, crypto_pwhash_OPSLIMIT_INTERACTIVE,
                      crypto_pwhash_MEMLIMIT_INTERACTIVE, crypto_pwhash_ALG_ARGON2ID13) != 0)
        return 1;
    std::printf("one Argon2id derivation (interactive: ops %d, %d MiB): %.3f s\n",
                static_cast<int>(crypto_pwhash_OPSLIMIT_INTERACTIVE), static_cast<int>(crypto_pwhash_MEMLIMIT_INTERACTIVE >> 20),
                seconds_since(t1));
    return 0;
}
