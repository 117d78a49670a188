// The output writer (meshmark/output.hpp): a set is published whole or not
// at all, in staging order, by the same rules for every file.
#include <gtest/gtest.h>

#include <cstdlib>
#include <dirent.h>
#include <fstream>
#include <functional>
#include <string>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

#include "meshmark/output.hpp"

namespace {

using meshmark::Error;
using meshmark::Status;
using meshmark::io::OutputSet;

struct TempDir {
    std::string path;
    TempDir() {
        char tmpl[] = "/tmp/meshmark-output-XXXXXX";
        path = mkdtemp(tmpl);
    }
    ~TempDir() { std::system(("rm -rf '" + path + "'").c_str()); }
    std::string operator/(const std::string& name) const { return path + "/" + name; }
    std::vector<std::string> entries() const {
        std::vector<std::string> names;
        DIR* d = opendir(path.c_str());
        while (dirent* e = readdir(d))
            if (std::string(e->d_name) != "." && std::string(e->d_name) != "..") names.push_back(e->d_name);
        closedir(d);
        return names;
    }
};

std::string slurp(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

void put(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

Status status_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.code();
    }
    return Status::ok;
}

TEST(OutputSet, NothingAppearsBeforePublishAndNothingStaysWithoutIt) {
    TempDir d;
    {
        OutputSet out;
        out.stage(d / "r.json", "record");
        out.stage(d / "m.obj", "mesh");
        EXPECT_EQ(d.entries().size(), 2u);  // the two temporary files
        for (const auto& n : d.entries()) EXPECT_NE(n.find(".tmp-meshmark-"), std::string::npos) << n;
    }  // never published
    EXPECT_TRUE(d.entries().empty());
    OutputSet out;
    out.stage(d / "r.json", "record");
    out.stage(d / "m.obj", "mesh");
    out.publish();
    EXPECT_EQ(slurp(d / "r.json"), "record");
    EXPECT_EQ(slurp(d / "m.obj"), "mesh");
    EXPECT_EQ(d.entries().size(), 2u);
}

TEST(OutputSet, AFailedRenameTakesBackThoseBeforeIt) {
    TempDir d;
    OutputSet out;  // no overwrite
    out.stage(d / "r.json", "record");
    out.stage(d / "m.obj", "mesh");
    put(d / "m.obj", "someone else's");  // appears between staging and publishing
    EXPECT_EQ(status_of([&] { out.publish(); }), Status::invalid_argument);
    EXPECT_EQ(slurp(d / "m.obj"), "someone else's");
    struct stat st;
    EXPECT_NE(lstat((d / "r.json").c_str(), &st), 0) << "the record stayed without its mesh";
}

TEST(OutputSet, ProtectedFilesAreNeverReplaced) {
    TempDir d;
    put(d / "in.bin", "input");
    ASSERT_EQ(link((d / "in.bin").c_str(), (d / "alias.bin").c_str()), 0);
    OutputSet out(true);
    out.protect(d / "in.bin");
    EXPECT_EQ(status_of([&] { out.stage(d / "alias.bin", "x"); }), Status::invalid_argument);
    EXPECT_EQ(status_of([&] { out.stage(d / "in.bin", "x"); }), Status::invalid_argument);
    EXPECT_EQ(slurp(d / "in.bin"), "input");
}

TEST(OutputSet, ALinkAtTheTargetIsReplacedNotFollowed) {
    TempDir d;
    put(d / "victim", "victim");
    ASSERT_EQ(symlink((d / "victim").c_str(), (d / "out.obj").c_str()), 0);
    EXPECT_EQ(status_of([&] { meshmark::io::write_file_atomic(d / "out.obj", "x", false); }), Status::invalid_argument);
    meshmark::io::write_file_atomic(d / "out.obj", "mesh", true);
    EXPECT_EQ(slurp(d / "victim"), "victim");
    struct stat st;
    ASSERT_EQ(lstat((d / "out.obj").c_str(), &st), 0);
    EXPECT_TRUE(S_ISREG(st.st_mode));
}

TEST(OutputSet, TheSameFileTwiceIsRefused) {
    TempDir d;
    OutputSet out;
    out.stage(d / "a.json", "1");
    EXPECT_EQ(status_of([&] { out.stage(d.path + "/./a.json", "2"); }), Status::invalid_argument);
}

TEST(OutputSet, AMissingFolderIsAnIoError) {
    TempDir d;
    OutputSet out;
    EXPECT_EQ(status_of([&] { out.stage(d / "no/such/r.json", "1"); }), Status::io_error);
    EXPECT_TRUE(d.entries().empty());
}

TEST(OutputSet, RemovePendingOutputsRemovesTemporaryFiles) {
    TempDir d;
    OutputSet out;
    out.stage(d / "r.json", "record");
    meshmark::io::remove_pending_outputs();  // what the CLI's signal handler calls
    EXPECT_TRUE(d.entries().empty());
}

}  // namespace
