// Internal stages of libmeshmark. Each stage is a pure function of its inputs;
// they are declared here and defined one stage per file.
#pragma once

#include <array>
#include <cmath>
#include <memory>
#include <cstdint>
#include <string>
#include <vector>

#include "meshmark/meshmark.hpp"

namespace meshmark {
namespace detail {

struct Vec3 {
    double x = 0, y = 0, z = 0;
    Vec3() = default;
    Vec3(double a, double b, double c) : x(a), y(b), z(c) {}
    Vec3 operator+(const Vec3& o) const { return {x + o.x, y + o.y, z + o.z}; }
    Vec3 operator-(const Vec3& o) const { return {x - o.x, y - o.y, z - o.z}; }
    Vec3 operator*(double s) const { return {x * s, y * s, z * s}; }
    Vec3& operator+=(const Vec3& o) { x += o.x; y += o.y; z += o.z; return *this; }
    Vec3& operator-=(const Vec3& o) { x -= o.x; y -= o.y; z -= o.z; return *this; }
    double dot(const Vec3& o) const { return x * o.x + y * o.y + z * o.z; }
    Vec3 cross(const Vec3& o) const { return {y * o.z - z * o.y, z * o.x - x * o.z, x * o.y - y * o.x}; }
    // Inline (it is in every inner loop of the metrics and the curvature); the
    // same operations as before, so the same results.
    double norm() const { return std::sqrt(x * x + y * y + z * z); }
};

// ---------------------------------------------------------------- surface.cpp
// The welded, validated surface the scheme works on. Input vertices that share
// a position are one surface vertex; degenerate and duplicate faces are dropped.
struct Surface {
    std::size_t input_vertex_count = 0;
    std::size_t input_face_count = 0;
    std::vector<std::uint32_t> welded_of_input;   // input vertex -> surface vertex
    std::vector<Vec3> P;                          // surface positions
    std::vector<std::array<std::uint32_t, 3>> T;  // surface triangles
    // per triangle: 1 where duplicates of it came in both windings and nothing
    // decided between them; such a triangle adds nothing to vertex normals
    std::vector<std::uint8_t> unoriented;
    // vertex adjacency, CSR, neighbours sorted by index
    std::vector<std::uint32_t> adj_start, adj;
    // undirected edges (a < b), CSR-aligned lookup: edge_of_adj[k] is the edge
    // index of the adjacency entry k
    std::vector<std::array<std::uint32_t, 2>> edges;
    std::vector<std::uint32_t> edge_of_adj;
    // per triangle: the edge index of the side opposite each corner (the side
    // t[k+1], t[k+2]), so that the metrics need no adjacency search
    std::vector<std::array<std::uint32_t, 3>> face_edges;
    std::vector<std::uint8_t> used;               // vertex referenced by a face
    std::vector<std::uint8_t> on_boundary;        // vertex of an edge with one face
    std::size_t boundary_edges = 0, nonmanifold_edges = 0, components = 0;
    std::size_t dropped_degenerate = 0, dropped_duplicate = 0, unreferenced = 0;

    std::size_t n() const { return P.size(); }
};

// Throws Error(invalid_mesh) naming the first bad element.
Surface build_surface(const MeshView& mesh);
void set_positions(Surface& s, const std::vector<Vec3>& P);  // same connectivity
// Surface positions back to the caller's vertices (every welded copy moves alike).
std::vector<double> input_positions(const Surface& s, const std::vector<Vec3>& P);

struct Metrics {  // geometric quantities of a surface at its current positions
    std::vector<double> vertex_area;   // lumped (1/3 of incident face areas)
    std::vector<double> cot_weight;    // per edge, clamped >= 0
    std::vector<double> edge_length;   // per edge
    std::vector<Vec3> vertex_normal;   // area-weighted, unit (0 if undefined)
    double area = 0;
    double bbox_diag = 0;
};
Metrics compute_metrics(const Surface& s);
// The mean of the edge lengths, summed in edge order (0 without edges).
// The mean length of the edges at vertex v (0 for an isolated vertex).
inline double mean_edge_at(const Surface& s, const Metrics& m, long v) {
    double e = 0;
    int deg = 0;
    for (std::uint32_t k = s.adj_start[v]; k < s.adj_start[v + 1]; ++k, ++deg) e += m.edge_length[s.edge_of_adj[k]];
    return deg > 0 ? e / deg : 0.0;
}
inline double mean_edge_length(const Metrics& m) {
    double sum = 0;
    for (double l : m.edge_length) sum += l;
    return m.edge_length.empty() ? 0.0 : sum / static_cast<double>(m.edge_length.size());
}

// ---------------------------------------------------------------- curvature.cpp
// Per-vertex mean curvature magnitude (eq. 1 as engineered in docs/method.md):
// length-weighted average over the 1-ring edges of the difference of the
// filtered normals, divided by the edge length and made dimensionless by the
// reference length. The filter F is a diffusion of the normal field with
// scale sigma (absolute length).
// The filter, factorised once for a surface; solve_nearby handles the same
// connectivity with slightly moved positions (the closed loop).
class Diffusion {
public:
    Diffusion(const Surface& s, const Metrics& m, double t);
    ~Diffusion();
    std::vector<Vec3> solve(const Metrics& m, const std::vector<Vec3>& field) const;
    // The filter of time t on a moved copy s (same connectivity), the
    // factorisation as preconditioner. tolerance: relative residual per
    // column; start: the solution of a nearby system (default: the
    // original's filtered field).
    std::vector<Vec3> solve_nearby(const Surface& s, const Metrics& m, const std::vector<Vec3>& field, double t,
                                   double tolerance, const std::vector<Vec3>* start = nullptr) const;
private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};
// The relative residual the filter is solved to (per column), by both paths.
constexpr double kFilterTolerance = 1e-10;
// With `nearby`: solved by nearby->solve_nearby to `tolerance`, started from
// *filtered if it is given and not empty; *filtered receives the filtered field.
std::vector<double> curvature(const Surface& s, const Metrics& m, double sigma, double ref_length,
                              const Diffusion* nearby = nullptr, double tolerance = kFilterTolerance,
                              std::vector<Vec3>* filtered = nullptr);
// One implicit diffusion step (M + t L) X = M F of a per-vertex vector field.
std::vector<Vec3> diffuse(const Surface& s, const Metrics& m, double t, const std::vector<Vec3>& field);

// ---------------------------------------------------------------- patches.cpp
struct PatchSet {
    std::vector<Patch> patches;     // significant patches (unordered: index order of seeds)
    std::vector<int> label;         // per surface vertex: patch index or -1
    double threshold = 0;           // curvature threshold of the growing area
};
PatchSet find_patches(const Surface& s, const Metrics& m, const std::vector<double>& kappa,
                      const Params& p);
double salient_value(const Surface& s, const std::vector<std::uint32_t>& vertices, const Metrics& m,
                     const std::vector<double>& kappa, double threshold);
// The window a patch's salient value is measured in (docs/method.md §2): the
// mean curvature over the geodesic disc of `radius` around `centre`, weighted
// by area, by (1 - (d/r)^2)^2 and by the height above `threshold` (the
// original's growing-area threshold, a constant: no segmentation decision).
// Distances start from the surface vertex nearest to the centre and its ring
// (Euclidean to the centre), so the value moves continuously with the centre. Returns 0 if no vertex is within
// `radius` of the centre. `snap` (optional) receives that nearest distance,
// `area` the disc's area weighted by (1 - (d/r)^2)^2 (a crop that cuts into
// the window lowers it), `clearance` the geodesic distance from the centre to
// the nearest boundary vertex of the disc over the radius (1 where the disc
// holds none).
double window_salient(const Surface& s, const Metrics& m, const std::vector<double>& kappa, const Vec3& centre,
                      double radius, double threshold, double* snap = nullptr, long* at = nullptr, double* area = nullptr,
                      double* clearance = nullptr);
// The vertices within geodesic `radius` of `centre` with their distances, in
// the order Dijkstra settles them (the distance model of window_salient).
std::vector<std::pair<std::uint32_t, double>> geodesic_disc(const Surface& s, const Metrics& m, const Vec3& centre,
                                                            double radius, double* snap = nullptr, long* at = nullptr);
// Where a window's gain acts (docs/method.md §4): per vertex of the window's
// disc, sorted by vertex, the share (0, 1] of the gain it takes: a taper (1
// inside r/2, smoothstep to 0 at r) times the height of curvature above the
// threshold relative to the disc's taper-weighted mean height, capped at 1. It depends on the
// surface, the centre, the radius and the record's threshold only, never on a
// segmentation, so recovery rebuilds the embedding's operators.
std::vector<std::pair<std::uint32_t, double>> window_support(const Surface& s, const Metrics& m,
                                                             const std::vector<double>& kappa, const Vec3& centre,
                                                             double radius, double threshold);
// The centre of a patch: the position of its vertex nearest to the patch's
// mean position weighted by area and by the height of curvature above the
// threshold (a point on the surface, unlike the weighted mean itself).
Vec3 patch_centre(const Surface& s, const Metrics& m, const std::vector<double>& kappa,
                  const std::vector<std::uint32_t>& vertices, double threshold, long* index = nullptr);
// The window radius for a patch of `area` (absolute): 1.5 x the radius of a disc of that area.
double window_radius(double area);

// ---------------------------------------------------------------- ordering.cpp
// Geodesic distance (edge graph, Dijkstra) between patches: G[a][b] is the
// area-weighted mean distance of b's vertices from a's vertex set, symmetrised.
// Unreachable pairs are +inf.
std::vector<std::vector<double>> patch_distances(const Surface& s, const Metrics& m,
                                                 const PatchSet& ps);
// Paper §4.2: pivot = max salient value; order by geodesic distance from it.
std::vector<int> geodesic_order(const PatchSet& ps, const std::vector<std::vector<double>>& G);

struct Anchors {
    int a[3] = {0, 1, 2};
    double length = 0;  // G(a0,a1)+G(a0,a2)+G(a1,a2)
};
// Picks the three anchor patches (indices into the ordered list) that make the
// distance descriptors of all patches most distinct.
Anchors choose_anchors(const std::vector<Patch>& ordered, const std::vector<std::vector<double>>& G);

struct Match {
    std::vector<int> found;        // per record patch: suspect patch index or -1
    std::vector<double> cost;      // per record patch: descriptor residual
    std::vector<long> window_vertex;     // per record patch: suspect vertex its window was read at, or -1 (detect)
    std::vector<double> window_radius;   // per record patch: the radius it was read with (detect)
    double score = 0;
};
Match match_patches(const Record& rec, const PatchSet& suspect,
                    const std::vector<std::vector<double>>& G);

// ---------------------------------------------------------------- analysis (shared by stages)
struct Analyzed {
    Surface surface;
    Metrics metrics;
    double ref_length = 0;         // the length sigma is a fraction of
    std::vector<double> kappa;     // per surface vertex
    PatchSet patches;
    std::vector<std::vector<double>> G;
};
// ref_length <= 0: use the bounding-box diagonal.
void analyze_surface(Analyzed& a, const Params& p, double ref_length);
// The same with a.metrics already computed for a.surface's positions. With
// `nearby` (the filter of a surface of the same connectivity, e.g. the
// original of a marked copy), the curvature filter is solved through it to
// kFilterTolerance, started from *filtered if given and not empty (see curvature()).
void analyze_with_metrics(Analyzed& a, const Params& p, double ref_length, const Diffusion* nearby = nullptr,
                          std::vector<Vec3>* filtered = nullptr);

// ---------------------------------------------------------------- locate.cpp
// The record's centre_vertex indices on a suspect that kept the original's
// vertex order (re-posed, baked, ARAP-deformed; docs/method.md §5), decided
// from positions only: at least 4 hinted vertices must lie where the
// registration puts the record's centres (within 0.3 of a window radius), or,
// without a registration, at least 6 where one similarity of the hints' own,
// at the areas' scale, puts them. vertex[i] is the suspect vertex of record
// patch i; all -1 when the test fails (a reordered or different mesh).
struct Similarity;
struct OrderHints {
    std::vector<long> vertex;  // per record patch
    double scale = 0;          // the core's scale (suspect length per original length), 0: hints not kept
    int core = 0;              // hinted centres the core's similarity explains
    bool by_registration = false;  // the core is the registration's (else the hints' own similarity)
};
OrderHints order_hints(const Record& rec, const Surface& s, const Metrics& m, const Similarity* registered);
// With hints the registration agrees with: per record patch, 1 where the
// window is read at its hinted vertex rather than where the similarity puts it.
std::vector<char> misplaced_windows(const Record& rec, const Surface& s, const Metrics& m, const OrderHints& h,
                                    const Similarity& T);
// A window's shape (docs/method.md §5, "a window's shape"), for suspects
// that kept the vertex order. The window's vertices are those within
// RecordPatch::shape_hops edges of its centre vertex (by the connectivity,
// so a posed copy has the same ones); its shape is kShapeSums keyed sums of
// the logarithms of their distances to the centre, with weights of mean
// zero, so that a rigid motion or a uniform scale changes none of them.
// record_shape fills rp.shape_* from surface s (the marked mesh) for the
// window at vertex c of radius r; false (and nothing recorded) when it
// cannot. shape_change: on a suspect, the root mean square change of the
// log distances those sums estimate; -1 where the suspect's window has
// another vertex count (another connectivity) or a distance is zero.
bool record_shape(const Surface& s, long c, double radius, RecordPatch& rp);
double shape_change(const Surface& s, long c, const RecordPatch& rp);

// ---------------------------------------------------------------- detect.cpp
// One reading path (docs/reading.md): every reader of a mark (embed's
// verification, detect, recover, the glTF checks) runs the same stages,
// register -> refine and lock -> place windows -> read -> decode, and differs
// only in these options.
struct ReadingOptions {
    // The vertex-order placement of §5 (off: the reading any reordered copy
    // gets, which the embedder verifies, and Draco edgebreaker data gets).
    bool order_hints = true;
    // Rounds of the analysis redone at the registered scale, with the search
    // over lost areas where nothing registers (0: the given analysis only).
    int scale_rounds = 3;
    // The snaps start from the record's own centre vertices, so that the
    // windows sit at the original's vertices (recover's operators).
    bool exact_windows = false;
    // The record's global layer read on the suspect and joined to the decision.
    bool global_layer = true;

    // detect and the glTF checks (hints off for Draco edgebreaker data).
    static ReadingOptions detection(bool order_hints = true) {
        ReadingOptions o;
        o.order_hints = order_hints;
        return o;
    }
    // embed's verification of the marked surface: as a reordered copy reads
    // it, so that no copy reads worse than what was verified (tosca_cat0 read
    // BER 0 by its hints alone and 0.75 once permuted, before this).
    static ReadingOptions verification() { return detection(false); }
    // recover's windows for its operators (the decision is detect's own).
    static ReadingOptions recovery_windows() {
        ReadingOptions o;
        o.exact_windows = true;
        o.global_layer = false;
        return o;
    }
};
// A reading: the report, the matching with where each window was read
// (Match::window_vertex, window_radius), the registered scale (suspect length
// per original length, 0 if none held) and the reference length of the
// analysis it comes from.
struct Reading {
    Report report;
    Match match;
    double scale = 0;
    double reference_length = 0;
};
// The reading of analysis a (its surface is analysed again at other scales
// when opt.scale_rounds > 0).
Reading read_mark(const Analyzed& a, const Record& rec, const ReadingOptions& opt);
// The same from a mesh, analysed at the record's reference length for its area.
Reading read_mesh(const MeshView& mesh, const Record& rec, const ReadingOptions& opt);
double reference_length_for(const Metrics& m, const Record& rec);
// A detector's threshold (DetectOptions::alpha), returned if it is in (0, 1);
// else Error(invalid_argument).
double checked_alpha(double alpha);

// ---------------------------------------------------------------- code.cpp
// The payload's parity code (docs/method.md §6, "a parity code"): carriers
// beyond one per payload bit carry parity checks of the payload instead of
// second copies of single bits.
constexpr int kMaxCodedBits = 16;  // ML decoding enumerates 2^bits codewords
constexpr int kMaxChecks = 16;     // carriers beyond bits + kMaxChecks repeat payload bits
// min(r, kMaxChecks) parity checks over nb payload bits, chosen greedily for
// the largest minimum distance (then the fewest codewords at it): row k has
// '1' at the payload bits check k adds up. Empty when r is 0 or nb >
// kMaxCodedBits.
std::vector<std::string> parity_rows(int nb, int r);
// ---------------------------------------------------------------- placement.cpp
// The code bit each carrier (window centre and radius, embedding order)
// takes: a permutation of 0 .. nb + parity.size() - 1 chosen so that simulated
// plane cuts leave the fewest payload bits undecided (docs/method.md §6,
// "where the code bits go"); the identity where there are no checks or
// carriers repeat bits.
std::vector<int> place_code_bits(const Surface& s, const Metrics& m, const std::vector<Vec3>& centre,
                                 const std::vector<double>& radius, int nb, const std::vector<std::string>& parity);
// One carrier's evidence for the decoder: the code bit it carries (payload
// bit, or bits.size() + k for check k), the bit it reads and its weight.
struct CodeVote {
    int code_bit = 0;
    int bit = 0;
    std::int64_t weight = 0;
};
// Soft maximum-likelihood decoding: the payloads whose codewords agree best
// with the votes (sum of the weights of agreeing minus disagreeing votes,
// exact in integers); among those, the ones the fallback votes agree with
// best. A payload bit on which the remaining payloads disagree is '?'.
std::string decode_payload(int nb, const std::vector<std::string>& parity, const std::vector<CodeVote>& votes,
                           const std::vector<CodeVote>& fallback);
// A carrier's confidence (in [0, 1/2]) as an exact integer weight.
std::int64_t vote_weight(double conf);

// ---------------------------------------------------------------- log.cpp
// Whether the caller set a log callback (set_log_callback): diagnostics that
// cost something to gather are gathered only then.
bool log_enabled();
// One diagnostic line, printf-formatted, to the caller's callback (nothing without one).
#if defined(__GNUC__) || defined(__clang__)
__attribute__((format(printf, 1, 2)))
#endif
void log_message(const char* format, ...);

// ---------------------------------------------------------------- util.cpp
std::uint64_t splitmix64(std::uint64_t& state);
std::uint32_t crc32(const std::string& bytes);
double binomial_tail_half(int n, int k);  // P(Bin(n, 1/2) >= k)
// P(agreements >= c) between a fixed reading and a keyed pattern drawn
// uniformly among the patterns of n carriers with n1 ones, when r carriers
// were read and w of the readings are ones (docs/method.md §6).
double balanced_tail(int n, int n1, int r, int w, int c);
// The counts of ones a keyed pattern of n carriers may have: n/2 -+ max(1, n/6).
void pattern_ones_range(int n, int* lo, int* hi);
// balanced_tail for a pattern uniform over all patterns with a count in that range.
double pattern_tail(int n, int r, int w, int c);
double psnr_positions(const std::vector<Vec3>& a, const std::vector<Vec3>& b, double diag);

}  // namespace detail
}  // namespace meshmark
