// Stage 4: embedding (paper eq. 2-5) with a closed loop (docs/method.md §4).
//
// The paper multiplies the differential coordinates of a 1-patch by (1 + h)
// and expects its salient value to rise by h. Measured, it rises by about a
// tenth of that. Here the gain g_k of each 1-patch is a free variable: the
// deformation is linear in the gains, so one factorisation gives a response
// field per patch and the loop only recombines them. The loop measures the
// salient values with the detector's own curvature, moves each gain by a
// secant step toward the target rise h, and finally runs the whole detector
// (patch extraction, matching, alignment) on the result; the mark is written
// only if every bit reads back with margin.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <functional>
#include <map>

#include "commitment.hpp"
#include "deform.hpp"
#include "global_layer.hpp"
#include "internal.hpp"
#include "tuning.hpp"

namespace meshmark {

void validate_params(const Params& p);

namespace detail {
namespace {

[[noreturn]] void capacity_error(const std::string& what) { throw Error(Status::capacity, what); }

// Process CPU seconds, for the stage timings of the diagnostics (log_message).
double cpu_seconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

std::string make_bits(std::uint64_t seed, int n) {
    std::uint64_t st = seed ^ 0x6d6573686d61726bull;  // "meshmark"
    std::string b(n, '0');
    for (int i = 0; i < n; ++i) b[i] = (splitmix64(st) >> 63) ? '1' : '0';
    return b;
}

// What a mark's keyed choices are drawn from (commitment.hpp): the key
// root, and what the record carries to let a reader derive it again.
struct KeyInfo {
    KeyRoot root{};
    std::uint64_t seed = 0;
    std::string original;   // Record::original
    std::string key_proof;  // Record::key_proof (signed embeds)
};

// The key of an original (its digest and, if any, its global measurements
// in g) for the options' seed, or the options' signing key.
KeyInfo derive_key(const std::string& original, const GlobalLayer& g, const EmbedOptions& opt) {
    KeyInfo k;
    k.seed = opt.seed;
    k.original = original;
    Record r;
    r.original = original;
    r.global = g;
    const crypto::Digest c = original_commitment(r);
    if (opt.sign) {
        k.key_proof = crypto::sign(opt.signing_key, key_proof_message(c));
        k.root = key_root_of_proof(k.key_proof);
    } else {
        k.root = key_root_of_seed(opt.seed, c);
    }
    return k;
}

}  // namespace
}  // namespace detail

namespace detail {
namespace {

// Where each patch's salient value is measured (window_salient): centre,
// radius, and the value on the original mesh.
struct Windows {
    std::vector<Vec3> centre;
    std::vector<long> centre_vertex;
    std::vector<double> radius, s0, area, clearance;
    Support support;  // where a gain on the patch acts (window_support)
};

Windows patch_windows(const Analyzed& a) {
    Windows w;
    for (const Patch& pt : a.patches.patches) {
        long cv = -1;
        w.centre.push_back(patch_centre(a.surface, a.metrics, a.kappa, pt.vertices, a.patches.threshold, &cv));
        w.centre_vertex.push_back(cv);
        w.radius.push_back(window_radius(pt.area * a.metrics.area));
        double ar = 0, cl = 1;
        w.s0.push_back(window_salient(a.surface, a.metrics, a.kappa, w.centre.back(), w.radius.back(), a.patches.threshold,
                                      nullptr, nullptr, &ar, &cl));
        w.area.push_back(ar);
        w.clearance.push_back(cl);
        w.support.push_back(window_support(a.surface, a.metrics, a.kappa, w.centre.back(), w.radius.back(), a.patches.threshold));
    }
    return w;
}

// The filter's residual in the probe and in phase 1 (steering only); phase 2,
// the verdict, solves to the detector's kFilterTolerance.
using tuning::kLoopTolerance;
using tuning::kProbeTolerance;

// A displacement field that is zero but at `vertex` (increasing).
struct Response {
    std::vector<std::uint32_t> vertex;
    std::vector<Vec3> d;
};

// A response of `sys` (a full field, zero off its unknowns), at its unknowns.
Response response_at_unknowns(const LaplaceSystem& sys, const std::vector<Vec3>& full) {
    Response r;
    r.vertex = sys.vertices();
    r.d.reserve(r.vertex.size());
    for (std::uint32_t v : r.vertex) r.d.push_back(full[v]);
    return r;
}

// The sampling density of a surface: the square root of its area over its
// mean edge length (about 0.95 times the square root of the vertex count on
// an even triangulation).
double edges_across(const Analyzed& a) {
    const std::vector<double>& len = a.metrics.edge_length;
    if (len.empty()) return 0.0;
    double sum = 0;
    for (double e : len) sum += e;
    return std::sqrt(a.metrics.area) / (sum / static_cast<double>(len.size()));
}

// The closed loop's unit of gain: 1 up to tuning::kGainUnitEdges edges across
// the surface, growing as the square of the density above. The deformation
// trades the Laplacian term (fourth power of the edge length) against the
// edge term (its square), so on a finer sampling of the same surface a gain
// moves the windows less, toward the square of the edge length: the same rise
// takes a gain about this many times larger. The gain bounds, the steps and
// the probe's gain are in this unit (docs/scale.md).
double gain_unit(const Analyzed& a) {
    const double r = edges_across(a) / tuning::kGainUnitEdges;
    return r > 1 ? r * r : 1.0;
}

struct Probe {
    std::vector<double> sens;  // d log S / d gain, signed toward the larger rise
    std::vector<double> cost;  // squared displacement per unit gain
    std::vector<Response> u;   // per patch: its response to gain 1, from its own window's system
};

// Patches closer than a few filter widths are probed in different rounds, so
// that their effects on each other's salient value do not mix: greedy
// colouring in index order over `members` (-1 for the others).
std::vector<int> probe_groups(const Analyzed& a, const std::vector<int>& members, double sig_abs, int* count) {
    const int k = static_cast<int>(a.patches.patches.size());
    std::vector<int> group(k, -1);
    int groups = 0;
    for (std::size_t x = 0; x < members.size(); ++x) {
        const int j = members[x];
        for (int c = 0;; ++c) {
            bool clash = false;
            for (std::size_t y = 0; y < x; ++y)
                if (group[members[y]] == c && a.G[j][members[y]] < 8 * sig_abs) clash = true;
            if (!clash) { group[j] = c; groups = std::max(groups, c + 1); break; }
        }
    }
    *count = groups;
    return group;
}

// Every patch gained by +g0 gives its sensitivity and the displacement its
// gain costs; a patch whose value does not rise at +g0 (falls or stays) is
// probed at -g0 as well, and minified if that raises it more. Each response
// comes from a deformation system of the patch's own window (below).
//
// Cost (docs/method.md §4): the -g0 rounds only move the patches that need
// them (grouped anew among themselves, so fewer rounds): when the response is
// linear, a rise at +g0 decides the sign and -g0 only repeated it. Measured
// with seed 1 on 17 corpus models (both dragons, nefertiti, horse.ply,
// rocker-arm, armadillo, beast, kitten, camelhead, fandisk, tosca_cat0 and
// cat6, happy_vrip_res3, ogre, face, cheburashka, homer): of 81 patches that
// rose by less than 0.1 % of S at +g0, the 45 that rose at all never rose more
// at -g0, and 33 of the 36 that did not rise did. (Until this, patches rising
// by less than d log S / d gain = 0.005 were probed at -g0 too.)
Probe probe_patches(const Analyzed& a, const Windows& win, const Params& p, const Diffusion& base) {
    const Surface& s = a.surface;
    const int k = static_cast<int>(a.patches.patches.size());
    Probe pr;
    pr.sens.assign(k, 0.0);
    pr.cost.assign(k, 0.0);
    const double sig_abs = p.sigma * a.ref_length;
    std::vector<int> all(k);
    std::iota(all.begin(), all.end(), 0);
    int groups = 0;
    const std::vector<int> group = probe_groups(a, all, sig_abs, &groups);
    const double g0 = 0.2 * gain_unit(a);  // the same displacement at any sampling density
    // Each patch's response from a system of its own window and the rings
    // around it: the probe asks how a patch answers its own gain, and a
    // system of one window is a small fraction of the one over all windows
    // (euclid/dragon.ply: 26 windows, 28 917 unknowns together). The
    // deformation is local to each window, so the sensitivities are nearly
    // those of the joint system (measured on that dragon: the 18 patches
    // above 0.002 within 1.6 %, 16 of them within 0.2 %; the 8 weaker ones,
    // far below the 0.5 h an extra carrier needs, within 11 %).
    const double tq = cpu_seconds();
    std::vector<Response>& u = pr.u;
    u.reserve(k);
    for (int j = 0; j < k; ++j) {
        LaplaceSystem one(s, a.metrics, Support{win.support[j]}, p, region_rings());
        u.push_back(response_at_unknowns(one, one.response(0, s.P)));
    }
    if (log_enabled()) log_message("time: probe systems %.3f s\n", cpu_seconds() - tq);
    for (int j = 0; j < k; ++j)
        for (const Vec3& d : u[j].d) pr.cost[j] += d.dot(d);
    Surface t = s;
    // One round: the patches of group c moved by sg * g0 together; returns
    // each one's d log S / d gain measured there.
    auto round = [&](const std::vector<int>& grp, int c, double sg, std::vector<double>& r) {
        t.P = s.P;
        for (int j = 0; j < k; ++j)
            if (grp[j] == c)
                for (std::size_t q = 0; q < u[j].vertex.size(); ++q) t.P[u[j].vertex[q]] += u[j].d[q] * (sg * g0);
        Metrics mm = compute_metrics(t);
        std::vector<double> kap = curvature(t, mm, p.sigma * a.ref_length, a.ref_length, &base, kProbeTolerance);
        for (int j = 0; j < k; ++j) {
            if (grp[j] != c) continue;
            double sv = window_salient(t, mm, kap, win.centre[j], win.radius[j], a.patches.threshold);
            r[j] = sv > 0 && win.s0[j] > 0 ? std::log(sv / win.s0[j]) / g0 : 0.0;
        }
    };
    std::vector<double> r(k, 0.0);
    if (log_enabled()) log_message("probe: %d rounds at +g0\n", groups);
    for (int c = 0; c < groups; ++c) round(group, c, +1.0, r);
    pr.sens = r;
    std::vector<int> weak;
    for (int j = 0; j < k; ++j)
        if (!(r[j] > 0)) weak.push_back(j);
    int wgroups = 0;
    const std::vector<int> wgroup = probe_groups(a, weak, sig_abs, &wgroups);
    if (log_enabled()) log_message("probe: %zu weak patches, %d rounds at -g0\n", weak.size(), wgroups);
    for (int c = 0; c < wgroups; ++c) round(wgroup, c, -1.0, r);
    for (int j : weak)
        if (r[j] > pr.sens[j]) pr.sens[j] = -r[j];  // minifying raises it more
    if (log_enabled())
        for (int j = 0; j < k; ++j) log_message("probe: patch %d sensitivity %.5f cost %.6g\n", j, pr.sens[j], pr.cost[j]);
    return pr;
}

struct Attempt {
    bool ok = false;
    int bad_patch = -1;      // index into a.patches of the patch that failed
    std::string why;
    std::vector<Vec3> P;
    Record rec;
    int iterations = 0;
    // Per carrier (record order), on success: its patch (index into
    // a.patches) and its share of the displacement's energy, the sum over
    // vertices of |gain x unit response|^2 over that of all carriers.
    std::vector<int> patch_of;
    std::vector<double> share;
    // Per carrier: the payload bit assign_payload spreads it to (the code
    // bit where there is no parity code).
    std::vector<int> spread;
};

// The carrier to leave out of a good mark that one carrier's displacement
// dominates: the one with more than kDominantShare of the energy, if its
// payload bit has another carrier (docs/method.md §4, "a dominant carrier");
// else -1.
int dominant_carrier(const Attempt& at) {
    const int n = static_cast<int>(at.share.size());
    int best = -1;
    for (int i = 0; i < n; ++i)
        if (at.share[i] > tuning::kDominantShare) best = i;
    if (best < 0) return -1;
    int copies = 0;
    for (int g : at.spread) copies += g == at.spread[best];
    return copies >= 2 ? best : -1;
}

// Which payload bit each carrier (in embedding order) takes: the first
// len(bits) carriers take the bits in order; each further carrier goes to the
// bit with the fewest carriers so far, among those the one whose carriers are
// farthest from it (geodesically), then the lowest index, so that copies of a
// bit sit apart and one crop or one damaged region rarely takes them all.
std::vector<int> assign_payload(int n, int nb, const std::vector<std::vector<double>>& Go) {
    std::vector<int> pb(n);
    std::vector<int> count(nb, 0);
    for (int i = 0; i < n; ++i) {
        if (i < nb) { pb[i] = i; ++count[i]; continue; }
        int best = -1;
        double best_d = -1;
        for (int b = 0; b < nb; ++b) {
            if (best >= 0 && count[b] > count[best]) continue;
            double d = std::numeric_limits<double>::infinity();
            for (int q = 0; q < i; ++q)
                if (pb[q] == b) d = std::min(d, Go[i][q]);
            if (best < 0 || count[b] < count[best] || d > best_d) { best = b; best_d = d; }
        }
        pb[i] = best;
        ++count[best];
    }
    return pb;
}

// Deals the code bits out over a good mark's carriers so that a plane cut
// leaves the fewest payload bits undecided (place_code_bits). Every carrier
// embeds its keyed-pattern bit E whatever it carries, so this changes the
// mask and the record's payload_bit only, never the marked mesh.
void place_code_bits_of(Record& rec, const Analyzed& a, const Windows& win, const std::vector<int>& pid,
                        const std::string& E) {
    std::vector<Vec3> centre;
    std::vector<double> radius;
    for (int p : pid) {
        centre.push_back(win.centre[p]);
        radius.push_back(win.radius[p]);
    }
    const int nb = static_cast<int>(rec.bits.size());
    const std::vector<int> code_of = place_code_bits(a.surface, a.metrics, centre, radius, nb, rec.parity);
    const std::string cw = rec.codeword();
    for (std::size_t i = 0; i < pid.size(); ++i) {
        if (code_of[i] == rec.patches[i].payload_bit) continue;
        rec.patches[i].payload_bit = code_of[i];
        rec.mask[i] = static_cast<char>('0' + ((cw[static_cast<std::size_t>(code_of[i])] - '0') ^ (E[i] - '0')));
    }
}

// Responses of clusters of windows whose systems touch, by the windows in
// embedding order: kept across attempts, which mostly differ by one window.
using ResponseCache = std::map<std::vector<int>, std::vector<Response>>;

// The responses of the deformation system over the supports of the patches
// pid (in embedding order) to gain 1 on each. That system splits into
// blocks, one per cluster of windows whose systems share a Laplacian row
// (system_rows); a window alone in its block answers as its own system, which
// the probe solved, and each larger block is solved as one system. The same
// responses as the system over all the supports, but for rounding (the
// factorisation orders the unknowns otherwise).
std::vector<const Response*> joint_responses(const Analyzed& a, const Windows& win, const Probe& pr,
                                             const std::vector<int>& pid, const Params& p, ResponseCache& cache,
                                             bool debug) {
    const int m = static_cast<int>(pid.size());
    std::vector<int> parent(m);
    std::iota(parent.begin(), parent.end(), 0);
    std::function<int(int)> root = [&](int x) { return parent[x] == x ? x : parent[x] = root(parent[x]); };
    std::vector<int> owner(a.surface.n(), -1);  // the first window (embedding position) with a row there
    for (int i = 0; i < m; ++i)
        for (std::uint32_t v : system_rows(a.surface, win.support[pid[i]], region_rings())) {
            if (owner[v] < 0) owner[v] = i;
            else {
                const int x = root(owner[v]), y = root(i);
                if (x != y) parent[std::max(x, y)] = std::min(x, y);
            }
        }
    std::vector<const Response*> U(m);
    int systems = 0, cached = 0;
    std::size_t largest = 0;
    for (int i = 0; i < m; ++i) {
        if (root(i) != i) continue;
        std::vector<int> members;  // embedding positions, increasing
        for (int q = i; q < m; ++q)
            if (root(q) == i) members.push_back(q);
        if (members.size() == 1) { U[i] = &pr.u[pid[i]]; continue; }
        std::vector<int> key;
        for (int q : members) key.push_back(pid[q]);
        auto it = cache.find(key);
        if (it == cache.end()) {
            Support part;
            for (int q : members) part.push_back(win.support[pid[q]]);
            LaplaceSystem sys(a.surface, a.metrics, part, p, region_rings());
            largest = std::max(largest, sys.unknowns());
            const std::vector<std::vector<Vec3>> full = sys.responses(a.surface.P);
            std::vector<Response> r;
            for (const std::vector<Vec3>& f : full) r.push_back(response_at_unknowns(sys, f));
            it = cache.emplace(key, std::move(r)).first;
            ++systems;
        } else {
            ++cached;
        }
        for (std::size_t q = 0; q < members.size(); ++q) U[members[q]] = &it->second[q];
    }
    if (debug)
        log_message("responses: %d windows, %d new systems (largest %zu unknowns), %d from earlier attempts\n", m,
                     systems, largest, cached);
    return U;
}

// The carriers of an attempt (indices into a.patches, increasing): the m
// patches whose salient value moves most per unit of displacement (ties:
// larger patch, then index). Beyond one carrier per payload bit, only patches
// that reach the rise with a probe gain of at most kMaxExtraCarrierGain (h /
// 0.02 times that above the default h, so that stronger marks keep their
// carriers; in the density's unit of gain, gain_unit; docs/tuning.md).
std::vector<int> choose_carriers(const Analyzed& a, const Probe& pr, const std::vector<std::uint8_t>& excluded, int m, int nb,
                                 const Params& p) {
    const int k = static_cast<int>(a.patches.patches.size());
    const double D = std::log1p(p.h);
    const double unit = gain_unit(a);
    std::vector<int> chosen;
    for (int j = 0; j < k; ++j)
        if (!excluded[j]) chosen.push_back(j);
    auto eff = [&](int j) { return pr.cost[j] > 0 ? std::fabs(pr.sens[j]) / std::sqrt(pr.cost[j]) : 0.0; };
    std::sort(chosen.begin(), chosen.end(), [&](int x, int y) {
        double ex = eff(x), ey = eff(y);
        if (ex != ey) return ex > ey;
        double ax = a.patches.patches[x].area, ay = a.patches.patches[y].area;
        return ax != ay ? ax > ay : x < y;
    });
    std::vector<int> c(chosen.begin(), chosen.begin() + std::min<std::size_t>(chosen.size(), static_cast<std::size_t>(nb)));
    for (std::size_t q = c.size(); q < chosen.size() && static_cast<int>(c.size()) < m; ++q)
        if (std::fabs(pr.sens[chosen[q]]) >= D / (tuning::kMaxExtraCarrierGain * unit) * std::min(1.0, Params().h / p.h))
            c.push_back(chosen[q]);
    std::sort(c.begin(), c.end());
    return c;
}

// The carriers in embedding order (geodesic order from the pivot, paper
// §4.2) with their distances and anchors.
struct CarrierOrder {
    std::vector<int> pid;                   // embedding position -> index into a.patches
    std::vector<std::vector<double>> Go;    // patch distances in embedding order
    Anchors anc;
};

CarrierOrder order_carriers(const Analyzed& a, const std::vector<int>& chosen) {
    const int m = static_cast<int>(chosen.size());
    PatchSet sub;
    for (int c : chosen) sub.patches.push_back(a.patches.patches[c]);
    std::vector<std::vector<double>> Gs(m, std::vector<double>(m));
    for (int x = 0; x < m; ++x)
        for (int y = 0; y < m; ++y) Gs[x][y] = a.G[chosen[x]][chosen[y]];
    std::vector<int> order = geodesic_order(sub, Gs);
    CarrierOrder co;
    co.pid.resize(m);
    std::vector<Patch> ordered_copy;
    for (int i = 0; i < m; ++i) { co.pid[i] = chosen[order[i]]; ordered_copy.push_back(a.patches.patches[co.pid[i]]); }
    co.Go.assign(m, std::vector<double>(m));
    for (int x = 0; x < m; ++x)
        for (int y = 0; y < m; ++y) co.Go[x][y] = a.G[co.pid[x]][co.pid[y]];
    co.anc = choose_anchors(ordered_copy, co.Go);
    return co;
}

// The record of an attempt before its gains: the payload, the code and the
// keyed pattern E, the surface's figures and each carrier's window.
// code_bit receives each carrier's code bit.
//
// The first len(bits) carriers take the payload bits in order. The
// carriers beyond them carry parity checks of the payload (docs/method.md
// §6, "a parity code"): with two checks over the 12 bits a lost carrier
// anywhere is recovered (a misread one is outvoted when it is the least
// sure of its checks), where a second copy of one bit protects that bit
// only. Payloads above kMaxCodedBits repeat bits as before, and so do
// carriers beyond kMaxChecks checks. The embedded levels are the keyed
// pattern E either way, so the mark itself does not depend on the code;
// assign_payload's spread copies still say which carriers the
// dominant-carrier rule may drop. Once the mark is good, its code bits
// are dealt out over the carriers (place_code_bits_of), which, for the
// same reason, changes the record only.
void start_record(Record& rec, const Analyzed& a, const Windows& win, const CarrierOrder& co,
                  const std::vector<int>& code_bit) {
    const Surface& s = a.surface;
    const int m = static_cast<int>(co.pid.size());
    for (int c = 0; c < 3; ++c) rec.anchors[c] = co.anc.a[c];
    const double sqrtA = std::sqrt(a.metrics.area);
    rec.diag_over_sqrt_area = a.metrics.bbox_diag / sqrtA;
    rec.anchor_length = co.anc.length / sqrtA;
    rec.vertex_count = s.input_vertex_count;
    rec.welded_vertex_count = s.n();
    rec.face_count = s.input_face_count;
    rec.surface_area = a.metrics.area;
    rec.threshold = a.patches.threshold;
    rec.patches.resize(m);
    for (int i = 0; i < m; ++i) {
        const int j = co.pid[i];
        RecordPatch& rp = rec.patches[i];
        rp.salient = win.s0[j];
        rp.centre[0] = win.centre[j].x;
        rp.centre[1] = win.centre[j].y;
        rp.centre[2] = win.centre[j].z;
        rp.radius = win.radius[j];
        rp.window_area = win.area[j];
        rp.boundary_clearance = win.clearance[j];
        rp.centre_vertex = win.centre_vertex[j];
        rp.area = a.patches.patches[j].area;
        for (int c = 0; c < 3; ++c) rp.dist[c] = co.Go[i][co.anc.a[c]] / co.anc.length;
        rp.payload_bit = code_bit[i];
    }
}

// The keyed pattern of a started record, derived from the key root and the
// commitment to its measured fields, and the mask that makes each carrier's
// code bit: embedded = code bit xor mask = E.
std::string set_pattern(Record& rec, const KeyInfo& key) {
    const int m = static_cast<int>(rec.patches.size());
    const std::string E = balanced_pattern(patch_key(key.root, patch_commitment(rec)), m);
    const std::string cw = rec.codeword();
    rec.mask.resize(m);
    for (int i = 0; i < m; ++i) {
        RecordPatch& rp = rec.patches[i];
        rp.embedded = E[i] - '0';
        rec.mask[i] = static_cast<char>('0' + ((cw[rp.payload_bit] - '0') ^ rp.embedded));
    }
    return E;
}

// What the closed loop of an attempt steers: every carrier's gain, the
// displacement being linear in the gains (U[g]: the displacement of gain 1
// on carrier g, in embedding order). Every carrier is steered: 1-patches to
// a rise of h, 0-patches to no change (the paper holds them, but the
// 1-patches' deformation and the shift of the growing-area threshold move
// them too). Bounds and the largest step of a gain are in the density's unit
// of gain (gain_unit); the upper bound grows with the strength above the default.
struct GainLoop {
    const Analyzed& a;
    const Windows& win;
    const Probe& pr;
    const Diffusion& base;
    const Params& p;
    const std::vector<int>& pid;
    const std::string& E;
    std::vector<const Response*> U;
    double D = 0, unit = 0, gmin = 0, gmax = 0, gstep = 0;

    int size() const { return static_cast<int>(pid.size()); }
    double target(int g) const { return E[g] == '1' ? D : 0.0; }
    double clamp(double g) const { return std::max(gmin, std::min(gmax, g)); }
    std::vector<Vec3> positions(const std::vector<double>& gv) const {
        std::vector<Vec3> P = a.surface.P;
        for (int g = 0; g < size(); ++g)
            if (gv[g] != 0)
                for (std::size_t q = 0; q < U[g]->vertex.size(); ++q) P[U[g]->vertex[q]] += U[g]->d[q] * gv[g];
        return P;
    }
};

// Whether carrier g stops the loop for good: held at a bound of the gain
// (the step asks for more) and far from the target now and at the last
// iteration, or no progress. errs: its distance from the target at each
// iteration so far, this one last.
bool carrier_stuck(const std::vector<double>& errs, bool held, double last_err, double D, int it) {
    const double err = errs.back();
    if (it > 0 && held && err > 0.25 * D && last_err > 0.25 * D) return true;
    const std::size_t ne = errs.size();
    // Early: more than half of D off at each of the first three iterations
    // and never 10 % nearer than at the first (euclid/dragon.ply, seed
    // 20261214: a patch at +0.90, +0.69, +0.93 % whose attempt failed after
    // 6 iterations, now after 3).
    if (ne == 3 && err > 0.5 * D && errs[1] > 0.5 * D && errs[0] > 0.5 * D && std::min(err, errs[1]) > 0.9 * errs[0])
        return true;
    // No progress: far from the target at each of the last three iterations
    // and no nearer than at the three or more before them (a response that
    // does not rise with the gain).
    if (ne >= 6 && err > 0.25 * D && errs[ne - 2] > 0.25 * D && errs[ne - 3] > 0.25 * D) {
        const double recent = std::min({errs[ne - 1], errs[ne - 2], errs[ne - 3]});
        const double before = *std::min_element(errs.begin(), errs.end() - 3);
        if (recent > 0.95 * before) return true;
    }
    return false;
}

// Phase 1: secant steps per carrier on the original patch sets, measured with
// the detector's curvature, until every carrier is in its band or settled
// (within the band, or held at a bound of the gain: more iterations leave it
// where it is), or one is stuck. ratio receives each carrier's last log
// ratio, filtered the last iteration's filtered normals.
void steer_gains(const GainLoop& L, const Record& rec, std::vector<double>& gains, std::vector<double>& ratio,
                 std::vector<Vec3>& filtered, int& iterations, bool debug) {
    const int ng = L.size();
    std::vector<double> last_ratio(ng, 0), last_gain(ng, 0);
    std::vector<std::vector<double>> errs(ng);
    Surface marked = L.a.surface;
    for (int it = 0; it < L.p.max_iterations; ++it) {
        ++iterations;
        marked.P = L.positions(gains);
        Metrics mm = compute_metrics(marked);
        double ref = rec.diag_over_sqrt_area * std::sqrt(mm.area);
        std::vector<double> kap = curvature(marked, mm, L.p.sigma * ref, ref, &L.base, kLoopTolerance, &filtered);
        bool ok = true, settled = true, stuck = false;
        std::vector<double> next = gains;
        for (int g = 0; g < ng; ++g) {
            const int j = L.pid[g];
            double sv = window_salient(marked, mm, kap, L.win.centre[j], L.win.radius[j], L.a.patches.threshold);
            double r = sv > 0 ? std::log(sv / rec.patches[g].salient) : -10.0;
            const double target = L.target(g);
            ratio[g] = r;
            if (std::fabs(r - target) > 0.05 * L.D) ok = false;
            if (debug) log_message("it %d patch %d gain %.4f logratio %.5f", it, g, gains[g], r);
            double slope = L.pr.sens[j];
            if (it > 0 && std::fabs(gains[g] - last_gain[g]) > 1e-6) {
                double sl = (r - last_ratio[g]) / (gains[g] - last_gain[g]);
                if (std::fabs(sl) * L.unit > 1e-3) slope = sl;
            }
            next[g] = L.clamp(gains[g] + std::max(-L.gstep, std::min(L.gstep, (target - r) / slope)));
            const double err = std::fabs(r - target);
            const bool held = (gains[g] == L.gmin || gains[g] == L.gmax) && next[g] == gains[g];
            errs[g].push_back(err);
            if (carrier_stuck(errs[g], held, std::fabs(last_ratio[g] - target), L.D, it)) stuck = true;
            if (err > 0.05 * L.D && !held) settled = false;
            last_ratio[g] = r;
            last_gain[g] = gains[g];
        }
        if (ok || settled || stuck) break;
        gains = next;
    }
}

// The share of the displacement's energy of each carrier (record order).
std::vector<double> energy_shares(const GainLoop& L, const std::vector<double>& gains) {
    std::vector<double> share(L.size(), 0.0);
    double total = 0;
    for (int g = 0; g < L.size(); ++g) {
        double e = 0;
        for (const Vec3& d : L.U[g]->d) e += d.dot(d);
        share[g] = gains[g] * gains[g] * e;
        total += share[g];
    }
    if (total > 0)
        for (double& x : share) x /= total;
    return share;
}

// Phase 2: the detector's verdict on the whole result (patches extracted
// anew, matched, aligned), read as a reordered copy reads it
// (ReadingOptions::verification); its own measurement corrects the gains.
// True when every carrier reads its bit within 0.3 D of its level; else
// out.bad_patch and out.why name the worst.
bool verify_gains(const GainLoop& L, Record& rec, const std::vector<int>& code_bit, std::vector<double>& gains,
                  std::vector<Vec3>& filtered, Attempt& out, bool debug) {
    const int m = L.size();
    const std::string cw = rec.codeword();
    Analyzed check;
    check.surface = L.a.surface;
    const double t0 = cpu_seconds();
    for (int it = 0; it < 4; ++it) {
        out.P = L.positions(gains);
        check.surface.P = out.P;
        check.metrics = compute_metrics(check.surface);
        analyze_with_metrics(check, L.p, reference_length_for(check.metrics, rec), &L.base, &filtered);
        Report rep = read_mark(check, rec, ReadingOptions::verification()).report;
        if (debug) log_message("phase2 %d (%.3f s): %s", it, cpu_seconds() - t0, rep.to_json().c_str());
        bool good = true;
        int worst = -1;
        double worst_err = 0;
        for (int i = 0; i < m; ++i) {
            const PatchReport& q = rep.per_patch[i];
            double err = 10;
            if (q.located) {
                double x = std::log1p(q.relative_change);
                err = std::fabs(x - L.target(i)) / L.D;
                if (q.bit != cw[code_bit[i]]) err = std::max(err, 1.0);
            }
            if (err > 0.3) good = false;
            if (err > worst_err) { worst_err = err; worst = i; }
        }
        for (int i = 0; i < m; ++i) rec.patches[i].salient_marked = rep.per_patch[i].salient_found;
        if (good) return true;
        out.bad_patch = L.pid[worst];
        out.why = !rep.per_patch[worst].located
                      ? "patch " + std::to_string(worst) + " is not found again on the marked mesh"
                      : "patch " + std::to_string(worst) + " reads a relative change of " +
                            std::to_string(rep.per_patch[worst].relative_change) + " (target " +
                            (L.E[worst] == '1' ? std::to_string(L.p.h) : std::string("0")) + ")";
        for (int g = 0; g < m; ++g) {
            const PatchReport& q = rep.per_patch[g];
            if (!q.located) continue;
            double x = std::log1p(q.relative_change);  // aligned, as the detector reads it
            gains[g] = L.clamp(gains[g] + std::max(-L.gstep, std::min(L.gstep, (L.target(g) - x) / L.pr.sens[L.pid[g]])));
        }
        ++out.iterations;
    }
    return false;
}

// One attempt at a mark with up to m carriers (>= bits.size()) among the
// patches not excluded: the carriers and their record, the closed loop on
// their gains (phase 1), then the detector's verification (phase 2).
Attempt attempt(const Analyzed& a, const Windows& win, const Probe& pr, const Diffusion& base, const std::vector<std::uint8_t>& excluded,
                int m, const std::string& bits, const KeyInfo& key, const Params& p, ResponseCache& cache, bool debug) {
    const double D = std::log1p(p.h);
    const double unit = gain_unit(a);
    Attempt out;
    const int nb = static_cast<int>(bits.size());
    const CarrierOrder co = order_carriers(a, choose_carriers(a, pr, excluded, m, nb, p));
    const std::vector<int>& pid = co.pid;
    m = static_cast<int>(pid.size());
    Record& rec = out.rec;
    rec.params = p;
    rec.bits = bits;
    rec.seed = key.seed;
    rec.original = key.original;
    rec.key_proof = key.key_proof;
    const std::vector<int> pb = assign_payload(m, nb, co.Go);
    rec.parity = nb <= kMaxCodedBits ? parity_rows(nb, m - nb) : std::vector<std::string>{};
    rec.format_version = 6;
    std::vector<int> code_bit(pb);  // beyond the checks (more than kMaxChecks extra carriers): repeated bits
    for (int i = nb; i < m && i < nb + static_cast<int>(rec.parity.size()); ++i) code_bit[i] = i;  // check i - nb
    start_record(rec, a, win, co, code_bit);
    const std::string E = set_pattern(rec, key);

    double t0 = cpu_seconds();
    GainLoop L{a, win, pr, base, p, pid, E, {}, D, unit, -0.8 * unit, 3.0 * unit * std::max(1.0, p.h / Params().h), 0.5 * unit};
    // Superposed (the default): each window's response in its own system, which the probe solved.
    if (p.deformation == Deformation::superposed)
        for (int g = 0; g < m; ++g) L.U.push_back(&pr.u[pid[g]]);
    else
        L.U = joint_responses(a, win, pr, pid, p, cache, debug);
    if (debug) log_message("time: system and responses %.3f s", cpu_seconds() - t0);
    if (debug) log_message("gain unit %.4g (%.4g edges across): gains within [%.4g, %.4g]", unit, edges_across(a), L.gmin, L.gmax);
    // Gains are signed: where magnifying delta lowers the salient value
    // (measured on some concave and saddle-shaped patches), it is minified.
    std::vector<double> gains(m);
    for (int g = 0; g < m; ++g) gains[g] = E[g] == '1' ? L.clamp(D / pr.sens[pid[g]]) : 0.0;
    t0 = cpu_seconds();
    std::vector<double> ratio(m, 0);
    std::vector<Vec3> filtered;  // the last iteration's filtered normals: the next one starts from them
    steer_gains(L, rec, gains, ratio, filtered, out.iterations, debug);
    if (debug) log_message("time: phase 1, %d iterations, %.3f s", out.iterations, cpu_seconds() - t0);
    // A 1-patch that cannot be brought near the target is a poor carrier.
    // The first patch in embedding order that is not near its target is
    // dropped (when the loop stopped early, the patch that stopped it is one).
    for (int g = 0; g < m; ++g)
        if (std::fabs(ratio[g] - L.target(g)) > 0.25 * D) {
            out.bad_patch = pid[g];
            out.why = "patch " + std::to_string(g) + " reaches a rise of " + std::to_string(std::expm1(ratio[g])) +
                      " instead of " + (E[g] == '1' ? std::to_string(p.h) : std::string("0"));
            return out;
        }
    if (!verify_gains(L, rec, code_bit, gains, filtered, out, debug)) return out;
    out.ok = true;
    const double tp = cpu_seconds();
    place_code_bits_of(out.rec, a, win, pid, E);
    if (debug) log_message("time: code bits dealt out %.3f s", cpu_seconds() - tp);
    for (int g = 0; g < m; ++g) rec.patches[g].gain = gains[g];
    out.patch_of = pid;
    out.spread = pb;
    out.share = energy_shares(L, gains);
    return out;
}

// What the marks of one embedding share: the original's analysis with its
// filter, windows and probe, the probe's exclusions, the payload and the key.
struct MarkSetup {
    const MeshView& mesh;
    const EmbedOptions& opt;
    const Analyzed& a;
    const Windows& win;
    const Probe& pr;
    const Diffusion& base;
    std::vector<std::uint8_t> probe_excluded;
    int probe_usable = 0;
    int m = 0, k = 0;  // payload bits, significant patches
    std::string bits;
    KeyInfo key;
    bool debug = false;
};

// The carrier search of one mark: the patches excluded so far, the cap on
// carriers, the best attempt and its mark.
struct CarrierSearch {
    std::vector<std::uint8_t> excluded;
    int usable = 0, cap = 0, iterations = 0;
    Attempt best;
    EmbedResult res;
    bool failed_with_extras = false, restarted = false;

    // Once, and only after attempts with extra carriers excluded patches:
    // back to the probe's exclusions with one carrier per bit.
    bool restart_with_one_per_bit(const MarkSetup& S) {
        if (!failed_with_extras || restarted) return false;
        excluded = S.probe_excluded;
        usable = S.probe_usable;
        cap = S.m;
        restarted = true;
        return true;
    }
};

// Carriers: every payload bit gets one patch, and as capacity allows a
// second (default: up to 2 x the payload bits, docs/method.md §6), so that
// a crop or a damaged region that loses a window does not lose its bit.
// Attempts that fail drop their worst patch (and with it a carrier, while
// there are more carriers than bits); a mark below the PSNR limit is tried
// again with fewer carriers (without the carrier that dominates the
// displacement if there is one, else the least efficient ones) before the
// embedder gives up. Ends with c.best good, or throws Error(capacity).
void search_carriers(const MarkSetup& S, const Params& q, ResponseCache& cache, CarrierSearch& c) {
    const int m = S.m;
    for (;;) {
        // Failures with extra carriers have used up the patches: start again
        // with one carrier per bit and only the probe's exclusions.
        if (c.usable < m) c.restart_with_one_per_bit(S);
        if (c.usable < m)
            capacity_error("the mesh has " + std::to_string(S.k) + " significant patches but only " + std::to_string(c.usable) +
                           " carry a bit that reads back; " + std::to_string(m) + " bits requested" +
                           (c.best.why.empty() ? std::string() : " (last failure: " + c.best.why + ")"));
        c.best = attempt(S.a, S.win, S.pr, S.base, c.excluded, std::min(c.usable, c.cap), S.bits, S.key, q, cache, S.debug);
        c.iterations += c.best.iterations;
        const int n = static_cast<int>(c.best.rec.patches.size());  // the carriers it used
        if (!c.best.ok) {
            if (S.debug) log_message("attempt with %d carriers failed: %s", n, c.best.why.c_str());
            if (n > m) c.failed_with_extras = true;
            c.excluded[c.best.bad_patch] = 1;
            --c.usable;
            continue;
        }
        c.res.positions = input_positions(S.a.surface, c.best.P);
        c.res.psnr = psnr(S.mesh, c.res.positions.data());
        if (c.res.psnr >= q.min_psnr) return;
        if (n <= m) {
            // Below the limit with one carrier per bit: if attempts with extra
            // carriers excluded patches, once more without those exclusions.
            if (c.restart_with_one_per_bit(S)) continue;
            return;
        }
        if (S.debug) log_message("%d carriers give PSNR %.2f dB: fewer", n, c.res.psnr);
        const int dom = dominant_carrier(c.best);
        if (dom >= 0) {
            c.excluded[c.best.patch_of[dom]] = 1;
            --c.usable;
            c.cap = n - 1;
        } else {
            c.cap = std::max(m, n - std::max(2, (n - m) / 2));
        }
    }
}

// With a PSNR budget, a good mark that one carrier's displacement dominates
// is tried again without it (up to twice), and the new mark is kept if it
// reads back at a higher PSNR. Without a budget the strength is given and
// the carriers are what the crops need (docs/method.md §4).
void drop_dominant_carriers(const MarkSetup& S, const Params& q, ResponseCache& cache, CarrierSearch& c) {
    for (int round = 0; S.opt.target_psnr > 0 && round < 2; ++round) {
        const int dom = dominant_carrier(c.best);
        const int n = static_cast<int>(c.best.rec.patches.size());
        if (dom < 0 || n <= S.m) break;
        std::vector<std::uint8_t> ex = c.excluded;
        ex[c.best.patch_of[dom]] = 1;
        Attempt t = attempt(S.a, S.win, S.pr, S.base, ex, n - 1, S.bits, S.key, q, cache, S.debug);
        c.iterations += t.iterations;
        if (!t.ok) break;
        std::vector<double> pos = input_positions(S.a.surface, t.P);
        const double ps = psnr(S.mesh, pos.data());
        if (S.debug)
            log_message("without the dominant carrier %d (%.0f %% of the energy): PSNR %.2f dB (was %.2f)", dom,
                        100 * c.best.share[dom], ps, c.res.psnr);
        if (!(ps > c.res.psnr)) break;
        c.best = std::move(t);
        c.res.positions = std::move(pos);
        c.res.psnr = ps;
        c.excluded = std::move(ex);
    }
}

// One mark at the parameters q (q.h its strength).
EmbedResult mark_at(const MarkSetup& S, const Params& q, ResponseCache& cache) {
    CarrierSearch c;
    c.excluded = S.probe_excluded;
    c.usable = S.probe_usable;
    c.cap = S.opt.carriers > 0 ? std::max(S.m, S.opt.carriers) : 2 * S.m;
    search_carriers(S, q, cache, c);
    if (c.res.psnr < q.min_psnr)
        capacity_error("marking this mesh needs a distortion of PSNR " + std::to_string(c.res.psnr) +
                       " dB, below the limit of " + std::to_string(q.min_psnr) + " dB");
    drop_dominant_carriers(S, q, cache, c);
    c.best.rec.psnr = c.res.psnr;
    // Each window's shape on the mark kept, for detection on copies that
    // kept the vertex order (docs/method.md §5, "a window's shape").
    Surface marked = S.a.surface;
    marked.P = c.best.P;
    for (RecordPatch& rp : c.best.rec.patches) record_shape(marked, rp.centre_vertex, rp.radius, rp);
    EmbedResult res = std::move(c.res);
    res.record = std::move(c.best.rec);
    res.iterations = c.iterations;
    return res;
}

// The strength search of EmbedOptions::target_psnr (docs/method.md §4, "a
// PSNR budget"): the marks at h = params.h x 1.5^k. From params.h up while
// the mark keeps the target (the strongest such is kept; the first that fails
// or falls below it ends the search), or, where params.h's own mark is below
// the target, down (k = -1, -2, -3) to the first that keeps it. PSNR falls
// with h nearly always but not strictly (other carriers can win), so the
// search stops at the first step down rather than skipping over it.
constexpr double kStrengthStep = 1.5;
constexpr int kStrengthStepsUp = 6;    // up to 11.4 x params.h (0.23 at the default)
constexpr int kStrengthStepsDown = 3;  // down to 0.30 x params.h (0.0059)

template <class Mark>
EmbedResult strongest_within(const Params& p, double target, Mark&& mark_at, bool debug) {
    Params q = p;
    auto at = [&](int k) {
        q.h = p.h * std::pow(kStrengthStep, k);
        return q;
    };
    EmbedResult base = mark_at(p);  // a failure here is the embedder's answer, as without a target
    if (debug) log_message("strength h = %.4g: PSNR %.2f dB (target %.2f)\n", p.h, base.psnr, target);
    if (base.psnr >= target) {
        for (int k = 1; k <= kStrengthStepsUp; ++k) {
            EmbedResult r;
            try {
                r = mark_at(at(k));
            } catch (const Error& e) {
                if (e.code() != Status::capacity) throw;
                if (debug) log_message("strength h = %.4g: %s\n", q.h, e.what());
                break;
            }
            if (debug) log_message("strength h = %.4g: PSNR %.2f dB\n", q.h, r.psnr);
            if (r.psnr < target) break;
            r.iterations += base.iterations;
            base = std::move(r);
        }
        return base;
    }
    std::string last;
    for (int k = 1; k <= kStrengthStepsDown; ++k) {
        EmbedResult r;
        try {
            r = mark_at(at(-k));
        } catch (const Error& e) {
            if (e.code() != Status::capacity) throw;
            last = std::string("refused (") + e.what() + ")";
            continue;
        }
        if (debug) log_message("strength h = %.4g: PSNR %.2f dB\n", q.h, r.psnr);
        if (r.psnr >= target) return r;
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.2f dB", r.psnr);
        last = buf;
    }
    char msg[160];
    std::snprintf(msg, sizeof msg, "no mark keeps the target PSNR of %g dB: %.2f dB at h = %g, and at h = %g (the weakest tried) ",
                  target, base.psnr, p.h, q.h);
    capacity_error(msg + last);
}

}  // namespace

// Refuses bad options with an invalid_argument naming them.
void validate_options(const EmbedOptions& opt) {
    const Params& p = opt.params;
    validate_params(p);
    const int m = opt.bits.empty() ? opt.nbits : static_cast<int>(opt.bits.size());
    for (char c : opt.bits)
        if (c != '0' && c != '1') throw Error(Status::invalid_argument, "bits must be a string of '0' and '1'");
    if (m < 3 || m > 256) throw Error(Status::invalid_argument, "the payload must have 3 to 256 bits");
    if (!(opt.target_psnr == 0 || (std::isfinite(opt.target_psnr) && opt.target_psnr >= p.min_psnr))) {
        char msg[160];
        std::snprintf(msg, sizeof msg, "target_psnr must be 0 (off) or a PSNR in dB of at least min_psnr (%g), got %g",
                      p.min_psnr, opt.target_psnr);
        throw Error(Status::invalid_argument, msg);
    }
}

// A seed from the clock where the options give none (0).
std::uint64_t seed_or_clock(std::uint64_t seed) {
    if (seed != 0) return seed;
    seed = static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()) ^
           static_cast<std::uint64_t>(std::chrono::system_clock::now().time_since_epoch().count());
    return seed == 0 ? 1 : seed;
}

// The local layer (the paper's patches) alone, on `mesh`. `given`: the key
// of the original when `mesh` is the original with the global layer already
// on it (its bits in options.bits); none: `mesh` is the original.
EmbedResult embed_local(const MeshView& mesh, const EmbedOptions& options, const KeyInfo* given = nullptr) {
    const Params& p = options.params;
    validate_options(options);
    EmbedOptions opt = options;
    opt.seed = seed_or_clock(opt.seed);
    const int m = opt.bits.empty() ? opt.nbits : static_cast<int>(opt.bits.size());
    const bool debug = log_enabled();

    Analyzed a;
    a.surface = build_surface(mesh);
    const KeyInfo key = given ? *given : derive_key(original_digest(a.surface), GlobalLayer(), opt);
    const std::string bits = opt.bits.empty() ? make_bits(payload_key(key.root), m) : opt.bits;
    a.metrics = compute_metrics(a.surface);
    if (!(a.metrics.area > 0)) throw Error(Status::invalid_mesh, "mesh has zero surface area");
    // The filter factorised once: the analysis of the original takes its
    // curvature from it (a direct solve), and so does every marked copy the
    // closed loop measures (docs/method.md §4, "cost").
    const double sig_abs = p.sigma * a.metrics.bbox_diag;
    double t0 = cpu_seconds();
    Diffusion base(a.surface, a.metrics, sig_abs * sig_abs / 4.0);
    if (debug) log_message("time: filter factorised %.3f s\n", cpu_seconds() - t0);
    t0 = cpu_seconds();
    analyze_with_metrics(a, p, 0, &base);
    if (debug) log_message("time: analysis %.3f s\n", cpu_seconds() - t0);
    const int k = static_cast<int>(a.patches.patches.size());
    if (k < m)
        capacity_error("the mesh carries " + std::to_string(k) + " bits at these parameters (" + std::to_string(k) +
                       " significant patches), " + std::to_string(m) + " requested");
    t0 = cpu_seconds();
    Windows win = patch_windows(a);
    if (debug) log_message("time: windows %.3f s\n", cpu_seconds() - t0);
    t0 = cpu_seconds();
    Probe pr = probe_patches(a, win, p, base);
    if (debug) log_message("time: probe %.3f s\n", cpu_seconds() - t0);
    std::vector<std::uint8_t> excluded(k, 0);
    int usable = 0;
    for (int j = 0; j < k; ++j) {
        const bool avoided = std::find(opt.avoid_centres.begin(), opt.avoid_centres.end(), win.centre_vertex[j]) !=
                             opt.avoid_centres.end();
        if (std::fabs(pr.sens[j]) * gain_unit(a) < 1e-3 || !(win.s0[j] > 0) || avoided) excluded[j] = 1;
        else ++usable;
    }
    // The responses to unit gains do not depend on the strength: kept across
    // the marks of a strength search.
    ResponseCache cache;
    const MarkSetup setup{mesh, opt, a, win, pr, base, excluded, usable, m, k, bits, key, debug};
    auto mark = [&](const Params& q) { return mark_at(setup, q, cache); };
    if (!(opt.target_psnr > 0)) return mark(p);
    return strongest_within(p, opt.target_psnr, mark, debug);
}

namespace {

// The global layer's share of the distortion (docs/method.md §8): by default
// its own displacement is at tuning::kGlobalPsnr; with a --target-psnr budget
// each layer marks at the target plus tuning::kLayerShareDb.
// A mark whose total falls below the floor (min_psnr, or the target) is made
// again with the global layer's share set from what the patches cost on the
// previous attempt (total aimed kFloorMarginDb above the floor). Shares are
// squared-error shares (squared_error_share), subtracted exactly.
constexpr double kFloorMarginDb = 0.3;
constexpr int kGlobalAttempts = 3;

// The key both layers share, from the original's digest and the global
// layer's measurements of it (in g), and the payload drawn from it where
// the options give none.
KeyInfo draw_key(const Surface& original, const GlobalLayer& g, EmbedOptions& o) {
    o.seed = seed_or_clock(o.seed);
    const KeyInfo key = derive_key(original_digest(original), g, o);
    if (o.bits.empty() && o.nbits >= 3 && o.nbits <= 256) o.bits = make_bits(payload_key(key.root), o.nbits);
    return key;
}

// Every global carrier reads its bit on the final mark.
bool global_reads(const MeshView& mesh, const std::vector<double>& positions, const Record& rec) {
    const MeshView marked(positions.data(), mesh.vertex_count, mesh.faces, mesh.face_count);
    const GlobalReading g = read_global(build_surface(marked), rec);
    return g.correct == static_cast<int>(rec.global.carriers());
}

}  // namespace
}  // namespace detail

namespace detail {
namespace {

// Up to kGlobalAttempts marks with both layers: the global one on the
// original within `share` (a squared-error share), then the patches (options `local`) on top of it
// (the local closed loop measures its windows on the globally marked
// surface, so the global displacement cannot disturb them), then a check
// that the global carriers still read. True with `out` set when a mark keeps
// `floor` in total and both layers read; `fitted` says whether the global
// layer alone ever fitted its share.
// `measured`: the global layer's measurements of the original, which the
// key (of the original) commits to.
bool mark_both_layers(const MeshView& mesh, const Surface& s, const EmbedOptions& opt, const EmbedOptions& local,
                      const GlobalLayer& measured, const KeyInfo& key, double share, double floor, bool debug,
                      EmbedResult& out, bool& fitted) {
    const std::vector<double> original(mesh.positions, mesh.positions + 3 * mesh.vertex_count);
    fitted = false;
    for (int attempt = 0; attempt < kGlobalAttempts && share > 0; ++attempt) {
        Record grec;
        grec.seed = opt.seed;
        grec.bits = opt.bits;
        grec.global = measured;
        std::vector<double> pos = original;
        if (opt.bits.empty() || !add_global_layer(mesh, s, share, global_key(key.root), pos, grec, debug)) return false;
        fitted = true;
        const MeshView marked(pos.data(), mesh.vertex_count, mesh.faces, mesh.face_count);
        EmbedResult res;
        try {
            res = embed_local(marked, local, &key);
        } catch (const Error& e) {
            if (e.code() != Status::capacity) throw;
            if (debug) log_message("global: the patches on the global mark: %s\n", e.what());
            continue;
        }
        res.record.global = grec.global;
        bool reads = global_reads(mesh, res.positions, res.record);
        if (!reads) {
            // The patches moved some global carrier off: a correction after
            // them, and both layers checked again as a suspect is read.
            std::vector<double> fixed = res.positions;
            if (correct_global_layer(s, fixed, res.record.global, opt.bits, debug)) {
                const MeshView m2(fixed.data(), mesh.vertex_count, mesh.faces, mesh.face_count);
                const Report check = read_mesh(m2, res.record, ReadingOptions::verification()).report;
                reads = check.carriers_correct == res.record.patches.size() &&
                        check.global_carriers_correct == res.record.global.carriers();
                if (debug) log_message("global: corrected after the patches: %s\n", reads ? "both read" : "not both");
                if (reads) res.positions = std::move(fixed);
            }
        }
        res.psnr = psnr(mesh, res.positions.data());
        res.record.psnr = res.psnr;
        if (debug) log_message("global: attempt %d, total %.2f dB, global carriers %s\n", attempt, res.psnr,
                                reads ? "all read" : "not all read");
        if (res.psnr >= floor && reads) {
            out = std::move(res);
            return true;
        }
        share = squared_error_share_of_psnr(floor + kFloorMarginDb) - squared_error_share(marked, res.positions);
    }
    return false;
}

}  // namespace
}  // namespace detail

// Both layers (docs/method.md §8, "order and budget"): by default the global
// layer at its own share and the patches at their default strength; where
// the patches' mark leaves the global layer too little of min_psnr, both
// share it as under a budget of min_psnr (the patches made weaker); failing
// both, the patches alone.
namespace detail {
namespace {
EmbedResult embed_layers(const MeshView& mesh, const EmbedOptions& options) {
    if (!options.global_layer) return embed_local(mesh, options);
    validate_options(options);
    EmbedOptions opt = options;
    const bool debug = log_enabled();
    const Surface s = build_surface(mesh);
    GlobalLayer measured;
    if (!measure_global_layer(s, measured)) {
        EmbedResult res = embed_local(mesh, options);
        res.warnings.push_back("the global layer was left out: the mesh's distribution of radii is degenerate");
        return res;
    }
    const KeyInfo key = draw_key(s, measured, opt);
    const bool budget = opt.target_psnr > 0;
    const double floor = budget ? opt.target_psnr : opt.params.min_psnr;
    EmbedOptions local = opt;
    if (budget) local.target_psnr = floor + tuning::kLayerShareDb;
    EmbedResult res;
    bool fitted = false;
    const double share = squared_error_share_of_psnr(budget ? floor + tuning::kLayerShareDb : tuning::kGlobalPsnr);
    if (mark_both_layers(mesh, s, opt, local, measured, key, share, floor, debug, res, fitted)) return res;
    if (!budget && fitted) {
        if (debug) log_message("global: both layers share min_psnr, the patches weaker\n");
        local.target_psnr = floor + tuning::kLayerShareDb;
        const double half = squared_error_share_of_psnr(floor + tuning::kLayerShareDb);
        if (mark_both_layers(mesh, s, opt, local, measured, key, half, floor, debug, res, fitted)) return res;
    }
    res = embed_local(mesh, options);
    res.warnings.push_back("the global layer was left out: the distortion budget leaves it too little, or it did not read back");
    return res;
}
}  // namespace
}  // namespace detail

// The mark, and its record signed when the options carry a key: the
// signature covers the record as the embedder leaves it.
EmbedResult embed(const MeshView& mesh, const EmbedOptions& options) {
    EmbedResult res = detail::embed_layers(mesh, options);
    if (options.sign) res.record.sign(options.signing_key);
    // The record as every reader will read it (through its JSON): its keyed
    // fields are the ones derived from its commitment.
    try {
        detail::check_derived_keys(Record::from_json(res.record.to_json()));
    } catch (const Error& e) {
        throw Error(Status::internal, std::string("embed wrote a record its readers refuse: ") + e.what());
    }
    return res;
}

}  // namespace meshmark
