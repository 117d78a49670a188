/* meshmark glTF 2.0 assets through the C ABI: .glb / .gltf bytes in memory
 * (no filesystem), including KHR_draco_mesh_compression and
 * KHR_mesh_quantization. Pure C99; the conventions are those of meshmark.h:
 * status codes, meshmark_last_error(), out-pointers, inputs borrowed for the
 * call, library-owned results freed by their destroy call, zero-initialised
 * options meaning defaults, no C++ exception crossing.
 *
 * Only available when libmeshmark is built with MESHMARK_WITH_GLTF (default).
 *
 * A glTF input given as .gltf JSON must be self-contained (buffers as data:
 * URIs); a .glb may carry its buffer in the BIN chunk. Each glTF mesh (all
 * its triangle primitives, welded by position) is marked separately; the
 * asset record (JSON, "kind": "meshmark-asset-record") lists, per marked
 * mesh, its index, name, vertex counts and the core record.
 */
#ifndef MESHMARK_GLTF_H
#define MESHMARK_GLTF_H

#include "meshmark/meshmark.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum meshmark_gltf_format {
    MESHMARK_GLTF_GLB = 0,   /* binary .glb */
    MESHMARK_GLTF_GLTF = 1,  /* .gltf JSON, buffers as data: URIs */
    MESHMARK_GLTF_FORMAT_MAX_ENUM = 0x7fffffff
} meshmark_gltf_format;

typedef struct meshmark_gltf_options {
    size_t size;                         /* sizeof(meshmark_gltf_options), or 0 */
    const meshmark_embed_options* embed; /* payload and parameters for every mesh; NULL: defaults.
                                            A non-zero seed is offset by the mesh index. */
    int32_t draco_qp;                    /* >0: Draco position quantization bits; 0: keep the input's */
    int32_t no_draco;                    /* non-zero: write Draco primitives uncompressed */
    int32_t no_verify;                   /* non-zero: do not re-read and check the encoded output */
    meshmark_gltf_format format;         /* output container (default .glb) */
    int32_t whole_asset;                 /* non-zero: one mark over all meshes even where a mesh alone
                                            holds the payload (docs/gltf.md, "One payload per asset") */
} meshmark_gltf_options;

/* The result of a glTF call: output bytes (embed, recover) and JSON texts. */
typedef struct meshmark_gltf_result meshmark_gltf_result;

/* Marks every mesh with enough capacity. Fails with MESHMARK_CAPACITY if no
 * mesh could be marked (or none read back from the encoded output), with
 * MESHMARK_INVALID_MESH for a bad asset (the message names where). */
MESHMARK_API meshmark_status meshmark_gltf_embed(const void* data, size_t size,
                                                 const meshmark_gltf_options* options,
                                                 meshmark_gltf_result** out);

/* record_json: an asset record (or a single-mesh core record, matched against
 * every mesh); record_length 0 means NUL-terminated. */
MESHMARK_API meshmark_status meshmark_gltf_detect(const void* data, size_t size,
                                                  const char* record_json, size_t record_length,
                                                  meshmark_gltf_result** out);

/* meshmark_gltf_detect with the detector's options (NULL: the defaults, as
 * meshmark_gltf_detect): the asset is detected iff its p-value is at most
 * options->alpha, never a record's value. */
MESHMARK_API meshmark_status meshmark_gltf_detect_with(const void* data, size_t size,
                                                       const char* record_json, size_t record_length,
                                                       const meshmark_detect_options* options,
                                                       meshmark_gltf_result** out);

/* Restores the meshes whose mark is detected; MESHMARK_NOT_DETECTED if none. */
MESHMARK_API meshmark_status meshmark_gltf_recover(const void* data, size_t size,
                                                   const char* record_json, size_t record_length,
                                                   meshmark_gltf_format format,
                                                   meshmark_gltf_result** out);

/* Per mesh: primitives, vertices, faces, patches, capacity (JSON). */
MESHMARK_API meshmark_status meshmark_gltf_info(const void* data, size_t size,
                                                const meshmark_params* params,
                                                meshmark_gltf_result** out);

/* The same from files: in_path/path is a .glb or .gltf whose external
 * buffers are read from its folder (as the command-line program reads them);
 * embed writes out_path (format by its extension; a .gltf's external buffers
 * become <stem>.bin next to it) atomically, nothing on failure. The result
 * has the record / report JSON and no output bytes. */
MESHMARK_API meshmark_status meshmark_gltf_embed_file(const char* in_path, const char* out_path,
                                                      const meshmark_gltf_options* options,
                                                      meshmark_gltf_result** out);
MESHMARK_API meshmark_status meshmark_gltf_detect_file(const char* path,
                                                       const char* record_json, size_t record_length,
                                                       meshmark_gltf_result** out);
MESHMARK_API meshmark_status meshmark_gltf_detect_file_with(const char* path,
                                                            const char* record_json, size_t record_length,
                                                            const meshmark_detect_options* options,
                                                            meshmark_gltf_result** out);

/* Output bytes of embed/recover (NULL and 0 for detect/info); owned by the result. */
MESHMARK_API const uint8_t* meshmark_gltf_result_data(const meshmark_gltf_result* result,
                                                      size_t* out_size);
/* NUL-terminated JSON owned by the result: embed -> the asset record;
 * detect/recover -> the asset report; info -> the info. */
MESHMARK_API const char* meshmark_gltf_result_json(const meshmark_gltf_result* result);
/* embed -> per-mesh outcome and write statistics; otherwise the same as _json. */
MESHMARK_API const char* meshmark_gltf_result_summary(const meshmark_gltf_result* result);
/* detect/recover: 1 if any mesh's mark was detected; embed: number of marked meshes. */
MESHMARK_API int meshmark_gltf_result_detected(const meshmark_gltf_result* result);
/* detect/recover: the asset's graded verdict, "detected", "probable" or
 * "not found" (as meshmark_report_verdict); embed/info: "". */
MESHMARK_API const char* meshmark_gltf_result_verdict(const meshmark_gltf_result* result);
MESHMARK_API void meshmark_gltf_result_destroy(meshmark_gltf_result* result);

/* 1 if the JSON text is an asset record, else 0. length 0: NUL-terminated. */
MESHMARK_API int meshmark_gltf_is_asset_record(const char* json, size_t length);

#ifdef __cplusplus
}
#endif

#endif /* MESHMARK_GLTF_H */
