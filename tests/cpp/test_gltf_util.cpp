// tinygltf is compiled here (once for the test binary), with its Draco decoder
// so that the tests can read Draco output independently of meshmark.
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#define TINYGLTF_ENABLE_DRACO
#include "test_gltf_util.hpp"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace gltf_test {

namespace {
bool ignore_image(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int,
                  void*) {
    return true;
}
}  // namespace

Builder::Builder() {
    m.asset.version = "2.0";
    m.asset.generator = "meshmark tests";
    m.buffers.emplace_back();
    m.scenes.emplace_back();
    m.defaultScene = 0;
}

int Builder::view(const std::string& bytes, int target) {
    auto& buf = m.buffers[0].data;
    while (buf.size() % 4) buf.push_back(0);
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = buf.size();
    v.byteLength = bytes.size();
    v.target = target;
    buf.insert(buf.end(), bytes.begin(), bytes.end());
    m.bufferViews.push_back(v);
    return static_cast<int>(m.bufferViews.size() - 1);
}

int Builder::accessor(int view, int ct, int type, std::size_t count, bool normalized) {
    tinygltf::Accessor a;
    a.bufferView = view;
    a.componentType = ct;
    a.type = type;
    a.count = count;
    a.normalized = normalized;
    m.accessors.push_back(a);
    return static_cast<int>(m.accessors.size() - 1);
}

int Builder::floats(const std::vector<float>& v, int type, int target, bool minmax) {
    int comps = tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(type));
    std::string bytes(reinterpret_cast<const char*>(v.data()), v.size() * 4);
    int a = accessor(view(bytes, target), TINYGLTF_COMPONENT_TYPE_FLOAT, type, v.size() / static_cast<std::size_t>(comps));
    if (minmax) {
        std::vector<double> lo(static_cast<std::size_t>(comps), 1e300), hi(static_cast<std::size_t>(comps), -1e300);
        for (std::size_t i = 0; i < v.size(); ++i) {
            lo[i % comps] = std::min(lo[i % comps], static_cast<double>(v[i]));
            hi[i % comps] = std::max(hi[i % comps], static_cast<double>(v[i]));
        }
        m.accessors[static_cast<std::size_t>(a)].minValues = lo;
        m.accessors[static_cast<std::size_t>(a)].maxValues = hi;
    }
    return a;
}

int Builder::indices(const std::vector<std::uint32_t>& idx) {
    std::string bytes(reinterpret_cast<const char*>(idx.data()), idx.size() * 4);
    return accessor(view(bytes, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER), TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT,
                    TINYGLTF_TYPE_SCALAR, idx.size());
}

int Builder::mesh(const std::string& name, const std::vector<tinygltf::Primitive>& prims) {
    tinygltf::Mesh me;
    me.name = name;
    me.primitives = prims;
    m.meshes.push_back(me);
    tinygltf::Node n;
    n.mesh = static_cast<int>(m.meshes.size() - 1);
    n.name = name + "_node";
    m.nodes.push_back(n);
    m.scenes[0].nodes.push_back(static_cast<int>(m.nodes.size() - 1));
    return n.mesh;
}

std::string Builder::glb() const { return write_glb(m); }

std::string write_glb(const tinygltf::Model& m) {
    tinygltf::TinyGLTF t;
    std::ostringstream os;
    if (!t.WriteGltfSceneToStream(&m, os, false, true)) throw std::runtime_error("tinygltf could not write the glb");
    return os.str();
}

std::string Builder::gltf() const {
    tinygltf::TinyGLTF t;
    std::ostringstream os;
    if (!t.WriteGltfSceneToStream(&m, os, true, false)) throw std::runtime_error("tinygltf could not write the gltf");
    return os.str();
}

tinygltf::Model load(const std::string& bytes) {
    tinygltf::TinyGLTF t;
    t.SetImageLoader(ignore_image, nullptr);
    tinygltf::Model m;
    std::string err, warn;
    bool ok;
    if (bytes.compare(0, 4, "glTF") == 0)
        ok = t.LoadBinaryFromMemory(&m, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                    static_cast<unsigned int>(bytes.size()));
    else
        ok = t.LoadASCIIFromString(&m, &err, &warn, bytes.data(), static_cast<unsigned int>(bytes.size()), "");
    if (!ok) throw std::runtime_error("tinygltf cannot read the asset: " + err);
    return m;
}

namespace {
struct Where {
    const unsigned char* base;
    std::size_t stride, esize;
    int comps, ct;
    bool normalized;
};
Where where(const tinygltf::Model& m, int acc) {
    const auto& a = m.accessors[static_cast<std::size_t>(acc)];
    const auto& v = m.bufferViews[static_cast<std::size_t>(a.bufferView)];
    const auto& b = m.buffers[static_cast<std::size_t>(v.buffer)];
    Where w;
    w.comps = tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(a.type));
    w.ct = a.componentType;
    w.esize = static_cast<std::size_t>(tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(a.componentType)) * w.comps);
    w.stride = static_cast<std::size_t>(a.ByteStride(v));
    w.base = b.data.data() + v.byteOffset + a.byteOffset;
    w.normalized = a.normalized;
    return w;
}
}  // namespace

std::vector<double> values(const tinygltf::Model& m, int acc) {
    const auto& a = m.accessors[static_cast<std::size_t>(acc)];
    Where w = where(m, acc);
    std::vector<double> out;
    int cs = tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(w.ct));
    for (std::size_t i = 0; i < a.count; ++i)
        for (int c = 0; c < w.comps; ++c) {
            const unsigned char* p = w.base + i * w.stride + static_cast<std::size_t>(c * cs);
            double v = 0;
            switch (w.ct) {
                case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; std::memcpy(&f, p, 4); v = f; break; }
                case TINYGLTF_COMPONENT_TYPE_BYTE: { std::int8_t x; std::memcpy(&x, p, 1); v = w.normalized ? std::max(x / 127.0, -1.0) : x; break; }
                case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: { v = w.normalized ? *p / 255.0 : *p; break; }
                case TINYGLTF_COMPONENT_TYPE_SHORT: { std::int16_t x; std::memcpy(&x, p, 2); v = w.normalized ? std::max(x / 32767.0, -1.0) : x; break; }
                case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { std::uint16_t x; std::memcpy(&x, p, 2); v = w.normalized ? x / 65535.0 : x; break; }
                case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { std::uint32_t x; std::memcpy(&x, p, 4); v = x; break; }
                default: break;
            }
            out.push_back(v);
        }
    return out;
}

std::vector<std::string> raw_elements(const tinygltf::Model& m, int acc) {
    const auto& a = m.accessors[static_cast<std::size_t>(acc)];
    Where w = where(m, acc);
    std::vector<std::string> out;
    for (std::size_t i = 0; i < a.count; ++i)
        out.emplace_back(reinterpret_cast<const char*>(w.base + i * w.stride), w.esize);
    return out;
}

Builder seam_asset(int nx, int ny, int split) {
    Builder b;
    auto height = [](double x, double y) { return 0.3 * std::sin(1.3 * x) * std::cos(0.9 * y) + 0.05 * x * y; };
    std::vector<tinygltf::Primitive> prims;
    for (int part = 0; part < 2; ++part) {
        int x0 = part == 0 ? 0 : split, x1 = part == 0 ? split : nx;
        int w = x1 - x0 + 1;
        std::vector<float> P, N, UV;
        for (int j = 0; j <= ny; ++j)
            for (int i = x0; i <= x1; ++i) {
                double x = i * 0.25, y = j * 0.25;
                P.insert(P.end(), {static_cast<float>(x), static_cast<float>(y), static_cast<float>(height(x, y))});
                // analytic normal of the height field
                double dx = 0.3 * 1.3 * std::cos(1.3 * x) * std::cos(0.9 * y) + 0.05 * y;
                double dy = -0.3 * 0.9 * std::sin(1.3 * x) * std::sin(0.9 * y) + 0.05 * x;
                double l = std::sqrt(dx * dx + dy * dy + 1);
                N.insert(N.end(), {static_cast<float>(-dx / l), static_cast<float>(-dy / l), static_cast<float>(1 / l)});
                UV.insert(UV.end(), {static_cast<float>(part + (i - x0) / double(w)), static_cast<float>(j / double(ny))});
            }
        std::vector<std::uint32_t> idx;
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < w - 1; ++i) {
                std::uint32_t a = static_cast<std::uint32_t>(j * w + i), c = a + static_cast<std::uint32_t>(w);
                idx.insert(idx.end(), {a, a + 1, c + 1, a, c + 1, c});
            }
        tinygltf::Primitive p;
        p.mode = TINYGLTF_MODE_TRIANGLES;
        p.attributes["POSITION"] = b.floats(P, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
        p.attributes["NORMAL"] = b.floats(N, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER);
        p.attributes["TEXCOORD_0"] = b.floats(UV, TINYGLTF_TYPE_VEC2, TINYGLTF_TARGET_ARRAY_BUFFER);
        p.indices = b.indices(idx);
        prims.push_back(p);
    }
    b.mesh("Terrain", prims);
    return b;
}

std::string corpus_dir() {
    const char* env = std::getenv("MESHMARK_CORPUS");
    std::string d = env && *env ? env : std::string(MESHMARK_SOURCE_DIR) + "/../shared/corpus";
    std::ifstream f(d + "/manifest.json");
    return f ? d : std::string();
}

}  // namespace gltf_test
