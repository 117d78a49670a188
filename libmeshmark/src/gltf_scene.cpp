// Node transforms of the default scene (see gltf_scene.hpp).
#include "gltf_scene.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <unordered_map>
#include <utility>

#include "meshmark/meshmark.hpp"

namespace meshmark {
namespace gltf {

using json = nlohmann::ordered_json;

namespace {

[[noreturn]] void bad(const std::string& what) { throw Error(Status::invalid_mesh, what); }

// n finite numbers from node[key], or the defaults when the key is absent.
template <std::size_t N>
std::array<double, N> numbers(const json& node, const char* key, std::array<double, N> value, const std::string& where) {
    auto it = node.find(key);
    if (it == node.end()) return value;
    if (!it->is_array() || it->size() != N) bad(where + ": '" + key + "' is not an array of " + std::to_string(N) + " numbers");
    for (std::size_t i = 0; i < N; ++i) {
        const json& x = (*it)[i];
        if (!x.is_number() || !std::isfinite(x.get<double>())) bad(where + ": '" + key + "' has an entry that is not a finite number");
        value[i] = x.get<double>();
    }
    return value;
}

// The node's own transform: its matrix (column-major), else T * R * S.
Placement local_transform(const json& node, const std::string& where) {
    Placement p;
    if (node.contains("matrix")) {
        std::array<double, 16> m{};
        m = numbers<16>(node, "matrix", m, where);
        for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < 3; ++c) p.linear[static_cast<std::size_t>(3 * r + c)] = m[static_cast<std::size_t>(4 * c + r)];
            p.offset[static_cast<std::size_t>(r)] = m[static_cast<std::size_t>(12 + r)];
        }
        return p;
    }
    const auto t = numbers<3>(node, "translation", {{0, 0, 0}}, where);
    const auto q = numbers<4>(node, "rotation", {{0, 0, 0, 1}}, where);  // x, y, z, w
    const auto s = numbers<3>(node, "scale", {{1, 1, 1}}, where);
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!(n > 0)) bad(where + ": 'rotation' is the zero quaternion");
    const double x = q[0] / n, y = q[1] / n, z = q[2] / n, w = q[3] / n;
    const double R[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),
                         2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                         2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y)};
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
            p.linear[static_cast<std::size_t>(3 * r + c)] = R[3 * r + c] * s[static_cast<std::size_t>(c)];
    p.offset = t;
    return p;
}

// parent o child: x -> Ap (Ac x + tc) + tp.
Placement compose(const Placement& parent, const Placement& child) {
    Placement out;
    for (int r = 0; r < 3; ++r) {
        double t = parent.offset[static_cast<std::size_t>(r)];
        for (int c = 0; c < 3; ++c) {
            double a = 0;
            for (int k = 0; k < 3; ++k)
                a += parent.linear[static_cast<std::size_t>(3 * r + k)] * child.linear[static_cast<std::size_t>(3 * k + c)];
            out.linear[static_cast<std::size_t>(3 * r + c)] = a;
            t += parent.linear[static_cast<std::size_t>(3 * r + c)] * child.offset[static_cast<std::size_t>(c)];
        }
        out.offset[static_cast<std::size_t>(r)] = t;
    }
    return out;
}

// The default scene's root nodes; without scenes, every node no node names
// as a child.
std::vector<std::size_t> scene_roots(const json& doc, std::size_t node_count) {
    std::vector<std::size_t> roots;
    auto valid = [&](const json& v) {
        return v.is_number_integer() && v.get<long long>() >= 0 && static_cast<std::size_t>(v.get<long long>()) < node_count;
    };
    auto scenes = doc.find("scenes");
    if (scenes != doc.end() && scenes->is_array() && !scenes->empty()) {
        std::size_t s = 0;
        auto chosen = doc.find("scene");
        if (chosen != doc.end() && chosen->is_number_integer() && chosen->get<long long>() >= 0 &&
            static_cast<std::size_t>(chosen->get<long long>()) < scenes->size())
            s = static_cast<std::size_t>(chosen->get<long long>());
        const json& scene = (*scenes)[s];
        if (scene.is_object() && scene.contains("nodes") && scene["nodes"].is_array())
            for (const json& v : scene["nodes"])
                if (valid(v)) roots.push_back(static_cast<std::size_t>(v.get<long long>()));
        return roots;
    }
    std::vector<bool> is_child(node_count, false);
    const json& nodes = doc["nodes"];
    for (const json& n : nodes)
        if (n.is_object() && n.contains("children") && n["children"].is_array())
            for (const json& c : n["children"])
                if (valid(c)) is_child[static_cast<std::size_t>(c.get<long long>())] = true;
    for (std::size_t i = 0; i < node_count; ++i)
        if (!is_child[i]) roots.push_back(i);
    return roots;
}

}  // namespace

namespace {

// The first joint of skin `skin` and its placement, if the scene reaches it.
bool skin_placement(const json& doc, long long skin, const std::vector<bool>& seen,
                    const std::vector<Placement>& world, const InverseBind& inverse_bind, Placement& out) {
    auto skins = doc.find("skins");
    if (skins == doc.end() || !skins->is_array() || skin < 0 || static_cast<std::size_t>(skin) >= skins->size())
        return false;
    const json& s = (*skins)[static_cast<std::size_t>(skin)];
    if (!s.is_object() || !s.contains("joints") || !s["joints"].is_array() || s["joints"].empty()) return false;
    const json& j0 = s["joints"][0];
    if (!j0.is_number_integer() || j0.get<long long>() < 0 || static_cast<std::size_t>(j0.get<long long>()) >= seen.size())
        return false;
    const std::size_t joint = static_cast<std::size_t>(j0.get<long long>());
    if (!seen[joint]) return false;
    const std::array<double, 16> m = inverse_bind(static_cast<std::size_t>(skin));
    Placement ibm;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) ibm.linear[static_cast<std::size_t>(3 * r + c)] = m[static_cast<std::size_t>(4 * c + r)];
        ibm.offset[static_cast<std::size_t>(r)] = m[static_cast<std::size_t>(12 + r)];
    }
    out = compose(world[joint], ibm);
    return true;
}

bool index_in(const json& node, const char* key, std::size_t size, long long& value) {
    auto it = node.find(key);
    if (it == node.end() || !it->is_number_integer()) return false;
    value = it->get<long long>();
    return value >= 0 && static_cast<std::size_t>(value) < size;
}

}  // namespace

std::vector<Placement> mesh_placements(const json& doc, std::size_t mesh_count, const InverseBind& inverse_bind) {
    std::vector<Placement> out(mesh_count);
    auto nodes_it = doc.find("nodes");
    if (nodes_it == doc.end()) return out;
    if (!nodes_it->is_array()) bad("'nodes' is not an array");
    const json& nodes = *nodes_it;
    std::vector<bool> seen(nodes.size(), false);
    std::vector<Placement> world(nodes.size());
    std::vector<std::pair<std::size_t, long long>> drawn;  // (node, mesh), in visiting order
    std::vector<std::pair<std::size_t, Placement>> stack;
    const std::vector<std::size_t> roots = scene_roots(doc, nodes.size());
    for (auto r = roots.rbegin(); r != roots.rend(); ++r) stack.emplace_back(*r, Placement());
    while (!stack.empty()) {
        auto [index, parent] = stack.back();
        stack.pop_back();
        if (seen[index]) continue;
        seen[index] = true;
        const json& node = nodes[index];
        const std::string where = "node " + std::to_string(index);
        if (!node.is_object()) bad(where + " is not an object");
        world[index] = compose(parent, local_transform(node, where));
        long long mesh = -1;
        if (index_in(node, "mesh", mesh_count, mesh)) drawn.emplace_back(index, mesh);
        auto children = node.find("children");
        if (children == node.end() || !children->is_array()) continue;
        for (auto c = children->rbegin(); c != children->rend(); ++c)
            if (c->is_number_integer() && c->get<long long>() >= 0 &&
                static_cast<std::size_t>(c->get<long long>()) < nodes.size())
                stack.emplace_back(static_cast<std::size_t>(c->get<long long>()), world[index]);
    }
    // placements once every node's transform is known (joints may come later)
    for (const auto& [index, mesh] : drawn) {
        Placement& p = out[static_cast<std::size_t>(mesh)];
        if (p.instances++ > 0) continue;
        Placement placed = world[index];
        long long skin = -1;
        if (index_in(nodes[index], "skin", ~std::size_t{0} >> 1, skin))
            skin_placement(doc, skin, seen, world, inverse_bind, placed);
        p.linear = placed.linear;
        p.offset = placed.offset;
    }
    return out;
}

bool invert_linear(const Placement& p, std::array<double, 9>& inv) {
    const auto& a = p.linear;
    const double c0 = a[4] * a[8] - a[5] * a[7], c1 = a[5] * a[6] - a[3] * a[8], c2 = a[3] * a[7] - a[4] * a[6];
    const double det = a[0] * c0 + a[1] * c1 + a[2] * c2;
    double scale = 0;
    for (double x : a) scale = std::max(scale, std::fabs(x));
    if (!(std::fabs(det) > 1e-12 * scale * scale * scale)) return false;
    inv = {{c0 / det, (a[2] * a[7] - a[1] * a[8]) / det, (a[1] * a[5] - a[2] * a[4]) / det,
            c1 / det, (a[0] * a[8] - a[2] * a[6]) / det, (a[2] * a[3] - a[0] * a[5]) / det,
            c2 / det, (a[1] * a[6] - a[0] * a[7]) / det, (a[0] * a[4] - a[1] * a[3]) / det}};
    return true;
}

namespace {

const double kSeamWeld = 1e-6;  // of the scene's diagonal

void to_scene(const MeshPart& part, std::size_t v, double out[3]) {
    const double* x = &part.surface.positions[3 * v];
    for (std::size_t r = 0; r < 3; ++r) {
        out[r] = part.scene_offset[r];
        for (std::size_t c = 0; c < 3; ++c) out[r] += part.scene_linear[3 * r + c] * x[c];
        if (out[r] == 0) out[r] = 0;  // -0 and 0 are one position
    }
}

// Merges placed positions closer than eps, in the order they come (the first
// copy is kept): a hash of eps-cells, each position compared with the
// representatives of its 27 neighbouring cells.
class PositionWeld {
public:
    explicit PositionWeld(double eps) : eps_(eps) {}
    std::uint32_t add(const double x[3], std::vector<double>& positions) {
        long long c[3];
        for (int i = 0; i < 3; ++i) c[i] = static_cast<long long>(std::floor(x[i] / eps_));
        for (long long dx = -1; dx <= 1; ++dx)
            for (long long dy = -1; dy <= 1; ++dy)
                for (long long dz = -1; dz <= 1; ++dz) {
                    auto it = cells_.find(key(c[0] + dx, c[1] + dy, c[2] + dz));
                    if (it == cells_.end()) continue;
                    for (std::uint32_t v : it->second) {
                        const double* p = &positions[3 * v];
                        const double d2 = (p[0] - x[0]) * (p[0] - x[0]) + (p[1] - x[1]) * (p[1] - x[1]) +
                                          (p[2] - x[2]) * (p[2] - x[2]);
                        if (d2 <= eps_ * eps_) return v;
                    }
                }
        const auto v = static_cast<std::uint32_t>(positions.size() / 3);
        positions.insert(positions.end(), x, x + 3);
        cells_[key(c[0], c[1], c[2])].push_back(v);
        return v;
    }

private:
    static std::string key(long long a, long long b, long long c) {
        const long long k[3] = {a, b, c};
        return std::string(reinterpret_cast<const char*>(k), sizeof k);
    }
    double eps_;
    std::unordered_map<std::string, std::vector<std::uint32_t>> cells_;
};

}  // namespace

SceneSurface scene_surface(const std::vector<MeshPart>& parts) {
    SceneSurface s;
    s.vertex_of.resize(parts.size());
    s.inverse.resize(parts.size());
    std::vector<std::vector<double>> placed(parts.size());
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (std::size_t k = 0; k < parts.size(); ++k) {
        const MeshPart& part = parts[k];
        const std::string label = "mesh " + std::to_string(k);
        if (!part.unusable.empty() || part.surface.face_count() == 0) {
            s.left_out.push_back(label + ": " + (part.unusable.empty() ? "no triangles" : part.unusable));
            continue;
        }
        Placement p;
        p.linear = part.scene_linear;
        p.offset = part.scene_offset;
        if (!invert_linear(p, s.inverse[k])) {
            s.left_out.push_back(label + ": its node's transform is singular");
            continue;
        }
        s.meshes.push_back(static_cast<int>(k));
        placed[k].resize(part.surface.positions.size());
        for (std::size_t v = 0; v < part.surface.vertex_count(); ++v) {
            to_scene(part, v, &placed[k][3 * v]);
            for (int c = 0; c < 3; ++c) {
                lo[c] = std::min(lo[c], placed[k][3 * v + static_cast<std::size_t>(c)]);
                hi[c] = std::max(hi[c], placed[k][3 * v + static_cast<std::size_t>(c)]);
            }
        }
    }
    if (s.meshes.empty()) return s;
    const double diagonal = std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                                      (hi[2] - lo[2]) * (hi[2] - lo[2]));
    // Seams between meshes: the same point stored in two frames lands within
    // float32 rounding of itself, far below any feature of the surface.
    PositionWeld weld(diagonal > 0 ? kSeamWeld * diagonal : 1e-300);
    for (int mesh : s.meshes) {
        const std::size_t k = static_cast<std::size_t>(mesh);
        auto& map = s.vertex_of[k];
        map.resize(parts[k].surface.vertex_count());
        for (std::size_t v = 0; v < map.size(); ++v) map[v] = weld.add(&placed[k][3 * v], s.surface.positions);
        const auto& f = parts[k].surface.faces;
        for (std::size_t t = 0; t + 2 < f.size(); t += 3) {
            const std::uint32_t a = map[f[t]], b = map[f[t + 1]], c = map[f[t + 2]];
            if (a == b || b == c || a == c) continue;
            s.surface.faces.insert(s.surface.faces.end(), {a, b, c});
        }
    }
    return s;
}

std::vector<std::vector<double>> local_positions(const std::vector<MeshPart>& parts, const SceneSurface& scene,
                                                 const std::vector<double>& moved) {
    std::vector<std::vector<double>> out(parts.size());
    for (int mesh : scene.meshes) {
        const std::size_t k = static_cast<std::size_t>(mesh);
        const auto& inv = scene.inverse[k];
        std::vector<double> p = parts[k].surface.positions;
        for (std::size_t v = 0; v < scene.vertex_of[k].size(); ++v) {
            const std::size_t s = scene.vertex_of[k][v];
            double d[3];
            for (std::size_t c = 0; c < 3; ++c) d[c] = moved[3 * s + c] - scene.surface.positions[3 * s + c];
            for (std::size_t r = 0; r < 3; ++r)
                p[3 * v + r] += inv[3 * r] * d[0] + inv[3 * r + 1] * d[1] + inv[3 * r + 2] * d[2];
        }
        out[k] = std::move(p);
    }
    return out;
}

}  // namespace gltf
}  // namespace meshmark
