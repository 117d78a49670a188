// The library's diagnostics go to the caller's log callback and nowhere else.
#include <gtest/gtest.h>

#include <mutex>
#include <string>
#include <vector>

#include "fixtures.hpp"
#include "meshmark/meshmark.hpp"

using namespace meshmark;

namespace {

// Embeds a small fixture; a capacity refusal is an answer too (the analysis
// before it logs its stage times).
void embed_fixture() {
    EmbedOptions eo;
    eo.seed = 3;
    eo.nbits = 4;
    eo.global_layer = false;
    try {
        embed(fixtures::bumpy_sphere(4, 12), eo);
    } catch (const Error& e) {
        ASSERT_EQ(e.code(), Status::capacity) << e.what();
    }
}

}  // namespace

TEST(Log, MessagesReachTheCallbackOneLineEach) {
    std::mutex mu;
    std::vector<std::string> got;
    LogCallback previous = set_log_callback([&](const std::string& m) {
        std::lock_guard<std::mutex> lock(mu);
        got.push_back(m);
    });
    embed_fixture();
    set_log_callback(std::move(previous));
    ASSERT_FALSE(got.empty());
    bool timing = false;
    for (const std::string& m : got) {
        EXPECT_EQ(m.find('\n'), std::string::npos) << m;
        timing = timing || m.rfind("time: ", 0) == 0;
    }
    EXPECT_TRUE(timing) << "no stage time among " << got.size() << " messages";
}

TEST(Log, NothingArrivesOnceTheCallbackIsCleared) {
    int calls = 0;
    set_log_callback([&](const std::string&) { ++calls; });
    const LogCallback mine = set_log_callback(nullptr);
    EXPECT_TRUE(static_cast<bool>(mine));  // the replaced callback is handed back
    embed_fixture();
    EXPECT_EQ(calls, 0);
}
