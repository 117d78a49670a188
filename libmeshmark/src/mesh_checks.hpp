// Our own checks of OBJ, OFF and STL files, run on the file's bytes before
// OpenMesh reads them: OpenMesh's readers skip what they cannot parse without
// telling, trust the counts a file declares, and open the material library an
// OBJ names. Each check walks the file once, in bounded time and memory, and
// throws Error(invalid_mesh) naming the file, the line and what is wrong.
#pragma once

#include <string>

#include "meshmark/limits.hpp"

namespace meshmark {
namespace io {

// Checks an OBJ's vertices and faces; returns the text to hand to OpenMesh,
// with every `mtllib` line blanked (materials are never read: a file may
// name any path, /dev/zero included).
std::string checked_obj(const std::string& path, const std::string& text, const Limits& limits);

// Checks an ASCII OFF (OFF, COFF, NOFF, CNOFF, STOFF and their combinations).
void check_off(const std::string& path, const std::string& text, const Limits& limits);

// Checks that a binary STL's facet count matches its size, or counts an ASCII
// STL's facets, against the limits.
void check_stl(const std::string& path, const std::string& bytes, const Limits& limits);

}  // namespace io
}  // namespace meshmark
