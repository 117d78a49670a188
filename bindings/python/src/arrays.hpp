// meshmark._core internals shared by module.cpp and gltf_bindings.cpp: the
// C++ -> numpy conversions of positions, faces and per-vertex vectors (one
// copy, so the two halves of the module hand out the same array types), and
// reports as Python values of the core's own JSON.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace meshmark_py {

// The Python value of a JSON text the core wrote (a report's to_json): one
// definition of each report's fields and nesting, shared with the CLI's
// --json, the C ABI and WASM.
inline pybind11::object from_json(const std::string& text) {
    return pybind11::module_::import("json").attr("loads")(text);
}

// Interleaved positions (x0 y0 z0 x1 ...) as a new float64 (n, 3) array.
inline pybind11::array_t<double> positions_array(const std::vector<double>& p) {
    const pybind11::ssize_t n = static_cast<pybind11::ssize_t>(p.size() / 3);
    pybind11::array_t<double> out({n, pybind11::ssize_t(3)});
    if (!p.empty()) std::memcpy(out.mutable_data(), p.data(), p.size() * sizeof(double));
    return out;
}

// Triangle corners (a0 b0 c0 a1 ...) as a new uint32 (f, 3) array.
inline pybind11::array_t<std::uint32_t> faces_array(const std::vector<std::uint32_t>& f) {
    const pybind11::ssize_t n = static_cast<pybind11::ssize_t>(f.size() / 3);
    pybind11::array_t<std::uint32_t> out({n, pybind11::ssize_t(3)});
    if (!f.empty()) std::memcpy(out.mutable_data(), f.data(), f.size() * sizeof(std::uint32_t));
    return out;
}

// A vector as a new one-dimensional array of the same element type.
template <typename T>
pybind11::array_t<T> vector_array(const std::vector<T>& v) {
    pybind11::array_t<T> out(static_cast<pybind11::ssize_t>(v.size()));
    if (!v.empty()) std::memcpy(out.mutable_data(), v.data(), v.size() * sizeof(T));
    return out;
}

}  // namespace meshmark_py
