// meshmark glTF 2.0 asset path: .glb / .gltf (external .bin, data URIs),
// KHR_draco_mesh_compression, EXT_meshopt_compression, KHR_mesh_quantization
// and EXT_mesh_gpu_instancing (docs/gltf.md lists what is read and refused).
//
// An asset is read into one welded surface per glTF mesh: all its triangle
// primitives (strips and fans converted) together, vertices welded by exact
// position, in the mesh's local space (node transforms are not applied; a mesh
// used by several nodes is one mesh). Writing back puts every new welded
// position into every stored copy of the vertex (no crack at UV/normal seams),
// updates the POSITION accessors' min/max, rotates the normals (and tangents)
// of moved vertices with their surface, and leaves every other byte of the
// asset's meaning untouched (the JSON is patched, not regenerated).
//
// Errors: Error(invalid_mesh) for a bad asset (the message names the mesh,
// primitive, accessor or buffer and what is wrong), Error(io_error) for files,
// Error(capacity) when no mesh can be marked, Error(invalid_record) for a bad
// asset record, Error(invalid_argument) for bad options.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "meshmark/meshmark.hpp"

namespace meshmark {
namespace gltf {

enum class Format { glb = 0, gltf = 1 };

// True if the path ends in .glb or .gltf (case-insensitive).
bool handles(const std::string& path);
// Format chosen by the extension of path (.gltf -> gltf, anything else -> glb).
Format format_for(const std::string& path);
// True if the JSON text is an asset record (top-level "kind": "meshmark-asset-record").
bool is_asset_record(const std::string& json_text);

// ---------------------------------------------------------------- the asset
struct PrimitiveInfo {
    int index = 0;              // primitive index in the glTF mesh
    int mode = 4;               // glTF primitive mode
    bool draco = false;         // KHR_draco_mesh_compression
    bool used = false;          // part of the surface (triangles, strip or fan)
    std::size_t vertices = 0;   // stored (decoded) vertices of the primitive
    std::size_t triangles = 0;  // after strip/fan conversion
    std::string note;           // why a primitive is not used, if it is not
};

struct MeshPart {
    int mesh_index = 0;                // index in the glTF "meshes" array
    std::string name;                  // glTF mesh name (may be empty)
    Mesh surface;                      // welded positions (local space) and triangles
    std::size_t stored_vertices = 0;   // distinct stored vertices behind the surface
    std::size_t primitive_vertices = 0;  // sum of the used primitives' vertex counts
    bool draco = false, quantized = false, skinned = false, morph_targets = false;
    int draco_position_bits = 0;       // coarsest Draco position quantization of the mesh (0: none)
    // A used primitive decodes from Draco edgebreaker data: its points come in
    // the decoder's traversal order, which no earlier order survives (two
    // encodings of one mesh give different orders), so the record's
    // vertex-order hints (docs/method.md section 5) cannot apply to it.
    bool draco_edgebreaker = false;
    std::vector<PrimitiveInfo> primitives;
    // per entry of primitives: stored vertex (accessor element, or decoded
    // Draco point) -> surface vertex; empty for primitives not in the surface
    std::vector<std::vector<std::uint32_t>> surface_vertex;
    std::string unusable;              // non-empty: why this mesh cannot be marked
    // Where the default scene draws the mesh: its first node's transform
    // (x -> A x + t, A row-major; identity if no node draws it) and how many
    // nodes draw it.
    std::array<double, 9> scene_linear{{1, 0, 0, 0, 1, 0, 0, 0, 1}};
    std::array<double, 3> scene_offset{{0, 0, 0}};
    int instances = 0;
};

struct WriteOptions {
    int draco_qp = 0;       // >0: Draco position quantization bits (default: the input's)
    bool no_draco = false;  // write Draco primitives as plain accessors
    bool overwrite = true;  // files: replace outputs that exist (never the input's own files)
};

// Reading from files: external buffers are read only from inside the asset's
// folder (no absolute paths, no `..`, no symbolic link leading out), or from
// inside allow_dir when the caller names one.
struct ReadOptions {
    std::string allow_dir;
};

// What a write changed (filled by encode/write_file if asked).
struct WriteStats {
    std::size_t positions_written = 0;   // stored vertex copies whose position changed
    std::size_t normals_updated = 0;
    std::size_t tangents_updated = 0;
    std::size_t draco_reencoded = 0;     // Draco primitives re-encoded
    std::size_t draco_decompressed = 0;  // Draco primitives written plain (no_draco)
};

class Asset {
public:
    Asset();
    ~Asset();
    Asset(Asset&&) noexcept;
    Asset& operator=(Asset&&) noexcept;

    // Reads a .glb or .gltf file; external buffers are resolved next to it
    // (see ReadOptions; a uri leading out is Error(invalid_mesh)).
    static Asset read_file(const std::string& path, const ReadOptions& options = ReadOptions());
    // Reads .glb or .gltf bytes. External (non data:) buffer URIs cannot be
    // resolved without a filesystem and are reported as invalid_mesh.
    static Asset read_memory(const void* data, std::size_t size);
    // An asset whose one mesh is a surface read from another format (an OBJ,
    // PLY or STL export of an asset), for detection with an asset record; it
    // cannot be encoded (Error(invalid_argument)).
    static Asset of_surface(const Mesh& surface);

    const std::vector<MeshPart>& meshes() const;
    bool had_draco() const;
    // The files the asset was read from: the asset file, then its external
    // buffers (empty for read_memory).
    const std::vector<std::string>& source_files() const;

    // positions[k]: new welded positions of meshes()[k] (3 doubles per surface
    // vertex), or empty to leave mesh k unchanged. positions may be shorter
    // than meshes(). Returns the whole asset as .glb or .gltf bytes (in .gltf
    // every buffer becomes a data: URI; images keep their URIs).
    std::string encode(const std::vector<std::vector<double>>& positions, Format format,
                       const WriteOptions& options = WriteOptions(),
                       WriteStats* stats = nullptr) const;
    // Writes to path (format by extension) through the output writer
    // (meshmark/output.hpp), never over one of source_files(). For .gltf,
    // buffers that were external files in the input are written as
    // <stem>.bin (<stem>_<i>.bin if several) next to path.
    void write_file(const std::string& path, const std::vector<std::vector<double>>& positions,
                    const WriteOptions& options = WriteOptions(),
                    WriteStats* stats = nullptr) const;
    // What write_file writes, as (path, bytes): the side .bin files, then path.
    std::vector<std::pair<std::string, std::string>> encode_files(
        const std::string& path, const std::vector<std::vector<double>>& positions,
        const WriteOptions& options = WriteOptions(), WriteStats* stats = nullptr) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// ---------------------------------------------------------------- operations
struct AssetEmbedOptions {
    meshmark::EmbedOptions embed;  // payload and parameters, used for every mesh
                                   // (a non-zero seed is offset by the mesh index)
    WriteOptions write;
    ReadOptions read;              // embed_file: where the input's external buffers may be
    // embed_file: where to write the asset record (empty: not written). It is
    // published with the output, before it, so the marked asset never exists
    // without its record.
    std::string record_path;
    bool verify = true;            // re-read the encoded output and detect
    // With verify: the read-back mesh is also put on a grid of this many bits
    // over each primitive's bounding box (what a third party's re-encode with
    // Draco -qp N does to it) and detected there, then likewise on a grid of
    // requantize_fine_bits; a mesh whose mark does not read on both with BER 0
    // is marked again: in round 1 at the same h without the carriers that
    // failed on the grid, in rounds 2, 3, ... with h raised 1.5 times per
    // round after the first (at
    // most requantize_rounds rounds, each mark within min_psnr), and the
    // first mark that reads back and reads with BER 0 on both grids is kept
    // (else the first mark). 0: no such check (docs/gltf.md,
    // "Re-quantization check").
    int requantize_bits = 11;
    int requantize_fine_bits = 14;  // a second grid each mark must also read on (0: none)
    int requantize_rounds = 3;
    // With the check: a mesh whose kept mark still fails it is left unmarked
    // (its reason says so) when another mesh of the asset has a mark that
    // passes it. false: every mark that reads back is written.
    bool drop_fragile = true;
    // Mark the asset's meshes as one surface in the scene's frame even where a
    // mesh alone holds the payload (without it: only where none does; see
    // docs/gltf.md, "One payload per asset"). The re-quantization check is
    // per mesh and does not apply to a whole-asset mark.
    bool whole_asset = false;
};

struct MeshOutcome {
    int mesh = 0;
    std::string name;
    std::size_t stored_vertices = 0, welded_vertices = 0, faces = 0;
    std::size_t capacity = 0;
    bool marked = false;           // marked and (if verify) read back from the encoded output
    std::string reason;            // why not marked
    double psnr = 0;               // of the welded surface, as embedded
    double verify_ber = 1;         // BER read back from the encoded output
    double verify_p_value = 1;
    double requantize_ber = -1;    // BER after the re-quantization check (-1: not checked)
    double requantize_p_value = 1;
    double h = 0;                  // the embedding strength of the kept mark (params.h)
    int strengthened = 0;          // rounds of the re-quantization check it took (0: the first mark)
    int avoided = 0;               // window centres left out of the kept mark (round 1 of the check)
};

struct AssetEmbedResult {
    std::string record_json;       // the asset record (kind meshmark-asset-record)
    std::string summary_json;      // per-mesh outcome, write statistics
    std::vector<MeshOutcome> meshes;
    bool whole_asset = false;      // one mark over the asset's meshes (their psnr is the asset's)
    double psnr = 0;               // whole asset: PSNR of its scene surface as embedded
    std::size_t capacity = 0;      // whole asset: bits its scene surface holds
    WriteStats stats;
    std::string output;            // encoded bytes (memory functions only)
};

// Throws Error(capacity) if no mesh could be marked (or none read back).
AssetEmbedResult embed_memory(const void* data, std::size_t size, const AssetEmbedOptions& options,
                              Format output_format);
// Reads in, writes out (format by out's extension). No output on failure.
AssetEmbedResult embed_file(const std::string& in, const std::string& out,
                            const AssetEmbedOptions& options);

// Detection of one record entry. The asset mesh (and weld) to test is chosen
// before any bit is read, from vertex and face counts (see detect_memory), so
// each entry makes at most one test and the asset-level decision can state
// its false-positive bound (docs/method.md section 6, docs/gltf.md).
struct MeshDetection {
    int entry = 0;                 // index in the record's entries
    int record_mesh = 0;           // mesh index the record names (-1: a single-mesh core record
                                   // or a whole-asset entry)
    bool whole_asset = false;      // the entry marks the asset's meshes as one surface: tested on
                                   // the suspect's meshes together (matched_mesh -1)
    std::string record_name;
    int matched_mesh = -1;         // asset mesh the report is about (-1: none usable)
    std::size_t run = 1;           // meshes read as one from matched_mesh on: > 1 where a tool
                                   // wrote the recorded mesh's primitives as meshes of their own
    std::string matched_name;
    bool by_index = true;          // matched_mesh == record_mesh
    bool tolerant_weld = false;    // tested after welding vertices within 1e-3 of the
                                   // diagonal (per-primitive Draco quantization by other tools)
    std::string chosen_by;         // "index": the recorded mesh, its counts within 5 % of the
                                   // record's; "counts": the closest counts (of a mesh, or of a
                                   // run of consecutive meshes read as one); "": nothing usable
    std::size_t meshes_considered = 0;  // usable meshes the choice looked at (counts only)
    std::size_t welds_considered = 0;   // tolerant welds among the candidates (counts only)
    std::size_t tests = 0;         // core detections whose p-value was read (0 or 1)
    double p_value_corrected = 1;  // adjusted for the record's entries: Hochberg's step-up
                                   // (entries with distinct seeds) or Bonferroni (p * entries)
    bool detected = false;         // p_value_corrected <= alpha: this entry's mark is claimed
    Report report;                 // the core's report; report.detected is the per-mesh test alone
};

struct AssetReport {
    bool detected = false;         // overall.p_value <= alpha: an unmarked asset reads detected
                                   // with probability <= alpha
    std::vector<MeshDetection> meshes;
    Report overall;                // detected, bits, expected_bits, ber, p_value, patches; p_value:
                                   // Simes over the entries' p-values (distinct seeds), else
                                   // Bonferroni (entries * smallest p)
    std::size_t tests = 0;         // core detections whose p-value was read, all entries
    double alpha = 1e-3;           // the threshold the decision used (smallest of the entries')
    bool independent = true;       // the entries' seeds are distinct (Simes/Hochberg used)
    std::string signer = "unsigned";  // the entries' signer (Record::signer()); "mixed: A, B" if they differ
    std::string to_json() const;
};

// For each record entry the candidates are every usable mesh, welded exactly
// (as read) and, where that merges anything, within 1e-3 of its diagonal. The
// one tested is the recorded mesh when its counts are within 5 % of the
// record's (the closer of its two welds), otherwise the candidate whose
// vertex and face counts are closest; a candidate the core rejects as a mesh
// passes to the next one. Nothing in that choice depends on the bits read, so
// each entry gives one p-value. Entries with distinct seeds have independent
// keyed patterns: the asset's p-value is the Simes combination of the
// entries' and each entry's is adjusted by Hochberg's step-up; otherwise both
// are Bonferroni. The asset is detected iff its p-value <= options.alpha (the
// detector's, never a record's), which an unmarked asset reaches with
// probability <= options.alpha.
AssetReport detect_memory(const void* data, std::size_t size, const std::string& record_json,
                          const DetectOptions& options = DetectOptions());
AssetReport detect_file(const std::string& path, const std::string& record_json,
                        const ReadOptions& read = ReadOptions(), const DetectOptions& options = DetectOptions());
// The same on a single-mesh export of the asset: the surface is the one
// candidate for every entry of the asset record.
AssetReport detect_surface(const Mesh& surface, const std::string& record_json,
                           const DetectOptions& options = DetectOptions());

struct AssetRecoverResult {
    AssetReport report;
    std::string output;            // memory function only
};
// Restores the meshes whose mark is detected; throws Error(not_detected) if none.
AssetRecoverResult recover_memory(const void* data, std::size_t size,
                                  const std::string& record_json, Format output_format);
AssetRecoverResult recover_file(const std::string& in, const std::string& out,
                                const std::string& record_json, const ReadOptions& read = ReadOptions(),
                                const WriteOptions& write = WriteOptions());

struct MeshInfo {
    int mesh = 0;
    std::string name;
    std::size_t primitives = 0, stored_vertices = 0, vertices = 0, faces = 0;
    bool draco = false, quantized = false, skinned = false;
    int draco_position_bits = 0;
    std::size_t patches = 0, capacity = 0;
    std::string unusable;          // why the mesh cannot be marked
    std::vector<std::string> warnings;
};

struct AssetInfo {
    std::vector<MeshInfo> meshes;
    std::string to_json() const;
};

AssetInfo info_memory(const void* data, std::size_t size, const Params& params = Params());
AssetInfo info_file(const std::string& path, const Params& params = Params(),
                    const ReadOptions& read = ReadOptions());

}  // namespace gltf
}  // namespace meshmark
