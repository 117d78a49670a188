// The output writer (meshmark/output.hpp): exclusive temporary files beside
// each target, checked writes, fsync, and renames that publish a set together.
#include "meshmark/output.hpp"

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <random>
#include <sys/stat.h>
#include <unistd.h>

namespace meshmark {
namespace io {

namespace {

// ---------------------------------------------------------------- pending files
// Paths to remove if the process is interrupted: a fixed table of heap copies
// that a signal handler can walk without locking or allocating.
constexpr std::size_t kPendingSlots = 256;
std::atomic<char*> g_pending[kPendingSlots];

// Registers path; returns its slot, or kPendingSlots if the table is full
// (the file is then still removed on error, only not on a signal).
std::size_t register_pending(const std::string& path) {
    char* copy = static_cast<char*>(std::malloc(path.size() + 1));
    if (!copy) return kPendingSlots;
    std::memcpy(copy, path.c_str(), path.size() + 1);
    for (std::size_t i = 0; i < kPendingSlots; ++i) {
        char* expected = nullptr;
        if (g_pending[i].compare_exchange_strong(expected, copy)) return i;
    }
    std::free(copy);
    return kPendingSlots;
}

void unregister_pending(std::size_t slot) {
    if (slot >= kPendingSlots) return;
    std::free(g_pending[slot].exchange(nullptr));
}

std::string error_text(int err) { return std::strerror(err); }

std::string folder_of(const std::string& path) {
    const std::size_t k = path.find_last_of('/');
    if (k == std::string::npos) return ".";
    return k == 0 ? "/" : path.substr(0, k);
}

std::string base_of(const std::string& path) {
    const std::size_t k = path.find_last_of('/');
    return k == std::string::npos ? path : path.substr(k + 1);
}

// An unpredictable suffix for temporary names (the name is also created with
// O_EXCL, so a guess planted beforehand only makes us draw again).
std::string random_suffix() {
    static thread_local std::mt19937_64 gen{std::random_device{}()};
    const char* digits = "0123456789abcdefghijklmnopqrstuvwxyz";
    std::string s;
    std::uint64_t v = gen();
    for (int i = 0; i < 12; ++i, v /= 36) s.push_back(digits[v % 36]);
    return s;
}

// The target's folder resolved, and its name: two spellings of one path agree.
std::string canonical_name(const std::string& path) {
    char* dir = realpath(folder_of(path).c_str(), nullptr);
    if (!dir) return path;
    std::string name = std::string(dir) + "/" + base_of(path);
    std::free(dir);
    return name;
}

struct FileId {
    dev_t dev = 0;
    ino_t ino = 0;
};

bool file_id(const std::string& path, FileId& id) {
    struct stat st;
    if (stat(path.c_str(), &st) != 0) return false;
    id.dev = st.st_dev;
    id.ino = st.st_ino;
    return true;
}

bool entry_id(const std::string& path, FileId& id) {
    struct stat st;
    if (lstat(path.c_str(), &st) != 0) return false;
    id.dev = st.st_dev;
    id.ino = st.st_ino;
    return true;
}

bool exists_no_follow(const std::string& path) {
    struct stat st;
    return lstat(path.c_str(), &st) == 0;
}

// Writes all of bytes to fd; false with errno set on failure.
bool write_all(int fd, const std::string& bytes) {
    std::size_t done = 0;
    while (done < bytes.size()) {
        ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            if (n == 0) errno = EIO;
            return false;
        }
        done += static_cast<std::size_t>(n);
    }
    return true;
}

// Renames from onto to; without overwrite, fails with EEXIST if to exists
// (atomically where the system offers it).
bool rename_into_place(const std::string& from, const std::string& to, bool overwrite) {
    if (overwrite) return std::rename(from.c_str(), to.c_str()) == 0;
#if defined(__linux__) && !defined(__EMSCRIPTEN__) && defined(RENAME_NOREPLACE)
    if (renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_NOREPLACE) == 0) return true;
    if (errno != EINVAL && errno != ENOSYS) return false;
#endif
    // a hard link fails if the name exists; then the temporary name goes
    if (link(from.c_str(), to.c_str()) != 0) return false;
    unlink(from.c_str());
    return true;
}

// Flushes the folder's entries (the renames) to disk; file systems that
// cannot sync a folder say EINVAL, which is not a failure of ours.
void sync_folder(const std::string& folder) {
    int fd = open(folder.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return;
    fsync(fd);
    close(fd);
}

}  // namespace

// ---------------------------------------------------------------- OutputSet
struct OutputSet::Impl {
    struct Staged {
        std::string target, temp;
        std::size_t slot = kPendingSlots;
        bool published = false;
    };
    bool overwrite = false;
    bool done = false;
    std::vector<FileId> protected_files;
    std::vector<Staged> staged;

    void check_target(const std::string& target) const;
    Staged create_temp(const std::string& target, int& fd) const;
    void rename_all();  // in staging order; throws at the first that fails
    void discard() noexcept;
};

void OutputSet::Impl::check_target(const std::string& target) const {
    if (target.empty() || target.back() == '/') throw Error(Status::invalid_argument, "'" + target + "' is not a file name");
    FileId id;
    const bool exists = file_id(target, id);
    for (const FileId& p : protected_files)
        if (exists && p.dev == id.dev && p.ino == id.ino)
            throw Error(Status::invalid_argument, target + " is an input file: refusing to overwrite it");
    // two outputs are the same if their names are, or if they are one file
    // (the entries themselves: a link at a target is replaced, not followed)
    FileId entry, other;
    const bool has_entry = entry_id(target, entry);
    for (const Staged& s : staged) {
        if (canonical_name(s.target) == canonical_name(target) ||
            (has_entry && entry_id(s.target, other) && other.dev == entry.dev && other.ino == entry.ino))
            throw Error(Status::invalid_argument, "the same file is given for two outputs: " + target);
    }
    if (!overwrite && exists_no_follow(target))
        throw Error(Status::invalid_argument, target + " exists: refusing to overwrite it (use --force)");
}

// Creates the temporary file beside target; fd is left open for writing.
OutputSet::Impl::Staged OutputSet::Impl::create_temp(const std::string& target, int& fd) const {
    Staged s;
    s.target = target;
    const std::string dir = folder_of(target);
    const std::string prefix = (dir == "." && target.find('/') == std::string::npos ? std::string() : dir + "/") +
                               base_of(target) + ".tmp-meshmark-";
    for (int attempt = 0; attempt < 100; ++attempt) {
        std::string name = prefix + random_suffix();
        s.slot = register_pending(name);
        fd = open(name.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
        if (fd >= 0) {
            s.temp = name;
            return s;
        }
        const int err = errno;
        unregister_pending(s.slot);
        if (err != EEXIST)
            throw Error(Status::io_error, target + ": cannot create a file in " + dir + " (" + error_text(err) + ")");
    }
    throw Error(Status::io_error, target + ": cannot create a temporary file in " + dir);
}

void OutputSet::Impl::discard() noexcept {
    for (Staged& s : staged) {
        if (!s.temp.empty() && !s.published) unlink(s.temp.c_str());
        if (s.published) unlink(s.target.c_str());
        unregister_pending(s.slot);
        s.slot = kPendingSlots;
    }
    staged.clear();
}

OutputSet::OutputSet(bool overwrite) : impl_(new Impl) { impl_->overwrite = overwrite; }

OutputSet::~OutputSet() {
    if (!impl_->done) impl_->discard();
}

void OutputSet::protect(const std::string& path) {
    FileId id;
    if (file_id(path, id)) impl_->protected_files.push_back(id);
}

void OutputSet::stage(const std::string& target, const std::string& bytes) {
    if (impl_->done) throw Error(Status::internal, target + ": staged after the outputs were published");
    impl_->check_target(target);
    int fd = -1;
    impl_->staged.push_back(impl_->create_temp(target, fd));
    const bool ok = write_all(fd, bytes) && fsync(fd) == 0;
    const int err = errno;
    if (close(fd) != 0 && ok) throw Error(Status::io_error, target + ": write failed (" + error_text(errno) + ")");
    if (!ok) throw Error(Status::io_error, target + ": write failed (" + error_text(err) + ")");
}

void OutputSet::publish() {
    try {
        impl_->rename_all();
    } catch (...) {
        impl_->discard();  // the files already renamed go too: all or nothing
        throw;
    }
    Impl& I = *impl_;
    for (const Impl::Staged& s : I.staged) sync_folder(folder_of(s.target));
    I.done = true;
    for (Impl::Staged& s : I.staged) unregister_pending(s.slot);
    I.staged.clear();
}

void OutputSet::Impl::rename_all() {
    Impl& I = *this;
    for (Impl::Staged& s : I.staged) {
        // checked again: the folder may have changed since staging
        FileId id;
        if (file_id(s.target, id))
            for (const FileId& p : I.protected_files)
                if (p.dev == id.dev && p.ino == id.ino)
                    throw Error(Status::invalid_argument, s.target + " is an input file: refusing to overwrite it");
        // the target becomes the pending name before the rename, so that an
        // interruption between the two removes it rather than leaving half a set
        std::size_t target_slot = register_pending(s.target);
        if (!rename_into_place(s.temp, s.target, I.overwrite)) {
            const int err = errno;
            unregister_pending(target_slot);
            if (err == EEXIST) throw Error(Status::invalid_argument, s.target + " exists: refusing to overwrite it (use --force)");
            throw Error(Status::io_error, s.target + ": cannot rename into place (" + error_text(err) + ")");
        }
        s.published = true;
        unregister_pending(s.slot);
        s.slot = target_slot;
    }
}

void write_file_atomic(const std::string& path, const std::string& bytes, bool overwrite) {
    OutputSet out(overwrite);
    out.stage(path, bytes);
    out.publish();
}

void remove_pending_outputs() noexcept {
    for (std::size_t i = 0; i < kPendingSlots; ++i) {
        char* p = g_pending[i].load();
        if (p) unlink(p);
    }
}

bool same_file(const std::string& a, const std::string& b) {
    FileId x, y;
    return file_id(a, x) && file_id(b, y) && x.dev == y.dev && x.ino == y.ino;
}

}  // namespace io
}  // namespace meshmark
