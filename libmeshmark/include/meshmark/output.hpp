// The one way meshmark writes files: every output of an operation (a marked
// mesh, its record, a .gltf's side .bin files) is staged in a temporary file
// created exclusively in its target's folder, written and flushed to disk with
// every error checked, then all are renamed into place together, in the order
// they were staged. Callers stage the record before the mesh, so a marked file
// never exists without its record. Until an OutputSet is published, or if
// publishing fails, everything it wrote is removed (also by
// remove_pending_outputs() from a signal handler).
//
// Rules, the same for every file: a target that exists is replaced only with
// `overwrite`; a target that is one of the protected files (the input and the
// files it refers to, compared by device and inode, so links and other names
// of the same file count) is never replaced; a symbolic link at a target is
// replaced, never followed.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "meshmark/meshmark.hpp"

namespace meshmark {
namespace io {

class OutputSet {
public:
    explicit OutputSet(bool overwrite = false);
    ~OutputSet();  // removes what it wrote unless publish() succeeded
    OutputSet(const OutputSet&) = delete;
    OutputSet& operator=(const OutputSet&) = delete;

    // A file that must not be replaced by any output (no-op if it does not exist).
    void protect(const std::string& path);
    // Checks target against the rules (Error(invalid_argument) if it breaks
    // one) and writes bytes to a temporary file beside it (Error(io_error)).
    void stage(const std::string& target, const std::string& bytes);
    // Renames every staged file into place, in staging order; on failure
    // removes those already renamed and throws Error.
    void publish();

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// One file, by the same rules (no protected files).
void write_file_atomic(const std::string& path, const std::string& bytes, bool overwrite = true);

// Removes every temporary file, and every file of an unfinished OutputSet,
// that exists at the moment. Async-signal-safe: for a SIGINT/SIGTERM handler.
void remove_pending_outputs() noexcept;

// True if the two paths name the same existing file (device and inode).
bool same_file(const std::string& a, const std::string& b);

}  // namespace io
}  // namespace meshmark
