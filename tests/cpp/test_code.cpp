// The payload's parity code (code.cpp) and its place in the record.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fixtures.hpp"
#include "internal.hpp"
#include "record_edit.hpp"

using namespace meshmark;
using namespace meshmark::detail;

namespace {

// Minimum distance of the code, by enumerating every nonzero payload.
int min_distance(int nb, const std::vector<std::string>& rows) {
    int d = 1 << 30;
    for (std::uint32_t u = 1; u < (1u << nb); ++u) {
        int w = 0;
        for (int b = 0; b < nb; ++b) w += static_cast<int>(u >> b & 1u);
        for (const std::string& row : rows) {
            int v = 0;
            for (int b = 0; b < nb; ++b) v ^= (row[static_cast<std::size_t>(b)] == '1') & static_cast<int>(u >> b & 1u);
            w += v;
        }
        d = std::min(d, w);
    }
    return d;
}

std::string codeword_of(const std::string& bits, const std::vector<std::string>& rows) {
    Record r;
    r.bits = bits;
    r.parity = rows;
    return r.codeword();
}

}  // namespace

// The search finds good codes for 12 bits and 1 to 12 checks: one check is
// the parity of all bits (d 2; d 3 needs 5 checks by the Hamming bound),
// 5 and 6 checks reach the shortened Hamming and extended Hamming codes'
// 3 and 4, 11 the Golay code's 7 and 12 the extended Golay code's 8.
TEST(Code, ParityRowsReachTheBestKnownDistances) {
    EXPECT_EQ(parity_rows(12, 1), std::vector<std::string>{"111111111111"});
    const int want[12] = {2, 2, 2, 2, 3, 4, 4, 4, 5, 6, 7, 8};  // r = 1 .. 12
    for (int r = 1; r <= 12; ++r) {
        const std::vector<std::string> rows = parity_rows(12, r);
        ASSERT_EQ(rows.size(), static_cast<std::size_t>(r));
        const int d = min_distance(12, rows);
        EXPECT_EQ(d, want[r - 1]) << "r = " << r;
        EXPECT_GE(d, 2) << "every single erasure is corrected";
    }
    EXPECT_EQ(min_distance(16, parity_rows(16, 4)), 2);
    EXPECT_TRUE(parity_rows(12, 0).empty());
    EXPECT_TRUE(parity_rows(kMaxCodedBits + 1, 4).empty()) << "too many bits to decode by enumeration";
    EXPECT_EQ(parity_rows(12, 6), parity_rows(12, 6)) << "deterministic";
}

// Soft maximum-likelihood decoding corrects what the distance allows:
// up to d - 1 erasures, or up to (d - 1) / 2 errors among equally sure
// carriers; a less sure carrier is outvoted; what cannot be decided is '?'.
TEST(Code, DecodingCorrectsErasuresAndErrors) {
    const std::string bits = "101100111000";
    const std::vector<std::string> golay = parity_rows(12, 11);
    const std::string cw = codeword_of(bits, golay);
    ASSERT_EQ(cw.size(), 23u);
    auto votes_of = [&](const std::string& read) {
        std::vector<CodeVote> v;
        for (std::size_t i = 0; i < read.size(); ++i)
            if (read[i] != '?') v.push_back({static_cast<int>(i), read[i] - '0', vote_weight(0.4)});
        return v;
    };
    EXPECT_EQ(decode_payload(12, golay, votes_of(cw), {}), bits);
    // six erasures, payload bits among them
    std::string erased = cw;
    for (int i : {0, 2, 3, 7, 15, 22}) erased[static_cast<std::size_t>(i)] = '?';
    EXPECT_EQ(decode_payload(12, golay, votes_of(erased), {}), bits);
    // three errors
    std::string wrong = cw;
    for (int i : {1, 5, 19}) wrong[static_cast<std::size_t>(i)] ^= 1;
    EXPECT_EQ(decode_payload(12, golay, votes_of(wrong), {}), bits);
    // nothing read: nothing decided
    EXPECT_EQ(decode_payload(12, golay, {}, {}), std::string(12, '?'));

    // One check over all bits (d 2): one erasure is filled in, one error is
    // found and the least sure carrier of the check gives way.
    const std::vector<std::string> one = parity_rows(12, 1);
    const std::string c1 = codeword_of(bits, one);
    std::string e1 = c1;
    e1[4] = '?';
    EXPECT_EQ(decode_payload(12, one, votes_of(e1), {}), bits);
    std::vector<CodeVote> v1 = votes_of(c1);
    v1[4].bit ^= 1;
    v1[4].weight = vote_weight(0.1);
    EXPECT_EQ(decode_payload(12, one, v1, {}), bits);
    // two erasures are beyond it: those two bits are undecided, no other
    std::string e2 = c1;
    e2[4] = e2[9] = '?';
    std::string want = bits;
    want[4] = want[9] = '?';
    EXPECT_EQ(decode_payload(12, one, votes_of(e2), {}), want);
    // ... unless a carrier above its band (the fallback) settles the tie
    EXPECT_EQ(decode_payload(12, one, votes_of(e2), {{4, bits[4] - '0', 1}}), bits);
    // A payload bit with two carriers (beyond kMaxChecks checks) is their
    // summed vote: the surer right one outweighs the wrong one, and alone the
    // wrong one would win (no checks here to overrule it).
    std::vector<CodeVote> twice = votes_of(bits);
    twice[2].bit ^= 1;
    twice[2].weight = vote_weight(0.3);
    std::string flipped2 = bits;
    flipped2[2] = flipped2[2] == '1' ? '0' : '1';
    EXPECT_EQ(decode_payload(12, {}, twice, {}), flipped2);
    twice.push_back({2, bits[2] - '0', vote_weight(0.45)});
    EXPECT_EQ(decode_payload(12, {}, twice, {}), bits);
    EXPECT_EQ(parity_rows(12, kMaxChecks + 5).size(), static_cast<std::size_t>(kMaxChecks));
    // Without checks each bit is its own carriers' vote.
    std::string plain = bits;
    plain[3] = '?';
    std::string want_plain = bits;
    want_plain[3] = '?';
    EXPECT_EQ(decode_payload(12, {}, votes_of(plain), {}), want_plain);
}

// Every embed with more carriers than payload bits writes a format 5
// record with its checks; the reader checks them, and records made before
// format 6 are refused.
TEST(Code, RecordCarriesTheChecks) {
    EmbedOptions eo;
    eo.seed = 5;
    eo.bits = "101100111000";
    EmbedResult r = embed(fixtures::bumpy_sphere(5, 16), eo);
    ASSERT_GT(r.record.patches.size(), r.record.bits.size());
    const nlohmann::json j = nlohmann::json::parse(r.record.to_json());
    EXPECT_EQ(j["format_version"], 6);
    ASSERT_TRUE(j.contains("parity"));
    Record back = Record::from_json(r.record.to_json());
    EXPECT_EQ(back.parity, r.record.parity);
    EXPECT_EQ(back.codeword().size(), r.record.patches.size());
    // what each carrier embeds is its code bit xor its mask bit
    for (std::size_t i = 0; i < back.patches.size(); ++i)
        EXPECT_EQ(back.patches[i].embedded,
                  (back.codeword()[static_cast<std::size_t>(back.patches[i].payload_bit)] - '0') ^ (back.mask[i] - '0'));

    nlohmann::json v4 = j;
    v4["format_version"] = 5;
    record_edit::expect_refused(v4, "made before format 6: embed again");
    nlohmann::json none = j;
    none.erase("parity");
    record_edit::expect_refused(none, "'payload_bit' must index the payload");
    nlohmann::json empty = j;
    empty["parity"] = nlohmann::json::array();
    record_edit::expect_refused(empty, "non-empty array");
    nlohmann::json shortrow = j;
    shortrow["parity"][0] = "0101";
    record_edit::expect_refused(shortrow, "parity check 0");
    nlohmann::json zero = j;
    zero["parity"][0] = std::string(12, '0');
    record_edit::expect_refused(zero, "parity check 0");
    nlohmann::json many = j;
    while (many["parity"].size() <= static_cast<std::size_t>(kMaxChecks)) many["parity"].push_back(j["parity"][0]);
    record_edit::expect_refused(many, "parity checks (at most");
    nlohmann::json far = j;
    far["patches"][0]["payload_bit"] = static_cast<int>(r.record.patches.size());
    record_edit::expect_refused(far, "payload_bit");
    // a changed check no longer agrees with what its carrier embedded: flip
    // the check's use of a payload bit that is 1 (its value flips)
    nlohmann::json flipped = j;
    std::string row = flipped["parity"][0].get<std::string>();
    const std::size_t at1 = r.record.bits.find('1');
    ASSERT_NE(at1, std::string::npos);
    row[at1] = row[at1] == '1' ? '0' : '1';
    if (row.find('1') == std::string::npos) row[r.record.bits.find('0')] = '1';  // a 0 bit: the value stays flipped
    flipped["parity"][0] = row;
    Record edited = r.record;
    edited.parity[0] = row;
    ASSERT_NE(edited.codeword(), r.record.codeword());
    record_edit::expect_refused(flipped, "disagrees");

    // one carrier per payload bit: no parity field
    EmbedOptions one = eo;
    one.carriers = 12;
    EmbedResult r4 = embed(fixtures::bumpy_sphere(5, 16), one);
    const nlohmann::json j4 = nlohmann::json::parse(r4.record.to_json());
    EXPECT_EQ(j4["format_version"], 6);
    EXPECT_FALSE(j4.contains("parity"));
}

// The marked mesh reads its payload through the code; the carriers'
// own bits are the codeword's (xor nothing: the mask is undone).
TEST(Code, MarkedMeshReadsTheCodeword) {
    EmbedOptions eo;
    eo.seed = 5;
    eo.bits = "101100111000";
    EmbedResult r = embed(fixtures::bumpy_sphere(5, 16), eo);
    Mesh marked = fixtures::bumpy_sphere(5, 16);
    marked.positions = r.positions;
    Report rep = detect(marked, r.record);
    EXPECT_TRUE(rep.detected);
    EXPECT_EQ(rep.bits, eo.bits);
    EXPECT_EQ(rep.ber, 0.0);
    std::string expect;
    for (const RecordPatch& p : r.record.patches) expect.push_back(r.record.codeword()[static_cast<std::size_t>(p.payload_bit)]);
    EXPECT_EQ(rep.carrier_bits, expect);
    for (const PatchReport& p : rep.per_patch) EXPECT_EQ(p.bit, p.expected);
}
