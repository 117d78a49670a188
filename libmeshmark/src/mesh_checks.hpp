// Our own checks of OBJ and STL files, run on the file's bytes before
// OpenMesh reads them, and our own reader of OFF files: OpenMesh's readers
// skip what they cannot parse without telling, trust the counts a file
// declares, and open the material library an OBJ names (and its OFF reader,
// given a stream, keeps the header flags of the last file it was given by
// name). Each check walks the file once, in bounded time and memory, and
// throws Error(invalid_mesh) naming the file, the line and what is wrong.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "meshmark/limits.hpp"

namespace meshmark {
namespace io {

// Checks an OBJ's vertices and faces; returns the text to hand to OpenMesh,
// with every `mtllib` line blanked (materials are never read: a file may
// name any path, /dev/zero included).
std::string checked_obj(const std::string& path, const std::string& text, const Limits& limits);

// An ASCII OFF as read_off reads it: positions and normals in single
// precision (as OpenMesh's reader holds them), and the polygons.
struct OffFile {
    std::vector<float> positions;        // 3 per vertex
    std::vector<float> normals;          // 3 per vertex for the N variants, else empty
    std::vector<std::uint32_t> corners;  // the polygons' vertex indices, one polygon after another
    std::vector<std::uint32_t> sizes;    // each polygon's corner count
};

// Checks and reads an ASCII OFF (OFF, COFF, NOFF, CNOFF, STOFF and their
// combinations). Colours and texture coordinates are not read.
OffFile read_off(const std::string& path, const std::string& text, const Limits& limits);

// Checks that a binary STL's facet count matches its size, or counts an ASCII
// STL's facets, against the limits.
void check_stl(const std::string& path, const std::string& bytes, const Limits& limits);

}  // namespace io
}  // namespace meshmark
