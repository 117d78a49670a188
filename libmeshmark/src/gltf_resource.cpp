// Where a glTF asset's external file (a buffer or image uri) may be read
// from: inside the asset's own folder, or a folder the caller allowed. A uri
// that leads elsewhere (an absolute path, a `..` segment, a symbolic link
// out of the folder) is refused, so that marking an uploaded asset never
// reads, and copies into its output, a file of the machine that marks it.
#include "gltf_resource.hpp"

#include <cstdlib>
#include <sys/stat.h>

namespace meshmark {
namespace gltf {

namespace {

std::string real_path(const std::string& path) {
    char* r = realpath(path.empty() ? "." : path.c_str(), nullptr);
    if (!r) return std::string();
    std::string s(r);
    std::free(r);
    return s;
}

bool inside(const std::string& real, const std::string& folder_real) {
    if (folder_real.empty()) return false;
    if (folder_real == "/") return true;
    return real.size() > folder_real.size() && real.compare(0, folder_real.size(), folder_real) == 0 &&
           real[folder_real.size()] == '/';
}

// A `..` segment anywhere in a relative path.
bool climbs(const std::string& path) {
    std::size_t start = 0;
    while (start <= path.size()) {
        std::size_t end = path.find('/', start);
        if (end == std::string::npos) end = path.size();
        if (path.compare(start, end - start, "..") == 0 && end - start == 2) return true;
        start = end + 1;
    }
    return false;
}

}  // namespace

std::string resolve_resource(const std::string& asset_dir, const std::string& decoded_uri,
                             const std::string& allowed_dir) {
    const std::string hint = allowed_dir.empty() ? " (allow a folder with --resource-dir)" : "";
    if (decoded_uri.empty()) throw Error(Status::invalid_mesh, "empty uri");
    if (decoded_uri.find('\0') != std::string::npos) throw Error(Status::invalid_mesh, "uri has a NUL byte");
    if (decoded_uri[0] == '/')
        throw Error(Status::invalid_mesh, "uri is an absolute path, outside the asset's folder" + hint);
    if (allowed_dir.empty() && climbs(decoded_uri))
        throw Error(Status::invalid_mesh, "uri climbs out of the asset's folder through '..'" + hint);
    const std::string joined = asset_dir + decoded_uri;
    const std::string real = real_path(joined);
    if (real.empty()) throw Error(Status::invalid_mesh, "cannot resolve '" + joined + "' (no such file)");
    if (!inside(real, real_path(asset_dir)) && !(!allowed_dir.empty() && inside(real, real_path(allowed_dir))))
        throw Error(Status::invalid_mesh, "uri resolves to " + real + ", outside the asset's folder" +
                                              (allowed_dir.empty() ? hint : " and outside " + allowed_dir));
    struct stat st;
    if (stat(real.c_str(), &st) != 0 || !S_ISREG(st.st_mode))
        throw Error(Status::invalid_mesh, "'" + joined + "' is not a regular file");
    return real;
}

}  // namespace gltf
}  // namespace meshmark
