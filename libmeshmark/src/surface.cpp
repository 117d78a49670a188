// Stage 0: from caller arrays to the welded, validated surface.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "input_guard.hpp"
#include "internal.hpp"
#include "weld.hpp"

namespace meshmark {
namespace detail {


namespace {
[[noreturn]] void bad_mesh(const std::string& what) { throw Error(Status::invalid_mesh, what); }

// A vertex in very many triangles (a fan of thousands, as a large polygon
// becomes) makes the neighbourhood stages quadratic: refuse it by the limits.
void check_vertex_faces(const std::vector<std::array<std::uint32_t, 3>>& T, std::size_t vertex_count) {
    const std::uint32_t limit = current_limits().max_vertex_faces;
    std::vector<std::uint32_t> faces_at(vertex_count, 0);
    for (const auto& t : T)
        for (std::uint32_t v : t)
            if (++faces_at[v] > limit)
                guard::at_most(faces_at[v], limit, "max_vertex_faces",
                               "vertex " + std::to_string(v) + " of the welded surface: its triangle count");
}
}  // namespace

namespace {
// Stable counting sort of the positions in `order` by key[position] < buckets:
// the order of equal keys is kept, so passes from the least to the most
// significant key give a lexicographic order (LSD radix sort), the same order
// as std::sort with that comparator and the position as last tie-break.
void counting_pass(std::vector<std::uint32_t>& order, const std::vector<std::uint32_t>& key, std::size_t buckets,
                   std::vector<std::uint32_t>& tmp) {
    std::vector<std::uint32_t> start(buckets + 1, 0);
    for (std::uint32_t i : order) ++start[key[i] + 1];
    for (std::size_t b = 0; b < buckets; ++b) start[b + 1] += start[b];
    tmp.resize(order.size());
    for (std::uint32_t i : order) tmp[start[key[i]]++] = i;
    order.swap(tmp);
}
// Refuses a mesh the surface cannot be built from, naming the first bad element.
void check_input(const MeshView& mesh) {
    if (mesh.vertex_count == 0) bad_mesh("mesh has no vertices");
    if (mesh.face_count == 0) bad_mesh("mesh has no triangles");
    if (!mesh.positions || !mesh.faces) bad_mesh("mesh arrays are null");
    if (mesh.vertex_count >= 0xffffffffu) bad_mesh("mesh has too many vertices");
    const std::size_t nv = mesh.vertex_count;
    for (std::size_t i = 0; i < nv * 3; ++i) {
        if (!std::isfinite(mesh.positions[i])) {
            std::ostringstream os;
            os << "vertex " << i / 3 << " has a non-finite coordinate (" << "xyz"[i % 3] << " = "
               << mesh.positions[i] << ")";
            bad_mesh(os.str());
        }
    }
    for (std::size_t f = 0; f < mesh.face_count; ++f) {
        for (int k = 0; k < 3; ++k) {
            std::uint32_t v = mesh.faces[3 * f + k];
            if (v >= nv) {
                std::ostringstream os;
                os << "face " << f << " refers to vertex " << v << " but the mesh has " << nv
                   << " vertices";
                bad_mesh(os.str());
            }
        }
    }
}

// Vertices at one position become one, numbered in input order; faces with a
// repeated welded index are dropped.
void weld_faces(const MeshView& mesh, Surface& s) {
    const double* p = mesh.positions;
    Weld weld = weld_exact(p, mesh.vertex_count);
    s.welded_of_input = std::move(weld.welded_of);
    s.P.reserve(weld.first_of.size());
    for (std::uint32_t r : weld.first_of) s.P.emplace_back(p[3 * r], p[3 * r + 1], p[3 * r + 2]);
    s.T.reserve(mesh.face_count);
    for (std::size_t f = 0; f < mesh.face_count; ++f) {
        std::array<std::uint32_t, 3> t = {s.welded_of_input[mesh.faces[3 * f]],
                                          s.welded_of_input[mesh.faces[3 * f + 1]],
                                          s.welded_of_input[mesh.faces[3 * f + 2]]};
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
            ++s.dropped_degenerate;
            continue;
        }
        s.T.push_back(t);
    }
}

// Of a run of duplicate faces one is kept. Which one must not depend on the
// order of the faces (a reordered copy of a scan must give the same
// surface), and the kept winding enters the vertex normals: the majority
// winding; on a tie, the winding its neighbours (faces that are not
// duplicated) agree with across its edges; on a tie again, the face is kept
// without a normal contribution (Surface::unoriented).
void drop_duplicate_faces(Surface& s) {
    std::vector<std::uint32_t> fo(s.T.size());
    std::iota(fo.begin(), fo.end(), 0u);
    std::vector<std::array<std::uint32_t, 3>> sorted(s.T.size());
    for (std::size_t f = 0; f < s.T.size(); ++f) {
        sorted[f] = s.T[f];
        std::sort(sorted[f].begin(), sorted[f].end());
    }
    // fo: faces by their sorted corners, then by position (three stable
    // counting passes, last corner first).
    {
        std::vector<std::uint32_t> key(s.T.size()), tmp;
        for (int c = 2; c >= 0; --c) {
            for (std::size_t f = 0; f < s.T.size(); ++f) key[f] = sorted[f][c];
            counting_pass(fo, key, s.P.size(), tmp);
        }
    }
    auto even = [](const std::array<std::uint32_t, 3>& t) {  // winding class of a triangle
        std::array<std::uint32_t, 3> r = t;
        while (r[0] != std::min({t[0], t[1], t[2]})) r = {r[1], r[2], r[0]};
        return r[1] < r[2];
    };
    std::vector<std::uint8_t> keep(s.T.size(), 1), flat(s.T.size(), 0);
    std::vector<std::uint8_t> duplicated(s.T.size(), 0);
    for (std::size_t i = 1; i < fo.size(); ++i)
        if (sorted[fo[i]] == sorted[fo[i - 1]]) duplicated[fo[i]] = duplicated[fo[i - 1]] = 1;
    const bool any_duplicate = std::find(duplicated.begin(), duplicated.end(), 1) != duplicated.end();
    std::vector<std::uint64_t> directed;  // half-edges of the faces that are not duplicated (only needed if any is)
    for (std::size_t f = 0; any_duplicate && f < s.T.size(); ++f)
        if (!duplicated[f])
            for (int k = 0; k < 3; ++k)
                directed.push_back(std::uint64_t(s.T[f][k]) << 32 | s.T[f][(k + 1) % 3]);
    std::sort(directed.begin(), directed.end());
    auto count_he = [&](std::uint32_t a, std::uint32_t b) {
        std::uint64_t key = std::uint64_t(a) << 32 | b;
        auto r = std::equal_range(directed.begin(), directed.end(), key);
        return static_cast<long>(r.second - r.first);
    };
    for (std::size_t i = 0; i < fo.size();) {
        std::size_t j = i + 1;
        while (j < fo.size() && sorted[fo[j]] == sorted[fo[i]]) ++j;
        if (j - i > 1) {
            long ne = 0, no = 0;
            std::uint32_t first_even = 0xffffffffu, first_odd = 0xffffffffu;  // lowest input position of each
            for (std::size_t q = i; q < j; ++q) {
                std::uint32_t f = fo[q];  // ascending within the run
                if (even(s.T[f])) { ++ne; if (first_even == 0xffffffffu) first_even = f; }
                else { ++no; if (first_odd == 0xffffffffu) first_odd = f; }
            }
            int choice = ne > no ? 1 : no > ne ? -1 : 0;
            if (choice == 0) {
                // neighbours' vote for the even winding: an edge a->b of it agrees with a face holding b->a
                const auto& t = s.T[first_even];
                long vote = 0;
                for (int k = 0; k < 3; ++k) {
                    std::uint32_t a = t[k], b = t[(k + 1) % 3];
                    vote += count_he(b, a) - count_he(a, b);
                }
                choice = vote > 0 ? 1 : vote < 0 ? -1 : 0;
            }
            std::uint32_t kept = choice >= 0 ? first_even : first_odd;
            for (std::size_t q = i; q < j; ++q)
                if (fo[q] != kept) keep[fo[q]] = 0;
            if (choice == 0) flat[kept] = 1;
        }
        i = j;
    }
    std::vector<std::array<std::uint32_t, 3>> T2;
    T2.reserve(s.T.size());
    for (std::size_t f = 0; f < s.T.size(); ++f) {
        if (keep[f]) { T2.push_back(s.T[f]); s.unoriented.push_back(flat[f]); }
        else ++s.dropped_duplicate;
    }
    s.T.swap(T2);
}

// The undirected edges with face counts: the faces' sides as (lower, higher)
// vertex, in lexicographic order (two stable counting passes); boundary and
// non-manifold edges counted, boundary vertices marked.
void build_edges(Surface& s) {
    const std::size_t n = s.P.size();
    std::vector<std::uint32_t> he_lo, he_hi;
    he_lo.reserve(s.T.size() * 3);
    he_hi.reserve(s.T.size() * 3);
    for (auto& t : s.T)
        for (int k = 0; k < 3; ++k) {
            std::uint32_t a = t[k], b = t[(k + 1) % 3];
            he_lo.push_back(std::min(a, b));
            he_hi.push_back(std::max(a, b));
        }
    std::vector<std::uint32_t> he(he_lo.size());
    {
        std::iota(he.begin(), he.end(), 0u);
        std::vector<std::uint32_t> tmp;
        counting_pass(he, he_hi, n, tmp);
        counting_pass(he, he_lo, n, tmp);
    }
    s.edges.reserve(he.size() / 2 + 1);
    s.on_boundary.assign(n, 0);
    for (std::size_t i = 0; i < he.size();) {
        const std::uint32_t a = he_lo[he[i]], b = he_hi[he[i]];
        std::size_t j = i + 1;
        while (j < he.size() && he_lo[he[j]] == a && he_hi[he[j]] == b) ++j;
        std::size_t count = j - i;
        if (count == 1) {
            ++s.boundary_edges;
            s.on_boundary[a] = s.on_boundary[b] = 1;
        }
        else if (count > 2) ++s.nonmanifold_edges;
        s.edges.push_back({a, b});
        i = j;
    }
}

// The CSR vertex adjacency from the edges, each vertex's neighbours sorted
// by index.
void build_adjacency(Surface& s) {
    const std::size_t n = s.P.size();
    s.adj_start.assign(n + 1, 0);
    for (auto& e : s.edges) { ++s.adj_start[e[0] + 1]; ++s.adj_start[e[1] + 1]; }
    for (std::size_t i = 0; i < n; ++i) s.adj_start[i + 1] += s.adj_start[i];
    s.adj.resize(s.adj_start[n]);
    s.edge_of_adj.resize(s.adj_start[n]);
    std::vector<std::uint32_t> fill(s.adj_start.begin(), s.adj_start.end() - 1);
    for (std::uint32_t e = 0; e < s.edges.size(); ++e) {
        std::uint32_t a = s.edges[e][0], b = s.edges[e][1];
        s.adj[fill[a]] = b; s.edge_of_adj[fill[a]++] = e;
        s.adj[fill[b]] = a; s.edge_of_adj[fill[b]++] = e;
    }
    // Edges are sorted by (a, b), so each vertex's list is already sorted for
    // neighbours greater than it; sort each list fully (stable, by index).
    // (A vertex's neighbours are distinct: an insertion sort in place.)
    for (std::size_t i = 0; i < n; ++i) {
        const std::uint32_t b = s.adj_start[i], e = s.adj_start[i + 1];
        for (std::uint32_t k = b + 1; k < e; ++k) {
            const std::uint32_t v = s.adj[k], ed = s.edge_of_adj[k];
            std::uint32_t q = k;
            for (; q > b && s.adj[q - 1] > v; --q) { s.adj[q] = s.adj[q - 1]; s.edge_of_adj[q] = s.edge_of_adj[q - 1]; }
            s.adj[q] = v;
            s.edge_of_adj[q] = ed;
        }
    }
}

// Per face, the edge index of the side opposite each corner.
void build_face_edges(Surface& s) {
    s.face_edges.resize(s.T.size());
    for (std::size_t f = 0; f < s.T.size(); ++f)
        for (int k = 0; k < 3; ++k) {
            std::uint32_t a = s.T[f][(k + 1) % 3], b = s.T[f][(k + 2) % 3];
            std::uint32_t lo = s.adj_start[a], hi = s.adj_start[a + 1];
            auto it = std::lower_bound(s.adj.begin() + lo, s.adj.begin() + hi, b);
            s.face_edges[f][k] = s.edge_of_adj[static_cast<std::size_t>(it - s.adj.begin())];
        }
}

// The connected components over the used vertices.
void count_components(Surface& s) {
    const std::size_t n = s.P.size();
    std::vector<std::uint32_t> comp(n, 0xffffffffu), stack;
    for (std::uint32_t v = 0; v < n; ++v) {
        if (!s.used[v] || comp[v] != 0xffffffffu) continue;
        std::uint32_t c = static_cast<std::uint32_t>(s.components++);
        comp[v] = c;
        stack.push_back(v);
        while (!stack.empty()) {
            std::uint32_t u = stack.back();
            stack.pop_back();
            for (std::uint32_t k = s.adj_start[u]; k < s.adj_start[u + 1]; ++k)
                if (comp[s.adj[k]] == 0xffffffffu) { comp[s.adj[k]] = c; stack.push_back(s.adj[k]); }
        }
    }
}

}  // namespace

Surface build_surface(const MeshView& mesh) {
    check_input(mesh);
    Surface s;
    s.input_vertex_count = mesh.vertex_count;
    s.input_face_count = mesh.face_count;
    weld_faces(mesh, s);
    drop_duplicate_faces(s);
    if (s.T.empty()) bad_mesh("mesh has no non-degenerate triangles");
    check_vertex_faces(s.T, s.P.size());
    const std::size_t n = s.P.size();
    s.used.assign(n, 0);
    for (auto& t : s.T) s.used[t[0]] = s.used[t[1]] = s.used[t[2]] = 1;
    for (std::size_t i = 0; i < n; ++i) s.unreferenced += s.used[i] ? 0 : 1;
    build_edges(s);
    build_adjacency(s);
    build_face_edges(s);
    count_components(s);
    return s;
}

void set_positions(Surface& s, const std::vector<Vec3>& P) { s.P = P; }

std::vector<double> input_positions(const Surface& s, const std::vector<Vec3>& P) {
    std::vector<double> out(s.input_vertex_count * 3);
    for (std::size_t v = 0; v < s.input_vertex_count; ++v) {
        const Vec3& q = P[s.welded_of_input[v]];
        out[3 * v] = q.x;
        out[3 * v + 1] = q.y;
        out[3 * v + 2] = q.z;
    }
    return out;
}

Metrics compute_metrics(const Surface& s) {
    Metrics m;
    const std::size_t n = s.n();
    m.vertex_area.assign(n, 0.0);
    m.cot_weight.assign(s.edges.size(), 0.0);
    m.edge_length.assign(s.edges.size(), 0.0);
    m.vertex_normal.assign(n, Vec3());
    auto edge_index = [&](std::uint32_t a, std::uint32_t b) -> std::uint32_t {
        std::uint32_t lo = s.adj_start[a], hi = s.adj_start[a + 1];
        auto it = std::lower_bound(s.adj.begin() + lo, s.adj.begin() + hi, b);
        return s.edge_of_adj[static_cast<std::size_t>(it - s.adj.begin())];
    };
    for (std::size_t f = 0; f < s.T.size(); ++f) {
        const auto& t = s.T[f];
        const bool oriented = f >= s.unoriented.size() || !s.unoriented[f];
        const std::array<std::uint32_t, 3>* fe = f < s.face_edges.size() ? &s.face_edges[f] : nullptr;
        const Vec3 &a = s.P[t[0]], &b = s.P[t[1]], &c = s.P[t[2]];
        Vec3 cr = (b - a).cross(c - a);
        double area2 = cr.norm();
        double area = 0.5 * area2;
        m.area += area;
        for (int k = 0; k < 3; ++k) {
            m.vertex_area[t[k]] += area / 3.0;
            if (oriented) m.vertex_normal[t[k]] += cr;
        }
        if (area2 <= 0) continue;
        // cot of the angle at each corner, given to the opposite edge
        for (int k = 0; k < 3; ++k) {
            const Vec3& o = s.P[t[k]];
            const Vec3& u = s.P[t[(k + 1) % 3]];
            const Vec3& w = s.P[t[(k + 2) % 3]];
            double cot = (u - o).dot(w - o) / area2;
            m.cot_weight[fe ? (*fe)[k] : edge_index(t[(k + 1) % 3], t[(k + 2) % 3])] += 0.5 * cot;
        }
    }
    for (std::size_t e = 0; e < s.edges.size(); ++e) {
        m.edge_length[e] = (s.P[s.edges[e][0]] - s.P[s.edges[e][1]]).norm();
        // Clamp: negative (obtuse) and huge (sliver) weights make the
        // operators indefinite or ill-conditioned on real scans.
        double w = m.cot_weight[e];
        if (!(w > 1e-3)) w = 1e-3;
        if (w > 1e3) w = 1e3;
        m.cot_weight[e] = w;
    }
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (std::size_t i = 0; i < n; ++i) {
        if (!s.used[i]) continue;
        const double c[3] = {s.P[i].x, s.P[i].y, s.P[i].z};
        for (int k = 0; k < 3; ++k) { lo[k] = std::min(lo[k], c[k]); hi[k] = std::max(hi[k], c[k]); }
        double len = m.vertex_normal[i].norm();
        m.vertex_normal[i] = len > 0 ? m.vertex_normal[i] * (1.0 / len) : Vec3();
    }
    m.bbox_diag = std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                            (hi[2] - lo[2]) * (hi[2] - lo[2]));
    return m;
}

}  // namespace detail
}  // namespace meshmark
