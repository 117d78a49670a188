// What one input may cost: the most bytes, vertices, faces, polygon corners,
// JSON nesting and record patches a reader accepts before it refuses the
// input (Error(invalid_mesh) or Error(invalid_record), naming the limit).
// A field left 0 means its default; the defaults suit a server marking files
// uploaded by strangers, and set_limits raises (or lowers) them for the
// whole process.
#pragma once

#include <cstdint>

namespace meshmark {

struct Limits {
    std::uint64_t max_file_bytes = 0;        // a mesh, asset or record file, or a glTF buffer (default 512 MiB)
    std::uint64_t max_vertices = 0;          // vertices of one mesh (default 10 000 000)
    std::uint64_t max_faces = 0;             // triangles of one mesh (default 20 000 000)
    std::uint32_t max_polygon_vertices = 0;  // corners of one polygon in OBJ, OFF or PLY (default 256)
    std::uint32_t max_vertex_faces = 0;      // triangles around one welded vertex (default 1 024)
    std::uint32_t max_json_depth = 0;        // nesting of arrays and objects in glTF JSON and records (default 64)
    std::uint64_t max_record_bytes = 0;      // one record's JSON text (default 16 MiB)
    std::uint32_t max_record_patches = 0;    // patches one record lists (default 1 024)
};

// The limits with every 0 replaced by its default.
Limits resolved(Limits limits);

// Sets the process-wide limits every reader checks (0 fields: defaults).
void set_limits(const Limits& limits);

// The process-wide limits in force, resolved.
Limits current_limits();

}  // namespace meshmark
