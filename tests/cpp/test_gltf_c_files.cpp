// The glTF C ABI from files: a .gltf with an external .bin is marked and
// detected through meshmark_gltf_embed_file / meshmark_gltf_detect_file.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "meshmark/io.hpp"
#include "meshmark/meshmark_gltf.h"
#include "test_gltf_util.hpp"

namespace {

std::string temp_dir() {
    char tmpl[] = "/tmp/meshmark-cfiles-XXXXXX";
    const char* d = mkdtemp(tmpl);
    return d ? d : "";
}

bool exists(const std::string& p) { return std::ifstream(p).good(); }

// A .glb's JSON and BIN chunk laid out as name.gltf + name.bin in dir.
void write_gltf_with_bin(const std::string& glb, const std::string& dir, const std::string& name) {
    std::uint32_t jlen, blen;
    std::memcpy(&jlen, glb.data() + 12, 4);
    std::memcpy(&blen, glb.data() + 20 + jlen, 4);
    nlohmann::ordered_json doc = nlohmann::ordered_json::parse(glb.substr(20, jlen));
    doc["buffers"][0]["uri"] = name + ".bin";
    std::ofstream(dir + "/" + name + ".gltf") << doc.dump(1);
    std::ofstream(dir + "/" + name + ".bin", std::ios::binary) << glb.substr(28 + jlen, blen);
}

}  // namespace

TEST(GltfCApiFiles, GltfWithExternalBinIsMarkedAndDetected) {
    std::string corpus = gltf_test::corpus_dir();
    if (corpus.empty()) GTEST_SKIP() << "corpus not found (set MESHMARK_CORPUS)";
    std::string dir = temp_dir();
    ASSERT_FALSE(dir.empty());
    write_gltf_with_bin(meshmark::io::read_file(corpus + "/classic/threedscans/tennyson_10k.glb"), dir, "bust");

    meshmark_gltf_result* marked = nullptr;
    ASSERT_EQ(meshmark_gltf_embed_file((dir + "/bust.gltf").c_str(), (dir + "/marked.gltf").c_str(), nullptr, &marked),
              MESHMARK_OK)
        << meshmark_last_error();
    EXPECT_EQ(meshmark_gltf_result_detected(marked), 1);
    std::size_t n = 99;
    EXPECT_EQ(meshmark_gltf_result_data(marked, &n), nullptr);
    EXPECT_EQ(n, 0u);
    EXPECT_TRUE(exists(dir + "/marked.bin"));  // the external buffer stays external
    std::string record = meshmark_gltf_result_json(marked);
    meshmark_gltf_result_destroy(marked);

    meshmark_gltf_result* report = nullptr;
    ASSERT_EQ(meshmark_gltf_detect_file((dir + "/marked.gltf").c_str(), record.c_str(), 0, &report), MESHMARK_OK)
        << meshmark_last_error();
    EXPECT_EQ(meshmark_gltf_result_detected(report), 1);
    EXPECT_STREQ(meshmark_gltf_result_verdict(report), "detected");
    meshmark_gltf_result_destroy(report);
    ASSERT_EQ(meshmark_gltf_detect_file((dir + "/bust.gltf").c_str(), record.c_str(), 0, &report), MESHMARK_OK);
    EXPECT_EQ(meshmark_gltf_result_detected(report), 0);  // the unmarked original
    EXPECT_STREQ(meshmark_gltf_result_verdict(report), "not found");
    meshmark_gltf_result_destroy(report);

    // the .bin missing: a clear error naming it, and no output
    std::remove((dir + "/bust.bin").c_str());
    EXPECT_EQ(meshmark_gltf_embed_file((dir + "/bust.gltf").c_str(), (dir + "/again.gltf").c_str(), nullptr, &marked),
              MESHMARK_INVALID_MESH);
    EXPECT_EQ(marked, nullptr);
    EXPECT_NE(std::string(meshmark_last_error()).find("bust.bin"), std::string::npos) << meshmark_last_error();
    EXPECT_FALSE(exists(dir + "/again.gltf"));
    EXPECT_EQ(meshmark_gltf_detect_file(nullptr, record.c_str(), 0, &report), MESHMARK_INVALID_ARGUMENT);
    std::system(("rm -rf '" + dir + "'").c_str());
}
