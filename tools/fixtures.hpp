// Small meshes generated in code for the tests (the repository holds no
// copied models): a subdivided icosahedron pushed out by Gaussian bumps.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include "meshmark/meshmark.hpp"

namespace fixtures {

inline meshmark::Mesh icosphere(int subdivisions) {
    const double t = (1.0 + std::sqrt(5.0)) / 2.0;
    std::vector<std::array<double, 3>> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                                            {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    std::vector<std::array<std::uint32_t, 3>> f = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11},
                                                   {1, 5, 9}, {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                                   {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8}, {3, 8, 9},
                                                   {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
    auto norm = [](std::array<double, 3> p) {
        double l = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
        return std::array<double, 3>{p[0] / l, p[1] / l, p[2] / l};
    };
    for (auto& p : v) p = norm(p);
    for (int s = 0; s < subdivisions; ++s) {
        std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
        auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
            auto key = std::make_pair(std::min(a, b), std::max(a, b));
            auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            std::array<double, 3> p = {(v[a][0] + v[b][0]) / 2, (v[a][1] + v[b][1]) / 2, (v[a][2] + v[b][2]) / 2};
            v.push_back(norm(p));
            std::uint32_t id = static_cast<std::uint32_t>(v.size() - 1);
            mid[key] = id;
            return id;
        };
        std::vector<std::array<std::uint32_t, 3>> nf;
        for (auto& tri : f) {
            std::uint32_t a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]), c = midpoint(tri[2], tri[0]);
            nf.push_back({tri[0], a, c});
            nf.push_back({tri[1], b, a});
            nf.push_back({tri[2], c, b});
            nf.push_back({a, b, c});
        }
        f.swap(nf);
    }
    meshmark::Mesh m;
    for (auto& p : v) m.positions.insert(m.positions.end(), p.begin(), p.end());
    for (auto& tri : f) m.faces.insert(m.faces.end(), tri.begin(), tri.end());
    return m;
}

// A sphere with `bumps` Gaussian bumps of different heights and widths, at
// well-spread directions (a Fibonacci spiral): a model with clear features.
inline meshmark::Mesh bumpy_sphere(int subdivisions = 5, int bumps = 16, double scale = 1.0) {
    meshmark::Mesh m = icosphere(subdivisions);
    std::vector<std::array<double, 4>> c;  // direction + height
    const double golden = M_PI * (3.0 - std::sqrt(5.0));
    for (int j = 0; j < bumps; ++j) {
        double y = 1 - 2 * (j + 0.5) / bumps, r = std::sqrt(1 - y * y), th = golden * j;
        c.push_back({r * std::cos(th), y, r * std::sin(th), 0.12 + 0.10 * ((j * 7) % 5) / 4.0});
    }
    for (std::size_t i = 0; i < m.vertex_count(); ++i) {
        double* p = &m.positions[3 * i];
        double rad = 1.0;
        for (int j = 0; j < bumps; ++j) {
            double d2 = (p[0] - c[j][0]) * (p[0] - c[j][0]) + (p[1] - c[j][1]) * (p[1] - c[j][1]) +
                        (p[2] - c[j][2]) * (p[2] - c[j][2]);
            double w = 0.16 + 0.04 * (j % 3);
            rad += c[j][3] * std::exp(-d2 / (w * w));
        }
        for (int k = 0; k < 3; ++k) p[k] *= rad * scale;
    }
    return m;
}

}  // namespace fixtures
