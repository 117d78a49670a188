// Embind layer of the meshmark WebAssembly module.
//
// Every function takes bytes (a JS Uint8Array arrives as std::string, copied
// into the module's heap for the call) and plain strings, and returns a plain
// JS value built here by copy: nothing the caller receives points into the
// module's memory, so nothing needs freeing. Errors never cross as C++
// exceptions: each call returns {error: {code, message}} instead, which the
// ES-module wrapper (js/meshmark.js) turns into a thrown MeshmarkError.
#include <emscripten/bind.h>
#include <emscripten/val.h>

#include <cstdint>
#include <exception>
#include <new>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "meshmark/io.hpp"
#include "meshmark/meshmark.hpp"

#if defined(MESHMARK_WASM_WITH_GLTF)
#include "meshmark/gltf.hpp"
#endif

using emscripten::val;
using json = nlohmann::json;

namespace meshmark {
namespace wasm {
namespace {

val error_value(const std::string& code, const std::string& message) {
    val e = val::object();
    e.set("code", code);
    e.set("message", message);
    val r = val::object();
    r.set("error", e);
    return r;
}

// The status as an identifier (status_name() is for people).
const char* code_name(Status s) {
    switch (s) {
        case Status::ok: return "ok";
        case Status::invalid_argument: return "invalid_argument";
        case Status::invalid_mesh: return "invalid_mesh";
        case Status::invalid_record: return "invalid_record";
        case Status::capacity: return "capacity";
        case Status::io_error: return "io_error";
        case Status::not_detected: return "not_detected";
        case Status::internal: return "internal";
    }
    return "internal";
}

// Runs f, turning every exception into an {error} value.
template <class F>
val guarded(const char* what, F&& f) {
    try {
        return f();
    } catch (const Error& e) {
        return error_value(code_name(e.code()), e.what());
    } catch (const json::exception& e) {
        return error_value("invalid_argument", std::string(what) + ": " + e.what());
    } catch (const std::bad_alloc&) {
        return error_value("internal", std::string(what) + ": out of memory");
    } catch (const std::exception& e) {
        return error_value("internal", std::string(what) + ": " + e.what());
    } catch (...) {
        return error_value("internal", std::string(what) + ": unknown error");
    }
}

val from_json_text(const std::string& text) {
    return val::global("JSON").call<val>("parse", text);
}

template <class T>
val typed_copy(const char* ctor, const T* data, std::size_t n) {
    // new Ctor(view) copies the view while the C++ buffer is still alive.
    return val::global(ctor).new_(emscripten::typed_memory_view(n, data));
}

// The format the caller names, or else the one the bytes hold.
io::Format resolve_format(const std::string& bytes, const std::string& hint) {
    if (hint.empty()) {
        io::Format f = io::sniff_format(bytes);
        if (f == io::Format::unknown)
            throw Error(Status::invalid_mesh,
                        "unrecognised input: not glTF/GLB, OBJ, PLY, OFF or STL (" +
                            std::to_string(bytes.size()) + " bytes)");
        return f;
    }
    io::Format f = io::format_named(hint);
    if (f == io::Format::unknown)
        throw Error(Status::invalid_argument, "unknown format '" + hint + "' (glb, gltf, obj, ply, off, stl)");
    return f;
}

// A mesh file's bytes through the library's document layer (the native readers).
io::Document read_document(std::string bytes, io::Format format) {
    return io::Document::read_memory(std::move(bytes), format);
}

[[noreturn]] void no_gltf() {
    throw Error(Status::invalid_argument, "this build of the module was made without glTF support");
}

Params params_from(const json& o, Params p) {
    if (!o.is_object()) return p;
    auto num = [&](const char* k, double& dst) {
        if (o.contains(k)) {
            if (!o[k].is_number()) throw Error(Status::invalid_argument, std::string("options.params.") + k + " must be a number");
            dst = o[k].get<double>();
        }
    };
    num("sigma", p.sigma);
    num("growing_fraction", p.growing_fraction);
    num("min_patch", p.min_patch);
    num("h", p.h);
    num("alpha", p.alpha);
    num("beta", p.beta);
    num("min_psnr", p.min_psnr);
    num("alpha_detect", p.alpha_detect);
    if (o.contains("max_iterations")) {
        if (!o["max_iterations"].is_number_integer())
            throw Error(Status::invalid_argument, "options.params.max_iterations must be an integer");
        p.max_iterations = o["max_iterations"].get<int>();
    }
    if (o.contains("deformation")) {
        const json& d = o["deformation"];
        if (d == "superposed") p.deformation = Deformation::superposed;
        else if (d == "joint") p.deformation = Deformation::joint;
        else throw Error(Status::invalid_argument, "options.params.deformation must be \"superposed\" or \"joint\"");
    }
    return p;
}

json analysis_summary(const Analysis& a) {
    json j;
    j["vertices"] = a.vertex_count;
    j["faces"] = a.face_count;
    j["welded_vertices"] = a.welded_vertex_count;
    j["used_faces"] = a.used_face_count;
    j["components"] = a.components;
    j["boundary_edges"] = a.boundary_edges;
    j["nonmanifold_edges"] = a.nonmanifold_edges;
    j["capacity"] = a.capacity;
    json ps = json::array();
    for (const auto& p : a.patches) {
        ps.push_back({{"vertices", p.vertices.size()}, {"salient", p.salient}, {"area", p.area},
                      {"representative", p.representative}});
    }
    j["patches"] = ps;
    j["warnings"] = a.warnings;
    return j;
}

// ------------------------------------------------------------------ API

val version() { return val(std::string(MESHMARK_VERSION_STRING)); }

val sniff(std::string bytes) { return val(io::format_name(io::sniff_format(bytes))); }

// alpha: the detector's threshold (DetectOptions::alpha), never the record's.
val detect(std::string bytes, std::string record_json, std::string format, double alpha) {
    return guarded("detect", [&]() -> val {
        DetectOptions options;
        options.alpha = alpha;
        io::Format f = resolve_format(bytes, format);
        if (io::is_asset_format(f)) {
#if defined(MESHMARK_WASM_WITH_GLTF)
            return from_json_text(gltf::detect_memory(bytes.data(), bytes.size(), record_json, options).to_json());
#else
            no_gltf();
#endif
        }
        io::Document doc = read_document(std::move(bytes), f);
        Record rec = Record::from_json(record_json);
        Report rep = meshmark::detect(doc.mesh(), rec, options);
        return from_json_text(rep.to_json());
    });
}

val info(std::string bytes, std::string format) {
    return guarded("info", [&]() -> val {
        io::Format f = resolve_format(bytes, format);
        if (io::is_asset_format(f)) {
#if defined(MESHMARK_WASM_WITH_GLTF)
            return from_json_text(gltf::info_memory(bytes.data(), bytes.size()).to_json());
#else
            no_gltf();
#endif
        }
        io::Document doc = read_document(std::move(bytes), f);
        json j = analysis_summary(analyze(doc.mesh()));
        j["format"] = io::format_name(f);
        return from_json_text(j.dump());
    });
}

val embed(std::string bytes, std::string options_json, std::string format) {
    return guarded("embed", [&]() -> val {
        io::Format f = resolve_format(bytes, format);
        json o = options_json.empty() ? json::object() : json::parse(options_json);
        if (!o.is_object()) throw Error(Status::invalid_argument, "embed options must be an object");
        EmbedOptions eo;
        if (o.contains("bits") && !o["bits"].is_null()) {
            if (!o["bits"].is_string()) throw Error(Status::invalid_argument, "options.bits must be a string of 0/1");
            eo.bits = o["bits"].get<std::string>();
        }
        if (o.contains("nbits")) {
            if (!o["nbits"].is_number_integer()) throw Error(Status::invalid_argument, "options.nbits must be an integer");
            eo.nbits = o["nbits"].get<int>();
        }
        if (o.contains("seed") && !o["seed"].is_null()) {
            // a decimal string (64-bit seeds do not fit a JS number) or a safe integer
            const json& s = o["seed"];
            if (s.is_string()) {
                const std::string t = s.get<std::string>();
                if (t.empty() || t.find_first_not_of("0123456789") != std::string::npos || t.size() > 20)
                    throw Error(Status::invalid_argument, "options.seed must be a decimal integer, got '" + t + "'");
                eo.seed = std::stoull(t);
            } else if (s.is_number_unsigned()) {
                eo.seed = s.get<std::uint64_t>();
            } else {
                throw Error(Status::invalid_argument, "options.seed must be a non-negative integer or decimal string");
            }
        }
        if (o.contains("params")) eo.params = params_from(o["params"], eo.params);
        if (o.contains("target_psnr") && !o["target_psnr"].is_null()) {
            if (!o["target_psnr"].is_number()) throw Error(Status::invalid_argument, "options.target_psnr must be a number (dB)");
            eo.target_psnr = o["target_psnr"].get<double>();
        }
        if (o.contains("global_layer") && !o["global_layer"].is_null()) {
            if (!o["global_layer"].is_boolean()) throw Error(Status::invalid_argument, "options.global_layer must be a boolean");
            eo.global_layer = o["global_layer"].get<bool>();
        }

        if (io::is_asset_format(f)) {
#if defined(MESHMARK_WASM_WITH_GLTF)
            gltf::AssetEmbedOptions ao;
            ao.embed = eo;
            if (o.contains("draco_qp")) {
                if (!o["draco_qp"].is_number_integer()) throw Error(Status::invalid_argument, "options.draco_qp must be an integer");
                ao.write.draco_qp = o["draco_qp"].get<int>();
            }
            if (o.contains("no_draco")) {
                if (!o["no_draco"].is_boolean()) throw Error(Status::invalid_argument, "options.no_draco must be a boolean");
                ao.write.no_draco = o["no_draco"].get<bool>();
            }
            if (o.contains("whole_asset")) {
                if (!o["whole_asset"].is_boolean()) throw Error(Status::invalid_argument, "options.whole_asset must be a boolean");
                ao.whole_asset = o["whole_asset"].get<bool>();
            }
            gltf::AssetEmbedResult ar = gltf::embed_memory(bytes.data(), bytes.size(), ao,
                                                           f == io::Format::gltf ? gltf::Format::gltf : gltf::Format::glb);
            val r = val::object();
            r.set("bytes", typed_copy("Uint8Array", reinterpret_cast<const std::uint8_t*>(ar.output.data()), ar.output.size()));
            r.set("record", ar.record_json);
            r.set("summary", from_json_text(ar.summary_json.empty() ? std::string("{}") : ar.summary_json));
            return r;
#else
            no_gltf();
#endif
        }
        io::Document doc = read_document(std::move(bytes), f);
        EmbedResult er = meshmark::embed(doc.mesh(), eo);
        std::string out_bytes = doc.encode(f, er.positions.data());
        json summary;
        summary["format"] = io::format_name(f);
        summary["psnr"] = er.psnr;
        summary["iterations"] = er.iterations;
        summary["bits"] = er.record.bits;
        summary["seed"] = std::to_string(er.record.seed);
        summary["warnings"] = er.warnings;
        val r = val::object();
        r.set("bytes", typed_copy("Uint8Array", reinterpret_cast<const std::uint8_t*>(out_bytes.data()), out_bytes.size()));
        r.set("record", er.record.to_json());
        r.set("summary", from_json_text(summary.dump()));
        return r;
    });
}

val analyze_mesh_value(const Mesh& mesh, const std::string& name, int index, const Params& params) {
    Analysis a = analyze(mesh, params);
    std::vector<float> pos(mesh.positions.begin(), mesh.positions.end());
    val m = val::object();
    m.set("index", index);
    m.set("name", name);
    m.set("positions", typed_copy("Float32Array", pos.data(), pos.size()));
    m.set("faces", typed_copy("Uint32Array", mesh.faces.data(), mesh.faces.size()));
    std::vector<std::int32_t> labels(a.patch_label.begin(), a.patch_label.end());
    m.set("labels", typed_copy("Int32Array", labels.data(), labels.size()));
    m.set("curvature", typed_copy("Float64Array", a.curvature.data(), a.curvature.size()));
    m.set("summary", from_json_text(analysis_summary(a).dump()));
    return m;
}

val analyze_bytes(std::string bytes, std::string format) {
    return guarded("analyze", [&]() -> val {
        io::Format f = resolve_format(bytes, format);
        val meshes = val::array();
        if (io::is_asset_format(f)) {
#if defined(MESHMARK_WASM_WITH_GLTF)
            gltf::Asset asset = gltf::Asset::read_memory(bytes.data(), bytes.size());
            for (const gltf::MeshPart& part : asset.meshes()) {
                if (!part.unusable.empty() || part.surface.face_count() == 0) {
                    val m = val::object();
                    m.set("index", part.mesh_index);
                    m.set("name", part.name);
                    m.set("unusable", part.unusable.empty() ? std::string("no triangles") : part.unusable);
                    meshes.call<void>("push", m);
                    continue;
                }
                try {
                    meshes.call<void>("push", analyze_mesh_value(part.surface, part.name, part.mesh_index, Params()));
                } catch (const Error& e) {  // one unusable mesh does not hide the others
                    val m = val::object();
                    m.set("index", part.mesh_index);
                    m.set("name", part.name);
                    m.set("unusable", std::string(e.what()));
                    meshes.call<void>("push", m);
                }
            }
#else
            no_gltf();
#endif
        } else {
            io::Document doc = read_document(std::move(bytes), f);
            meshes.call<void>("push", analyze_mesh_value(doc.mesh(), "", 0, Params()));
        }
        val r = val::object();
        r.set("format", io::format_name(f));
        r.set("meshes", meshes);
        return r;
    });
}

val has_gltf() {
#if defined(MESHMARK_WASM_WITH_GLTF)
    return val(true);
#else
    return val(false);
#endif
}

// The library's diagnostics to a JS function (one string each); null or
// undefined turns them off. The module runs on the caller's thread, so the
// function is called synchronously, inside the call that logs.
void set_log_callback(val fn) {
    if (fn.isNull() || fn.isUndefined()) {
        meshmark::set_log_callback(nullptr);
        return;
    }
    auto holder = std::make_shared<val>(fn);
    meshmark::set_log_callback([holder](const std::string& message) { (*holder)(message); });
}

}  // namespace
}  // namespace wasm
}  // namespace meshmark

EMSCRIPTEN_BINDINGS(meshmark) {
    using namespace meshmark::wasm;
    emscripten::function("version", &version);
    emscripten::function("hasGltf", &has_gltf);
    emscripten::function("sniff", &sniff);
    emscripten::function("detect", &detect);
    emscripten::function("info", &info);
    emscripten::function("embed", &embed);
    emscripten::function("analyze", &analyze_bytes);
    emscripten::function("setLogCallback", &set_log_callback);
}
