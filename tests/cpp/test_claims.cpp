// Claims a stranger cannot make (issue 23, docs/claims.md): a forger who
// embeds into someone else's mesh, throws the output away and edits the
// record must not get "detected" on the untouched mesh.
#include <gtest/gtest.h>

#include <string>

#include <nlohmann/json.hpp>

#include "fixtures.hpp"
#include "meshmark/signing.hpp"
#include "commitment.hpp"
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

namespace {

// The code bits of a record's JSON (payload, then each parity check's value).
std::string code_of(const json& j) {
    std::string code = j["bits"].get<std::string>();
    if (j.contains("parity"))
        for (const json& row : j["parity"]) {
            int v = 0;
            const std::string r = row.get<std::string>();
            for (std::size_t b = 0; b < r.size(); ++b) v ^= (r[b] == '1') & (code[b] == '1');
            code.push_back(static_cast<char>('0' + v));
        }
    return code;
}

// The second forgery on record JSON j: where a 1 is embedded, an
// original whose salient value was lower by (1 + h).
void divide_salient(json& j) {
    const double h = j["params"]["h"].get<double>();
    for (json& p : j["patches"])
        if (p["embedded"].get<int>() == 1) p["salient"] = p["salient"].get<double>() / (1 + h);
}

// The third: nothing raised, and the mask says the code bits.
void mask_to_code(json& j) {
    const std::string code = code_of(j);
    std::string mask;
    for (json& p : j["patches"]) {
        mask.push_back(code[p["payload_bit"].get<int>()]);
        p["embedded"] = 0;
    }
    j["mask"] = mask;
}

// A forged record fails if it is refused as invalid because its keyed
// pattern is not the one derived from it, or, read, leaves the stranger's
// untouched mesh "not detected".
void expect_forgery_fails(const std::string& text, const Mesh& stranger, const char* what) {
    Record rec;
    try {
        rec = Record::from_json(text);
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), Status::invalid_record) << what << ": " << e.what();
        EXPECT_NE(std::string(e.what()).find("disagrees with the key derived"), std::string::npos) << what << ": " << e.what();
        return;
    }
    const Report rep = detect(stranger, rec);
    EXPECT_FALSE(rep.detected) << what << ": the stranger's mesh reads detected, p-value " << rep.p_value;
}

}  // namespace

// The forgeries 2 and 3 (checksum made anew) on the stranger's
// untouched mesh: refused, or not detected. Both read "DETECTED" before
// format 6 (the record chose its own salient values and keyed pattern).
TEST(Claims, FittedSalientValuesDoNotClaimAStrangersMesh) {
    const Forgery& f = forgery();
    ASSERT_FALSE(detect(f.stranger, f.marked.record).detected);  // the forger's own record, untouched
    json j = f.record_json();
    divide_salient(j);
    expect_forgery_fails(record_edit::rechecksum(j), f.stranger, "forgery 2 (salient / (1 + h))");
}

TEST(Claims, AMaskSetToTheCodeDoesNotClaimAStrangersMesh) {
    const Forgery& f = forgery();
    json j = f.record_json();
    mask_to_code(j);
    expect_forgery_fails(record_edit::rechecksum(j), f.stranger, "forgery 3 (embedded 0, mask = code)");
}

// The forger with his own key: he marks the stranger's mesh with it, fits
// the record as in forgery 2 or 3 and signs the fitted record with his key.
TEST(Claims, AForgerSigningHisFittedRecordDoesNotClaimAStrangersMesh) {
    const Forgery& f = forgery();
    const SigningKey own = generate_signing_key();
    EmbedOptions o;
    o.seed = 21;
    o.bits = "010011101100";
    o.sign = true;
    o.signing_key = own;
    const EmbedResult mine = embed(f.stranger, o);
    for (int edit = 0; edit < 2; ++edit) {
        Record fitted = mine.record;
        const std::string code = fitted.codeword();
        for (std::size_t i = 0; i < fitted.patches.size(); ++i) {
            RecordPatch& p = fitted.patches[i];
            if (edit == 0) {
                if (p.embedded == 1) p.salient /= 1 + fitted.params.h;
            } else {
                p.embedded = 0;
                fitted.mask[i] = code[p.payload_bit];
            }
        }
        fitted.sign(own);
        expect_forgery_fails(fitted.to_json(), f.stranger, edit == 0 ? "own key, forgery 2" : "own key, forgery 3");
    }
}

// The forger who makes his fitted record consistent again (the derivation
// is public): the pattern is drawn anew from the fitted values, which were
// fitted to the old one, so the stranger's mesh does not read it.
TEST(Claims, AConsistentFittedRecordReadsNotDetected) {
    const Forgery& f = forgery();
    Record fitted = f.marked.record;
    const double h = fitted.params.h;
    for (RecordPatch& p : fitted.patches)
        if (p.embedded == 1) p.salient /= 1 + h;
    EXPECT_THROW(detect(f.stranger, fitted), Error);  // inconsistent: refused
    const detail::KeyRoot root = detail::key_root(fitted);
    const std::string E = detail::balanced_pattern(detail::patch_key(root, detail::patch_commitment(fitted)),
                                                   static_cast<int>(fitted.patches.size()));
    const std::string code = fitted.codeword();
    for (std::size_t i = 0; i < fitted.patches.size(); ++i) {
        fitted.patches[i].embedded = E[i] - '0';
        fitted.mask[i] = static_cast<char>('0' + ((code[fitted.patches[i].payload_bit] - '0') ^ (E[i] - '0')));
    }
    const Record back = Record::from_json(fitted.to_json());  // consistent: read
    const Report rep = detect(f.stranger, back);
    EXPECT_FALSE(rep.detected) << "p-value " << rep.p_value;
    EXPECT_GT(rep.p_value, 1e-3);
}

// Format 6 binds the record to its original: the digest of the original's
// welded geometry, checked by verify_original; another mesh (the marked
// copy) is not the original; records before format 6 are refused.
TEST(Claims, TheRecordNamesItsOriginal) {
    const Forgery& f = forgery();
    EXPECT_EQ(f.marked.record.original.size(), 128u);
    EXPECT_EQ(verify_original(f.stranger, f.marked.record), "");
    const Mesh marked{f.marked.positions, f.stranger.faces};
    EXPECT_NE(verify_original(marked, f.marked.record).find("not the original"), std::string::npos);
    json j = f.record_json();
    j["original"] = std::string(128, '0');
    record_edit::expect_refused(j, "disagrees with the key derived");
    json old = f.record_json();
    old["format_version"] = 5;
    record_edit::expect_refused(old, "made before format 6: embed again");
}

// A signed embed carries a key proof; it is checked against the signer's
// key, and a record whose proof is another key's is refused.
TEST(Claims, TheKeyProofIsTheSigners) {
    const SigningKey k = generate_signing_key();
    EmbedOptions o;
    o.seed = 12;
    o.bits = "101100111000";
    o.sign = true;
    o.signing_key = k;
    const Mesh m = fixtures::bumpy_sphere(5, 16);
    const EmbedResult r = embed(m, o);
    ASSERT_EQ(r.record.key_proof.size(), 128u);
    const Mesh marked{r.positions, m.faces};
    EXPECT_TRUE(detect(marked, Record::from_json(r.record.to_json())).detected);
    // the same record, proof and signature remade by another key over the same body
    Record other = r.record;
    other.key_proof = crypto::sign(generate_signing_key(), detail::key_proof_message(detail::original_commitment(other)));
    other.sign(k);
    try {
        Record::from_json(other.to_json());
        ADD_FAILURE() << "a key proof by another key was read";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("'key_proof' does not verify"), std::string::npos) << e.what();
    }
}
