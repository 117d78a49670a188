// Shared by the C entry points (c_api.cpp, gltf_c_api.cpp): status mapping,
// the exception barrier, and reading the size-prefixed options structs.
#pragma once

#include <new>
#include <string>

#include "meshmark/meshmark.h"
#include "meshmark/meshmark.hpp"
#include "meshmark/signing.hpp"

namespace meshmark {
namespace detail {
// Sets the message meshmark_last_error() returns on this thread (c_api.cpp).
void set_last_error(const std::string& message);
}  // namespace detail

namespace capi {

inline meshmark_status to_c(meshmark::Status s) {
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

inline meshmark_status fail(meshmark_status s, const std::string& msg) {
    detail::set_last_error(msg);
    return s;
}

// Runs f; any exception becomes a status and a message. Nothing escapes.
template <class F>
meshmark_status guard(F&& f) {
    try {
        detail::set_last_error(std::string());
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

// Fields beyond a caller's struct size keep their defaults.
template <class S>
bool has_field(const S* s, const void* field, std::size_t len) {
    std::size_t n = s->size ? s->size : sizeof(S);
    return static_cast<std::size_t>(reinterpret_cast<const char*>(field) - reinterpret_cast<const char*>(s)) + len <= n;
}

inline meshmark::Params read_params(const meshmark_params* p) {
    meshmark::Params q;
    if (!p) return q;
    if (p->size != 0 && p->size < sizeof(std::size_t))
        throw meshmark::Error(meshmark::Status::invalid_argument, "meshmark_params.size is too small");
    auto set = [&](const double& field, double& dst) {
        if (has_field(p, &field, sizeof(double)) && field != 0) dst = field;
    };
    set(p->sigma, q.sigma);
    set(p->growing_fraction, q.growing_fraction);
    set(p->min_patch, q.min_patch);
    set(p->h, q.h);
    set(p->alpha, q.alpha);
    set(p->beta, q.beta);
    set(p->min_psnr, q.min_psnr);
    set(p->alpha_detect, q.alpha_detect);
    return q;
}

inline meshmark::EmbedOptions read_embed(const meshmark_embed_options* o) {
    meshmark::EmbedOptions eo;
    if (!o) return eo;
    if (o->size != 0 && o->size < sizeof(std::size_t))
        throw meshmark::Error(meshmark::Status::invalid_argument, "meshmark_embed_options.size is too small");
    if (has_field(o, &o->bits, sizeof(o->bits)) && o->bits) eo.bits = o->bits;
    if (has_field(o, &o->nbits, sizeof(o->nbits)) && o->nbits) eo.nbits = static_cast<int>(o->nbits);
    if (has_field(o, &o->seed, sizeof(o->seed))) eo.seed = o->seed;
    if (has_field(o, &o->params, sizeof(o->params))) eo.params = read_params(o->params);
    if (has_field(o, &o->carriers, sizeof(o->carriers))) eo.carriers = static_cast<int>(o->carriers);
    if (has_field(o, &o->target_psnr, sizeof(o->target_psnr))) eo.target_psnr = o->target_psnr;
    if (has_field(o, &o->patches_only, sizeof(o->patches_only))) eo.global_layer = o->patches_only == 0;
    if (has_field(o, &o->signing_key, sizeof(o->signing_key)) && o->signing_key) {
        eo.sign = true;
        eo.signing_key = meshmark::signing_key_from_text(o->signing_key);
    }
    return eo;
}

}  // namespace capi
}  // namespace meshmark
