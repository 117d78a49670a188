// meshmark._core glTF part: binds meshmark/gltf.hpp (assets, asset records).
// Compiled only when libmeshmark is built with glTF support.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "meshmark/gltf.hpp"
#include "meshmark/meshmark.hpp"

#include "arrays.hpp"

namespace py = pybind11;
namespace gltf = meshmark::gltf;
using meshmark_py::faces_array;
using meshmark_py::positions_array;

namespace {

gltf::Format format_of(const std::string& name) {
    if (name == "glb") return gltf::Format::glb;
    if (name == "gltf") return gltf::Format::gltf;
    throw meshmark::Error(meshmark::Status::invalid_argument, "format must be 'glb' or 'gltf', got '" + name + "'");
}

std::string bytes_of(const py::object& data) {
    if (py::isinstance<py::bytes>(data)) return data.cast<std::string>();
    // bytearray, memoryview, numpy uint8 ...: through the buffer protocol
    py::buffer_info info = py::reinterpret_borrow<py::buffer>(data).request();
    return std::string(static_cast<const char*>(info.ptr), static_cast<std::size_t>(info.size * info.itemsize));
}

// Positions per mesh: None or an empty list leaves a mesh unchanged; else a
// C-contiguous float64 (n, 3) array with the mesh's welded vertex count.
std::vector<std::vector<double>> positions_list(const gltf::Asset& asset, const py::list& positions) {
    const auto& meshes = asset.meshes();
    if (positions.size() > meshes.size())
        throw meshmark::Error(meshmark::Status::invalid_argument,
                              "positions has " + std::to_string(positions.size()) + " entries but the asset has " +
                                  std::to_string(meshes.size()) + " meshes");
    std::vector<std::vector<double>> out(positions.size());
    for (std::size_t k = 0; k < positions.size(); ++k) {
        py::object item = positions[k];
        if (item.is_none()) continue;
        py::array a = py::array::ensure(item);
        if (!a || !a.dtype().is(py::dtype::of<double>()) || a.ndim() != 2 || a.shape(1) != 3 ||
            !(a.flags() & py::array::c_style))
            throw meshmark::Error(meshmark::Status::invalid_argument,
                                  "positions[" + std::to_string(k) + "] must be a C-contiguous float64 (n, 3) array");
        if (a.shape(0) == 0) continue;
        if (static_cast<std::size_t>(a.shape(0)) != meshes[k].surface.vertex_count())
            throw meshmark::Error(meshmark::Status::invalid_argument,
                                  "positions[" + std::to_string(k) + "] has " + std::to_string(a.shape(0)) +
                                      " vertices, mesh " + std::to_string(k) + " has " +
                                      std::to_string(meshes[k].surface.vertex_count()));
        out[k].resize(static_cast<std::size_t>(a.shape(0)) * 3);
        std::memcpy(out[k].data(), a.data(), out[k].size() * sizeof(double));
    }
    return out;
}

py::dict part_dict(const gltf::MeshPart& p) {
    py::dict d;
    d["mesh"] = p.mesh_index;
    d["name"] = p.name;
    d["vertices"] = positions_array(p.surface.positions);
    d["faces"] = faces_array(p.surface.faces);
    d["stored_vertices"] = p.stored_vertices;
    d["primitive_vertices"] = p.primitive_vertices;
    d["draco"] = p.draco;
    d["quantized"] = p.quantized;
    d["skinned"] = p.skinned;
    d["morph_targets"] = p.morph_targets;
    d["draco_position_bits"] = p.draco_position_bits;
    py::list prims;
    for (const auto& q : p.primitives) {
        py::dict e;
        e["index"] = q.index;
        e["mode"] = q.mode;
        e["draco"] = q.draco;
        e["used"] = q.used;
        e["vertices"] = q.vertices;
        e["triangles"] = q.triangles;
        e["note"] = q.note;
        prims.append(e);
    }
    d["primitives"] = prims;
    d["unusable"] = p.unusable;
    return d;
}

py::dict stats_dict(const gltf::WriteStats& s) {
    py::dict d;
    d["positions_written"] = s.positions_written;
    d["normals_updated"] = s.normals_updated;
    d["tangents_updated"] = s.tangents_updated;
    d["draco_reencoded"] = s.draco_reencoded;
    d["draco_decompressed"] = s.draco_decompressed;
    return d;
}

py::dict embed_result_dict(const gltf::AssetEmbedResult& r, bool with_output) {
    py::dict d;
    d["record_json"] = r.record_json;
    d["summary_json"] = r.summary_json;
    py::list meshes;
    for (const auto& m : r.meshes) {
        py::dict e;
        e["mesh"] = m.mesh;
        e["name"] = m.name;
        e["stored_vertices"] = m.stored_vertices;
        e["welded_vertices"] = m.welded_vertices;
        e["faces"] = m.faces;
        e["capacity"] = m.capacity;
        e["marked"] = m.marked;
        e["reason"] = m.reason;
        e["psnr"] = m.psnr;
        e["verify_ber"] = m.verify_ber;
        e["verify_p_value"] = m.verify_p_value;
        meshes.append(e);
    }
    d["meshes"] = meshes;
    d["whole_asset"] = r.whole_asset;
    d["psnr"] = r.psnr;
    d["capacity"] = r.capacity;
    d["stats"] = stats_dict(r.stats);
    if (with_output) d["output"] = py::bytes(r.output);
    return d;
}

// Each record mesh's entry as in the report's to_json, with its reading as a
// Report object (entry["report"].detected).
py::list asset_report_meshes(const gltf::AssetReport& r) {
    py::list entries = meshmark_py::from_json(r.to_json())["meshes"];
    for (std::size_t k = 0; k < r.meshes.size() && k < entries.size(); ++k)
        entries[k]["report"] = py::cast(r.meshes[k].report);
    return entries;
}

gltf::AssetEmbedOptions embed_options(const std::string& bits, int nbits, std::uint64_t seed,
                                      const meshmark::Params& params, int draco_qp, bool no_draco, bool verify,
                                      double target_psnr, bool whole_asset) {
    gltf::AssetEmbedOptions o;
    o.whole_asset = whole_asset;
    o.embed.bits = bits;
    o.embed.nbits = nbits;
    o.embed.seed = seed;
    o.embed.params = params;
    o.embed.target_psnr = target_psnr;
    o.write.draco_qp = draco_qp;
    o.write.no_draco = no_draco;
    o.verify = verify;
    return o;
}

}  // namespace

void bind_gltf(py::module_& m) {
    py::class_<gltf::Asset>(m, "GltfAsset")
        .def_static(
            "read_file",
            [](const std::filesystem::path& path) {
                py::gil_scoped_release nogil;
                return gltf::Asset::read_file(path.string());
            },
            py::arg("path"))
        .def_static(
            "read_memory",
            [](const py::object& data) {
                std::string bytes = bytes_of(data);
                py::gil_scoped_release nogil;
                return gltf::Asset::read_memory(bytes.data(), bytes.size());
            },
            py::arg("data"))
        .def_property_readonly("meshes",
                               [](const gltf::Asset& a) {
                                   py::list l;
                                   for (const auto& p : a.meshes()) l.append(part_dict(p));
                                   return l;
                               })
        .def_property_readonly("mesh_count", [](const gltf::Asset& a) { return a.meshes().size(); })
        .def("mesh_vertices",
             [](const gltf::Asset& a, std::size_t k) { return positions_array(a.meshes().at(k).surface.positions); })
        .def("mesh_faces", [](const gltf::Asset& a, std::size_t k) { return faces_array(a.meshes().at(k).surface.faces); })
        .def_property_readonly("had_draco", &gltf::Asset::had_draco)
        .def(
            "encode",
            [](const gltf::Asset& a, const py::list& positions, const std::string& format, int draco_qp,
               bool no_draco) {
                auto pos = positions_list(a, positions);
                gltf::WriteOptions wo;
                wo.draco_qp = draco_qp;
                wo.no_draco = no_draco;
                gltf::Format f = format_of(format);
                std::string out;
                {
                    py::gil_scoped_release nogil;
                    out = a.encode(pos, f, wo);
                }
                return py::bytes(out);
            },
            py::arg("positions"), py::arg("format") = "glb", py::arg("draco_qp") = 0, py::arg("no_draco") = false)
        .def(
            "write_file",
            [](const gltf::Asset& a, const std::filesystem::path& path, const py::list& positions, int draco_qp,
               bool no_draco) {
                auto pos = positions_list(a, positions);
                gltf::WriteOptions wo;
                wo.draco_qp = draco_qp;
                wo.no_draco = no_draco;
                gltf::WriteStats stats;
                {
                    py::gil_scoped_release nogil;
                    a.write_file(path.string(), pos, wo, &stats);
                }
                return stats_dict(stats);
            },
            py::arg("path"), py::arg("positions"), py::arg("draco_qp") = 0, py::arg("no_draco") = false)
        .def(
            "encode_files",
            [](const gltf::Asset& a, const std::filesystem::path& path, const py::list& positions) {
                auto pos = positions_list(a, positions);
                std::vector<std::pair<std::string, std::string>> files;
                {
                    py::gil_scoped_release nogil;
                    files = a.encode_files(path.string(), pos);
                }
                py::list l;
                for (const auto& f : files) l.append(py::make_tuple(f.first, py::bytes(f.second)));
                return l;
            },
            py::arg("path"), py::arg("positions"), "What write_file writes: [(path, bytes)], side .bin files first.")
        .def_property_readonly("source_files", &gltf::Asset::source_files);

    py::class_<gltf::AssetReport>(m, "AssetReport")
        .def_readonly("signer", &gltf::AssetReport::signer)
        .def_readonly("detected", &gltf::AssetReport::detected)
        .def_property_readonly("verdict", [](const gltf::AssetReport& r) { return r.overall.verdict; })
        .def_readonly("overall", &gltf::AssetReport::overall)
        // the asset's reading, named as in a mesh's Report
        .def_property_readonly("bits", [](const gltf::AssetReport& r) { return r.overall.bits; })
        .def_property_readonly("expected_bits", [](const gltf::AssetReport& r) { return r.overall.expected_bits; })
        .def_property_readonly("ber", [](const gltf::AssetReport& r) { return r.overall.ber; })
        .def_property_readonly("ber_read", [](const gltf::AssetReport& r) { return r.overall.ber_read; })
        .def_property_readonly("p_value", [](const gltf::AssetReport& r) { return r.overall.p_value; })
        .def_readonly("tests", &gltf::AssetReport::tests)
        .def_readonly("alpha", &gltf::AssetReport::alpha)
        .def_readonly("independent", &gltf::AssetReport::independent)
        .def_property_readonly("meshes", &asset_report_meshes)
        .def("to_json", &gltf::AssetReport::to_json)
        .def("__repr__", [](const gltf::AssetReport& r) {
            return std::string("<meshmark.AssetReport verdict='") + r.overall.verdict + "' detected=" + (r.detected ? "True" : "False") +
                   " meshes=" + std::to_string(r.meshes.size()) + " bits='" + r.overall.bits + "'>";
        });

    m.def("gltf_handles", [](const std::filesystem::path& p) { return gltf::handles(p.string()); }, py::arg("path"));
    m.def("gltf_is_asset_record", &gltf::is_asset_record, py::arg("json_text"));

    m.def(
        "gltf_embed_file",
        [](const std::filesystem::path& in, const std::filesystem::path& out, const std::string& bits, int nbits,
           std::uint64_t seed, const meshmark::Params& params, int draco_qp, bool no_draco, bool verify,
           double target_psnr, const std::string& record_path, bool overwrite, bool whole_asset) {
            auto o = embed_options(bits, nbits, seed, params, draco_qp, no_draco, verify, target_psnr, whole_asset);
            o.record_path = record_path;
            o.write.overwrite = overwrite;
            gltf::AssetEmbedResult r;
            {
                py::gil_scoped_release nogil;
                r = gltf::embed_file(in.string(), out.string(), o);
            }
            return embed_result_dict(r, false);
        },
        py::arg("input"), py::arg("output"), py::arg("bits"), py::arg("nbits"), py::arg("seed"), py::arg("params"),
        py::arg("draco_qp") = 0, py::arg("no_draco") = false, py::arg("verify") = true, py::arg("target_psnr") = 0.0,
        py::arg("record_path") = "", py::arg("overwrite") = true, py::arg("whole_asset") = false);
    m.def(
        "gltf_embed_memory",
        [](const py::object& data, const std::string& format, const std::string& bits, int nbits, std::uint64_t seed,
           const meshmark::Params& params, int draco_qp, bool no_draco, bool verify, double target_psnr,
           bool whole_asset) {
            std::string bytes = bytes_of(data);
            auto o = embed_options(bits, nbits, seed, params, draco_qp, no_draco, verify, target_psnr, whole_asset);
            gltf::Format f = format_of(format);
            gltf::AssetEmbedResult r;
            {
                py::gil_scoped_release nogil;
                r = gltf::embed_memory(bytes.data(), bytes.size(), o, f);
            }
            return embed_result_dict(r, true);
        },
        py::arg("data"), py::arg("format"), py::arg("bits"), py::arg("nbits"), py::arg("seed"), py::arg("params"),
        py::arg("draco_qp") = 0, py::arg("no_draco") = false, py::arg("verify") = true, py::arg("target_psnr") = 0.0,
        py::arg("whole_asset") = false);

    m.def(
        "gltf_detect_file",
        [](const std::filesystem::path& path, const std::string& record_json, double alpha) {
            meshmark::DetectOptions options;
            options.alpha = alpha;
            py::gil_scoped_release nogil;
            return gltf::detect_file(path.string(), record_json, gltf::ReadOptions(), options);
        },
        py::arg("path"), py::arg("record_json"), py::arg("alpha") = meshmark::DetectOptions().alpha);
    m.def(
        "gltf_detect_memory",
        [](const py::object& data, const std::string& record_json, double alpha) {
            std::string bytes = bytes_of(data);
            meshmark::DetectOptions options;
            options.alpha = alpha;
            py::gil_scoped_release nogil;
            return gltf::detect_memory(bytes.data(), bytes.size(), record_json, options);
        },
        py::arg("data"), py::arg("record_json"), py::arg("alpha") = meshmark::DetectOptions().alpha);

    m.def(
        "gltf_detect_surface",
        [](const py::array_t<double, py::array::c_style>& positions,
           const py::array_t<std::uint32_t, py::array::c_style>& faces, const std::string& record_json,
           double alpha) {
            meshmark::Mesh mesh;
            mesh.positions.assign(positions.data(), positions.data() + positions.size());
            mesh.faces.assign(faces.data(), faces.data() + faces.size());
            meshmark::DetectOptions options;
            options.alpha = alpha;
            py::gil_scoped_release nogil;
            return gltf::detect_surface(mesh, record_json, options);
        },
        py::arg("positions"), py::arg("faces"), py::arg("record_json"), py::arg("alpha") = meshmark::DetectOptions().alpha);

    m.def(
        "gltf_recover_file",
        [](const std::filesystem::path& in, const std::filesystem::path& out, const std::string& record_json) {
            py::gil_scoped_release nogil;
            return gltf::recover_file(in.string(), out.string(), record_json).report;
        },
        py::arg("input"), py::arg("output"), py::arg("record_json"));
    m.def(
        "gltf_recover_memory",
        [](const py::object& data, const std::string& record_json, const std::string& format) {
            std::string bytes = bytes_of(data);
            gltf::Format f = format_of(format);
            gltf::AssetRecoverResult r;
            {
                py::gil_scoped_release nogil;
                r = gltf::recover_memory(bytes.data(), bytes.size(), record_json, f);
            }
            return py::make_tuple(py::bytes(r.output), std::move(r.report));
        },
        py::arg("data"), py::arg("record_json"), py::arg("format") = "glb");

    // The asset's JSON (as the CLI's inspect --json writes it) and its text.
    auto info_to_py = [](const gltf::AssetInfo& a) {
        std::string text = a.to_json();
        py::object d = meshmark_py::from_json(text);
        d["json"] = text;
        return d;
    };
    m.def(
        "gltf_info_file",
        [info_to_py](const std::filesystem::path& path, const meshmark::Params& params) {
            gltf::AssetInfo a;
            {
                py::gil_scoped_release nogil;
                a = gltf::info_file(path.string(), params);
            }
            return info_to_py(a);
        },
        py::arg("path"), py::arg("params"));
    m.def(
        "gltf_info_memory",
        [info_to_py](const py::object& data, const meshmark::Params& params) {
            std::string bytes = bytes_of(data);
            gltf::AssetInfo a;
            {
                py::gil_scoped_release nogil;
                a = gltf::info_memory(bytes.data(), bytes.size(), params);
            }
            return info_to_py(a);
        },
        py::arg("data"), py::arg("params"));
}
