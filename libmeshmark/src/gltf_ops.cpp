// Asset-level operations over glTF assets: embed (with verification on the
// encoded output), detect (per mesh and overall), recover, info.
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <unordered_map>
#include <unordered_set>
#include <array>
#include <numeric>

#include <nlohmann/json.hpp>

#include "input_guard.hpp"
#include "meshmark/gltf.hpp"
#include "meshmark/io.hpp"
#include "internal.hpp"
#include "gltf_scene.hpp"
#include "weld.hpp"

namespace meshmark {
namespace gltf {

using json = nlohmann::ordered_json;

namespace {

const char* kRecordKind = "meshmark-asset-record";
const int kRecordVersion = 1;

std::string mesh_label(int index, const std::string& name) {
    return "mesh " + std::to_string(index) + (name.empty() ? "" : " '" + guard::printable(name) + "'");
}

std::size_t wanted_bits(const meshmark::EmbedOptions& e) {
    return e.bits.empty() ? static_cast<std::size_t>(std::max(0, e.nbits)) : e.bits.size();
}

json parse_json(const std::string& text, Status code, const std::string& what) {
    const Limits limits = current_limits();
    guard::json_text(text, limits.max_record_bytes, "max_record_bytes", limits.max_json_depth, what, code);
    json j = json::parse(text, nullptr, false);
    if (j.is_discarded()) throw Error(code, what + " is not valid JSON");
    return j;
}

// The core's reading of a surface with detect's options (the one reading
// path, docs/reading.md), the vertex-order hints as given.
Report read_core(const Mesh& surface, const Record& rec, bool order_hints) {
    return detail::read_mesh(surface, rec, detail::ReadingOptions::detection(order_hints)).report;
}

// The core's detection on a surface of `part` (as read, welded tolerantly or
// re-quantized). The record's vertex-order hints (docs/method.md section 5)
// are left out where the part's points come from Draco edgebreaker data: the
// decoder's traversal order is not the order of anything the record was made
// on, but it can be close to it in space (an asset that was Draco already,
// re-encoded again: the corpus einstein after draco_transcoder -qp 14 had 8
// of 23 hints where the registration put their centres, enough for the
// hints' test, and read BER 0.25 at the hinted vertices).

Report detect_on(const MeshPart& part, const Mesh& surface, const Record& rec) {
    return read_core(surface, rec, !part.draco_edgebreaker);
}

Mesh weld_tolerant(const Mesh& m, double eps);
double tolerant_eps(const Mesh& m);
double count_distance(std::size_t n, std::size_t recorded);

// Vertices at exactly the same position merged (the reader's weld), in the
// order of their first copy; faces renumbered.
Mesh weld_exact(const Mesh& m) {
    std::vector<double> stored = m.positions;
    detail::unsign_zeros(stored);  // as the reader welds
    const detail::Weld weld = detail::weld_exact(stored.data(), m.vertex_count());
    Mesh out;
    out.positions.reserve(3 * weld.first_of.size());
    for (std::uint32_t r : weld.first_of) out.positions.insert(out.positions.end(), &stored[3 * r], &stored[3 * r] + 3);
    out.faces.reserve(m.faces.size());
    for (std::uint32_t v : m.faces) out.faces.push_back(weld.welded_of[v]);
    return out;
}

// The mesh as a third party's re-encode at `bits` position bits gives it
// back: draco_transcoder (-qp N) and glTF-Transform quantize each primitive
// on a grid of its own (origin at the low corner of the primitive's bounding
// box, one step its largest extent over 2^bits - 1), and each coordinate goes
// to the nearest grid point. Each primitive gets its own copies of the
// vertices it uses, so a vertex shared by two primitives splits in two (its
// copies on two grids), as in such a file. One grid for the whole mesh would
// be harsher than any such tool: vertices of two primitives that come within
// a step of each other would merge (mannequiny, h 0.03: BER 0.33-0.83 on one
// grid, 0 on draco_transcoder's at qp 11).
Mesh requantized(const MeshPart& part, int bits) {
    const Mesh& m = part.surface;
    Mesh out;
    std::size_t f = 0;
    auto quantize_faces = [&](std::size_t f0, std::size_t f1) {
        // this primitive's vertices, its box and its grid
        std::unordered_map<std::uint32_t, std::uint32_t> copy;
        const double inf = std::numeric_limits<double>::infinity();
        double lo[3] = {inf, inf, inf}, hi[3] = {-inf, -inf, -inf};
        for (std::size_t g = 3 * f0; g < 3 * f1; ++g)
            for (int c = 0; c < 3; ++c) {
                const double x = m.positions[3 * m.faces[g] + static_cast<std::size_t>(c)];
                lo[c] = std::min(lo[c], x);
                hi[c] = std::max(hi[c], x);
            }
        const double range = f1 > f0 ? std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]}) : 0.0;
        const double step = range / (std::ldexp(1.0, bits) - 1);
        for (std::size_t g = 3 * f0; g < 3 * f1; ++g) {
            const std::uint32_t v = m.faces[g];
            auto ins = copy.emplace(v, static_cast<std::uint32_t>(out.positions.size() / 3));
            if (ins.second)
                for (int c = 0; c < 3; ++c) {
                    double x = m.positions[3 * v + static_cast<std::size_t>(c)];
                    if (range > 0) x = lo[c] + std::floor((x - lo[c]) / step + 0.5) * step;
                    out.positions.push_back(x);
                }
            out.faces.push_back(ins.first->second);
        }
    };
    for (const PrimitiveInfo& pi : part.primitives) {  // faces come primitive by primitive
        if (!pi.used) continue;
        const std::size_t f1 = std::min(m.face_count(), f + pi.triangles);
        quantize_faces(f, f1);
        f = f1;
    }
    if (f != m.face_count()) {  // not primitive by primitive: one grid over the whole mesh
        out = Mesh();
        quantize_faces(0, m.face_count());
    }
    return out;
}

// What detection tests of such a file: the reader's exact weld, or the
// tolerant weld when that is closer to the record's vertex and face counts,
// as detect_asset chooses for the recorded mesh.
Mesh requantized_suspect(const MeshPart& part, int bits, const Record& rec) {
    Mesh exact = weld_exact(requantized(part, bits));
    Mesh tol = weld_tolerant(exact, tolerant_eps(exact));
    if (tol.vertex_count() == exact.vertex_count() || tol.face_count() == 0) return exact;
    const std::size_t nv = part.surface.vertex_count(), nf = rec.face_count;
    auto dist = [&](const Mesh& x) { return std::max(count_distance(x.vertex_count(), nv), count_distance(x.face_count(), nf)); };
    return dist(tol) < dist(exact) ? tol : exact;
}

const double kStrengthen = 1.5;  // h per round of the re-quantization check, after round 1

// The re-quantization check of AssetEmbedOptions: each marked mesh, as read
// back from the encoded output (`back`), is put on the requantize_bits grid
// and then the requantize_fine_bits one
// (its primitives' grids, `requantized`) and detected. A mesh whose mark does
// not read there with BER 0 is marked again with h raised kStrengthen times
// per round (the record keeps the h used; detection reads it from there); a
// new mark is kept when it reads back from its own encoded output and reads
// with BER 0 on the grid. When no round gets there (or the core refuses the
// stronger mark, e.g. below min_psnr) the first mark stays. Returns whether
// any mark changed (positions, records and outcomes are updated in place).
// Bit-blind as far as the decision goes: only the embedder looks at the bits
// here, on its own marks.
template <class Options, class Encode>
bool requantize_check(const Asset& asset, const AssetEmbedOptions& opt, const Asset& back,
                      std::vector<std::vector<double>>& positions, std::vector<Record>& records,
                      std::vector<MeshOutcome>& outcomes, Options mesh_options, Encode encode) {
    const auto& parts = asset.meshes();
    // Without the vertex-order hints: a re-encode by Draco does not keep the
    // order, and where quantization merges vertices (mannequiny: 7138 -> 7131)
    // the core's weld renumbers every vertex after the first merge while the
    // count the hints' test compares stays the input's, so the hints would
    // name neighbours of their vertices (mannequiny h 0.03: 12 windows read
    // at them at a scale 8 % off, BER 0.83; without them BER 0).
    // issue #5 asks for BER 0 after a re-encode, not only a detection
    auto survives = [](const Report& r) { return r.detected && r.ber == 0; };
    // On the coarse grid, then (if it survives that) on the fine one: passing
    // 11 bits does not imply passing 14 (mannequiny, h 0.03: BER 0 on the
    // 11-bit grid and after draco_transcoder -qp 11, 0.33 on the 14-bit grid
    // and after -qp 14; the same four windows, read 10-62 % low, where the
    // per-primitive grids open or close the seam between two primitives).
    // The report is the first grid's failure, else the finer grid's reading.
    auto check = [&](const Asset& a, std::size_t k, const Record& rec) {
        Report r;
        if (k >= a.meshes().size() || a.meshes()[k].surface.face_count() == 0) return r;
        for (int bits : {opt.requantize_bits, opt.requantize_fine_bits}) {
            if (bits <= 0) continue;
            r = read_core(requantized_suspect(a.meshes()[k], bits, rec), rec, false);
            if (!survives(r)) break;
        }
        return r;
    };
    std::vector<MeshOutcome*> weak;
    // per weak mesh: the window centres of the carriers its first mark read
    // wrong or not at all on the grid (the core's avoid_centres)
    std::map<int, std::vector<long>> avoid;
    for (auto& o : outcomes) {
        if (!o.marked) continue;
        const Report r = check(back, static_cast<std::size_t>(o.mesh), records[static_cast<std::size_t>(o.mesh)]);
        o.requantize_ber = r.ber;
        o.requantize_p_value = r.p_value;
        if (detail::log_enabled())
            detail::log_message("requantize check: mesh %d h %g: BER %g, carriers %zu of %zu read right\n", o.mesh,
                         records[static_cast<std::size_t>(o.mesh)].params.h, r.ber, r.carriers_correct,
                         records[static_cast<std::size_t>(o.mesh)].patches.size());
        if (!survives(r)) {
            weak.push_back(&o);
            const Record& rec = records[static_cast<std::size_t>(o.mesh)];
            auto& c = avoid[o.mesh];
            for (const PatchReport& pr : r.per_patch) {
                if (pr.bit == pr.expected || pr.record_index < 0 ||
                    static_cast<std::size_t>(pr.record_index) >= rec.patches.size())
                    continue;
                const long v = rec.patches[static_cast<std::size_t>(pr.record_index)].centre_vertex;
                if (v >= 0 && std::find(c.begin(), c.end(), v) == c.end()) c.push_back(v);
            }
        }
    }
    bool changed = false;
    // Per mesh, the grid's BER of its latest mark (kept or tried): a mesh
    // whose stronger mark reads no better there is not tried again (rhino,
    // 141 018 vertices: BER 0.083 at h 0.02 and at h 0.03, then 9 attempts at
    // h 0.045 before the core refused it, 30 s of CPU for no change).
    std::map<int, double> last_ber, first_h;
    for (MeshOutcome* o : weak) {
        last_ber[o->mesh] = o->requantize_ber;
        first_h[o->mesh] = records[static_cast<std::size_t>(o->mesh)].params.h;
    }
    // Round 1 marks again at the same h without the carriers the grid broke
    // (their window centres, the core's avoid_centres): one window's value
    // moved by the grid (rhino on the 11-bit grid: one carrier at +0.3 %
    // instead of +2 %) need not cost the whole mesh a stronger mark, or its
    // mark when the stronger one is refused. Rounds 2, 3, ... raise h
    // kStrengthen times per round, with every carrier allowed again. A second
    // round without the carriers (also without round 1's failures) was tried
    // and not kept: BrainStem_threejs-reexport mesh 34 (seed 20261214) read
    // BER 0.42 on the 11-bit grid, 0.17 after round 1 and 0.58 after it.
    for (int round = 1; round <= opt.requantize_rounds && !weak.empty(); ++round) {
        const bool avoiding = round == 1;
        const int strength = round - 1;
        std::vector<std::vector<double>> trial = positions;
        std::vector<Record> trial_records(records.size());
        std::vector<double> trial_psnr(records.size(), 0.0);
        std::vector<MeshOutcome*> tried;
        for (MeshOutcome* o : weak) {
            const std::size_t k = static_cast<std::size_t>(o->mesh);
            if (avoiding && avoid[o->mesh].empty()) continue;  // nothing to leave out: on to the stronger rounds
            try {
                meshmark::EmbedOptions eo = mesh_options(parts[k]);
                // From the first mark's h (a target_psnr chose it), without
                // a search of its own.
                eo.params.h = first_h[o->mesh] * std::pow(kStrengthen, strength);
                eo.target_psnr = 0;
                if (avoiding) eo.avoid_centres = avoid[o->mesh];
                EmbedResult er = meshmark::embed(parts[k].surface, eo);
                trial[k] = std::move(er.positions);
                trial_records[k] = er.record;
                trial_psnr[k] = er.psnr;
                tried.push_back(o);
            } catch (const Error& e) {
                if (e.code() == Status::invalid_argument || e.code() == Status::internal) throw;
                // refused (the PSNR floor, no carriers left): keep the mark there is
                if (detail::log_enabled())
                    detail::log_message("requantize check: mesh %d round %d refused: %s\n", o->mesh, round, e.what());
            }
        }
        std::vector<MeshOutcome*> still;
        if (!tried.empty()) {
            WriteStats unused;
            const std::string bytes = encode(trial, &unused);
            const Asset again = Asset::read_memory(bytes.data(), bytes.size());
            for (MeshOutcome* o : tried) {
                const std::size_t k = static_cast<std::size_t>(o->mesh);
                Report plain;
                if (k < again.meshes().size() && again.meshes()[k].surface.face_count() > 0)
                    plain = detect_on(again.meshes()[k], again.meshes()[k].surface, trial_records[k]);
                if (!plain.detected || plain.ber > 0) continue;  // does not read back in full unattacked: keep the mark there is
                const Report r = check(again, k, trial_records[k]);
                if (detail::log_enabled())
                    detail::log_message("requantize check: mesh %d round %d h %g PSNR %.2f: BER %g, carriers %zu of %zu read right\n",
                                 o->mesh, round, trial_records[k].params.h, trial_psnr[k], r.ber, r.carriers_correct,
                                 trial_records[k].patches.size());
                if (!survives(r)) {
                    if (avoiding) continue;  // the stronger rounds compare with the first mark's reading
                    if (r.ber < last_ber[o->mesh]) still.push_back(o);
                    else if (detail::log_enabled())
                        detail::log_message("requantize check: mesh %d reads no better stronger: not tried again\n", o->mesh);
                    last_ber[o->mesh] = r.ber;
                    continue;
                }
                positions[k] = std::move(trial[k]);
                records[k] = trial_records[k];
                o->psnr = trial_psnr[k];
                o->h = trial_records[k].params.h;
                o->verify_ber = plain.ber;
                o->verify_p_value = plain.p_value;
                o->requantize_ber = r.ber;
                o->requantize_p_value = r.p_value;
                o->strengthened = round;
                o->avoided = avoiding ? static_cast<int>(avoid[o->mesh].size()) : 0;
                changed = true;
            }
        } else if (!avoiding) {
            break;
        }
        if (avoiding) {
            // After round 1 every weak mesh whose mark was not replaced goes
            // on to the stronger rounds.
            for (MeshOutcome* o : weak)
                if (o->strengthened == 0) still.push_back(o);
        }
        weak = still;
    }
    return changed;
}

// What the write changed, in an embed summary.
void add_write_stats(json& sum, const WriteStats& st) {
    sum["positions_written"] = st.positions_written;
    sum["normals_updated"] = st.normals_updated;
    sum["tangents_updated"] = st.tangents_updated;
    sum["draco_reencoded"] = st.draco_reencoded;
    sum["draco_decompressed"] = st.draco_decompressed;
}

// The record entry of a whole-asset mark: the meshes it spans and the core
// record of their scene surface.
json whole_asset_entry(const std::vector<MeshPart>& parts, const SceneSurface& scene, const Record& record) {
    json e = json::object();
    e["whole_asset"] = true;
    e["mesh"] = -1;
    e["name"] = "";
    json ms = json::array();
    for (int k : scene.meshes) {
        const MeshPart& p = parts[static_cast<std::size_t>(k)];
        ms.push_back(json{{"mesh", k}, {"name", p.name}, {"welded_vertices", p.surface.vertex_count()},
                          {"faces", p.surface.face_count()}});
    }
    e["meshes"] = ms;
    e["welded_vertices"] = scene.surface.vertex_count();
    e["faces"] = scene.surface.face_count();
    e["record"] = json::parse(record.to_json());
    return e;
}

// A mesh's outcome with what the asset says of it filled in (the marking
// fields are the caller's).
MeshOutcome outcome_of(const MeshPart& part) {
    MeshOutcome o;
    o.mesh = part.mesh_index;
    o.name = part.name;
    o.stored_vertices = part.stored_vertices;
    o.welded_vertices = part.surface.vertex_count();
    o.faces = part.surface.face_count();
    return o;
}

bool uses_order_hints(const std::vector<MeshPart>& parts) {
    return std::none_of(parts.begin(), parts.end(), [](const MeshPart& p) { return p.draco_edgebreaker; });
}

// The asset's meshes marked together as one surface in the scene's frame
// (docs/gltf.md, "One payload per asset"): what a game asset of many small
// meshes needs, where no mesh alone holds the payload. `res` comes with the
// per-mesh outcomes of the attempt mesh by mesh (or none).
template <class Encode>
AssetEmbedResult embed_whole_asset(const Asset& asset, const AssetEmbedOptions& opt, Encode encode,
                                   AssetEmbedResult res) {
    const auto& parts = asset.meshes();
    const SceneSurface scene = scene_surface(parts);
    std::string left_out;
    for (const auto& why : scene.left_out) left_out += "; " + why;
    if (scene.surface.face_count() == 0) throw Error(Status::capacity, "no mesh of the asset can be marked" + left_out);
    const std::size_t need = wanted_bits(opt.embed);
    const Analysis an = analyze(scene.surface, opt.embed.params);
    if (an.capacity < need) {
        std::ostringstream os;
        os << "capacity: the asset's " << scene.meshes.size() << " meshes together hold " << an.capacity << " bits ("
           << an.patches.size() << " significant patches), fewer than the " << need << " requested";
        throw Error(Status::capacity, os.str() + left_out);
    }
    EmbedResult er = meshmark::embed(scene.surface, opt.embed);
    std::vector<std::vector<double>> positions = local_positions(parts, scene, er.positions);
    std::string bytes = encode(positions, &res.stats);
    double verify_ber = -1, verify_p = 1;
    if (opt.verify) {
        Asset back = Asset::read_memory(bytes.data(), bytes.size());
        const Report r = read_core(scene_surface(back.meshes()).surface, er.record, uses_order_hints(parts));
        verify_ber = r.ber;
        verify_p = r.p_value;
        if (!r.detected || r.ber > 0) {
            std::ostringstream os;
            os << "the whole-asset mark did not read back from the encoded output (BER " << r.ber << ", p "
               << r.p_value << ")";
            throw Error(Status::capacity, os.str());
        }
    }
    res.whole_asset = true;
    res.psnr = er.psnr;
    res.capacity = an.capacity;
    res.output = std::move(bytes);
    res.meshes.clear();
    for (const MeshPart& part : parts) {
        MeshOutcome o = outcome_of(part);
        o.marked = !positions[static_cast<std::size_t>(part.mesh_index)].empty();
        if (o.marked) {
            o.psnr = er.psnr;
            o.h = er.record.params.h;
            o.verify_ber = verify_ber;
            o.verify_p_value = verify_p;
        } else {
            o.reason = part.unusable.empty() ? "not in the scene surface (a singular node transform)" : part.unusable;
        }
        res.meshes.push_back(o);
    }

    json rec = json::object();
    rec["kind"] = kRecordKind;
    rec["format_version"] = kRecordVersion;
    rec["meshes"] = parts.size();
    rec["entries"] = json::array({whole_asset_entry(parts, scene, er.record)});
    json skipped = json::array();
    for (const auto& o : res.meshes)
        if (!o.marked) skipped.push_back(json{{"mesh", o.mesh}, {"name", o.name}, {"reason", o.reason}});
    rec["skipped"] = skipped;
    res.record_json = rec.dump(1);

    json sum = json::object();
    sum["whole_asset"] = json{{"meshes", scene.meshes.size()}, {"vertices", scene.surface.vertex_count()},
                              {"faces", scene.surface.face_count()}, {"capacity", an.capacity},
                              {"psnr", er.psnr}, {"h", er.record.params.h}};
    if (opt.verify) {
        sum["whole_asset"]["verify_ber"] = verify_ber;
        sum["whole_asset"]["verify_p_value"] = verify_p;
    }
    json ms = json::array();
    for (const auto& o : res.meshes) {
        json m{{"mesh", o.mesh}, {"name", o.name}, {"stored_vertices", o.stored_vertices},
               {"welded_vertices", o.welded_vertices}, {"faces", o.faces}, {"marked", o.marked}};
        if (!o.marked) m["reason"] = o.reason;
        ms.push_back(m);
    }
    sum["meshes"] = ms;
    sum["marked"] = 1;
    add_write_stats(sum, res.stats);
    sum["verified"] = opt.verify;
    res.summary_json = sum.dump();
    return res;
}

// The core's options for a mesh: the asset's seed offset by the mesh index
// (the re-quantization check sets its own h).
meshmark::EmbedOptions mesh_embed_options(const AssetEmbedOptions& opt, const MeshPart& part) {
    meshmark::EmbedOptions eo = opt.embed;
    if (eo.seed != 0) eo.seed += static_cast<std::uint64_t>(part.mesh_index);
    return eo;
}

// One mesh of the asset marked on its own (positions and record set), or
// the reason it is not.
MeshOutcome mark_mesh(const MeshPart& part, const AssetEmbedOptions& opt, std::vector<double>& positions, Record& record) {
    MeshOutcome o = outcome_of(part);
    if (!part.unusable.empty()) {
        o.reason = part.unusable;
        return o;
    }
    const std::size_t need = wanted_bits(opt.embed);
    try {
        Analysis an = analyze(part.surface, opt.embed.params);
        o.capacity = an.capacity;
        if (an.capacity < need) {
            std::ostringstream os;
            os << "capacity " << an.capacity << " bits (" << an.patches.size() << " significant patches) < " << need
               << " requested";
            o.reason = os.str();
            return o;
        }
        EmbedResult er = meshmark::embed(part.surface, mesh_embed_options(opt, part));
        positions = std::move(er.positions);
        record = er.record;
        o.psnr = er.psnr;
        o.h = er.record.params.h;
        o.marked = true;
    } catch (const Error& e) {
        if (e.code() == Status::invalid_argument || e.code() == Status::internal) throw;
        o.reason = e.what();
    }
    return o;
}

bool any_marked(const std::vector<MeshOutcome>& meshes) {
    return std::any_of(meshes.begin(), meshes.end(), [](const MeshOutcome& o) { return o.marked; });
}

// Every mark read back from the encoded output `back` by the glTF check
// (detect_on); a mark that loses any bit to our own encoding (float32 or
// Draco positions) is too weak to keep and is left out. Returns whether one was.
bool verify_encoded(const Asset& back, const std::vector<MeshPart>& parts, const AssetEmbedOptions& opt,
                    const std::vector<Record>& records, std::vector<std::vector<double>>& positions,
                    std::vector<MeshOutcome>& meshes) {
    bool reverted = false;
    for (auto& o : meshes) {
        if (!o.marked) continue;
        std::size_t k = static_cast<std::size_t>(o.mesh);
        Report r;
        if (k < back.meshes().size() && back.meshes()[k].surface.face_count() > 0)
            r = detect_on(back.meshes()[k], back.meshes()[k].surface, records[k]);
        o.verify_ber = r.ber;
        o.verify_p_value = r.p_value;
        if (r.detected && r.ber == 0) continue;
        std::ostringstream os;
        os << "the mark did not read back from the encoded output (BER " << r.ber << ", p " << r.p_value << ")";
        int qb = parts[k].draco_position_bits;
        if (qb > 0 && opt.write.draco_qp == 0 && !opt.write.no_draco)
            os << "; its Draco positions are quantized to " << qb << " bits, coarser than the mark: a finer --draco-qp (e.g. "
               << std::max(qb + 3, 14) << ") or --no-draco keeps it";
        os << "; left unmarked";
        o.reason = os.str();
        o.marked = false;
        positions[k].clear();
        reverted = true;
    }
    return reverted;
}

// A mark that still fails the re-quantization check, in an asset where
// another mesh's mark passes it, is not written: a re-encode (Draco -qp 11)
// would make it read wrong bits while the asset's verdict rests on the marks
// that survive. Returns whether one was left out.
bool drop_fragile_marks(const AssetEmbedOptions& opt, std::vector<std::vector<double>>& positions,
                        std::vector<MeshOutcome>& meshes) {
    auto passes = [&](const MeshOutcome& o) {
        return o.marked && o.requantize_ber == 0 && o.requantize_p_value <= opt.embed.params.alpha_detect;
    };
    if (!opt.drop_fragile || std::none_of(meshes.begin(), meshes.end(), passes)) return false;
    bool changed = false;
    for (auto& o : meshes) {
        if (!o.marked || o.requantize_ber < 0 || passes(o)) continue;
        std::ostringstream os;
        os << "its mark reads BER " << o.requantize_ber << " (p " << o.requantize_p_value << ") after re-quantization to "
           << opt.requantize_bits << " or " << opt.requantize_fine_bits
           << " bits and other meshes of the asset carry marks that survive it; left unmarked";
        o.reason = os.str();
        o.marked = false;
        positions[static_cast<std::size_t>(o.mesh)].clear();
        changed = true;
    }
    return changed;
}

// The asset record: an entry per marked mesh with its core record, and the
// meshes skipped with their reasons.
std::string asset_record_json(std::size_t mesh_count, const std::vector<MeshOutcome>& meshes,
                              const std::vector<Record>& records) {
    json rec = json::object();
    rec["kind"] = kRecordKind;
    rec["format_version"] = kRecordVersion;
    rec["meshes"] = mesh_count;
    json entries = json::array(), skipped = json::array();
    for (const auto& o : meshes) {
        if (o.marked) {
            json e = json::object();
            e["mesh"] = o.mesh;
            e["name"] = o.name;
            e["stored_vertices"] = o.stored_vertices;
            e["welded_vertices"] = o.welded_vertices;
            e["faces"] = o.faces;
            e["record"] = json::parse(records[static_cast<std::size_t>(o.mesh)].to_json());
            entries.push_back(e);
        } else {
            skipped.push_back(json{{"mesh", o.mesh}, {"name", o.name}, {"reason", o.reason}});
        }
    }
    rec["entries"] = entries;
    rec["skipped"] = skipped;
    return rec.dump(1);
}

// The embedding's summary: per mesh its outcome and checks, and the write statistics.
std::string asset_summary_json(const AssetEmbedOptions& opt, const std::vector<MeshOutcome>& meshes, const WriteStats& stats) {
    json sum = json::object();
    json ms = json::array();
    std::size_t marked = 0;
    for (const auto& o : meshes) {
        json m{{"mesh", o.mesh}, {"name", o.name}, {"stored_vertices", o.stored_vertices},
               {"welded_vertices", o.welded_vertices}, {"faces", o.faces}, {"capacity", o.capacity},
               {"marked", o.marked}};
        if (o.marked) {
            ++marked;
            m["psnr"] = o.psnr;
            m["h"] = o.h;
            if (opt.verify) {
                m["verify_ber"] = o.verify_ber;
                m["verify_p_value"] = o.verify_p_value;
            }
            if (o.requantize_ber >= 0) {
                m["requantize_bits"] = opt.requantize_bits;
                m["requantize_fine_bits"] = opt.requantize_fine_bits;
                m["requantize_ber"] = o.requantize_ber;
                m["requantize_p_value"] = o.requantize_p_value;
                m["strengthened"] = o.strengthened;
                m["avoided"] = o.avoided;
            }
        } else {
            m["reason"] = o.reason;
        }
        ms.push_back(m);
    }
    sum["meshes"] = ms;
    sum["marked"] = marked;
    add_write_stats(sum, stats);
    sum["verified"] = opt.verify;
    return sum.dump();
}

// Marks the asset's meshes, encodes, verifies. `encode` turns per-mesh
// positions into the output bytes.
template <class Encode>
AssetEmbedResult embed_asset_as_asked(const Asset& asset, const AssetEmbedOptions& opt, Encode encode) {
    const auto& parts = asset.meshes();
    AssetEmbedResult res;
    if (opt.whole_asset) return embed_whole_asset(asset, opt, encode, std::move(res));
    auto mesh_options = [&](const MeshPart& part) { return mesh_embed_options(opt, part); };
    std::vector<std::vector<double>> positions(parts.size());
    std::vector<Record> records(parts.size());
    for (const MeshPart& part : parts) {
        const std::size_t k = static_cast<std::size_t>(part.mesh_index);
        res.meshes.push_back(mark_mesh(part, opt, positions[k], records[k]));
    }
    auto fail_all = [&](const std::string& head) {
        std::string msg = head;
        for (const auto& o : res.meshes)
            msg += "; " + mesh_label(o.mesh, o.name) + ": " + (o.reason.empty() ? "marked" : o.reason);
        throw Error(Status::capacity, msg);
    };
    if (!any_marked(res.meshes)) {
        const auto usable = std::count_if(parts.begin(), parts.end(), [](const MeshPart& p) {
            return p.unusable.empty() && p.surface.face_count() > 0;
        });
        if (usable < 2) fail_all("no mesh of the asset could be marked");
        try {
            return embed_whole_asset(asset, opt, encode, res);
        } catch (const Error& e) {
            if (e.code() != Status::capacity) throw;
            fail_all(std::string("no mesh of the asset could be marked alone, nor the asset as a whole (") + e.what() + ")");
        }
    }
    std::string bytes = encode(positions, &res.stats);
    if (opt.verify) {
        Asset back = Asset::read_memory(bytes.data(), bytes.size());
        const bool reverted = verify_encoded(back, parts, opt, records, positions, res.meshes);
        if (!any_marked(res.meshes)) fail_all("no mark read back from the encoded output");
        if (reverted) bytes = encode(positions, &res.stats);
        if (opt.requantize_bits > 0) {
            bool changed = requantize_check(asset, opt, back, positions, records, res.meshes, mesh_options, encode);
            changed = drop_fragile_marks(opt, positions, res.meshes) || changed;
            if (changed) bytes = encode(positions, &res.stats);
        }
    }
    res.output = std::move(bytes);
    res.record_json = asset_record_json(parts.size(), res.meshes, records);
    res.summary_json = asset_summary_json(opt, res.meshes, res.stats);
    return res;
}

// The largest payload of fewer than `asked` bits the asset takes at the
// options' PSNR floor (mark, encode and read back), found by bisection over
// [kMinProbeBits, asked - 1] (at most four tries for 12 bits); 0 if none of
// the sizes tried marks. `tried` gets the sizes tried, in order.
const std::size_t kMinProbeBits = 3;  // the core's smallest generated payload

template <class Encode>
std::size_t bits_the_asset_holds(const Asset& asset, AssetEmbedOptions opt, std::size_t asked, Encode encode,
                                 std::vector<std::size_t>& tried) {
    opt.embed.bits.clear();
    opt.record_path.clear();
    std::size_t lo = kMinProbeBits, hi = asked, best = 0;  // try n in [lo, hi)
    while (lo < hi) {
        const std::size_t n = lo + (hi - lo) / 2;
        opt.embed.nbits = static_cast<int>(n);
        tried.push_back(n);
        try {
            embed_asset_as_asked(asset, opt, encode);
            best = n;
            lo = n + 1;
        } catch (const Error& e) {
            if (e.code() != Status::capacity) throw;
            hi = n;
        }
    }
    return best;
}

// Marks the asset as asked; when it cannot hold the payload at the PSNR
// floor, the refusal says how many bits it does hold there.
template <class Encode>
AssetEmbedResult embed_asset(const Asset& asset, const AssetEmbedOptions& opt, Encode encode) {
    try {
        return embed_asset_as_asked(asset, opt, encode);
    } catch (const Error& e) {
        const std::size_t asked = wanted_bits(opt.embed);
        if (e.code() != Status::capacity || asked <= kMinProbeBits) throw;
        std::vector<std::size_t> tried;
        const std::size_t n = bits_the_asset_holds(asset, opt, asked, encode, tried);
        std::ostringstream os;
        os.setf(std::ios::fixed);
        os.precision(1);
        const double floor = opt.embed.params.min_psnr;
        std::string sizes;
        for (std::size_t t : tried) sizes += (sizes.empty() ? "" : ", ") + std::to_string(t);
        if (n > 0)
            os << "the asset holds " << n << " bits at " << floor << " dB (the largest of the sizes tried: " << sizes
               << "), not the " << asked << " asked for: ask for " << n << " bits (--nbits " << n << ", nbits=" << n
               << ") or lower the PSNR floor (--min-psnr)";
        else
            os << "the asset holds no payload at " << floor << " dB (" << asked << " bits asked for; also tried: " << sizes
               << " bits): it is too coarse to mark there; lower the PSNR floor (--min-psnr) to mark it";
        throw Error(Status::capacity, os.str() + ". " + e.what());
    }
}

struct Entry {
    int mesh = -1;  // -1: unknown (a single-mesh core record)
    std::string name;
    std::size_t vertices = 0, faces = 0;  // of the marked surface (asset record; else the core record's)
    bool whole_asset = false;             // the record is of the asset's scene surface
    Record record;
};

std::vector<Entry> parse_record(const std::string& text) {
    json j = parse_json(text, Status::invalid_record, "the record");
    std::vector<Entry> out;
    if (!j.is_object()) throw Error(Status::invalid_record, "the record is not a JSON object");
    auto kind = j.find("kind");
    if (kind == j.end()) {
        // a core (single-mesh) record: match it against every mesh
        Entry e;
        e.record = Record::from_json(text);
        out.push_back(std::move(e));
        return out;  // no asset counts: detect_asset uses the core record's vertex_count, face_count
    }
    if (!kind->is_string() || kind->get<std::string>() != kRecordKind)
        throw Error(Status::invalid_record, "the record's kind is not " + std::string(kRecordKind));
    if (!j.contains("format_version") || !j["format_version"].is_number_integer() ||
        j["format_version"].get<int>() != kRecordVersion)
        throw Error(Status::invalid_record, "unknown asset record format_version (this build reads 1)");
    if (!j.contains("entries") || !j["entries"].is_array())
        throw Error(Status::invalid_record, "the asset record has no entries");
    for (std::size_t i = 0; i < j["entries"].size(); ++i) {
        const json& e = j["entries"][i];
        std::string w = "asset record entry " + std::to_string(i);
        if (!e.is_object() || !e.contains("record") || !e["record"].is_object() || !e.contains("mesh") ||
            !e["mesh"].is_number_integer())
            throw Error(Status::invalid_record, w + " lacks mesh or record");
        Entry en;
        en.mesh = e["mesh"].get<int>();
        if (e.contains("name") && e["name"].is_string()) en.name = e["name"].get<std::string>();
        try {
            en.record = Record::from_json(e["record"].dump());
        } catch (const Error& err) {
            throw Error(Status::invalid_record, w + ": " + err.what());
        }
        if (e.contains("welded_vertices") && e["welded_vertices"].is_number_unsigned())
            en.vertices = e["welded_vertices"].get<std::size_t>();
        if (e.contains("faces") && e["faces"].is_number_unsigned()) en.faces = e["faces"].get<std::size_t>();
        en.whole_asset = e.contains("whole_asset") && e["whole_asset"].is_boolean() && e["whole_asset"].get<bool>();
        out.push_back(std::move(en));
    }
    if (out.empty()) throw Error(Status::invalid_record, "the asset record has no entries");
    return out;
}

// The diagonal of a mesh's bounding box.
double box_diagonal(const Mesh& m) {
    const std::size_t n = m.vertex_count();
    double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) {
            double v = m.positions[3 * i + static_cast<std::size_t>(c)];
            if (i == 0 || v < lo[c]) lo[c] = v;
            if (i == 0 || v > hi[c]) hi[c] = v;
        }
    return std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                     (hi[2] - lo[2]) * (hi[2] - lo[2]));
}

const double kToleranceWeld = 1e-3;  // of the diagonal: above a 11-bit Draco step (4.9e-4)
double tolerant_eps(const Mesh& m) { return kToleranceWeld * box_diagonal(m); }

// The surface with vertices closer than eps (tolerant_eps: a fraction of the
// bounding-box diagonal) merged. Tools that re-encode an
// asset with Draco (draco_transcoder, glTF-Transform) quantize each primitive
// on its own grid, so the copies of a seam vertex in two primitives no longer
// share a position and the exact weld of the reader leaves the mesh in
// pieces. Detection retries on this surface.
Mesh weld_tolerant(const Mesh& m, double eps) {
    const std::size_t n = m.vertex_count();
    if (!(eps > 0)) return m;
    struct KeyHash {
        std::size_t operator()(const std::array<long long, 3>& k) const {
            return std::hash<long long>()(k[0] * 73856093LL ^ k[1] * 19349663LL ^ k[2] * 83492791LL);
        }
    };
    std::unordered_map<std::array<long long, 3>, std::vector<std::uint32_t>, KeyHash> cells;
    std::vector<std::uint32_t> rep(n);
    Mesh out;
    for (std::size_t i = 0; i < n; ++i) {
        const double* p = &m.positions[3 * i];
        std::array<long long, 3> k{static_cast<long long>(std::floor(p[0] / eps)),
                                   static_cast<long long>(std::floor(p[1] / eps)),
                                   static_cast<long long>(std::floor(p[2] / eps))};
        long long found = -1;
        for (int dx = -1; dx <= 1 && found < 0; ++dx)
            for (int dy = -1; dy <= 1 && found < 0; ++dy)
                for (int dz = -1; dz <= 1 && found < 0; ++dz) {
                    auto it = cells.find({k[0] + dx, k[1] + dy, k[2] + dz});
                    if (it == cells.end()) continue;
                    for (std::uint32_t r : it->second) {
                        const double* q = &out.positions[3 * r];
                        double d2 = (p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]);
                        if (d2 < eps * eps) {
                            found = r;
                            break;
                        }
                    }
                }
        if (found < 0) {
            found = static_cast<long long>(out.positions.size() / 3);
            out.positions.insert(out.positions.end(), p, p + 3);
            cells[k].push_back(static_cast<std::uint32_t>(found));
        }
        rep[i] = static_cast<std::uint32_t>(found);
    }
    out.faces.reserve(m.faces.size());
    for (std::size_t f = 0; f + 2 < m.faces.size(); f += 3) {
        std::uint32_t a = rep[m.faces[f]], b = rep[m.faces[f + 1]], c = rep[m.faces[f + 2]];
        if (a == b || b == c || a == c) continue;
        out.faces.insert(out.faces.end(), {a, b, c});
    }
    return out;
}

// Which surface an entry is tested on is decided from vertex and face counts
// alone, before any bit is read (one test per entry; see detect_memory in
// gltf.hpp and docs/method.md section 6).
const double kIndexCountTolerance = 0.05;  // the recorded mesh is taken when its counts are this close

struct Candidate {
    std::size_t mesh = 0;
    std::size_t run = 1;  // > 1: meshes [mesh, mesh + run) read as one (union_of)
    bool tolerant = false;
    double distance = 0;  // max |log(count / recorded count)| over vertices and faces
};

// Runs of consecutive meshes are candidates in assets of at most this many meshes.
const std::size_t kMaxRunMeshes = 64;

// Meshes [first, first + run) as one surface, welded exactly: what is left of
// a recorded mesh when a tool writes each of its primitives as a mesh of its
// own (trimesh's .glb export). In the meshes' own frame where their nodes
// agree, else each placed by its node.
Mesh union_of(const std::vector<MeshPart>& parts, std::size_t first, std::size_t run) {
    bool same_frame = true;
    for (std::size_t k = first; k < first + run; ++k)
        same_frame = same_frame && parts[k].scene_linear == parts[first].scene_linear &&
                     parts[k].scene_offset == parts[first].scene_offset;
    Mesh out;
    for (std::size_t k = first; k < first + run; ++k) {
        const Mesh& m = parts[k].surface;
        const auto base = static_cast<std::uint32_t>(out.vertex_count());
        const auto& A = parts[k].scene_linear;
        const auto& t = parts[k].scene_offset;
        for (std::size_t i = 0; i < m.vertex_count(); ++i) {
            const double* p = &m.positions[3 * i];
            for (int r = 0; r < 3; ++r)
                out.positions.push_back(same_frame ? p[r] : A[3 * r] * p[0] + A[3 * r + 1] * p[1] + A[3 * r + 2] * p[2] + t[r]);
        }
        for (std::uint32_t v : m.faces) out.faces.push_back(base + v);
    }
    return weld_exact(out);
}

double count_distance(std::size_t n, std::size_t recorded) {
    double a = static_cast<double>(std::max<std::size_t>(1, n));
    double b = static_cast<double>(std::max<std::size_t>(1, recorded));
    return std::fabs(std::log(a / b));
}

// A whole-asset entry tested on the suspect's meshes together, placed in its
// scene: as read, or (where that merges anything) welded within 1e-3 of the
// diagonal, whichever has counts closer to the record's (one test).
MeshDetection detect_whole_asset(const Asset& asset, const Entry& e, std::size_t entry) {
    MeshDetection d;
    d.entry = static_cast<int>(entry);
    d.record_mesh = -1;
    d.whole_asset = true;
    d.record_name = e.name;
    const SceneSurface scene = scene_surface(asset.meshes());
    d.meshes_considered = scene.meshes.size();
    const Mesh& exact = scene.surface;
    Mesh tolerant = exact.face_count() > 0 ? weld_tolerant(exact, tolerant_eps(exact)) : Mesh();
    const std::size_t nv = e.vertices ? e.vertices : e.record.vertex_count;
    const std::size_t nf = e.faces ? e.faces : e.record.face_count;
    auto distance = [&](const Mesh& m) {
        return std::max(count_distance(m.vertex_count(), nv), count_distance(m.face_count(), nf));
    };
    const bool has_weld = tolerant.face_count() > 0 && tolerant.vertex_count() != exact.vertex_count();
    d.welds_considered = has_weld ? 1 : 0;
    d.tolerant_weld = has_weld && distance(tolerant) < distance(exact);
    d.chosen_by = "whole asset";
    const Mesh& tested = d.tolerant_weld ? tolerant : exact;
    if (tested.face_count() > 0) {
        try {
            d.report = read_core(tested, e.record, uses_order_hints(asset.meshes()));
            d.tests = 1;
        } catch (const Error& err) {
            if (err.code() != Status::invalid_mesh) throw;
        }
    }
    if (d.tests == 0) {
        d.report = Report();
        d.report.expected_bits = e.record.bits;
        d.report.bits = std::string(e.record.bits.size(), '?');
    }
    d.by_index = false;
    d.matched_name = "the whole asset (" + std::to_string(scene.meshes.size()) +
                     (scene.meshes.size() == 1 ? " mesh)" : " meshes)");
    return d;
}

// The entries' signer, or "mixed: A, B, ..." (in entry order) where they differ.
std::string signer_of(const std::vector<Entry>& entries) {
    std::vector<std::string> seen;
    for (const Entry& e : entries)
        if (std::find(seen.begin(), seen.end(), e.record.signer()) == seen.end()) seen.push_back(e.record.signer());
    if (seen.size() == 1) return seen[0];
    std::string out = "mixed:";
    for (std::size_t k = 0; k < seen.size(); ++k) out += (k ? ", " : " ") + seen[k];
    return out;
}

// alpha: the detector's threshold (DetectOptions::alpha), given to every
// entry's detection in place of anything its record says.
// The surfaces an entry may be tested on: each usable mesh as read and,
// where it merges anything, welded within 1e-3 of its diagonal.
struct SuspectSurfaces {
    const std::vector<MeshPart>& parts;
    std::vector<bool> usable, has_weld;
    std::vector<Mesh> welded;
    std::size_t usable_count = 0, weld_count = 0;

    explicit SuspectSurfaces(const std::vector<MeshPart>& p)
        : parts(p), usable(p.size(), false), has_weld(p.size(), false), welded(p.size()) {
        for (std::size_t k = 0; k < parts.size(); ++k) {
            usable[k] = parts[k].surface.face_count() > 0;
            if (!usable[k]) continue;
            ++usable_count;
            welded[k] = weld_tolerant(parts[k].surface, tolerant_eps(parts[k].surface));
            has_weld[k] = welded[k].vertex_count() != parts[k].surface.vertex_count() && welded[k].face_count() > 0;
            if (has_weld[k]) ++weld_count;
            detail::log_message("mesh %zu: %zu vertices as read, %zu after the tolerant weld", k,
                                parts[k].surface.vertex_count(), welded[k].vertex_count());
            if (!has_weld[k]) welded[k] = Mesh();
        }
    }
    const Mesh& of(const Candidate& c) const { return c.tolerant ? welded[c.mesh] : parts[c.mesh].surface; }
};

// The runs of two or more consecutive usable meshes as candidates, by the
// counts of their union as union_of welds it (distinct positions, -0 as 0);
// added where no mesh alone has the record's counts.
// Each run's counts come from its surfaces alone, never from bits.
void add_runs(const SuspectSurfaces& sus, std::size_t nv, std::size_t nf, std::vector<Candidate>& cands) {
    const std::size_t n = sus.parts.size();
    if (n > kMaxRunMeshes) return;
    struct PointHash {
        std::size_t operator()(const std::array<double, 3>& p) const {
            std::size_t h = 0;
            for (double c : p) h = h * 1000003u ^ std::hash<double>()(c);
            return h;
        }
    };
    for (std::size_t first = 0; first < n; ++first) {
        std::unordered_set<std::array<double, 3>, PointHash> points;
        std::size_t sf = 0;
        for (std::size_t k = first; k < n && sus.usable[k]; ++k) {
            const Mesh& m = sus.parts[k].surface;
            for (std::size_t i = 0; i < m.vertex_count(); ++i)
                points.insert({m.positions[3 * i] + 0.0, m.positions[3 * i + 1] + 0.0, m.positions[3 * i + 2] + 0.0});
            sf += m.face_count();
            if (k == first) continue;
            Candidate c;
            c.mesh = first;
            c.run = k - first + 1;
            c.distance = std::max(count_distance(points.size(), nv), count_distance(sf, nf));
            cands.push_back(c);
        }
    }
}

// One entry's single test: the recorded mesh first when its counts agree;
// then by count distance, the recorded mesh, the exact weld and the lower
// index breaking ties; a candidate the core refuses as a mesh passes to the next.
MeshDetection detect_entry(const SuspectSurfaces& sus, const Entry& e, std::size_t index) {
    MeshDetection d;
    d.entry = static_cast<int>(index);
    d.record_mesh = e.mesh;
    d.record_name = e.name;
    d.meshes_considered = sus.usable_count;
    d.welds_considered = sus.weld_count;
    const std::size_t nv = e.vertices ? e.vertices : e.record.vertex_count;
    const std::size_t nf = e.faces ? e.faces : e.record.face_count;
    std::vector<Candidate> cands;
    for (std::size_t k = 0; k < sus.parts.size(); ++k) {
        if (!sus.usable[k]) continue;
        for (int t = 0; t < 2; ++t) {
            if (t == 1 && !sus.has_weld[k]) continue;
            Candidate c;
            c.mesh = k;
            c.tolerant = t == 1;
            const Mesh& m = sus.of(c);
            c.distance = std::max(count_distance(m.vertex_count(), nv), count_distance(m.face_count(), nf));
            cands.push_back(c);
        }
    }
    // runs only where no mesh alone has the record's counts (within 5 %)
    double single_best = std::numeric_limits<double>::infinity();
    for (const Candidate& c : cands) single_best = std::min(single_best, c.distance);
    if (!(single_best <= std::log1p(kIndexCountTolerance))) add_runs(sus, nv, nf, cands);
    auto is_index = [&](const Candidate& c) { return e.mesh >= 0 && static_cast<int>(c.mesh) == e.mesh; };
    double index_best = std::numeric_limits<double>::infinity();
    for (const Candidate& c : cands)
        if (is_index(c)) index_best = std::min(index_best, c.distance);
    const bool by_index_rule = index_best <= std::log1p(kIndexCountTolerance);
    std::stable_sort(cands.begin(), cands.end(), [&](const Candidate& a, const Candidate& b) {
        bool ia = by_index_rule && is_index(a), ib = by_index_rule && is_index(b);
        if (ia != ib) return ia;
        if (a.distance != b.distance) return a.distance < b.distance;
        if (is_index(a) != is_index(b)) return is_index(a);
        if (a.run != b.run) return a.run < b.run;
        if (a.tolerant != b.tolerant) return !a.tolerant;
        return a.mesh < b.mesh;
    });
    for (const Candidate& c : cands) {
        Report r;
        try {
            r = c.run > 1 ? detect_on(sus.parts[c.mesh], union_of(sus.parts, c.mesh, c.run), e.record)
                          : detect_on(sus.parts[c.mesh], sus.of(c), e.record);
        } catch (const Error& err) {
            if (err.code() != Status::invalid_mesh) throw;
            continue;  // the core refuses this surface as a mesh: a property of the geometry, not of bits
        }
        d.report = r;
        d.matched_mesh = static_cast<int>(c.mesh);
        d.tolerant_weld = c.tolerant;
        d.chosen_by = by_index_rule && is_index(c) ? "index" : "counts";
        d.run = c.run;
        d.tests = 1;
        break;
    }
    if (d.tests == 0) {
        d.report = Report();
        d.report.expected_bits = e.record.bits;
        d.report.bits = std::string(e.record.bits.size(), '?');
    }
    d.by_index = d.matched_mesh == e.mesh && d.run == 1;
    if (d.matched_mesh >= 0) d.matched_name = sus.parts[static_cast<std::size_t>(d.matched_mesh)].name;
    if (d.run > 1) {
        d.chosen_by = "counts, meshes " + std::to_string(d.matched_mesh) + " to " +
                      std::to_string(d.matched_mesh + static_cast<int>(d.run) - 1) + " as one";
    }
    return d;
}

// The decision over the entries. Each entry's keyed pattern comes from its
// own seed (the embedder offsets the seed by the mesh index), so for an
// unmarked asset the entries' p-values are independent given the asset:
// the Simes test for the asset (p = min over i of E/i * p_(i)) and
// Hochberg's step-up adjustment per entry (p~_(i) = min over j >= i of
// (E - j + 1) * p_(j)) hold their level alpha. If two entries share a
// seed their patterns are not independent: Bonferroni (E * p) for both.
// Returns the asset's p-value.
double decide_entries(AssetReport& rep, const std::vector<Entry>& entries) {
    const std::size_t E = rep.meshes.size();
    std::vector<std::uint64_t> seeds;
    for (const Entry& e : entries) seeds.push_back(e.record.seed);
    std::sort(seeds.begin(), seeds.end());
    rep.independent = std::adjacent_find(seeds.begin(), seeds.end()) == seeds.end();
    std::vector<std::size_t> rank(E);
    std::iota(rank.begin(), rank.end(), std::size_t{0});
    std::stable_sort(rank.begin(), rank.end(), [&](std::size_t a, std::size_t b) {
        return rep.meshes[a].report.p_value < rep.meshes[b].report.p_value;
    });
    double asset_p = 1, running = 1;
    for (std::size_t j = E; j-- > 0;) {  // j: 0-based rank, ascending p
        MeshDetection& d = rep.meshes[rank[j]];
        const double pj = d.report.p_value;
        const double n = static_cast<double>(E);
        if (rep.independent) {
            running = std::min(running, static_cast<double>(E - j) * pj);  // Hochberg, step-up
            d.p_value_corrected = std::min(1.0, running);
            asset_p = std::min(asset_p, n / static_cast<double>(j + 1) * pj);  // Simes
        } else {
            d.p_value_corrected = std::min(1.0, n * pj);  // Bonferroni
            asset_p = std::min(asset_p, d.p_value_corrected);
        }
    }
    for (auto& d : rep.meshes) {
        if (d.tests == 0) d.p_value_corrected = 1;
        d.detected = d.tests > 0 && d.p_value_corrected <= rep.alpha;
    }
    return asset_p;
}

// The overall report: bits concatenated, BER over all bits, the asset's
// p-value and decision, and the carriers' counts summed over the meshes.
void overall_report(AssetReport& rep, double asset_p) {
    Report& o = rep.overall;
    double wrong = 0, total = 0, decoded = 0, decoded_wrong = 0;
    o.patches = 0;
    for (const auto& d : rep.meshes) {
        o.bits += d.report.bits;
        o.expected_bits += d.report.expected_bits;
        o.carrier_bits += d.report.carrier_bits;
        double n = static_cast<double>(d.report.expected_bits.size());
        wrong += d.report.ber * n;
        total += n;
        double dec = 0;
        for (std::size_t b = 0; b < d.report.bits.size(); ++b)
            if (d.report.bits[b] != '?') {
                ++dec;
                if (b < d.report.expected_bits.size() && d.report.bits[b] != d.report.expected_bits[b]) ++decoded_wrong;
            }
        decoded += dec;
        o.patches += d.report.patches;
        o.matched += d.report.matched;
        o.located += d.report.located;
        o.hinted += d.report.hinted;
        o.reshaped += d.report.reshaped;
        o.carriers_read += d.report.carriers_read;
        o.carriers_correct += d.report.carriers_correct;
        o.registered = o.registered || d.report.registered;
    }
    o.p_value = std::min(1.0, asset_p);
    rep.detected = rep.tests > 0 && o.p_value <= rep.alpha;
    o.detected = rep.detected;
    o.verdict = rep.tests > 0 ? verdict_of(o.p_value, rep.alpha) : "not found";
    o.ber = total > 0 ? wrong / total : 1;
    o.ber_read = decoded > 0 ? decoded_wrong / decoded : 1;
}

AssetReport detect_asset(const Asset& asset, std::vector<Entry> entries, double alpha) {
    AssetReport rep;
    rep.alpha = detail::checked_alpha(alpha);
    for (Entry& e : entries) e.record.params.alpha_detect = rep.alpha;
    rep.signer = signer_of(entries);
    const SuspectSurfaces sus(asset.meshes());
    for (std::size_t i = 0; i < entries.size(); ++i) {
        rep.meshes.push_back(entries[i].whole_asset ? detect_whole_asset(asset, entries[i], i) : detect_entry(sus, entries[i], i));
        rep.tests += rep.meshes.back().tests;
    }
    for (MeshDetection& m : rep.meshes) m.report.signer = entries[static_cast<std::size_t>(m.entry)].record.signer();
    overall_report(rep, decide_entries(rep, entries));
    return rep;
}

template <class Encode>
AssetRecoverResult recover_asset(const Asset& asset, const std::vector<Entry>& entries, Encode encode) {
    AssetRecoverResult res;
    res.report = detect_asset(asset, entries, DetectOptions().alpha);
    std::vector<std::vector<double>> positions(asset.meshes().size());
    bool any = false;
    for (std::size_t i = 0; i < entries.size(); ++i) {
        const MeshDetection& d = res.report.meshes[i];
        if (d.detected && d.whole_asset && !d.tolerant_weld) {
            const SceneSurface scene = scene_surface(asset.meshes());
            RecoverResult r = meshmark::recover(scene.surface, entries[i].record);
            positions = local_positions(asset.meshes(), scene, r.positions);
            any = true;
            break;  // an asset record has one whole-asset entry and nothing else
        }
        if (!d.detected || d.matched_mesh < 0) continue;  // the asset-level decision, not the mesh's alone
        std::size_t k = static_cast<std::size_t>(d.matched_mesh);
        if (!positions[k].empty() || !asset.meshes()[k].unusable.empty()) continue;
        RecoverResult r = meshmark::recover(asset.meshes()[k].surface, entries[i].record);
        positions[k] = std::move(r.positions);
        any = true;
    }
    if (!any) throw Error(Status::not_detected, "no mark of this record was detected on the asset");
    res.output = encode(positions);
    return res;
}

}  // namespace

std::string AssetReport::to_json() const {
    json j = json::object();
    j["kind"] = "meshmark-asset-report";
    j["detected"] = detected;
    j["verdict"] = overall.verdict;
    // the asset's reading at the top, named as in a mesh's report, so that
    // code reading report.ber or report.p_value reads either kind
    j["bits"] = overall.bits;
    j["expected_bits"] = overall.expected_bits;
    j["ber"] = overall.ber;
    j["ber_read"] = overall.ber_read;
    j["p_value"] = overall.p_value;
    j["patches"] = overall.patches;
    j["alpha"] = alpha;
    j["signer"] = signer;
    json ov = json::object();
    ov["detected"] = overall.detected;
    ov["verdict"] = overall.verdict;
    ov["bits"] = overall.bits;
    ov["expected_bits"] = overall.expected_bits;
    ov["ber"] = overall.ber;
    ov["ber_read"] = overall.ber_read;
    ov["p_value"] = overall.p_value;
    ov["patches"] = overall.patches;
    ov["matched"] = overall.matched;
    ov["located"] = overall.located;
    ov["carriers_read"] = overall.carriers_read;
    ov["carriers_correct"] = overall.carriers_correct;
    ov["hinted"] = overall.hinted;
    ov["reshaped"] = overall.reshaped;
    ov["entries"] = meshes.size();
    ov["tests"] = tests;
    ov["alpha"] = alpha;
    ov["correction"] = independent ? "simes-hochberg" : "bonferroni";
    j["overall"] = ov;
    json ms = json::array();
    for (const auto& d : meshes) {
        json m = json::object();
        m["entry"] = d.entry;
        m["record_mesh"] = d.record_mesh;
        m["whole_asset"] = d.whole_asset;
        m["record_name"] = d.record_name;
        m["matched_mesh"] = d.matched_mesh;
        m["matched_name"] = d.matched_name;
        m["by_index"] = d.by_index;
        m["tolerant_weld"] = d.tolerant_weld;
        m["chosen_by"] = d.chosen_by;
        m["meshes_read"] = d.run;
        m["meshes_considered"] = d.meshes_considered;
        m["welds_considered"] = d.welds_considered;
        m["tests"] = d.tests;
        m["detected"] = d.detected;
        m["mesh_detected"] = d.report.detected;
        m["bits"] = d.report.bits;
        m["ber"] = d.report.ber;
        m["p_value"] = d.report.p_value;
        m["p_value_corrected"] = d.p_value_corrected;
        m["report"] = json::parse(d.report.to_json());
        ms.push_back(m);
    }
    j["meshes"] = ms;
    return j.dump();
}

std::string AssetInfo::to_json() const {
    json ms = json::array();
    for (const auto& m : meshes) {
        json j{{"mesh", m.mesh}, {"name", m.name}, {"primitives", m.primitives},
               {"stored_vertices", m.stored_vertices}, {"vertices", m.vertices}, {"faces", m.faces},
               {"draco", m.draco}, {"draco_position_bits", m.draco_position_bits},
               {"quantized", m.quantized}, {"skinned", m.skinned},
               {"patches", m.patches}, {"capacity", m.capacity}};
        if (!m.unusable.empty()) j["unusable"] = m.unusable;
        j["warnings"] = m.warnings;
        ms.push_back(j);
    }
    return json{{"kind", "meshmark-asset-info"}, {"meshes", ms}}.dump();
}

// ---------------------------------------------------------------- entry points
AssetEmbedResult embed_memory(const void* data, std::size_t size, const AssetEmbedOptions& options,
                              Format output_format) {
    Asset a = Asset::read_memory(data, size);
    return embed_asset(a, options, [&](const std::vector<std::vector<double>>& p, WriteStats* st) {
        return a.encode(p, output_format, options.write, st);
    });
}

AssetEmbedResult embed_file(const std::string& in, const std::string& out, const AssetEmbedOptions& options) {
    if (!handles(out)) throw Error(Status::invalid_argument, out + ": the output of a glTF asset must be .glb or .gltf");
    Asset a = Asset::read_file(in, options.read);
    std::vector<std::vector<double>> final_positions;
    AssetEmbedResult r = embed_asset(a, options, [&](const std::vector<std::vector<double>>& p, WriteStats* st) {
        final_positions = p;
        return a.encode(p, format_for(out), options.write, st);
    });
    // Record first, then the output, published together. The bytes verified
    // above are what is written (for .gltf with external buffers the same
    // buffers go to .bin files).
    io::OutputSet files(options.write.overwrite);
    for (const std::string& s : a.source_files()) files.protect(s);
    if (!options.record_path.empty()) files.stage(options.record_path, r.record_json);
    if (format_for(out) == Format::glb) files.stage(out, r.output);
    else
        for (const auto& f : a.encode_files(out, final_positions, options.write)) files.stage(f.first, f.second);
    files.publish();
    r.output.clear();
    return r;
}

AssetReport detect_memory(const void* data, std::size_t size, const std::string& record_json,
                          const DetectOptions& options) {
    std::vector<Entry> entries = parse_record(record_json);
    Asset a = Asset::read_memory(data, size);
    return detect_asset(a, entries, options.alpha);
}

AssetReport detect_surface(const Mesh& surface, const std::string& record_json, const DetectOptions& options) {
    std::vector<Entry> entries = parse_record(record_json);
    return detect_asset(Asset::of_surface(surface), entries, options.alpha);
}

AssetReport detect_file(const std::string& path, const std::string& record_json, const ReadOptions& read,
                        const DetectOptions& options) {
    std::vector<Entry> entries = parse_record(record_json);
    Asset a = Asset::read_file(path, read);
    return detect_asset(a, entries, options.alpha);
}

AssetRecoverResult recover_memory(const void* data, std::size_t size, const std::string& record_json,
                                  Format output_format) {
    std::vector<Entry> entries = parse_record(record_json);
    Asset a = Asset::read_memory(data, size);
    return recover_asset(a, entries, [&](const std::vector<std::vector<double>>& p) {
        return a.encode(p, output_format);
    });
}

AssetRecoverResult recover_file(const std::string& in, const std::string& out, const std::string& record_json,
                                const ReadOptions& read, const WriteOptions& write) {
    if (!handles(out)) throw Error(Status::invalid_argument, out + ": the output of a glTF asset must be .glb or .gltf");
    std::vector<Entry> entries = parse_record(record_json);
    Asset a = Asset::read_file(in, read);
    AssetRecoverResult r = recover_asset(a, entries, [&](const std::vector<std::vector<double>>& p) {
        a.write_file(out, p, write);
        return std::string();
    });
    return r;
}

namespace {
AssetInfo info_asset(const Asset& a, const Params& params) {
    AssetInfo info;
    for (const MeshPart& p : a.meshes()) {
        MeshInfo m;
        m.mesh = p.mesh_index;
        m.name = p.name;
        m.primitives = p.primitives.size();
        m.stored_vertices = p.stored_vertices;
        m.vertices = p.surface.vertex_count();
        m.faces = p.surface.face_count();
        m.draco = p.draco;
        m.draco_position_bits = p.draco_position_bits;
        m.quantized = p.quantized;
        m.skinned = p.skinned;
        m.unusable = p.unusable;
        for (const auto& pr : p.primitives)
            if (!pr.note.empty()) m.warnings.push_back("primitive " + std::to_string(pr.index) + ": " + pr.note);
        if (m.faces > 0) {
            try {
                Analysis an = analyze(p.surface, params);
                m.patches = an.patches.size();
                m.capacity = an.capacity;
                for (const auto& w : an.warnings) m.warnings.push_back(w);
            } catch (const Error& e) {
                if (e.code() != Status::invalid_mesh) throw;
                m.warnings.push_back(e.what());
            }
        }
        info.meshes.push_back(m);
    }
    return info;
}
}  // namespace

AssetInfo info_memory(const void* data, std::size_t size, const Params& params) {
    return info_asset(Asset::read_memory(data, size), params);
}

AssetInfo info_file(const std::string& path, const Params& params, const ReadOptions& read) {
    return info_asset(Asset::read_file(path, read), params);
}

}  // namespace gltf
}  // namespace meshmark
