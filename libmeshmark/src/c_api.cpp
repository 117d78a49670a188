// The C ABI over the C++ API. Every entry point is an exception barrier.
#include "meshmark/meshmark.h"

#include <cmath>
#include <cstring>
#include <new>
#include <string>

#include "meshmark/meshmark.hpp"

struct meshmark_record {
    meshmark::Record record;
    std::string json;
};

struct meshmark_report {
    meshmark::Report report;
    std::string json;
};

namespace {

thread_local std::string g_last_error;

meshmark_status to_c(meshmark::Status s) {
    switch (s) {
        case meshmark::Status::ok: return MESHMARK_OK;
        case meshmark::Status::invalid_argument: return MESHMARK_INVALID_ARGUMENT;
        case meshmark::Status::invalid_mesh: return MESHMARK_INVALID_MESH;
        case meshmark::Status::invalid_record: return MESHMARK_INVALID_RECORD;
        case meshmark::Status::capacity: return MESHMARK_CAPACITY;
        case meshmark::Status::io_error: return MESHMARK_IO_ERROR;
        case meshmark::Status::not_detected: return MESHMARK_NOT_DETECTED;
        case meshmark::Status::internal: return MESHMARK_INTERNAL;
    }
    return MESHMARK_INTERNAL;
}

meshmark_status fail(meshmark_status s, const std::string& msg) {
    g_last_error = msg;
    return s;
}

template <class F>
meshmark_status guard(F&& f) {
    try {
        g_last_error.clear();
        return f();
    } catch (const meshmark::Error& e) {
        return fail(to_c(e.code()), e.what());
    } catch (const std::bad_alloc&) {
        return fail(MESHMARK_OUT_OF_MEMORY, "out of memory");
    } catch (const std::exception& e) {
        return fail(MESHMARK_INTERNAL, std::string("internal error: ") + e.what());
    } catch (...) {
        return fail(MESHMARK_INTERNAL, "internal error");
    }
}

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

meshmark::Params read_params(const meshmark_params* p) {
    meshmark::Params q;
    if (!p) return q;
    if (p->size != 0 && p->size < sizeof(std::size_t))
        throw meshmark::Error(meshmark::Status::invalid_argument, "meshmark_params.size is too small");
    // Fields beyond the caller's struct size keep their defaults.
    std::size_t n = p->size ? p->size : sizeof(meshmark_params);
    auto has = [&](const void* field, std::size_t len) {
        return static_cast<std::size_t>(reinterpret_cast<const char*>(field) - reinterpret_cast<const char*>(p)) + len <= n;
    };
    if (has(&p->sigma, 8) && p->sigma != 0) q.sigma = p->sigma;
    if (has(&p->growing_fraction, 8) && p->growing_fraction != 0) q.growing_fraction = p->growing_fraction;
    if (has(&p->min_patch, 8) && p->min_patch != 0) q.min_patch = p->min_patch;
    if (has(&p->h, 8) && p->h != 0) q.h = p->h;
    if (has(&p->alpha, 8) && p->alpha != 0) q.alpha = p->alpha;
    if (has(&p->beta, 8) && p->beta != 0) q.beta = p->beta;
    if (has(&p->min_psnr, 8) && p->min_psnr != 0) q.min_psnr = p->min_psnr;
    if (has(&p->alpha_detect, 8) && p->alpha_detect != 0) q.alpha_detect = p->alpha_detect;
    return q;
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

meshmark_status meshmark_record_from_json(const char* json, size_t length, meshmark_record** out) {
    return guard([&] {
        if (!out) return fail(MESHMARK_INVALID_ARGUMENT, "out is NULL");
        *out = nullptr;
        if (!json) return fail(MESHMARK_INVALID_ARGUMENT, "json is NULL");
        std::string text(json, length);
        meshmark_record* r = new meshmark_record{meshmark::Record::from_json(text), std::string()};
        r->json = r->record.to_json();
        *out = r;
        return MESHMARK_OK;
    });
}

const char* meshmark_record_json(const meshmark_record* r) { return r ? r->json.c_str() : ""; }
size_t meshmark_record_bit_count(const meshmark_record* r) { return r ? r->record.bits.size() : 0; }
void meshmark_record_destroy(meshmark_record* r) { delete r; }

meshmark_status meshmark_embed(const meshmark_mesh_desc* mesh, const meshmark_embed_options* options,
                               double* out_positions, meshmark_record** out_record) {
    return guard([&] {
        if (!out_positions || !out_record) return fail(MESHMARK_INVALID_ARGUMENT, "output pointer is NULL");
        *out_record = nullptr;
        meshmark::Mesh m;
        meshmark_status st = read_desc(mesh, m);
        if (st != MESHMARK_OK) return st;
        meshmark::EmbedOptions eo;
        if (options) {
            if (options->size != 0 && options->size < sizeof(size_t))
                return fail(MESHMARK_INVALID_ARGUMENT, "meshmark_embed_options.size is too small");
            if (options->bits) eo.bits = options->bits;
            if (options->nbits) eo.nbits = static_cast<int>(options->nbits);
            eo.seed = options->seed;
            eo.params = read_params(options->params);
        }
        meshmark::EmbedResult r = meshmark::embed(m, eo);
        std::memcpy(out_positions, r.positions.data(), r.positions.size() * sizeof(double));
        meshmark_record* rec = new meshmark_record{r.record, std::string()};
        rec->json = rec->record.to_json();
        *out_record = rec;
        return MESHMARK_OK;
    });
}

meshmark_status meshmark_detect(const meshmark_mesh_desc* mesh, const meshmark_record* record,
                                meshmark_report** out_report) {
    return guard([&] {
        if (!out_report) return fail(MESHMARK_INVALID_ARGUMENT, "out_report is NULL");
        *out_report = nullptr;
        if (!record) return fail(MESHMARK_INVALID_ARGUMENT, "record is NULL");
        meshmark::Mesh m;
        meshmark_status st = read_desc(mesh, m);
        if (st != MESHMARK_OK) return st;
        meshmark_report* rep = new meshmark_report{meshmark::detect(m, record->record), std::string()};
        rep->json = rep->report.to_json();
        *out_report = rep;
        return MESHMARK_OK;
    });
}

int meshmark_report_detected(const meshmark_report* r) { return r && r->report.detected ? 1 : 0; }
double meshmark_report_ber(const meshmark_report* r) { return r ? r->report.ber : 1.0; }
double meshmark_report_p_value(const meshmark_report* r) { return r ? r->report.p_value : 1.0; }
size_t meshmark_report_patches(const meshmark_report* r) { return r ? r->report.patches : 0; }
const char* meshmark_report_bits(const meshmark_report* r) { return r ? r->report.bits.c_str() : ""; }
const char* meshmark_report_expected_bits(const meshmark_report* r) { return r ? r->report.expected_bits.c_str() : ""; }
const char* meshmark_report_json(const meshmark_report* r) { return r ? r->json.c_str() : ""; }
void meshmark_report_destroy(meshmark_report* r) { delete r; }

meshmark_status meshmark_recover(const meshmark_mesh_desc* mesh, const meshmark_record* record, double* out_positions) {
    return guard([&] {
        if (!out_positions || !record) return fail(MESHMARK_INVALID_ARGUMENT, "record or out_positions is NULL");
        meshmark::Mesh m;
        meshmark_status st = read_desc(mesh, m);
        if (st != MESHMARK_OK) return st;
        meshmark::RecoverResult r = meshmark::recover(m, record->record);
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
        *out_bits = meshmark::analyze(m, read_params(params)).capacity;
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
