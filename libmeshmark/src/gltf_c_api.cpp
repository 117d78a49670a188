// The glTF part of the C ABI (meshmark_gltf.h) over meshmark/gltf.hpp. Every
// entry point is an exception barrier; failures set meshmark_last_error().
#include "meshmark/meshmark_gltf.h"

#include <cstring>
#include <new>
#include <string>

#include "meshmark/gltf.hpp"

struct meshmark_gltf_result {
    std::string data;
    std::string json;
    std::string summary;
    int detected = 0;
    std::string verdict;  // detect/recover: the asset report's
};

#include "c_api_common.hpp"

namespace {

using meshmark::capi::fail;
using meshmark::capi::has_field;
using meshmark::capi::read_embed;
using meshmark::capi::read_params;

template <class F>
meshmark_status guard(meshmark_gltf_result** out, F&& f) {
    if (!out) return fail(MESHMARK_INVALID_ARGUMENT, "out is NULL");
    *out = nullptr;
    return meshmark::capi::guard(std::forward<F>(f));
}

meshmark::gltf::Format read_format(meshmark_gltf_format f) {
    if (f == MESHMARK_GLTF_GLB) return meshmark::gltf::Format::glb;
    if (f == MESHMARK_GLTF_GLTF) return meshmark::gltf::Format::gltf;
    throw meshmark::Error(meshmark::Status::invalid_argument, "unknown meshmark_gltf_format " + std::to_string(static_cast<int>(f)));
}

meshmark_status check_bytes(const void* data, std::size_t size) {
    if (!data) return fail(MESHMARK_INVALID_ARGUMENT, "glTF data is NULL");
    if (size == 0) return fail(MESHMARK_INVALID_MESH, "glTF data is empty");
    return MESHMARK_OK;
}

meshmark_status check_path(const char* path, const char* what) {
    if (!path) return fail(MESHMARK_INVALID_ARGUMENT, std::string(what) + " is NULL");
    if (!*path) return fail(MESHMARK_INVALID_ARGUMENT, std::string(what) + " is empty");
    return MESHMARK_OK;
}

// The detector's options (NULL: the defaults), as meshmark_detect_with reads them.
meshmark_status read_detect_options(const meshmark_detect_options* options, meshmark::DetectOptions& o) {
    if (!options) return MESHMARK_OK;
    if (options->size != 0 && options->size < sizeof(size_t))
        return fail(MESHMARK_INVALID_ARGUMENT, "meshmark_detect_options.size is too small");
    if (has_field(options, &options->alpha, sizeof(double)) && options->alpha != 0) o.alpha = options->alpha;
    return MESHMARK_OK;
}

// The embed options a meshmark_gltf_options gives (the format field is the
// memory call's; the file call takes it from the output's extension).
meshmark::gltf::AssetEmbedOptions read_gltf_options(const meshmark_gltf_options* options,
                                                    meshmark::gltf::Format* format) {
    meshmark::gltf::AssetEmbedOptions eo;
    if (!options) return eo;
    if (options->size != 0 && options->size < sizeof(size_t))
        throw meshmark::Error(meshmark::Status::invalid_argument, "meshmark_gltf_options.size is too small");
    if (has_field(options, &options->embed, sizeof(options->embed))) eo.embed = read_embed(options->embed);
    if (has_field(options, &options->draco_qp, sizeof(options->draco_qp))) eo.write.draco_qp = options->draco_qp;
    if (has_field(options, &options->no_draco, sizeof(options->no_draco))) eo.write.no_draco = options->no_draco != 0;
    if (has_field(options, &options->no_verify, sizeof(options->no_verify))) eo.verify = options->no_verify == 0;
    if (has_field(options, &options->whole_asset, sizeof(options->whole_asset))) eo.whole_asset = options->whole_asset != 0;
    if (format && has_field(options, &options->format, sizeof(options->format))) *format = read_format(options->format);
    return eo;
}

meshmark_gltf_result* embed_result(meshmark::gltf::AssetEmbedResult& r) {
    auto* res = new meshmark_gltf_result;
    res->data = std::move(r.output);
    res->json = std::move(r.record_json);
    res->summary = std::move(r.summary_json);
    for (const auto& m : r.meshes) res->detected += m.marked ? 1 : 0;
    return res;
}

meshmark_gltf_result* report_result(const meshmark::gltf::AssetReport& r) {
    auto* res = new meshmark_gltf_result;
    res->json = r.to_json();
    res->summary = res->json;
    res->detected = r.detected ? 1 : 0;
    res->verdict = r.overall.verdict;
    return res;
}

meshmark_status read_text(const char* text, std::size_t length, std::string& out) {
    if (!text) return fail(MESHMARK_INVALID_ARGUMENT, "record_json is NULL");
    out.assign(text, length ? length : std::strlen(text));
    return MESHMARK_OK;
}

}  // namespace

extern "C" {

meshmark_status meshmark_gltf_embed(const void* data, size_t size, const meshmark_gltf_options* options,
                                    meshmark_gltf_result** out) {
    return guard(out, [&] {
        meshmark_status st = check_bytes(data, size);
        if (st != MESHMARK_OK) return st;
        meshmark::gltf::Format fmt = meshmark::gltf::Format::glb;
        meshmark::gltf::AssetEmbedOptions eo = read_gltf_options(options, &fmt);
        meshmark::gltf::AssetEmbedResult r = meshmark::gltf::embed_memory(data, size, eo, fmt);
        *out = embed_result(r);
        return MESHMARK_OK;
    });
}

meshmark_status meshmark_gltf_detect(const void* data, size_t size, const char* record_json, size_t record_length,
                                     meshmark_gltf_result** out) {
    return meshmark_gltf_detect_with(data, size, record_json, record_length, nullptr, out);
}

meshmark_status meshmark_gltf_detect_with(const void* data, size_t size, const char* record_json, size_t record_length,
                                          const meshmark_detect_options* options, meshmark_gltf_result** out) {
    return guard(out, [&] {
        meshmark_status st = check_bytes(data, size);
        if (st != MESHMARK_OK) return st;
        std::string rec;
        st = read_text(record_json, record_length, rec);
        if (st != MESHMARK_OK) return st;
        meshmark::DetectOptions o;
        st = read_detect_options(options, o);
        if (st != MESHMARK_OK) return st;
        *out = report_result(meshmark::gltf::detect_memory(data, size, rec, o));
        return MESHMARK_OK;
    });
}

meshmark_status meshmark_gltf_embed_file(const char* in_path, const char* out_path,
                                         const meshmark_gltf_options* options, meshmark_gltf_result** out) {
    return guard(out, [&] {
        meshmark_status st = check_path(in_path, "in_path");
        if (st == MESHMARK_OK) st = check_path(out_path, "out_path");
        if (st != MESHMARK_OK) return st;
        meshmark::gltf::AssetEmbedResult r =
            meshmark::gltf::embed_file(in_path, out_path, read_gltf_options(options, nullptr));
        *out = embed_result(r);
        return MESHMARK_OK;
    });
}

meshmark_status meshmark_gltf_detect_file(const char* path, const char* record_json, size_t record_length,
                                          meshmark_gltf_result** out) {
    return meshmark_gltf_detect_file_with(path, record_json, record_length, nullptr, out);
}

meshmark_status meshmark_gltf_detect_file_with(const char* path, const char* record_json, size_t record_length,
                                               const meshmark_detect_options* options, meshmark_gltf_result** out) {
    return guard(out, [&] {
        meshmark_status st = check_path(path, "path");
        if (st != MESHMARK_OK) return st;
        std::string rec;
        st = read_text(record_json, record_length, rec);
        if (st != MESHMARK_OK) return st;
        meshmark::DetectOptions o;
        st = read_detect_options(options, o);
        if (st != MESHMARK_OK) return st;
        *out = report_result(meshmark::gltf::detect_file(path, rec, meshmark::gltf::ReadOptions(), o));
        return MESHMARK_OK;
    });
}

meshmark_status meshmark_gltf_recover(const void* data, size_t size, const char* record_json, size_t record_length,
                                      meshmark_gltf_format format, meshmark_gltf_result** out) {
    return guard(out, [&] {
        meshmark_status st = check_bytes(data, size);
        if (st != MESHMARK_OK) return st;
        std::string rec;
        st = read_text(record_json, record_length, rec);
        if (st != MESHMARK_OK) return st;
        meshmark::gltf::AssetRecoverResult r = meshmark::gltf::recover_memory(data, size, rec, read_format(format));
        auto* res = new meshmark_gltf_result;
        res->data = std::move(r.output);
        res->json = r.report.to_json();
        res->summary = res->json;
        res->detected = r.report.detected ? 1 : 0;
        res->verdict = r.report.overall.verdict;
        *out = res;
        return MESHMARK_OK;
    });
}

meshmark_status meshmark_gltf_info(const void* data, size_t size, const meshmark_params* params,
                                   meshmark_gltf_result** out) {
    return guard(out, [&] {
        meshmark_status st = check_bytes(data, size);
        if (st != MESHMARK_OK) return st;
        meshmark::gltf::AssetInfo info = meshmark::gltf::info_memory(data, size, read_params(params));
        auto* res = new meshmark_gltf_result;
        res->json = info.to_json();
        res->summary = res->json;
        *out = res;
        return MESHMARK_OK;
    });
}

const uint8_t* meshmark_gltf_result_data(const meshmark_gltf_result* r, size_t* out_size) {
    if (out_size) *out_size = r ? r->data.size() : 0;
    if (!r || r->data.empty()) return nullptr;
    return reinterpret_cast<const uint8_t*>(r->data.data());
}

const char* meshmark_gltf_result_json(const meshmark_gltf_result* r) { return r ? r->json.c_str() : ""; }
const char* meshmark_gltf_result_summary(const meshmark_gltf_result* r) { return r ? r->summary.c_str() : ""; }
int meshmark_gltf_result_detected(const meshmark_gltf_result* r) { return r ? r->detected : 0; }
const char* meshmark_gltf_result_verdict(const meshmark_gltf_result* r) { return r ? r->verdict.c_str() : ""; }
void meshmark_gltf_result_destroy(meshmark_gltf_result* r) { delete r; }

int meshmark_gltf_is_asset_record(const char* json, size_t length) {
    if (!json) return 0;
    try {
        return meshmark::gltf::is_asset_record(std::string(json, length ? length : std::strlen(json))) ? 1 : 0;
    } catch (...) {
        return 0;
    }
}

}  // extern "C"
