/* meshmark: robust, invisible ownership watermarks for triangle meshes.
 *
 * The stable C ABI. Pure C99: no C++ types, nothing from OpenMesh or Eigen.
 *
 * Conventions
 *  - Every fallible call returns a meshmark_status; MESHMARK_OK is 0.
 *  - Results come back through out-pointers. Library-owned objects
 *    (meshmark_record, meshmark_report, meshmark_buffer) are freed by their
 *    destroy call; destroy(NULL) is a no-op.
 *  - Inputs are borrowed: read only during the call, never kept.
 *  - meshmark_last_error() returns the human-readable reason of the last
 *    failed call on the calling thread (empty string if none).
 *  - No C++ exception ever crosses this boundary.
 *  - Options structs are zero-initialised to mean "defaults"; their leading
 *    `size` field must be set to sizeof(the struct) (or 0 for defaults).
 */
#ifndef MESHMARK_H
#define MESHMARK_H

#include <stddef.h>
#include <stdint.h>

#include "meshmark/version.h"

#if defined(_WIN32) && !defined(MESHMARK_STATIC)
#  if defined(MESHMARK_BUILDING)
#    define MESHMARK_API __declspec(dllexport)
#  else
#    define MESHMARK_API __declspec(dllimport)
#  endif
#elif defined(__GNUC__) || defined(__clang__)
#  define MESHMARK_API __attribute__((visibility("default")))
#else
#  define MESHMARK_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

typedef enum meshmark_status {
    MESHMARK_OK = 0,
    MESHMARK_INVALID_ARGUMENT = 1,
    MESHMARK_INVALID_MESH = 2,
    MESHMARK_INVALID_RECORD = 3,
    MESHMARK_CAPACITY = 4,
    MESHMARK_IO_ERROR = 5,
    MESHMARK_NOT_DETECTED = 6,
    MESHMARK_INTERNAL = 7,
    MESHMARK_OUT_OF_MEMORY = 8,
    MESHMARK_STATUS_MAX_ENUM = 0x7fffffff
} meshmark_status;

/* Runtime version: (major << 16) | (minor << 8) | patch, and as a string. */
MESHMARK_API uint32_t meshmark_version(void);
MESHMARK_API const char* meshmark_version_string(void);

/* Reason for the last failure on this thread; never NULL. */
MESHMARK_API const char* meshmark_last_error(void);
MESHMARK_API const char* meshmark_status_string(meshmark_status status);

/* The library's diagnostics, one line each (no newline), go to fn(message,
 * user) and nowhere else; fn = NULL (the default) turns them off. Process-wide;
 * fn may be called from any thread that runs the library and must not call
 * into it. The message is valid during the call only. */
typedef void (*meshmark_log_fn)(const char* message, void* user);
MESHMARK_API void meshmark_set_log_callback(meshmark_log_fn fn, void* user);

/* A borrowed mesh: positions as doubles with a byte stride (0 = tightly packed,
 * 3 doubles), triangle indices as uint32. */
typedef struct meshmark_mesh_desc {
    const double* positions;
    size_t vertex_count;
    size_t position_stride; /* bytes between consecutive vertices; 0 means 3*sizeof(double) */
    const uint32_t* indices;
    size_t face_count;      /* triangles: indices has 3*face_count entries */
} meshmark_mesh_desc;

/* Parameters: zero means "default" for every field. */
typedef struct meshmark_params {
    size_t size;             /* sizeof(meshmark_params), or 0 */
    double sigma;            /* Gaussian filter scale, fraction of bbox diagonal (default 0.015) */
    double growing_fraction; /* top curvature fraction forming the growing area (0.30) */
    double min_patch;        /* minimum patch size, fraction of the mesh (0.005) */
    double h;                /* embedding amplitude (see docs/method.md) */
    double alpha;            /* edge-constraint weight (0.1) */
    double beta;             /* vertex-constraint weight (1.0) */
    double min_psnr;         /* refuse marks below this PSNR in dB (70) */
    double alpha_detect;     /* the embedder's check of its own mark (1e-3); detection uses
                                meshmark_detect_options.alpha, never a record's value */
} meshmark_params;

typedef struct meshmark_embed_options {
    size_t size;          /* sizeof(meshmark_embed_options), or 0 */
    const char* bits;     /* NUL-terminated '0'/'1' string, or NULL for random bits */
    uint32_t nbits;       /* length of random payload when bits is NULL (default 12) */
    uint64_t seed;        /* 0: seed from the clock (stored in the record) */
    const meshmark_params* params; /* NULL: defaults */
    uint32_t carriers;    /* patches carrying the payload, at least one per bit; 0: up to twice the payload bits */
    double target_psnr;   /* 0: params->h is the strength; else the strongest mark (h up to 11.4 x params->h) whose
                             PSNR is at least this many dB (since 0.1.0 of 2026-12-15; older callers' size omits it);
                             with the global layer the patches get this + 3 dB and the layer the rest */
    int patches_only;     /* 0: with the global layer (docs/method.md §8); 1: the paper's patches alone
                             (since 2026-12-22; older callers' size omits it and get the global layer) */
    const char* signing_key; /* NULL: an unsigned record; else a secret key file's text (`meshmark keygen`)
                                whose Ed25519 key signs the record (docs/claims.md) */
} meshmark_embed_options;

typedef struct meshmark_record meshmark_record;
typedef struct meshmark_report meshmark_report;

/* What one input may cost, for the whole process: the readers (files, glTF
 * bytes, records) refuse an input beyond a limit with MESHMARK_INVALID_MESH
 * or MESHMARK_INVALID_RECORD and a message naming the limit. A field left 0
 * keeps its default (in brackets); `size` is sizeof(meshmark_limits) or 0.
 * meshmark_set_limits(NULL) restores every default. */
typedef struct meshmark_limits {
    size_t size;
    uint64_t max_file_bytes;       /* a file or a glTF buffer [512 MiB] */
    uint64_t max_vertices;         /* vertices of one mesh [10 000 000] */
    uint64_t max_faces;            /* triangles of one mesh [20 000 000] */
    uint32_t max_polygon_vertices; /* corners of one OBJ/OFF/PLY polygon [256] */
    uint32_t max_vertex_faces;     /* triangles around one vertex [1 024] */
    uint32_t max_json_depth;       /* nesting of glTF JSON and records [64] */
    uint32_t max_record_patches;   /* patches of one record [1 024] */
    uint64_t max_record_bytes;     /* one record's JSON [16 MiB] */
} meshmark_limits;

MESHMARK_API meshmark_status meshmark_set_limits(const meshmark_limits* limits);

/* ---- records ------------------------------------------------------------ */
MESHMARK_API meshmark_status meshmark_record_from_json(const char* json, size_t length,
                                                       meshmark_record** out);
/* JSON text owned by the record; valid until the record is destroyed. */
MESHMARK_API const char* meshmark_record_json(const meshmark_record* record);
MESHMARK_API size_t meshmark_record_bit_count(const meshmark_record* record);
/* The signer's key fingerprint ("ed25519:" + 16 hex digits) or "unsigned";
 * owned by the record. A record whose signature does not verify is refused
 * by meshmark_record_from_json (MESHMARK_INVALID_RECORD). */
MESHMARK_API const char* meshmark_record_signer(const meshmark_record* record);
MESHMARK_API void meshmark_record_destroy(meshmark_record* record);

/* ---- embedding ----------------------------------------------------------- */
/* Writes vertex_count*3 doubles (tightly packed) to out_positions, which the
 * caller allocates: the marked positions, same vertex order as the input. */
MESHMARK_API meshmark_status meshmark_embed(const meshmark_mesh_desc* mesh,
                                            const meshmark_embed_options* options,
                                            double* out_positions,
                                            meshmark_record** out_record);

/* ---- detection ------------------------------------------------------------ */
MESHMARK_API meshmark_status meshmark_detect(const meshmark_mesh_desc* mesh,
                                             const meshmark_record* record,
                                             meshmark_report** out_report);
/* The detector's own settings (zero: default): nothing in a record changes
 * the decision. `size` is sizeof(meshmark_detect_options) or 0. */
typedef struct meshmark_detect_options {
    size_t size;
    double alpha;            /* "detected" iff the p-value is at most this, in (0, 1) [1e-3] */
} meshmark_detect_options;
/* meshmark_detect with options (NULL: the defaults, as meshmark_detect). */
MESHMARK_API meshmark_status meshmark_detect_with(const meshmark_mesh_desc* mesh,
                                                  const meshmark_record* record,
                                                  const meshmark_detect_options* options,
                                                  meshmark_report** out_report);
MESHMARK_API int meshmark_report_detected(const meshmark_report* report);
/* The graded verdict, owned by the report: "detected" (p <= alpha),
 * "probable" (p <= 10 alpha, a false-positive rate of at most 10 alpha) or
 * "not found". */
MESHMARK_API const char* meshmark_report_verdict(const meshmark_report* report);
MESHMARK_API double meshmark_report_ber(const meshmark_report* report);
MESHMARK_API double meshmark_report_p_value(const meshmark_report* report);
MESHMARK_API size_t meshmark_report_patches(const meshmark_report* report);
/* Each layer's reading (docs/method.md §8): the local patches' p-value, and
 * for a record with a global layer (meshmark_report_global_layer 1) its
 * p-value and carriers; the decision's p-value combines both. */
MESHMARK_API double meshmark_report_local_p_value(const meshmark_report* report);
MESHMARK_API int meshmark_report_global_layer(const meshmark_report* report);
MESHMARK_API double meshmark_report_global_p_value(const meshmark_report* report);
MESHMARK_API size_t meshmark_report_global_carriers_read(const meshmark_report* report);
MESHMARK_API size_t meshmark_report_global_carriers_correct(const meshmark_report* report);
/* NUL-terminated strings owned by the report. */
MESHMARK_API const char* meshmark_report_bits(const meshmark_report* report);
MESHMARK_API const char* meshmark_report_expected_bits(const meshmark_report* report);
MESHMARK_API const char* meshmark_report_json(const meshmark_report* report);
MESHMARK_API void meshmark_report_destroy(meshmark_report* report);

/* ---- recovery ------------------------------------------------------------- */
/* Writes vertex_count*3 doubles to out_positions (caller-allocated).
 * Fails with MESHMARK_NOT_DETECTED when the record's mark is not on the mesh. */
MESHMARK_API meshmark_status meshmark_recover(const meshmark_mesh_desc* mesh,
                                              const meshmark_record* record,
                                              double* out_positions);
/* meshmark_recover with the detector's options for the decision it rests on
 * (NULL: the defaults, as meshmark_recover). */
MESHMARK_API meshmark_status meshmark_recover_with(const meshmark_mesh_desc* mesh,
                                                   const meshmark_record* record,
                                                   const meshmark_detect_options* options,
                                                   double* out_positions);

/* ---- analysis --------------------------------------------------------------- */
/* Number of bits the mesh can carry with these parameters (NULL: defaults). */
MESHMARK_API meshmark_status meshmark_capacity(const meshmark_mesh_desc* mesh,
                                               const meshmark_params* params,
                                               size_t* out_bits);

/* PSNR (dB) of `positions` against the mesh's own positions; +inf if equal. */
MESHMARK_API meshmark_status meshmark_psnr(const meshmark_mesh_desc* original,
                                           const double* positions, double* out_db);

#ifdef __cplusplus
}
#endif

#endif /* MESHMARK_H */
