// The C ABI over the C++ API. Every entry point is an exception barrier.
#include "meshmark/meshmark.h"

#include <cmath>
#include <cstring>
#include <new>
#include <string>

#include "meshmark/meshmark.hpp"
#include "c_api_common.hpp"
#include "meshmark/limits.hpp"

struct meshmark_record {
    meshmark::Record record;
    std::string json;
    std::string signer;  // record.signer(), kept for meshmark_record_signer's pointer
};

struct meshmark_report {
    meshmark::Report report;
    std::string json;
};

namespace meshmark {
namespace {
thread_local std::string g_last_error;
}  // namespace
}  // namespace meshmark

namespace {
using meshmark::g_last_error;

using meshmark::capi::fail;
using meshmark::capi::guard;

// Copies a strided caller mesh into a packed one.
meshmark_status read_desc(const meshmark_mesh_desc* d, meshmark::Mesh& out) {
    if (!d) return fail(MESHMARK_INVALID_ARGUMENT, "mesh descriptor is NULL");
    if (!d->positions || d->vertex_count == 0) return fail(MESHMARK_INVALID_ARGUMENT, "mesh has no positions");
    if (!d->indices || d->face_count == 0) return fail(MESHMARK_INVALID_ARGUMENT, "mesh has no indices");
    std::size_t stride = d->position_stride ? d->position_stride : 3 * sizeof(double);
    if (stride < 3 * sizeof(double)) return fail(MESHMARK_INVALID_ARGUMENT, "position_stride is smaller than 3 doubles");
    out.positions.resize(d->vertex_count * 3);
    const unsigned char* base = reinterpret_cast<const unsigned char*>(d->positions);
    for (std::size_t i = 0; i < d->vertex_count; ++i) std::memcpy(&out.positions[3 * i], base + i * stride, 3 * sizeof(double));
    out.faces.assign(d->indices, d->indices + 3 * d->face_count);
    return MESHMARK_OK;
}


}  // namespace

namespace meshmark {
namespace detail {
// For the other C entry points (gltf_c_api.cpp): sets meshmark_last_error().
void set_last_error(const std::string& message) { g_last_error = message; }
}  // namespace detail
}  // namespace meshmark

extern "C" {

uint32_t meshmark_version(void) { return MESHMARK_VERSION; }
const char* meshmark_version_string(void) { return MESHMARK_VERSION_STRING; }
const char* meshmark_last_error(void) { return g_last_error.c_str(); }

void meshmark_set_log_callback(meshmark_log_fn fn, void* user) {
    if (!fn) {
        meshmark::set_log_callback(nullptr);
        return;
    }
    meshmark::set_log_callback([fn, user](const std::string& message) { fn(message.c_str(), user); });
}

const char* meshmark_status_string(meshmark_status s) {
    switch (s) {
        case MESHMARK_OK: return "ok";
        case MESHMARK_INVALID_ARGUMENT: return "invalid argument";
        case MESHMARK_INVALID_MESH: return "invalid mesh";
        case MESHMARK_INVALID_RECORD: return "invalid record";
        case MESHMARK_CAPACITY: return "not enough capacity";
        case MESHMARK_IO_ERROR: return "I/O error";
        case MESHMARK_NOT_DETECTED: return "watermark not detected";
        case MESHMARK_INTERNAL: return "internal error";
        case MESHMARK_OUT_OF_MEMORY: return "out of memory";
        default: return "unknown status";
    }
}

meshmark_status meshmark_set_limits(const meshmark_limits* l) {
    return guard([&] {
        meshmark::Limits limits;
        if (l) {
            if (l->size != 0 && l->size < sizeof(std::size_t))
                return fail(MESHMARK_INVALID_ARGUMENT, "meshmark_limits.size is too small");
            auto take = [&](const auto& field, auto& dst) {
                if (meshmark::capi::has_field(l, &field, sizeof field)) dst = field;
            };
            take(l->max_file_bytes, limits.max_file_bytes);
            take(l->max_vertices, limits.max_vertices);
            take(l->max_faces, limits.max_faces);
            take(l->max_polygon_vertices, limits.max_polygon_vertices);
            take(l->max_vertex_faces, limits.max_vertex_faces);
            take(l->max_json_depth, limits.max_json_depth);
            take(l->max_record_patches, limits.max_record_patches);
            take(l->max_record_bytes, limits.max_record_bytes);
        }
        meshmark::set_limits(limits);
        return MESHMARK_OK;
    });
}

meshmark_status meshmark_record_from_json(const char* json, size_t length, meshmark_record** out) {
    return guard([&] {
        if (!out) return fail(MESHMARK_INVALID_ARGUMENT, "out is NULL");
        *out = nullptr;
        if (!json) return fail(MESHMARK_INVALID_ARGUMENT, "json is NULL");
        std::string text(json, length);
        meshmark_record* r = new meshmark_record{meshmark::Record::from_json(text), std::string(), std::string()};
        r->json = r->record.to_json();
        r->signer = r->record.signer();
        *out = r;
        return MESHMARK_OK;
    });
}

const char* meshmark_record_json(const meshmark_record* r) { return r ? r->json.c_str() : ""; }
size_t meshmark_record_bit_count(const meshmark_record* r) { return r ? r->record.bits.size() : 0; }
const char* meshmark_record_signer(const meshmark_record* r) { return r ? r->signer.c_str() : "unsigned"; }
void meshmark_record_destroy(meshmark_record* r) { delete r; }

meshmark_status meshmark_embed(const meshmark_mesh_desc* mesh, const meshmark_embed_options* options,
                               double* out_positions, meshmark_record** out_record) {
    return guard([&] {
        if (!out_positions || !out_record) return fail(MESHMARK_INVALID_ARGUMENT, "output pointer is NULL");
        *out_record = nullptr;
        meshmark::Mesh m;
        meshmark_status st = read_desc(mesh, m);
        if (st != MESHMARK_OK) return st;
        meshmark::EmbedOptions eo = meshmark::capi::read_embed(options);
        meshmark::EmbedResult r = meshmark::embed(m, eo);
        std::memcpy(out_positions, r.positions.data(), r.positions.size() * sizeof(double));
        meshmark_record* rec = new meshmark_record{r.record, std::string(), std::string()};
        rec->json = rec->record.to_json();
        rec->signer = rec->record.signer();
        *out_record = rec;
        return MESHMARK_OK;
    });
}

meshmark_status meshmark_detect(const meshmark_mesh_desc* mesh, const meshmark_record* record,
                                meshmark_report** out_report) {
    return meshmark_detect_with(mesh, record, nullptr, out_report);
}

meshmark_status meshmark_detect_with(const meshmark_mesh_desc* mesh, const meshmark_record* record,
                                     const meshmark_detect_options* options, meshmark_report** out_report) {
    return guard([&] {
        if (!out_report) return fail(MESHMARK_INVALID_ARGUMENT, "out_report is NULL");
        *out_report = nullptr;
        if (!record) return fail(MESHMARK_INVALID_ARGUMENT, "record is NULL");
        meshmark::Mesh m;
        meshmark_status st = read_desc(mesh, m);
        if (st != MESHMARK_OK) return st;
        meshmark::DetectOptions o;
        if (options && options->size != 0 && options->size < sizeof(std::size_t))
            return fail(MESHMARK_INVALID_ARGUMENT, "meshmark_detect_options.size is too small");
        if (options && meshmark::capi::has_field(options, &options->alpha, sizeof(double)) && options->alpha != 0) o.alpha = options->alpha;
        meshmark_report* rep = new meshmark_report{meshmark::detect(m, record->record, o), std::string()};
        rep->json = rep->report.to_json();
        *out_report = rep;
        return MESHMARK_OK;
    });
}

int meshmark_report_detected(const meshmark_report* r) { return r && r->report.detected ? 1 : 0; }
const char* meshmark_report_verdict(const meshmark_report* r) { return r ? r->report.verdict.c_str() : "not found"; }
double meshmark_report_ber(const meshmark_report* r) { return r ? r->report.ber : 1.0; }
double meshmark_report_p_value(const meshmark_report* r) { return r ? r->report.p_value : 1.0; }
size_t meshmark_report_patches(const meshmark_report* r) { return r ? r->report.patches : 0; }
double meshmark_report_local_p_value(const meshmark_report* r) { return r ? r->report.local_p_value : 1.0; }
int meshmark_report_global_layer(const meshmark_report* r) { return r && r->report.global_layer ? 1 : 0; }
double meshmark_report_global_p_value(const meshmark_report* r) { return r ? r->report.global_p_value : 1.0; }
size_t meshmark_report_global_carriers_read(const meshmark_report* r) { return r ? r->report.global_carriers_read : 0; }
size_t meshmark_report_global_carriers_correct(const meshmark_report* r) { return r ? r->report.global_carriers_correct : 0; }
const char* meshmark_report_bits(const meshmark_report* r) { return r ? r->report.bits.c_str() : ""; }
const char* meshmark_report_expected_bits(const meshmark_report* r) { return r ? r->report.expected_bits.c_str() : ""; }
const char* meshmark_report_json(const meshmark_report* r) { return r ? r->json.c_str() : ""; }
void meshmark_report_destroy(meshmark_report* r) { delete r; }

meshmark_status meshmark_recover(const meshmark_mesh_desc* mesh, const meshmark_record* record, double* out_positions) {
    return meshmark_recover_with(mesh, record, nullptr, out_positions);
}

meshmark_status meshmark_recover_with(const meshmark_mesh_desc* mesh, const meshmark_record* record,
                                      const meshmark_detect_options* options, double* out_positions) {
    return guard([&] {
        if (!out_positions || !record) return fail(MESHMARK_INVALID_ARGUMENT, "record or out_positions is NULL");
        meshmark::Mesh m;
        meshmark_status st = read_desc(mesh, m);
        if (st != MESHMARK_OK) return st;
        meshmark::DetectOptions o;
        if (options && options->size != 0 && options->size < sizeof(std::size_t))
            return fail(MESHMARK_INVALID_ARGUMENT, "meshmark_detect_options.size is too small");
        if (options && meshmark::capi::has_field(options, &options->alpha, sizeof(double)) && options->alpha != 0) o.alpha = options->alpha;
        meshmark::RecoverResult r = meshmark::recover(m, record->record, o);
        std::memcpy(out_positions, r.positions.data(), r.positions.size() * sizeof(double));
        return MESHMARK_OK;
    });
}

meshmark_status meshmark_capacity(const meshmark_mesh_desc* mesh, const meshmark_params* params, size_t* out_bits) {
    return guard([&] {
        if (!out_bits) return fail(MESHMARK_INVALID_ARGUMENT, "out_bits is NULL");
        meshmark::Mesh m;
        meshmark_status st = read_desc(mesh, m);
        if (st != MESHMARK_OK) return st;
        *out_bits = meshmark::analyze(m, meshmark::capi::read_params(params)).capacity;
        return MESHMARK_OK;
    });
}

meshmark_status meshmark_psnr(const meshmark_mesh_desc* original, const double* positions, double* out_db) {
    return guard([&] {
        if (!out_db || !positions) return fail(MESHMARK_INVALID_ARGUMENT, "NULL argument");
        meshmark::Mesh m;
        meshmark_status st = read_desc(original, m);
        if (st != MESHMARK_OK) return st;
        *out_db = meshmark::psnr(m, positions);
        return MESHMARK_OK;
    });
}

}  // extern "C"
