// Claims a stranger cannot make (issue 23, docs/claims.md): a forger who
// embeds into someone else's mesh, throws the output away and edits the
// record must not get "detected" on the untouched mesh.
#include <gtest/gtest.h>

#include <string>

#include <nlohmann/json.hpp>

#include "fixtures.hpp"
#include "meshmark/signing.hpp"
#include "internal.hpp"
#include "record_edit.hpp"

using namespace meshmark;
using nlohmann::json;

namespace {

// The stranger's mesh, and the forger's mark of it (whose output the forger
// discards, keeping the record).
struct Forgery {
    Mesh stranger = fixtures::bumpy_sphere(5, 16);
    EmbedResult marked;
    Forgery() {
        EmbedOptions o;
        o.seed = 11;
        o.bits = "101100111000";
        marked = embed(stranger, o);
    }
    json record_json() const { return json::parse(marked.record.to_json()); }
};

const Forgery& forgery() {
    static const Forgery f;
    return f;
}

}  // namespace

// The first forgery: the record's alpha_detect set to 1 with the
// checksum made anew. The decision is the detector's, so the untouched
// mesh still reads "not detected".
TEST(Claims, TheRecordCannotChooseTheThreshold) {
    const Forgery& f = forgery();
    json j = f.record_json();
    j["params"]["alpha_detect"] = 1.0;
    const Record edited = Record::from_json(record_edit::rechecksum(j));
    const Report rep = detect(f.stranger, edited);
    EXPECT_FALSE(rep.detected) << "p-value " << rep.p_value;
    EXPECT_GT(rep.p_value, DetectOptions().alpha);
}

// The detector's alpha decides both ways: the genuine mark is detected at
// the default and not at a threshold below its p-value; a bad alpha is an
// invalid argument.
TEST(Claims, TheDetectorsAlphaDecides) {
    const Forgery& f = forgery();
    const Mesh marked{f.marked.positions, f.stranger.faces};
    const Report genuine = detect(marked, f.marked.record);
    ASSERT_TRUE(genuine.detected);
    DetectOptions strict;
    strict.alpha = genuine.p_value / 2;
    EXPECT_FALSE(detect(marked, f.marked.record, strict).detected);
    for (double bad : {0.0, 1.0, -0.5}) {
        DetectOptions o;
        o.alpha = bad;
        try {
            detect(marked, f.marked.record, o);
            ADD_FAILURE() << "alpha " << bad << " accepted";
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), Status::invalid_argument);
        }
    }
}

// Keys: the files' text reads back to the same key, and a fingerprint is
// "ed25519:" and 16 hex digits; malformed key files are refused by name.
TEST(Claims, KeyFilesRoundTrip) {
    const SigningKey k = generate_signing_key();
    const SigningKey back = signing_key_from_text(secret_key_text(k));
    EXPECT_EQ(back.seed, k.seed);
    EXPECT_EQ(back.public_key, k.public_key);
    EXPECT_EQ(public_key_from_text(public_key_text(k)), public_key_hex(k));
    const std::string fp = key_fingerprint(public_key_hex(k));
    EXPECT_EQ(fp.size(), 8u + 16u);
    EXPECT_EQ(fp.rfind("ed25519:", 0), 0u);
    for (const char* bad : {"", "meshmark-secret-key ed25519 12", "meshmark-public-key ed25519 " /* wrong tag */,
                            "meshmark-secret-key rsa 00"}) {
        EXPECT_THROW(signing_key_from_text(bad), Error) << bad;
    }
    EXPECT_THROW(public_key_from_text(secret_key_text(k)), Error);  // a secret key is not a public key
}

// A signed record reads back with its signer; any edit after signing, even
// with the checksum made anew, is refused; an unsigned record reads as such.
TEST(Claims, SignedRecordsVerify) {
    const Forgery& f = forgery();
    EXPECT_EQ(f.marked.record.signer(), "unsigned");
    EXPECT_EQ(Record::from_json(f.marked.record.to_json()).signer(), "unsigned");
    const SigningKey k = generate_signing_key();
    Record signed_rec = f.marked.record;
    signed_rec.sign(k);
    const Record back = Record::from_json(signed_rec.to_json());
    EXPECT_EQ(back.signer(), key_fingerprint(public_key_hex(k)));
    const Mesh marked{f.marked.positions, f.stranger.faces};
    const Report rep = detect(marked, back);
    EXPECT_TRUE(rep.detected);
    EXPECT_EQ(rep.signer, back.signer());
    json j = json::parse(signed_rec.to_json());
    j["patches"][0]["salient"] = j["patches"][0]["salient"].get<double>() * 0.98;
    record_edit::expect_refused(j, "signature does not verify");
    json other = json::parse(signed_rec.to_json());
    other["signature"]["public_key"] = public_key_hex(generate_signing_key());  // claimed by another key
    record_edit::expect_refused(other, "signature does not verify");
}

// The signature is made by embed itself when the options carry a key.
TEST(Claims, EmbedSigns) {
    const SigningKey k = generate_signing_key();
    EmbedOptions o;
    o.seed = 12;
    o.bits = "101100111000";
    o.global_layer = false;
    o.sign = true;
    o.signing_key = k;
    const EmbedResult r = embed(fixtures::bumpy_sphere(5, 16), o);
    EXPECT_EQ(Record::from_json(r.record.to_json()).signer(), key_fingerprint(public_key_hex(k)));
}
