// meshmark-fold: how far the global layer's displacement is from folding, and
// how well recover undoes it (docs/method.md §8; a benchmark, not a test).
//
//   meshmark-fold [--seed N] [--bits B] [--no-global-layer] MODEL|demo [MODEL ...]
//
// Per model (OBJ/PLY/OFF/STL, or the first usable mesh of a .glb/.gltf;
// `demo` is the generated demo model of `make demo`): the mark of both
// layers (default seed 7, 12 bits), the largest |slope| of the global
// offset along the vertex normals (the map folds where a slope reaches -1),
// the largest and 99th-percentile turn of the face normals (degrees), the
// marked PSNR, the PSNR recover reaches, and the PSNR of the global
// displacement alone applied to the original and inverted (what the layer's
// own inverse leaves, the patches aside). One markdown row each.
// --no-global-layer marks the patches alone (what they turn and recover).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "fixtures.hpp"
#include "global_layer.hpp"
#include "internal.hpp"
#include "meshmark/io.hpp"
#include "meshmark/meshmark.hpp"
#ifdef MESHMARK_BENCH_WITH_GLTF
#include "meshmark/gltf.hpp"
#endif

using namespace meshmark;
using namespace meshmark::detail;

namespace {

Mesh load(const std::string& path) {
    if (path == "demo") return fixtures::bumpy_sphere(6, 20);
#ifdef MESHMARK_BENCH_WITH_GLTF
    if (gltf::handles(path)) {
        const gltf::Asset asset = gltf::Asset::read_file(path);
        for (const auto& m : asset.meshes())
            if (m.unusable.empty()) return m.surface;
        throw Error(Status::invalid_mesh, "no usable mesh in the asset");
    }
#endif
    return io::Document::read(path).mesh();
}

// The angles (degrees) between each non-degenerate face's normal before and after.
std::vector<double> normal_turns(const Mesh& m, const std::vector<double>& after) {
    std::vector<double> turn;
    auto at = [](const double* p, std::uint32_t v) { return Vec3(p[3 * v], p[3 * v + 1], p[3 * v + 2]); };
    for (std::size_t f = 0; f < m.face_count(); ++f) {
        const std::uint32_t* t = &m.faces[3 * f];
        const Vec3 a = (at(m.positions.data(), t[1]) - at(m.positions.data(), t[0]))
                           .cross(at(m.positions.data(), t[2]) - at(m.positions.data(), t[0]));
        const Vec3 b = (at(after.data(), t[1]) - at(after.data(), t[0])).cross(at(after.data(), t[2]) - at(after.data(), t[0]));
        const double la = a.norm(), lb = b.norm();
        if (!(la > 0) || !(lb > 0)) continue;
        const double c = std::max(-1.0, std::min(1.0, a.dot(b) / (la * lb)));
        turn.push_back(std::acos(c) * 180 / M_PI);
    }
    std::sort(turn.begin(), turn.end());
    return turn;
}

void row(const std::string& path, std::uint64_t seed, const std::string& bits, bool global_layer) {
    const Mesh m = load(path);
    EmbedOptions o;
    o.seed = seed;
    o.bits = bits;
    o.global_layer = global_layer;
    const EmbedResult r = embed(m, o);
    const std::string name = path.substr(path.find_last_of('/') + 1);
    const GlobalLayer& g = r.record.global;
    double slope = 0, round_trip = 0;
    if (g.present()) {
        // The global displacement alone, forward from the original and back.
        const Surface s = build_surface(m);
        slope = largest_fold_slope(s, m.positions, g);
        std::vector<double> x = m.positions;
        displace(s, x, g, false);
        displace(s, x, g, true);
        round_trip = psnr(m, x.data());
    }
    const std::vector<double> turn = normal_turns(m, r.positions);
    const double p99 = turn.empty() ? 0 : turn[static_cast<std::size_t>(0.99 * (turn.size() - 1))];
    Mesh w = m;
    w.positions = r.positions;
    const RecoverResult back = recover(w, r.record);
    std::printf("| %s | %zu | %s | %.2f | %.1f | %.1f | %.2f | %.2f | %.1f |\n", name.c_str(), m.vertex_count(),
                g.present() ? "yes" : "no", slope, turn.empty() ? 0 : turn.back(), p99, r.psnr,
                psnr(m, back.positions.data()), round_trip);
    std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
    std::uint64_t seed = 7;
    std::string bits = "101100111000";
    bool global_layer = true;
    std::vector<std::string> models;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--seed" && i + 1 < argc) seed = std::strtoull(argv[++i], nullptr, 10);
        else if (a == "--bits" && i + 1 < argc) bits = argv[++i];
        else if (a == "--no-global-layer") global_layer = false;
        else models.push_back(a);
    }
    if (models.empty()) {
        std::fprintf(stderr, "usage: meshmark-fold [--seed N] [--bits B] [--no-global-layer] MODEL|demo [MODEL ...]\n");
        return 2;
    }
    std::printf("seed %llu, bits %s%s\n\n", static_cast<unsigned long long>(seed), bits.c_str(),
                global_layer ? "" : ", the patches alone");
    std::printf("| model | vertices | global layer | largest slope | normal turn max (°) | p99 (°) | marked PSNR (dB) | recovered PSNR (dB) | global layer alone, there and back (dB) |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|\n");
    int failed = 0;
    for (const std::string& p : models) {
        try {
            row(p, seed, bits, global_layer);
        } catch (const std::exception& e) {
            std::printf("| %s | | failed: %s | | | | | | |\n", p.c_str(), e.what());
            ++failed;
        }
    }
    return failed ? 1 : 0;
}
