// meshmark C++ API: the interface the CLI, the Python module and the WASM
// module are built on. Every stage is a pure function of its inputs; no I/O
// happens here except in the functions of io.hpp / gltf.hpp.
//
// Errors are reported by throwing meshmark::Error (a code and a message).
// Every boundary (C ABI, Python, WASM, CLI) catches it; nothing else is thrown
// on purpose (std::bad_alloc may still escape and is caught at the boundaries).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "meshmark/version.h"

// The C++ API's symbols, exported from a shared libmeshmark like the C ABI's
// (everything else in the library is hidden).
#if defined(_WIN32) && !defined(MESHMARK_STATIC)
#  if defined(MESHMARK_BUILDING)
#    define MESHMARK_CXX_API __declspec(dllexport)
#  else
#    define MESHMARK_CXX_API __declspec(dllimport)
#  endif
#elif defined(__GNUC__) || defined(__clang__)
#  define MESHMARK_CXX_API __attribute__((visibility("default")))
#else
#  define MESHMARK_CXX_API
#endif

namespace meshmark {

// ---------------------------------------------------------------- errors
enum class Status : int {
    ok = 0,
    invalid_argument = 1,  // bad parameter or bad usage of the API
    invalid_mesh = 2,      // the mesh is unreadable or unusable
    invalid_record = 3,    // the record is malformed, damaged or of an unknown version
    capacity = 4,          // the mesh cannot carry the payload
    io_error = 5,          // a file could not be read or written
    not_detected = 6,      // (recover) no watermark of this record on this mesh
    internal = 7,
};

MESHMARK_CXX_API const char* status_name(Status s) noexcept;

class MESHMARK_CXX_API Error : public std::runtime_error {
public:
    Error(Status code, const std::string& message) : std::runtime_error(message), code_(code) {}
    Status code() const noexcept { return code_; }

private:
    Status code_;
};

// ---------------------------------------------------------------- meshes
// A triangle mesh as flat arrays: positions x0 y0 z0 x1 ..., faces i0 j0 k0 ...
struct Mesh {
    std::vector<double> positions;
    std::vector<std::uint32_t> faces;
    std::size_t vertex_count() const { return positions.size() / 3; }
    std::size_t face_count() const { return faces.size() / 3; }
};

// A borrowed view of caller-owned arrays (read only during a call).
struct MeshView {
    const double* positions = nullptr;  // vertex_count * 3
    std::size_t vertex_count = 0;
    const std::uint32_t* faces = nullptr;  // face_count * 3
    std::size_t face_count = 0;

    MeshView() = default;
    MeshView(const double* p, std::size_t nv, const std::uint32_t* f, std::size_t nf)
        : positions(p), vertex_count(nv), faces(f), face_count(nf) {}
    MeshView(const Mesh& m)  // NOLINT: implicit on purpose
        : positions(m.positions.data()), vertex_count(m.vertex_count()),
          faces(m.faces.data()), face_count(m.face_count()) {}
};

// ---------------------------------------------------------------- parameters
// Defaults are the paper's where they serve (sigma, growing area, minimum patch
// size, alpha, beta); the others are ours and documented in docs/method.md.
// How the carriers' deformations combine (docs/method.md §4, "one system per
// window"): each window's deformation solved in a system of its own and the
// results added (the default), or one system over all the carriers' windows
// (what records written before 2026-12-15 used; they lack the field and are
// read as joint, so that recovery inverts what was embedded).
enum class Deformation { superposed, joint };

struct Params {
    double sigma = 0.015;          // Gaussian filter scale, fraction of the bounding-box diagonal
    double growing_fraction = 0.30; // top fraction of curvature forming the growing area
    double min_patch = 0.005;      // patches smaller than this fraction of the mesh are dropped
    double h = 0.02;               // embedding amplitude: target relative change of a 1-patch's salient value (see docs)
    double alpha = 0.1;            // edge-constraint weight (eq. 4)
    double beta = 1.0;             // vertex-constraint weight (eq. 4)
    int max_iterations = 12;       // closed-loop embedding iterations
    double min_psnr = 70.0;        // the embedder refuses to write a mark below this PSNR (dB)
    double alpha_detect = 1e-3;    // the embedder's check of its own mark; a detector uses DetectOptions::alpha
    Deformation deformation = Deformation::superposed;  // see above
};

// ---------------------------------------------------------------- record
struct RecordPatch {
    double salient = 0;      // S_i: mean curvature of the patch on the original mesh
    double salient_marked = 0; // S_i on the marked mesh (measured by the detector)
    double gain = 0;         // g_i: the Laplacian gain the closed loop chose (0 for held patches)
    double area = 0;         // patch area / mesh area
    double dist[3] = {0, 0, 0};  // geodesic distances to the three anchor patches / reference length
    double centre[3] = {0, 0, 0};  // where S_i is measured: the patch's centre, original-mesh coordinates
    double radius = 0;       // radius of the window S_i is measured in, original-mesh units
    double window_area = 0;  // the window's tapered area on the original (window_salient), original units squared
    double boundary_clearance = -1;  // geodesic distance from the centre to the original's boundary in the window / radius (1: none; -1: not recorded)
    long centre_vertex = -1; // the original's (welded surface) vertex at the centre; a hint, checked geometrically (-1: none)
    // The window's shape on the marked mesh, for suspects that kept the
    // vertex order (docs/method.md §5, "a window's shape"): the vertices
    // within shape_hops edges of centre_vertex (shape_count of them, the
    // centre not counted) and kShapeSums keyed sums of the logarithms of
    // their distances to the centre. shape_hops 0: not recorded.
    static constexpr int kShapeSums = 8;
    int shape_hops = 0;
    long shape_count = 0;
    double shape_sums[kShapeSums] = {0, 0, 0, 0, 0, 0, 0, 0};
    int embedded = 0;        // the bit physically embedded (code bit xor mask bit)
    // Which code bit this patch carries (an index into Record::codeword()):
    // below bits.size() that payload bit; bits.size() + k the parity check k.
    int payload_bit = 0;
};

// The global layer (docs/method.md §8): keyed pairs of radial bins of the
// surface's area-weighted distance distribution. Absent (edges empty) in
// records written before it existed; such records read as they always did.
struct GlobalLayer {
    std::vector<double> edges;      // K + 1 bin edges in normalised radius (distance to the area centroid / RMS radius)
    std::vector<double> stats;      // K: the original's area-weighted mean normalised radius in each bin
    std::vector<double> amplitude;  // K: the relative radial displacement embedded in each bin (recovery inverts it)
    std::vector<double> correction; // K or empty: a second displacement of the same kind, applied after the patches
    double centre[3] = {0, 0, 0};   // the frame the displacement was applied in: the area centroid ...
    double radius = 0;              // ... and the RMS radius of the mesh it was applied to
    double target = 0;              // the pair difference (normalised radius) the embedder aimed each carrier at
    std::string mask;               // per carrier (bins 2j, 2j+1): embedded sign = code bit xor mask
    std::vector<int> code_bit;      // per carrier: the index into Record::codeword() it carries
    bool present() const { return !edges.empty(); }
    std::size_t carriers() const { return mask.size(); }
};

// An Ed25519 key (meshmark/signing.hpp reads, writes and makes them).
struct SigningKey {
    std::array<std::uint8_t, 32> seed{};        // the secret
    std::array<std::uint8_t, 32> public_key{};  // derived from the seed
};

struct MESHMARK_CXX_API Record {
    int format_version = 6;
    Params params;
    std::string bits;        // the payload, '0'/'1' characters
    std::string mask;        // one per patch: embedded pattern = codeword()[payload_bit] xor mask (balanced on purpose)
    // Parity checks carried by the carriers beyond one per payload bit: row
    // k has '1' at the payload bits whose sum mod 2 check k is. Empty (no
    // checks, or payloads above 16 bits): extra carriers repeat payload bits.
    std::vector<std::string> parity;
    std::uint64_t seed = 0;  // the embedder's seed; the keys are derived (docs/claims.md)
    // What binds the record to its original (format 6, docs/claims.md): the
    // SHA-512 (128 hex digits) of the original's welded geometry, and, when
    // embed signed the record, the key proof: the signer's Ed25519 signature
    // of the commitment to the original, from which the keys are derived
    // (empty: they are derived from the seed).
    std::string original;
    std::string key_proof;
    int anchors[3] = {0, 1, 2};  // indices (into patches) of the three anchor patches
    double diag_over_sqrt_area = 0;  // bbox diagonal / sqrt(area) of the original, to rebuild sigma
    double anchor_length = 0;    // sum of the three anchor-pair distances / sqrt(area)
    double surface_area = 0;     // surface area of the original (units of the patch centres)
    double threshold = 0;        // growing-area curvature threshold of the original (weights S_i)
    std::size_t vertex_count = 0;   // of the original (informative)
    std::size_t welded_vertex_count = 0;  // of the original's welded surface (0: not recorded, records before 2026-12-15)
    std::size_t face_count = 0;
    double psnr = 0;             // watermarked PSNR measured at embedding
    std::vector<RecordPatch> patches;  // the carriers, in embedding order; each payload bit has one or more
    GlobalLayer global;                // the second, resampling-invariant layer (optional)
    // Ed25519 signature of the record's body (docs/claims.md), lowercase hex;
    // both empty: unsigned. from_json refuses a signature that does not verify.
    std::string signer_key;            // the signer's public key (64 hex digits)
    std::string signature;             // 128 hex digits

    // The payload followed by the value of each parity check (just bits when there are none).
    std::string codeword() const;
    std::string to_json() const;                      // with checksum
    static Record from_json(const std::string& text); // throws Error(invalid_record)
    // Signs the record as it is now (a later change voids the signature).
    void sign(const SigningKey& key);
    // The signer's key fingerprint ("ed25519:" + 16 hex digits), or "unsigned".
    std::string signer() const;
};

// ---------------------------------------------------------------- analysis
// Intermediate results, for info, plots and debugging.
struct Patch {
    std::vector<std::uint32_t> vertices;  // welded-vertex indices
    double salient = 0;
    double area = 0;                      // fraction of mesh area
    std::uint32_t representative = 0;     // max-curvature vertex
};

struct Analysis {
    std::size_t vertex_count = 0;         // input vertices
    std::size_t face_count = 0;           // input faces
    std::size_t welded_vertex_count = 0;  // after welding by position
    std::size_t used_face_count = 0;      // after dropping degenerate/duplicate faces
    std::size_t components = 0;
    std::size_t boundary_edges = 0;
    std::size_t nonmanifold_edges = 0;
    std::vector<double> curvature;        // per input vertex
    std::vector<int> patch_label;         // per input vertex: -1, or index into patches (embedding order)
    std::vector<Patch> patches;           // significant patches, in embedding (geodesic) order
    std::size_t capacity = 0;             // bits this mesh can carry
    std::vector<std::string> warnings;
};

MESHMARK_CXX_API Analysis analyze(const MeshView& mesh, const Params& params = Params());

// ---------------------------------------------------------------- embed / detect / recover
struct EmbedOptions {
    std::string bits;           // empty: random bits of length nbits from seed
    int nbits = 12;
    std::uint64_t seed = 0;     // 0: take one from the system clock (recorded)
    int carriers = 0;           // patches carrying the payload: 0 = up to twice the payload bits, as capacity allows;
                                // otherwise at most this many (at least one per payload bit)
    Params params;
    // Patches whose window is centred at one of these vertices (of the mesh
    // as embed welds it: RecordPatch::centre_vertex of an earlier mark of the
    // same mesh) carry no bit. The glTF re-quantization check uses it to mark
    // again without the carriers a coarser grid broke. Empty: no such rule.
    std::vector<long> avoid_centres;
    // A PSNR budget (dB): 0 = off, params.h is the strength. Otherwise the
    // strongest mark of h = params.h x 1.5^k, k = 0..6, whose PSNR is at
    // least this (or, if params.h's mark is below it, the first of
    // k = -1..-3 that is); the record keeps the h chosen. At least
    // params.min_psnr. Costs one closed loop per strength tried.
    double target_psnr = 0;
    // The second, global layer (docs/method.md §8) under the patches; false:
    // the patches alone, as every mark before 2026-12-22 was made. With a
    // target_psnr the patches get the target + 3 dB and the global layer
    // the rest.
    bool global_layer = true;
    // Sign the record with this key (docs/claims.md); false: an unsigned record.
    bool sign = false;
    SigningKey signing_key;
};

struct EmbedResult {
    std::vector<double> positions;  // same vertex count and order as the input
    Record record;
    double psnr = 0;                // watermarked PSNR (dB, paper's definition)
    int iterations = 0;
    std::vector<std::string> warnings;
};

MESHMARK_CXX_API EmbedResult embed(const MeshView& mesh, const EmbedOptions& options);

struct PatchReport {
    int record_index = 0;       // position in the record
    int found_patch = -1;       // index of the matched significant patch on the suspect, -1 if none
    double salient_record = 0;  // S_i
    double salient_found = 0;   // S*_i (0 if not found)
    double relative_change = 0; // after alignment: S*_i * exp(-offset) / S_i - 1
    double match_cost = 0;      // geometric matching residual
    bool located = false;       // the window of this patch was found on the suspect (S*_i valid)
    int payload_bit = 0;        // the code bit this patch carries (RecordPatch::payload_bit)
    char bit = '?';             // the bit this patch reads ('?': not located, or its value fits neither bit)
    char expected = '0';
    double shape_change = -1;   // on a copy taken for re-posed: how much the window's shape changed (docs/method.md §5); -1: not measured
};

struct MESHMARK_CXX_API Report {
    bool detected = false;      // p_value <= the detector's alpha (verdict "detected")
    std::string verdict = "not found";  // verdict_of(p_value, alpha): "detected", "probable" or "not found"
    std::string bits;           // payload bits decoded from the carriers' soft votes, '?' where undecided
    std::string expected_bits;
    double ber = 1;             // (wrong + unread) payload bits / payload bits
    double ber_read = 1;        // wrong / decoded payload bits (the paper's BER under cropping)
    double p_value = 1;         // P(an unmarked mesh reads at least this well): the local layer's, or with a
                                // global layer that reads intact Bonferroni's min(1, 2 min(local_p_value, global_p_value))
    double local_p_value = 1;   // the patches' own p-value (pattern tail over the carriers read)
    bool global_layer = false;  // the record has a global layer (the fields below are its reading)
    bool global_intact = false; // its pairs moved as a mark moves them (key-blind); else the decision is the local layer's
    double global_area_shift = 1; // half the L1 distance of its bins' area shares from the original's (key-blind)
    double global_p_value = 1;  // P(Bin(global_carriers_read, 1/2) >= global_carriers_correct)
    std::string global_carrier_bits;   // each global carrier's reading ('?': no sign), in record order
    std::size_t global_carriers_read = 0;
    std::size_t global_carriers_correct = 0;
    std::string carrier_bits;   // each record patch's own reading ('?' unread), in record order
    std::size_t carriers_read = 0;     // record patches giving a bit
    std::size_t carriers_correct = 0;  // ... that agree with the record
    std::size_t patches = 0;    // significant patches found on the suspect
    std::size_t matched = 0;    // record patches matched to suspect patches
    std::size_t located = 0;    // record patches whose window was found (matched or registered)
    bool registered = false;    // the record's centres were mapped by one similarity transform
    std::size_t hinted = 0;     // windows placed at the record's vertex indices (suspect kept the vertex order; re-posed)
    std::size_t reshaped = 0;   // of the re-posed copy's windows, those left unread because the pose changed their shape
    double offset = 0;          // salient-value alignment (log scale), eq. 7 generalised
    std::string signer = "unsigned";  // the record's signer (Record::signer()), whose signature verified
    std::vector<PatchReport> per_patch;
    std::string to_json() const;
};

// The detector's own settings: nothing a record says changes the decision.
struct DetectOptions {
    double alpha = 1e-3;        // "detected" iff the p-value is at most this; in (0, 1)
};

// The graded verdict of a reading: "detected" when p_value <= alpha (an
// unmarked mesh reads so with probability <= alpha), "probable" when
// p_value <= kProbableFactor * alpha (probability <= 10 alpha: the reading
// just above the threshold that a LOD or a re-encode leaves), else
// "not found". `detected` stays p_value <= alpha alone.
constexpr double kProbableFactor = 10;
MESHMARK_CXX_API const char* verdict_of(double p_value, double alpha);

MESHMARK_CXX_API Report detect(const MeshView& mesh, const Record& record,
                               const DetectOptions& options = DetectOptions());

struct RecoverResult {
    std::vector<double> positions;
    Report report;              // the detection the recovery was based on
};

// The decision recovery rests on is detect's with these options.
MESHMARK_CXX_API RecoverResult recover(const MeshView& mesh, const Record& record,
                                       const DetectOptions& options = DetectOptions());

// A dispute's check (docs/claims.md): whether `original` is the mesh the
// record was made from. Empty when its welded geometry hashes to
// Record::original and the global layer's measurements of it are the
// record's; otherwise one line saying what differs.
MESHMARK_CXX_API std::string verify_original(const MeshView& original, const Record& record);

// ---------------------------------------------------------------- diagnostics
// The library's diagnostics (stage timings, the closed loop's iterations, the
// reading's registration), one line each without a newline, go to the
// callback the caller sets and nowhere else; with none set (the default) they
// are not even formatted. Process-wide; the callback may be called from any
// thread that runs the library, and must not call back into it. Returns the
// callback it replaces (to be set again after a scoped change).
using LogCallback = std::function<void(const std::string& message)>;
MESHMARK_CXX_API LogCallback set_log_callback(LogCallback callback);

// PSNR of b against a (paper §4.4): 20 log10(diag(a) / RMSE); +inf when equal.
MESHMARK_CXX_API double psnr(const MeshView& original, const double* other_positions);

}  // namespace meshmark
