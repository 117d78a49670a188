// meshmark._core: the pybind11 layer over the C++ API (meshmark.hpp, io.hpp).
//
// This layer is thin on purpose. The pure-Python package (meshmark/) turns
// what users pass (lists, any int dtype, trimesh objects) into the two array
// types accepted here: C-contiguous float64 (n, 3) positions and C-contiguous
// uint32 (f, 3) faces. This file checks them again (a direct caller of _core
// gets a clear error too), copies them into C++ vectors while it holds the
// GIL, then releases the GIL for the computation.
//
// meshmark::Error is translated into the exception classes of
// meshmark/_errors.py (Error and its subclasses, chosen by the Status code).

#include <memory>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <signal.h>

#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "meshmark/io.hpp"
#include "meshmark/output.hpp"
#include "meshmark/limits.hpp"
#include "meshmark/meshmark.hpp"
#include "meshmark/signing.hpp"
#include "meshmark/version.h"

#include "arrays.hpp"

#if defined(MESHMARK_PY_HAVE_CLI)
#include "cli_main.h"
#endif
#if defined(MESHMARK_PY_HAVE_GLTF)
void bind_gltf(pybind11::module_& m);  // gltf_bindings.cpp
#endif

namespace py = pybind11;
using meshmark::Error;
using meshmark::Status;
using meshmark_py::faces_array;
using meshmark_py::positions_array;
using meshmark_py::vector_array;

namespace {

// SIGTERM in a worker: the core's in-flight output files removed, then the
// default action (the handler runs even while the core holds the thread).
void remove_outputs_and_end(int sig) {
    meshmark::io::remove_pending_outputs();
    std::signal(sig, SIG_DFL);
    std::raise(sig);
}

void remove_outputs_on_sigterm() {
    struct sigaction sa;
    std::memset(&sa, 0, sizeof sa);
    sigemptyset(&sa.sa_mask);
    sa.sa_handler = remove_outputs_and_end;
    sigaction(SIGTERM, &sa, nullptr);
}

// ------------------------------------------------------------ array checks

[[noreturn]] void bad_argument(const std::string& message) {
    throw Error(Status::invalid_argument, message);
}

std::string shape_string(const py::array& a) {
    std::ostringstream s;
    s << "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) {
        if (i) s << ", ";
        s << a.shape(i);
    }
    if (a.ndim() == 1) s << ",";
    s << ")";
    return s.str();
}

std::string dtype_string(const py::array& a) {
    return py::str(a.dtype()).cast<std::string>();
}

// Checks an (n, 3) C-contiguous array of T; `what` names it in messages.
template <typename T>
void check_n3(const py::array& a, const char* what, const char* dtype_name) {
    if (!a.dtype().is(py::dtype::of<T>()))
        bad_argument(std::string(what) + " must have dtype " + dtype_name + ", got " + dtype_string(a));
    if (a.ndim() != 2 || a.shape(1) != 3)
        bad_argument(std::string(what) + " must have shape (n, 3), got " + shape_string(a));
    if (!(a.flags() & py::array::c_style))
        bad_argument(std::string(what) + " must be C-contiguous");
}

std::vector<double> copy_positions(const py::array& a, const char* what = "vertices") {
    check_n3<double>(a, what, "float64");
    std::vector<double> out(static_cast<std::size_t>(a.shape(0)) * 3);
    if (!out.empty()) std::memcpy(out.data(), a.data(), out.size() * sizeof(double));
    return out;
}

std::vector<std::uint32_t> copy_faces(const py::array& a) {
    check_n3<std::uint32_t>(a, "faces", "uint32");
    std::vector<std::uint32_t> out(static_cast<std::size_t>(a.shape(0)) * 3);
    if (!out.empty()) std::memcpy(out.data(), a.data(), out.size() * sizeof(std::uint32_t));
    return out;
}

meshmark::Mesh copy_mesh(const py::array& positions, const py::array& faces) {
    meshmark::Mesh m;
    m.positions = copy_positions(positions);
    m.faces = copy_faces(faces);
    return m;
}

// ------------------------------------------------------------ dict views

py::dict params_dict(const meshmark::Params& p) {
    py::dict d;
    d["sigma"] = p.sigma;
    d["growing_fraction"] = p.growing_fraction;
    d["min_patch"] = p.min_patch;
    d["h"] = p.h;
    d["alpha"] = p.alpha;
    d["beta"] = p.beta;
    d["max_iterations"] = p.max_iterations;
    d["min_psnr"] = p.min_psnr;
    d["alpha_detect"] = p.alpha_detect;
    d["deformation"] = p.deformation == meshmark::Deformation::joint ? "joint" : "superposed";
    return d;
}

py::dict patch_dict(const meshmark::Patch& p) {
    py::dict d;
    d["vertices"] = vector_array(p.vertices);
    d["salient"] = p.salient;
    d["area"] = p.area;
    d["representative"] = p.representative;
    return d;
}

// A report's per-carrier readings, as in its to_json.
py::object report_per_patch(const meshmark::Report& r) { return meshmark_py::from_json(r.to_json())["per_patch"]; }

py::object report_dict(const meshmark::Report& r) { return meshmark_py::from_json(r.to_json()); }

// ------------------------------------------------------------ errors

// meshmark._errors._from_status(code, message) -> exception instance.
// Kept alive for the life of the process (never destroyed: no Python calls
// from static destructors at interpreter exit).
PyObject* g_make_error = nullptr;

void translate_exceptions(std::exception_ptr p) {
    try {
        if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
        if (!g_make_error) {
            PyErr_SetString(PyExc_RuntimeError, e.what());
            return;
        }
        py::object exc = py::reinterpret_borrow<py::object>(g_make_error)(static_cast<int>(e.code()), e.what());
        PyErr_SetObject(reinterpret_cast<PyObject*>(Py_TYPE(exc.ptr())), exc.ptr());
    }
}

// ------------------------------------------------------------ the calls

py::tuple py_embed(const py::array& positions, const py::array& faces, const std::string& bits, int nbits,
                   std::uint64_t seed, const meshmark::Params& params, int carriers, double target_psnr,
                   const std::vector<long>& avoid_centres, bool global_layer, const std::string& signing_key) {
    meshmark::Mesh mesh = copy_mesh(positions, faces);
    meshmark::EmbedOptions options;
    if (!signing_key.empty()) {
        options.sign = true;
        options.signing_key = meshmark::signing_key_from_text(signing_key);
    }
    options.avoid_centres = avoid_centres;
    options.bits = bits;
    options.nbits = nbits;
    options.seed = seed;
    options.params = params;
    options.carriers = carriers;
    options.target_psnr = target_psnr;
    options.global_layer = global_layer;
    meshmark::EmbedResult result;
    {
        py::gil_scoped_release nogil;
        result = meshmark::embed(mesh, options);
    }
    return py::make_tuple(positions_array(result.positions), std::move(result.record), result.psnr,
                          result.iterations, result.warnings);
}

meshmark::Report py_detect(const py::array& positions, const py::array& faces, const meshmark::Record& record,
                           double alpha) {
    meshmark::Mesh mesh = copy_mesh(positions, faces);
    meshmark::Record rec = record;  // copy: the Python object may change once the GIL is gone
    meshmark::DetectOptions options;
    options.alpha = alpha;
    py::gil_scoped_release nogil;
    return meshmark::detect(mesh, rec, options);
}

py::tuple py_recover(const py::array& positions, const py::array& faces, const meshmark::Record& record, double alpha) {
    meshmark::Mesh mesh = copy_mesh(positions, faces);
    meshmark::Record rec = record;
    meshmark::RecoverResult result;
    meshmark::DetectOptions options;
    options.alpha = alpha;
    {
        py::gil_scoped_release nogil;
        result = meshmark::recover(mesh, rec, options);
    }
    return py::make_tuple(positions_array(result.positions), std::move(result.report));
}

meshmark::Analysis py_analyze(const py::array& positions, const py::array& faces, const meshmark::Params& params) {
    meshmark::Mesh mesh = copy_mesh(positions, faces);
    meshmark::Params p = params;
    py::gil_scoped_release nogil;
    return meshmark::analyze(mesh, p);
}

double py_psnr(const py::array& original, const py::array& faces, const py::array& other) {
    meshmark::Mesh mesh = copy_mesh(original, faces);
    std::vector<double> b = copy_positions(other, "other vertices");
    if (b.size() != mesh.positions.size())
        bad_argument("the two vertex arrays differ in shape: " + shape_string(original) + " and " +
                     shape_string(other));
    py::gil_scoped_release nogil;
    return meshmark::psnr(mesh, b.data());
}

// The library's diagnostics to a Python callable, called with the GIL held
// from whichever thread logs (the core runs with the GIL released). An
// exception it raises is reported as unraisable, never thrown into the core.
void set_log_callback(py::object callback) {
    if (callback.is_none()) {
        meshmark::set_log_callback(nullptr);
        return;
    }
    if (!PyCallable_Check(callback.ptr())) throw py::type_error("set_log_callback: callback must be callable or None");
    std::shared_ptr<py::object> held(new py::object(std::move(callback)), [](py::object* o) {
        py::gil_scoped_acquire gil;
        delete o;
    });
    meshmark::set_log_callback([held](const std::string& message) {
        py::gil_scoped_acquire gil;
        try {
            (*held)(message);
        } catch (py::error_already_set& e) {
            e.discard_as_unraisable("meshmark log callback");
        }
    });
}

#if defined(MESHMARK_PY_HAVE_CLI)
int py_cli_main(const std::vector<std::string>& args) {
    std::vector<std::string> owned = args;
    if (owned.empty()) owned.emplace_back("meshmark");
    std::vector<char*> argv;
    argv.reserve(owned.size() + 1);
    for (auto& s : owned) argv.push_back(&s[0]);
    argv.push_back(nullptr);
    int rc;
    {
        py::gil_scoped_release nogil;
        rc = meshmark_cli_main(static_cast<int>(owned.size()), argv.data());
        std::cout.flush();
        std::cerr.flush();
        std::fflush(stdout);
        std::fflush(stderr);
    }
    return rc;
}
#endif

}  // namespace

PYBIND11_MODULE(_core, m) {
    m.doc() = "meshmark's C++ core (use the meshmark package, not this module)";
    m.attr("__version__") = MESHMARK_VERSION_STRING;
    m.attr("version_info") = py::make_tuple(MESHMARK_VERSION_MAJOR, MESHMARK_VERSION_MINOR, MESHMARK_VERSION_PATCH);

    // Exceptions come from the pure-Python package.
    {
        py::module_ errors = py::module_::import("meshmark._errors");
        g_make_error = py::object(errors.attr("_from_status")).release().ptr();
        py::register_exception_translator(&translate_exceptions);
    }

    // Input limits (meshmark/limits.hpp), process-wide: 0 keeps a default.
    m.def("set_limits",
          [](std::uint64_t max_file_bytes, std::uint64_t max_vertices, std::uint64_t max_faces,
             std::uint32_t max_polygon_vertices, std::uint32_t max_vertex_faces, std::uint32_t max_json_depth,
             std::uint64_t max_record_bytes, std::uint32_t max_record_patches) {
              meshmark::Limits l;
              l.max_file_bytes = max_file_bytes;
              l.max_vertices = max_vertices;
              l.max_faces = max_faces;
              l.max_polygon_vertices = max_polygon_vertices;
              l.max_vertex_faces = max_vertex_faces;
              l.max_json_depth = max_json_depth;
              l.max_record_bytes = max_record_bytes;
              l.max_record_patches = max_record_patches;
              meshmark::set_limits(l);
          },
          py::arg("max_file_bytes") = 0, py::arg("max_vertices") = 0, py::arg("max_faces") = 0,
          py::arg("max_polygon_vertices") = 0, py::arg("max_vertex_faces") = 0, py::arg("max_json_depth") = 0,
          py::arg("max_record_bytes") = 0, py::arg("max_record_patches") = 0,
          "Sets the input limits every reader checks (0: the default; see docs/hostile-input.md).");

    m.def("status_name", [](int code) { return std::string(meshmark::status_name(static_cast<Status>(code))); },
          py::arg("code"));

    // ---------------------------------------------------------------- Params
    py::class_<meshmark::Params>(m, "Params")
        .def(py::init<>())
        .def_readwrite("sigma", &meshmark::Params::sigma)
        .def_readwrite("growing_fraction", &meshmark::Params::growing_fraction)
        .def_readwrite("min_patch", &meshmark::Params::min_patch)
        .def_readwrite("h", &meshmark::Params::h)
        .def_readwrite("alpha", &meshmark::Params::alpha)
        .def_readwrite("beta", &meshmark::Params::beta)
        .def_readwrite("max_iterations", &meshmark::Params::max_iterations)
        .def_readwrite("min_psnr", &meshmark::Params::min_psnr)
        .def_readwrite("alpha_detect", &meshmark::Params::alpha_detect)
        .def_property(
            "deformation",
            [](const meshmark::Params& p) {
                return std::string(p.deformation == meshmark::Deformation::joint ? "joint" : "superposed");
            },
            [](meshmark::Params& p, const std::string& v) {
                if (v == "superposed") p.deformation = meshmark::Deformation::superposed;
                else if (v == "joint") p.deformation = meshmark::Deformation::joint;
                else throw py::value_error("deformation must be 'superposed' or 'joint', not '" + v + "'");
            },
            "how the carriers' deformations combine: 'superposed' (each window's own system; the default) or "
            "'joint' (one system over all the carriers' windows, as records before 2026-12-15)")
        .def("to_dict", &params_dict)
        .def("__repr__", [](const meshmark::Params& p) {
            return "Params(" + py::str(params_dict(p)).cast<std::string>() + ")";
        });

    // ---------------------------------------------------------------- Record
    py::class_<meshmark::Record>(m, "Record")
        .def(py::init<>())
        .def_static("from_json", &meshmark::Record::from_json, py::arg("text"))
        .def("to_json", &meshmark::Record::to_json)
        .def_readonly("format_version", &meshmark::Record::format_version)
        .def_property_readonly("signer", &meshmark::Record::signer,
                               "The signer's key fingerprint ('ed25519:' + 16 hex digits), or 'unsigned'; a record "
                               "whose signature does not verify is never read")
        .def_readonly("signer_key", &meshmark::Record::signer_key, "The signer's public key (64 hex digits), or ''")
        .def_readonly("original", &meshmark::Record::original,
                      "SHA-512 (hex) of the original's welded geometry, which the record's keys are bound to")
        .def_readonly("key_proof", &meshmark::Record::key_proof,
                      "The signer's signature of the commitment the keys are derived from (signed embeds), or ''")
        .def_property_readonly("params", [](const meshmark::Record& r) { return r.params; })
        .def_readonly("bits", &meshmark::Record::bits)
        .def_readonly("mask", &meshmark::Record::mask)
        .def_readonly("parity", &meshmark::Record::parity,
                      "Parity checks the carriers beyond one per payload bit carry: row k has '1' at the payload bits "
                      "check k adds up (empty in format 4 records)")
        .def_property_readonly("codeword", &meshmark::Record::codeword,
                               "The payload followed by each parity check's value; a carrier's payload_bit indexes it")
        .def_readonly("seed", &meshmark::Record::seed)
        .def_property_readonly("anchors",
                               [](const meshmark::Record& r) { return py::make_tuple(r.anchors[0], r.anchors[1], r.anchors[2]); })
        .def_readonly("diag_over_sqrt_area", &meshmark::Record::diag_over_sqrt_area)
        .def_readonly("anchor_length", &meshmark::Record::anchor_length)
        .def_readonly("vertex_count", &meshmark::Record::vertex_count)
        .def_readonly("face_count", &meshmark::Record::face_count)
        .def_readonly("psnr", &meshmark::Record::psnr)
        .def_property_readonly("patches",  // as in the record's JSON (docs/record-format.md)
                               [](const meshmark::Record& r) { return py::object(meshmark_py::from_json(r.to_json())["patches"]); })
        .def_static(
            "load",
            [](const std::filesystem::path& path) {
                py::gil_scoped_release nogil;
                return meshmark::Record::from_json(meshmark::io::read_file(path.string()));
            },
            py::arg("path"), "Reads a record file (JSON); raises RecordError if it is malformed or damaged.")
        .def(
            "save",
            [](const meshmark::Record& r, const std::filesystem::path& path) {
                std::string text = r.to_json();
                py::gil_scoped_release nogil;
                meshmark::io::write_file_atomic(path.string(), text);
            },
            py::arg("path"), "Writes the record as JSON, atomically (temporary file + rename).")
        .def("__eq__",
             [](const meshmark::Record& a, const py::object& b) -> py::object {
                 if (!py::isinstance<meshmark::Record>(b)) return py::reinterpret_borrow<py::object>(Py_NotImplemented);
                 return py::bool_(a.to_json() == b.cast<const meshmark::Record&>().to_json());
             })
        .def("__repr__",
             [](const meshmark::Record& r) {
                 std::ostringstream s;
                 s << "<meshmark.Record bits='" << r.bits << "' seed=" << r.seed << " patches=" << r.patches.size()
                   << " vertices=" << r.vertex_count << " psnr=" << r.psnr << ">";
                 return s.str();
             })
        .def(py::pickle([](const meshmark::Record& r) { return r.to_json(); },
                        [](const std::string& text) { return meshmark::Record::from_json(text); }));

    // ---------------------------------------------------------------- Report
    py::class_<meshmark::Report>(m, "Report")
        .def_readonly("detected", &meshmark::Report::detected)
        .def_readonly("verdict", &meshmark::Report::verdict)
        .def_readonly("signer", &meshmark::Report::signer)
        .def_readonly("bits", &meshmark::Report::bits)
        .def_readonly("expected_bits", &meshmark::Report::expected_bits)
        .def_readonly("ber", &meshmark::Report::ber)
        .def_readonly("ber_read", &meshmark::Report::ber_read)
        .def_readonly("carrier_bits", &meshmark::Report::carrier_bits)
        .def_readonly("carriers_read", &meshmark::Report::carriers_read)
        .def_readonly("carriers_correct", &meshmark::Report::carriers_correct)
        .def_readonly("hinted", &meshmark::Report::hinted)
        .def_readonly("reshaped", &meshmark::Report::reshaped)
        .def_readonly("p_value", &meshmark::Report::p_value)
        .def_readonly("local_p_value", &meshmark::Report::local_p_value)
        .def_readonly("global_layer", &meshmark::Report::global_layer)
        .def_readonly("global_intact", &meshmark::Report::global_intact)
        .def_readonly("global_area_shift", &meshmark::Report::global_area_shift)
        .def_readonly("global_p_value", &meshmark::Report::global_p_value)
        .def_readonly("global_carrier_bits", &meshmark::Report::global_carrier_bits)
        .def_readonly("global_carriers_read", &meshmark::Report::global_carriers_read)
        .def_readonly("global_carriers_correct", &meshmark::Report::global_carriers_correct)
        .def_readonly("patches", &meshmark::Report::patches)
        .def_readonly("matched", &meshmark::Report::matched)
        .def_readonly("located", &meshmark::Report::located)
        .def_readonly("registered", &meshmark::Report::registered)
        .def_readonly("offset", &meshmark::Report::offset)
        .def_property_readonly("per_patch", &report_per_patch)
        .def("to_json", &meshmark::Report::to_json)
        .def("to_dict", &report_dict)
        .def("__repr__", [](const meshmark::Report& r) {
            std::ostringstream s;
            s << "<meshmark.Report detected=" << (r.detected ? "True" : "False") << " bits='" << r.bits
              << "' expected_bits='" << r.expected_bits << "' ber=" << r.ber << " p_value=" << r.p_value
              << " patches=" << r.patches << " matched=" << r.matched << ">";
            return s.str();
        });

    // ---------------------------------------------------------------- Analysis
    py::class_<meshmark::Analysis>(m, "Analysis")
        .def_readonly("vertex_count", &meshmark::Analysis::vertex_count)
        .def_readonly("face_count", &meshmark::Analysis::face_count)
        .def_readonly("welded_vertex_count", &meshmark::Analysis::welded_vertex_count)
        .def_readonly("used_face_count", &meshmark::Analysis::used_face_count)
        .def_readonly("components", &meshmark::Analysis::components)
        .def_readonly("boundary_edges", &meshmark::Analysis::boundary_edges)
        .def_readonly("nonmanifold_edges", &meshmark::Analysis::nonmanifold_edges)
        .def_readonly("capacity", &meshmark::Analysis::capacity)
        .def_readonly("warnings", &meshmark::Analysis::warnings)
        .def_property_readonly("curvature", [](const meshmark::Analysis& a) { return vector_array(a.curvature); })
        .def_property_readonly("patch_labels", [](const meshmark::Analysis& a) { return vector_array(a.patch_label); })
        .def_property_readonly("patches",
                               [](const meshmark::Analysis& a) {
                                   py::list l;
                                   for (const auto& p : a.patches) l.append(patch_dict(p));
                                   return l;
                               })
        .def_property_readonly("order",
                               [](const meshmark::Analysis& a) {
                                   std::vector<std::uint32_t> rep;
                                   for (const auto& p : a.patches) rep.push_back(p.representative);
                                   return vector_array(rep);
                               },
                               "representative (max-curvature) vertex of each patch, in embedding order")
        .def("__repr__", [](const meshmark::Analysis& a) {
            std::ostringstream s;
            s << "<meshmark.Analysis vertices=" << a.vertex_count << " faces=" << a.face_count
              << " patches=" << a.patches.size() << " capacity=" << a.capacity << ">";
            return s.str();
        });

    // ---------------------------------------------------------------- compute
    m.def("embed", &py_embed, py::arg("positions"), py::arg("faces"), py::arg("bits"), py::arg("nbits"),
          py::arg("seed"), py::arg("params"), py::arg("carriers") = 0, py::arg("target_psnr") = 0.0,
          py::arg("avoid_centres") = std::vector<long>{}, py::arg("global_layer") = true,
          py::arg("signing_key") = std::string(),
          "embed(positions, faces, bits, nbits, seed, params, carriers=0, target_psnr=0, avoid_centres=[], "
          "global_layer=True, signing_key='') -> "
          "(positions, Record, psnr, iterations, warnings)");
    m.def(
        "keygen", [] {
            const meshmark::SigningKey k = meshmark::generate_signing_key();
            return py::make_tuple(meshmark::secret_key_text(k), meshmark::public_key_text(k));
        },
        "keygen() -> (secret key file text, public key file text): a fresh Ed25519 key pair");
    m.def(
        "key_fingerprint", [](const std::string& public_key_text) {
            return meshmark::key_fingerprint(meshmark::public_key_from_text(public_key_text));
        },
        py::arg("public_key_text"), "The fingerprint readers report for a public key file's text");
    m.def("detect", &py_detect, py::arg("positions"), py::arg("faces"), py::arg("record"),
          py::arg("alpha") = meshmark::DetectOptions().alpha);
    m.def("recover", &py_recover, py::arg("positions"), py::arg("faces"), py::arg("record"),
          py::arg("alpha") = meshmark::DetectOptions().alpha, "recover(positions, faces, record, alpha) -> (positions, Report)");
    m.def("analyze", &py_analyze, py::arg("positions"), py::arg("faces"), py::arg("params"));
    m.def("psnr", &py_psnr, py::arg("original"), py::arg("faces"), py::arg("other"));

    // ---------------------------------------------------------------- files
    py::class_<meshmark::io::Document>(m, "Document")
        .def_static(
            "read",
            [](const std::filesystem::path& path) {
                py::gil_scoped_release nogil;
                return meshmark::io::Document::read(path.string());
            },
            py::arg("path"))
        .def_static(
            "read_memory",
            [](const py::bytes& data, const std::string& format, const std::string& name) {
                std::string bytes = data;
                const meshmark::io::Format f = meshmark::io::format_named(format);
                if (f == meshmark::io::Format::unknown && !format.empty())
                    bad_argument("unknown format '" + format + "' (obj, ply, off, stl)");
                py::gil_scoped_release nogil;
                return meshmark::io::Document::read_memory(std::move(bytes), f, name);
            },
            py::arg("data"), py::arg("format") = "", py::arg("name") = "",
            "A document from a file's bytes (format by name, or sniffed from the bytes when empty).")
        .def_static(
            "handles", [](const std::filesystem::path& path) { return meshmark::io::Document::handles(path.string()); },
            py::arg("path"))
        .def_property_readonly("vertices",
                               [](const meshmark::io::Document& d) { return positions_array(d.mesh().positions); })
        .def_property_readonly("faces", [](const meshmark::io::Document& d) { return faces_array(d.mesh().faces); })
        .def_property_readonly("vertex_count", [](const meshmark::io::Document& d) { return d.mesh().vertex_count(); })
        .def_property_readonly("face_count", [](const meshmark::io::Document& d) { return d.mesh().face_count(); })
        .def(
            "write",
            [](const meshmark::io::Document& d, const std::filesystem::path& path, const py::array& positions) {
                std::vector<double> p = copy_positions(positions);
                if (p.size() != d.mesh().positions.size())
                    bad_argument("vertices must have shape (" + std::to_string(d.mesh().vertex_count()) +
                                 ", 3) to be written with this document, got " + shape_string(positions));
                py::gil_scoped_release nogil;
                d.write(path.string(), p.data());
            },
            py::arg("path"), py::arg("positions"))
        .def(
            "encode",
            [](const meshmark::io::Document& d, const std::filesystem::path& path, const py::array& positions) {
                std::vector<double> p = copy_positions(positions);
                if (p.size() != d.mesh().positions.size())
                    bad_argument("vertices must have shape (" + std::to_string(d.mesh().vertex_count()) +
                                 ", 3) to be encoded with this document, got " + shape_string(positions));
                std::string bytes;
                {
                    py::gil_scoped_release nogil;
                    bytes = d.encode(path.string(), p.data());
                }
                return py::bytes(bytes);
            },
            py::arg("path"), py::arg("positions"), "The bytes write() would write to path.")
        .def_property_readonly("source_path", &meshmark::io::Document::source_path)
        .def_property_readonly("format",
                               [](const meshmark::io::Document& d) { return meshmark::io::format_name(d.format()); });

    m.def("read_file", [](const std::filesystem::path& path) {
        std::string bytes;
        {
            py::gil_scoped_release nogil;
            bytes = meshmark::io::read_file(path.string());
        }
        return py::bytes(bytes);
    }, py::arg("path"));
    m.def("write_file_atomic", [](const std::filesystem::path& path, const py::bytes& data) {
        std::string bytes = data;
        py::gil_scoped_release nogil;
        meshmark::io::write_file_atomic(path.string(), bytes);
    }, py::arg("path"), py::arg("data"));
    m.def(
        "publish",
        [](const std::vector<std::pair<std::filesystem::path, py::bytes>>& files, bool overwrite,
           const std::vector<std::filesystem::path>& protect) {
            std::vector<std::pair<std::string, std::string>> staged;
            for (const auto& f : files) staged.emplace_back(f.first.string(), std::string(f.second));
            py::gil_scoped_release nogil;
            meshmark::io::OutputSet out(overwrite);
            for (const auto& p : protect) out.protect(p.string());
            for (const auto& f : staged) out.stage(f.first, f.second);
            out.publish();
        },
        py::arg("files"), py::arg("overwrite") = true, py::arg("protect") = std::vector<std::filesystem::path>(),
        "Writes (path, bytes) pairs through the core's output writer: all published together, in this order, "
        "never over a protected file.");
    m.def("remove_outputs_on_sigterm", &remove_outputs_on_sigterm,
          "In a worker process: SIGTERM first removes the outputs being written (temporary and staged files), "
          "then ends the process, even while the core is running.");

    m.def("set_log_callback", &set_log_callback, py::arg("callback"),
          "The library's diagnostics, one str each, to callback(message); None turns them off. "
          "meshmark sets one on import that logs them to the 'meshmark' logger at DEBUG.");

#if defined(MESHMARK_PY_HAVE_GLTF)
    bind_gltf(m);
    m.attr("HAVE_GLTF") = true;
#else
    m.attr("HAVE_GLTF") = false;
#endif

    // ---------------------------------------------------------------- the CLI
#if defined(MESHMARK_PY_HAVE_CLI)
    m.def("cli_main", &py_cli_main, py::arg("argv"),
          "Runs the meshmark command-line program in this process; argv[0] is the program name. Returns its exit code.");
    m.attr("HAVE_CLI") = true;
#else
    m.attr("HAVE_CLI") = false;
#endif
}
