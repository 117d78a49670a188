// The `meshmark` command-line program.
//   meshmark embed IN OUT --record REC.json [--bits B | --nbits N] [--seed N] [params]
//   meshmark detect IN --record REC.json [--json]
//   meshmark recover IN OUT --record REC.json
//   meshmark info IN [--json]
//   meshmark compare ORIGINAL OTHER
// Exit codes: 0 ok (detect: detected), 1 detect: not detected, 2 bad usage,
// 3 unreadable or invalid input (mesh or record), 4 not enough capacity,
// 5 internal error. Errors are one line on stderr starting "meshmark: error:".
#include "cli_main.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <csignal>
#include <cstring>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

#include "meshmark/io.hpp"
#include "meshmark/limits.hpp"
#include "meshmark/meshmark.hpp"
#include "meshmark/output.hpp"
#include "meshmark/signing.hpp"
#ifdef MESHMARK_CLI_WITH_GLTF
#include "meshmark/gltf.hpp"
#endif

namespace {

using namespace meshmark;

struct Usage : std::runtime_error {
    using std::runtime_error::runtime_error;
};

const char* kHelp =
    "usage: meshmark <command> [options]\n"
    "\n"
    "commands:\n"
    "  embed IN OUT --record REC.json [--bits 101100111000 | --nbits N] [--seed N] [--carriers N]\n"
    "        [--target-psnr DB] [--no-global-layer] [--sign SECRET_KEY] [--force]\n"
    "        mark IN, write the marked mesh to OUT and the record to REC.json\n"
    "  detect IN --record REC.json [--alpha P] [--json]\n"
    "        look for the record's watermark in IN (exit 0 detected, 1 not detected):\n"
    "        detected iff the p-value is at most P (default 0.001; the record cannot set it);\n"
    "        \"probable\" (exit 1) when it is at most 10 P\n"
    "        --trust KEY.pub: also say whether the record's signer is that key (exit 0 only if it is)\n"
    "  keygen SECRET_KEY [PUBLIC_KEY] [--force]\n"
    "        make an Ed25519 key pair: the secret key file (readable by you only) and the public\n"
    "        key file (default SECRET_KEY.pub); embed --sign SECRET_KEY signs the record with it\n"
    "  recover IN OUT --record REC.json [--alpha P] [--force]\n"
    "        undo the mark: write the recovered mesh to OUT (if detected at P, as detect decides)\n"
    "  verify-original ORIGINAL REC.json\n"
    "        a dispute's check: whether ORIGINAL is the mesh REC.json was made from (its geometry's\n"
    "        hash and the record's measurements of it; exit 0 it is, 1 it is not)\n"
    "  info IN [--json]\n"
    "        vertices, faces, significant patches and capacity in bits\n"
    "  compare ORIGINAL OTHER\n"
    "        PSNR of OTHER against ORIGINAL (same vertices), the paper's definition\n"
    "        (glTF: per mesh, over its welded surface vertices, and the lowest)\n"
    "  version\n"
    "\n"
    "parameters (embed, info): --sigma F --growing F --min-patch F --h F --alpha F --beta F\n"
    "                          --min-psnr DB --alpha-detect P --max-iterations N\n"
    "embed: --carriers N  patches carrying the payload (default: up to twice the bits, as capacity allows)\n"
    "       --target-psnr DB  spend this distortion budget: the strongest mark (h up to 11 x --h) whose\n"
    "                         PSNR is at least DB, or a weaker one if the --h mark is below it;\n"
    "                         with the global layer, the patches get DB + 3 and the global layer the rest\n"
    "       --no-global-layer  the patches alone (no resampling-invariant layer, docs/method.md §8)\n"
    "glTF input: --whole-asset  one mark over all the asset's meshes (by default only where no mesh alone\n"
    "                           holds the payload)\n"
    "            --resource-dir DIR  also read external buffers from inside DIR (by default only from\n"
    "                                inside the asset's own folder)\n"
    "other options: --timings (print stage times to stderr)\n"
    "               --verbose  the library's diagnostics to stderr (also on when MESHMARK_DEBUG is set)\n"
    "               --limit NAME=N  raise or lower an input limit (repeatable; N = 0: its default):\n"
    "                 file_bytes (512 MiB), vertices (10 000 000), faces (20 000 000), polygon_vertices (256),\n"
    "                 vertex_faces (1 024), json_depth (64), record_bytes (16 MiB), record_patches (1 024)\n"
    "formats: .obj .ply .off .stl"
#ifdef MESHMARK_CLI_WITH_GLTF
    " .glb .gltf"
#endif
    "\n"
    "exit codes: 0 ok/detected, 1 not detected, 2 usage, 3 invalid input, 4 capacity, 5 internal\n";

struct Args {
    std::string command;
    std::vector<std::string> positional;
    std::map<std::string, std::string> opts;
    std::vector<std::string> limits;  // the values of every --limit, in order
    bool has(const std::string& k) const { return opts.count(k) > 0; }
    std::string get(const std::string& k, const std::string& def = "") const {
        auto it = opts.find(k);
        return it == opts.end() ? def : it->second;
    }
};

const char* kFlags[] = {"--json", "--force", "--timings", "--verbose", "--no-draco", "--no-global-layer", "--whole-asset"};
const char* kValued[] = {"--record", "--bits", "--nbits", "--seed", "--sigma", "--growing", "--min-patch", "--h",
                         "--alpha", "--beta", "--min-psnr", "--alpha-detect", "--max-iterations", "--draco-qp", "--carriers",
                         "--target-psnr", "--resource-dir", "--sign", "--trust"};

Args parse(int argc, char** argv) {
    Args a;
    if (argc < 2) throw Usage("no command given");
    a.command = argv[1];
    for (int i = 2; i < argc; ++i) {
        std::string s = argv[i];
        if (s.rfind("--", 0) == 0) {
            std::string key = s, value;
            auto eq = s.find('=');
            if (eq != std::string::npos) { key = s.substr(0, eq); value = s.substr(eq + 1); }
            bool flag = false, valued = false;
            for (const char* f : kFlags) flag |= key == f;
            for (const char* v : kValued) valued |= key == v;
            if (key == "--limit") {
                if (eq == std::string::npos) {
                    if (i + 1 >= argc) throw Usage("option --limit needs NAME=N");
                    value = argv[++i];
                }
                a.limits.push_back(value);
            } else if (flag) {
                if (eq != std::string::npos) throw Usage("option " + key + " takes no value");
                a.opts[key] = "1";
            } else if (valued) {
                if (eq == std::string::npos) {
                    if (i + 1 >= argc) throw Usage("option " + key + " needs a value");
                    value = argv[++i];
                }
                a.opts[key] = value;
            } else {
                throw Usage("unknown option " + key);
            }
        } else {
            a.positional.push_back(s);
        }
    }
    return a;
}

// The process-wide input limits, with each --limit NAME=N applied.
void apply_limits(const Args& a) {
    Limits l;
    for (const std::string& item : a.limits) {
        const auto eq = item.find('=');
        const std::string name = item.substr(0, eq);
        const std::string value = eq == std::string::npos ? "" : item.substr(eq + 1);
        char* end = nullptr;
        errno = 0;
        const unsigned long long n = std::strtoull(value.c_str(), &end, 10);
        if (value.empty() || *end || errno || value[0] == '-') throw Usage("--limit " + name + " needs a non-negative integer");
        auto fit32 = [&](std::uint32_t& field) {
            if (n > 0xffffffffull) throw Usage("--limit " + name + " is at most 4294967295");
            field = static_cast<std::uint32_t>(n);
        };
        if (name == "file_bytes") l.max_file_bytes = n;
        else if (name == "vertices") l.max_vertices = n;
        else if (name == "faces") l.max_faces = n;
        else if (name == "polygon_vertices") fit32(l.max_polygon_vertices);
        else if (name == "vertex_faces") fit32(l.max_vertex_faces);
        else if (name == "json_depth") fit32(l.max_json_depth);
        else if (name == "record_bytes") l.max_record_bytes = n;
        else if (name == "record_patches") fit32(l.max_record_patches);
        else throw Usage("unknown limit '" + name + "'");
    }
    set_limits(l);
}

double num(const Args& a, const std::string& key, double def) {
    if (!a.has(key)) return def;
    const std::string v = a.get(key);
    char* end = nullptr;
    double d = std::strtod(v.c_str(), &end);
    if (v.empty() || *end || !std::isfinite(d)) throw Usage("option " + key + " needs a number, got '" + v + "'");
    return d;
}

std::uint64_t unsigned_num(const Args& a, const std::string& key, std::uint64_t def) {
    if (!a.has(key)) return def;
    const std::string v = a.get(key);
    if (v.empty() || v.find_first_not_of("0123456789") != std::string::npos)
        throw Usage("option " + key + " needs a non-negative integer, got '" + v + "'");
    return std::strtoull(v.c_str(), nullptr, 10);
}

// The detector's threshold: detect's --alpha P (embed's --alpha is the edge weight).
DetectOptions detect_options_from(const Args& a) {
    DetectOptions o;
    o.alpha = num(a, "--alpha", o.alpha);
    if (!(o.alpha > 0 && o.alpha < 1)) throw Usage("option --alpha needs a p-value threshold in (0, 1), got '" + a.get("--alpha") + "'");
    return o;
}

Params params_from(const Args& a) {
    Params p;
    p.sigma = num(a, "--sigma", p.sigma);
    p.growing_fraction = num(a, "--growing", p.growing_fraction);
    p.min_patch = num(a, "--min-patch", p.min_patch);
    p.h = num(a, "--h", p.h);
    p.alpha = num(a, "--alpha", p.alpha);
    p.beta = num(a, "--beta", p.beta);
    p.min_psnr = num(a, "--min-psnr", p.min_psnr);
    p.alpha_detect = num(a, "--alpha-detect", p.alpha_detect);
    p.max_iterations = static_cast<int>(num(a, "--max-iterations", p.max_iterations));
    return p;
}

void need_positional(const Args& a, std::size_t n, const char* what) {
    if (a.positional.size() != n)
        throw Usage(a.command + " takes " + what + " (" + std::to_string(a.positional.size()) + " given)");
}

bool exists(const std::string& p) {
    struct stat st;
    return lstat(p.c_str(), &st) == 0;
}

// Refuses early (before the work) what the output writer would refuse when
// publishing; the writer checks again, with the input's side files too.
void check_outputs(const Args& a, const std::string& in, const std::vector<std::string>& outs) {
    for (std::size_t i = 0; i < outs.size(); ++i) {
        if (io::same_file(in, outs[i]) || outs[i] == in)
            throw Usage("output " + outs[i] + " is the input file: refusing to overwrite it");
        for (std::size_t j = i + 1; j < outs.size(); ++j)
            if (outs[i] == outs[j]) throw Usage("the same path is given for two outputs: " + outs[i]);
        if (!a.has("--force") && exists(outs[i]))
            throw Usage(outs[i] + " exists: refusing to overwrite it (use --force)");
    }
}

#ifdef MESHMARK_CLI_WITH_GLTF
gltf::ReadOptions read_options(const Args& a) {
    gltf::ReadOptions r;
    r.allow_dir = a.get("--resource-dir");
    if (a.has("--resource-dir") && r.allow_dir.empty()) throw Usage("--resource-dir needs a folder");
    return r;
}
#endif

bool is_gltf(const std::string& path) {
#ifdef MESHMARK_CLI_WITH_GLTF
    return gltf::handles(path);
#else
    (void)path;
    return false;
#endif
}

struct Timer {
    bool on;
    std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
    void lap(const char* what) {
        auto t1 = std::chrono::steady_clock::now();
        if (on) std::fprintf(stderr, "meshmark: timing: %s %.3f s\n", what, std::chrono::duration<double>(t1 - t0).count());
        t0 = t1;
    }
};

std::string json_escape(const std::string& s) {
    std::string o;
    for (char c : s) {
        if (c == '"' || c == '\\') { o += '\\'; o += c; }
        else if (static_cast<unsigned char>(c) < 0x20) { char b[8]; std::snprintf(b, sizeof b, "\\u%04x", c); o += b; }
        else o += c;
    }
    return o;
}

// A key file's text; a file that cannot be read or parsed is invalid input (exit 3).
template <class Parse>
auto read_key(const std::string& path, Parse parse) {
    try {
        return parse(io::read_file(path));
    } catch (const Error& e) {
        throw Error(Status::invalid_record, path + ": " + e.what());
    }
}

// keygen SECRET [PUBLIC]: a fresh Ed25519 key pair, the secret file created
// readable by its owner only, both published together or neither.
int cmd_keygen(const Args& a) {
    if (a.positional.empty() || a.positional.size() > 2) throw Usage("keygen needs SECRET_KEY [PUBLIC_KEY]");
    const std::string secret = a.positional[0];
    const std::string pub = a.positional.size() > 1 ? a.positional[1] : secret + ".pub";
    check_outputs(a, "", {secret, pub});
    const SigningKey key = generate_signing_key();
    io::OutputSet outputs(a.has("--force"));
    const mode_t old_mask = umask(077);
    try {
        outputs.stage(secret, secret_key_text(key));
    } catch (...) {
        umask(old_mask);
        throw;
    }
    umask(old_mask);
    outputs.stage(pub, public_key_text(key));
    outputs.publish();
    const std::string fp = key_fingerprint(public_key_hex(key));
    std::printf("key %s: secret key %s (keep it private), public key %s\n", fp.c_str(), secret.c_str(), pub.c_str());
    return 0;
}

// Who signed the record embed wrote.
void print_record_signer(const EmbedOptions& eo) {
    if (eo.sign) std::printf("record signed by %s\n", key_fingerprint(public_key_hex(eo.signing_key)).c_str());
    else std::printf("record unsigned (embed --sign SECRET_KEY signs it)\n");
}

int cmd_embed(const Args& a) {
    need_positional(a, 2, "IN OUT");
    if (!a.has("--record")) throw Usage("embed needs --record REC.json");
    const std::string in = a.positional[0], out = a.positional[1], rec_path = a.get("--record");
    check_outputs(a, in, {out, rec_path});
    EmbedOptions eo;
    eo.params = params_from(a);
    eo.bits = a.get("--bits");
    if (a.has("--bits") && eo.bits.empty()) throw Usage("--bits needs a string of 0 and 1");
    if (a.has("--bits") && a.has("--nbits")) throw Usage("give --bits or --nbits, not both");
    eo.nbits = static_cast<int>(unsigned_num(a, "--nbits", 12));
    eo.seed = unsigned_num(a, "--seed", 0);
    eo.carriers = static_cast<int>(unsigned_num(a, "--carriers", 0));
    eo.target_psnr = num(a, "--target-psnr", 0.0);
    if (a.has("--target-psnr") && !(eo.target_psnr > 0)) throw Usage("--target-psnr needs a PSNR in dB, above 0");
    eo.global_layer = !a.has("--no-global-layer");
    if (a.has("--sign")) {
        eo.sign = true;
        eo.signing_key = read_key(a.get("--sign"), signing_key_from_text);
    }
    Timer t{a.has("--timings")};
#ifdef MESHMARK_CLI_WITH_GLTF
    if (is_gltf(in) || is_gltf(out)) {
        if (!is_gltf(in) || !is_gltf(out)) throw Usage("glTF input needs a glTF output (.glb or .gltf) and back");
        gltf::AssetEmbedOptions ao;
        ao.embed = eo;
        if (a.has("--draco-qp")) throw Usage("--draco-qp is not supported yet: Draco input keeps its quantization");
        ao.write.no_draco = a.has("--no-draco");
        ao.whole_asset = a.has("--whole-asset");
        ao.write.overwrite = a.has("--force");
        ao.read = read_options(a);
        ao.record_path = rec_path;  // published with the output, before it
        gltf::AssetEmbedResult r = gltf::embed_file(in, out, ao);
        t.lap("embed (asset)");
        if (r.whole_asset) {
            std::size_t in_mark = 0;
            for (const auto& mo : r.meshes) in_mark += mo.marked ? 1 : 0;
            std::printf("whole asset: %zu meshes marked as one surface, "
                        "capacity %zu bits, PSNR %.2f dB\n", in_mark, r.capacity, r.psnr);
        }
        for (const auto& mo : r.meshes) {
            if (r.whole_asset && mo.marked) continue;
            if (mo.marked)
                std::printf("mesh %d '%s': marked, %zu vertices, PSNR %.2f dB, read back from the output with BER %.3f\n",
                            mo.mesh, mo.name.c_str(), mo.welded_vertices, mo.psnr, mo.verify_ber);
            else
                std::printf("mesh %d '%s': skipped: %s\n", mo.mesh, mo.name.c_str(), mo.reason.c_str());
        }
        std::printf("marked %s -> %s, record %s\n", in.c_str(), out.c_str(), rec_path.c_str());
        print_record_signer(eo);
        return 0;
    }
#endif
    io::Document doc = io::Document::read(in);
    t.lap("read");
    EmbedResult r = embed(doc.mesh(), eo);
    t.lap("embed");
    // Both complete on disk, then published record first: the marked mesh
    // never exists without its record.
    io::OutputSet outputs(a.has("--force"));
    outputs.protect(in);
    outputs.stage(rec_path, r.record.to_json());
    outputs.stage(out, doc.encode(out, r.positions.data()));
    outputs.publish();
    t.lap("write");
    std::printf("marked %s -> %s: %zu bits %s, PSNR %.2f dB, strength h %.4g, record %s\n", in.c_str(), out.c_str(),
                r.record.bits.size(), r.record.bits.c_str(), r.psnr, r.record.params.h, rec_path.c_str());
    print_record_signer(eo);
    return 0;
}

std::string read_record_text(const std::string& path) {
    try {
        return io::read_file(path);
    } catch (const Error& e) {
        throw Error(Status::invalid_record, std::string("record ") + e.what());
    }
}

Record load_record(const std::string& path) {
    const std::string text = read_record_text(path);
    try {
        return Record::from_json(text);
    } catch (const Error& e) {
        throw Error(Status::invalid_record, path + ": " + e.what());
    }
}

// detect --trust KEY.pub: the signer the claim must come from ("" without
// the option), as a fingerprint.
std::string trusted_signer(const Args& a) {
    if (!a.has("--trust")) return "";
    return key_fingerprint(read_key(a.get("--trust"), public_key_from_text));
}

// The signer lines of detect's text output; with --trust, whether it is the
// trusted key.
void print_signer(const std::string& signer, const std::string& trusted) {
    if (signer == "unsigned") std::printf("  unsigned record: anyone could have written it\n");
    else std::printf("  signed by %s\n", signer.c_str());
    if (!trusted.empty())
        std::printf("  %s\n", signer == trusted ? ("the signer is the trusted key " + trusted).c_str()
                                                 : ("NOT signed by the trusted key " + trusted).c_str());
}

// A report's JSON with "trusted" added when --trust was given.
std::string with_trust(const std::string& report_json, const std::string& signer, const std::string& trusted) {
    if (trusted.empty() || report_json.size() < 2 || report_json[0] != '{') return report_json;
    return std::string("{\"trusted\":") + (signer == trusted ? "true" : "false") +
           (report_json.size() > 2 ? "," : "") + report_json.substr(1);
}

// detect's headline: the graded verdict (meshmark::verdict_of), with the
// false-positive rate a "probable" reading stands at.
std::string headline(const std::string& verdict, double p_value, double alpha) {
    if (verdict == "detected") return "watermark DETECTED";
    if (verdict != "probable") return "no watermark found";
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "watermark PROBABLE (p-value %.3g above alpha %g, within %g alpha: an unmarked copy reads so with "
                  "probability at most %g)",
                  p_value, alpha, kProbableFactor, kProbableFactor * alpha);
    return buf;
}

int cmd_detect(const Args& a) {
    need_positional(a, 1, "IN");
    if (!a.has("--record")) throw Usage("detect needs --record REC.json");
    const std::string in = a.positional[0];
    Timer t{a.has("--timings")};
#ifdef MESHMARK_CLI_WITH_GLTF
    std::string asset_rec_text = is_gltf(in) ? "" : read_record_text(a.get("--record"));
    if (is_gltf(in) || gltf::is_asset_record(asset_rec_text)) {
        // a glTF asset, or a single-mesh export of one read with its asset record
        std::string rec_text = is_gltf(in) ? read_record_text(a.get("--record")) : asset_rec_text;
        const DetectOptions opts = detect_options_from(a);
        const std::string trusted = trusted_signer(a);
        gltf::AssetReport rep = is_gltf(in) ? gltf::detect_file(in, rec_text, read_options(a), opts)
                                            : gltf::detect_surface(io::Document::read(in).mesh(), rec_text, opts);
        t.lap("detect (asset)");
        if (a.has("--json")) {
            std::printf("%s\n", with_trust(rep.to_json(), rep.signer, trusted).c_str());
        } else {
            std::printf("%s: %s\n", in.c_str(), headline(rep.overall.verdict, rep.overall.p_value, rep.alpha).c_str());
            print_signer(rep.signer, trusted);
            for (const auto& md : rep.meshes) {
                std::string which = md.whole_asset ? md.matched_name
                                                   : "mesh " + std::to_string(md.matched_mesh) + " '" + md.matched_name + "'";
                if (md.run > 1)  // the recorded mesh split into consecutive meshes, read as one
                    which = "meshes " + std::to_string(md.matched_mesh) + " to " +
                            std::to_string(md.matched_mesh + static_cast<int>(md.run) - 1) + " as one";
                std::printf("  %s: %s, bits %s (expected %s), BER %.3f, p-value %.3g (corrected for the record's entries %.3g)\n",
                            which.c_str(), md.detected ? "detected" : "not detected", md.report.bits.c_str(),
                            md.report.expected_bits.c_str(), md.report.ber, md.report.p_value, md.p_value_corrected);
            }
        }
        return rep.detected && (trusted.empty() || rep.signer == trusted) ? 0 : 1;
    }
#endif
    const DetectOptions opts = detect_options_from(a);
    const std::string trusted = trusted_signer(a);
    io::Document doc = io::Document::read(in);  // the mesh first: its limits are checked whatever the record
    Record rec = load_record(a.get("--record"));
    t.lap("read");
    Report rep = detect(doc.mesh(), rec, opts);
    t.lap("detect");
    if (a.has("--json")) {
        std::printf("%s\n", with_trust(rep.to_json(), rep.signer, trusted).c_str());
    } else {
        std::printf("%s: %s\n  bits     %s\n  expected %s\n  BER %.3f (read bits: %.3f), p-value %.3g, %zu patches, %zu matched\n",
                    in.c_str(), headline(rep.verdict, rep.p_value, opts.alpha).c_str(), rep.bits.c_str(),
                    rep.expected_bits.c_str(), rep.ber, rep.ber_read, rep.p_value, rep.patches, rep.matched);
        print_signer(rep.signer, trusted);
        // The carriers behind the verdict, and how many carry parity checks
        // rather than payload bits (docs/method.md §6).
        std::printf("  carriers %zu read of %zu, %zu agree; %zu carry parity checks\n", rep.carriers_read,
                    rec.patches.size(), rep.carriers_correct, rec.parity.size());
        // Each layer's own reading and p-value (docs/method.md §8).
        if (rep.global_layer)
            std::printf("  local layer p-value %.3g; global layer %zu read of %zu, %zu agree, p-value %.3g\n",
                        rep.local_p_value, rep.global_carriers_read, rep.global_carrier_bits.size(),
                        rep.global_carriers_correct, rep.global_p_value);
        // A re-posed copy: windows read at the record's vertices, and those
        // the pose deformed, left unread (docs/method.md §5).
        if (rep.hinted > 0 || rep.reshaped > 0)
            std::printf("  re-posed copy: %zu windows read at the record's vertices, %zu left unread (reshaped by the pose)\n",
                        rep.hinted, rep.reshaped);
    }
    return rep.detected && (trusted.empty() || rep.signer == trusted) ? 0 : 1;
}

int cmd_recover(const Args& a) {
    need_positional(a, 2, "IN OUT");
    if (!a.has("--record")) throw Usage("recover needs --record REC.json");
    const std::string in = a.positional[0], out = a.positional[1];
    check_outputs(a, in, {out});
    Timer t{a.has("--timings")};
#ifdef MESHMARK_CLI_WITH_GLTF
    if (is_gltf(in) || is_gltf(out)) {
        if (!is_gltf(in) || !is_gltf(out)) throw Usage("glTF input needs a glTF output (.glb or .gltf) and back");
        std::string rec_text = read_record_text(a.get("--record"));
        gltf::WriteOptions wo;
        wo.overwrite = a.has("--force");
        gltf::AssetRecoverResult r = gltf::recover_file(in, out, rec_text, read_options(a), wo);
        t.lap("recover (asset)");
        std::printf("recovered %s -> %s (%zu mesh entries)\n", in.c_str(), out.c_str(), r.report.meshes.size());
        return 0;
    }
#endif
    const DetectOptions opts = detect_options_from(a);
    Record rec = load_record(a.get("--record"));
    io::Document doc = io::Document::read(in);
    t.lap("read");
    RecoverResult r = recover(doc.mesh(), rec, opts);
    t.lap("recover");
    io::OutputSet outputs(a.has("--force"));
    outputs.protect(in);
    outputs.stage(out, doc.encode(out, r.positions.data()));
    outputs.publish();
    t.lap("write");
    std::printf("recovered %s -> %s (mark read with BER %.3f)\n", in.c_str(), out.c_str(), r.report.ber);
    return 0;
}

// A dispute's check (docs/claims.md): the original's geometry against the
// record's commitment to it.
int cmd_verify_original(const Args& a) {
    need_positional(a, 2, "ORIGINAL REC.json");
    const std::string in = a.positional[0];
    const Record rec = load_record(a.positional[1]);
    const std::string differs = verify_original(io::Document::read(in).mesh(), rec);
    if (differs.empty()) {
        std::printf("%s: the original of this record (sha512 %s...; signer %s)\n", in.c_str(), rec.original.substr(0, 16).c_str(),
                    rec.signer().c_str());
        return 0;
    }
    std::printf("%s: NOT the original of this record: %s\n", in.c_str(), differs.c_str());
    return 1;
}

int cmd_info(const Args& a) {
    need_positional(a, 1, "IN");
    const std::string in = a.positional[0];
#ifdef MESHMARK_CLI_WITH_GLTF
    if (is_gltf(in)) {
        gltf::AssetInfo info = gltf::info_file(in, params_from(a), read_options(a));
        if (a.has("--json")) {
            std::printf("%s\n", info.to_json().c_str());
        } else {
            std::printf("%s: %zu meshes\n", in.c_str(), info.meshes.size());
            for (const auto& mi : info.meshes) {
                std::printf("  mesh %d '%s': %zu vertices (%zu stored), %zu faces, %zu patches, capacity %zu bits%s%s\n",
                            mi.mesh, mi.name.c_str(), mi.vertices, mi.stored_vertices, mi.faces, mi.patches, mi.capacity,
                            mi.unusable.empty() ? "" : ", not markable: ", mi.unusable.c_str());
            }
        }
        return 0;
    }
#endif
    io::Document doc = io::Document::read(in);
    Analysis an = analyze(doc.mesh(), params_from(a));
    if (a.has("--json")) {
        std::ostringstream os;
        os << "{\"file\":\"" << json_escape(in) << "\",\"vertices\":" << an.vertex_count << ",\"faces\":" << an.face_count
           << ",\"welded_vertices\":" << an.welded_vertex_count << ",\"used_faces\":" << an.used_face_count
           << ",\"components\":" << an.components << ",\"boundary_edges\":" << an.boundary_edges
           << ",\"nonmanifold_edges\":" << an.nonmanifold_edges << ",\"patches\":" << an.patches.size()
           << ",\"capacity\":" << an.capacity << ",\"patch_sizes\":[";
        for (std::size_t i = 0; i < an.patches.size(); ++i) os << (i ? "," : "") << an.patches[i].vertices.size();
        os << "],\"warnings\":[";
        for (std::size_t i = 0; i < an.warnings.size(); ++i) os << (i ? "," : "") << "\"" << json_escape(an.warnings[i]) << "\"";
        os << "]}";
        std::printf("%s\n", os.str().c_str());
    } else {
        std::printf("%s: %zu vertices (%zu after welding), %zu faces, %zu components, %zu boundary edges, %zu non-manifold edges\n"
                    "  %zu significant patches, capacity %zu bits\n",
                    in.c_str(), an.vertex_count, an.welded_vertex_count, an.face_count, an.components,
                    an.boundary_edges, an.nonmanifold_edges, an.patches.size(), an.capacity);
        for (auto& w : an.warnings) std::printf("  note: %s\n", w.c_str());
    }
    return 0;
}

#ifdef MESHMARK_CLI_WITH_GLTF
// Sum over the points of b of the squared distance to the nearest point of a
// (exact: a uniform grid over a, searched in growing shells of cells). Stops
// early, returning more than limit, once the sum exceeds limit.
double nearest_se(const std::vector<double>& a, const std::vector<double>& b, double limit) {
    const std::size_t na = a.size() / 3, nb = b.size() / 3;
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (std::size_t i = 0; i < na; ++i)
        for (int k = 0; k < 3; ++k) { lo[k] = std::min(lo[k], a[3 * i + k]); hi[k] = std::max(hi[k], a[3 * i + k]); }
    const double diag = std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) + (hi[2] - lo[2]) * (hi[2] - lo[2]));
    const double h = std::max(diag / std::max(1.0, std::cbrt(static_cast<double>(na))), 1e-300);
    long dim[3];
    for (int k = 0; k < 3; ++k) dim[k] = std::min(1L << 20, static_cast<long>((hi[k] - lo[k]) / h) + 1);
    auto cell = [&](const double* p, long c[3]) {
        for (int k = 0; k < 3; ++k) c[k] = std::max(0L, std::min(dim[k] - 1, static_cast<long>(std::floor((p[k] - lo[k]) / h))));
    };
    auto key = [&](long x, long y, long z) { return (static_cast<std::uint64_t>(x) * dim[1] + y) * dim[2] + z; };
    std::vector<std::pair<std::uint64_t, std::uint32_t>> cells(na);
    for (std::size_t i = 0; i < na; ++i) {
        long c[3];
        cell(&a[3 * i], c);
        cells[i] = {key(c[0], c[1], c[2]), static_cast<std::uint32_t>(i)};
    }
    std::sort(cells.begin(), cells.end());
    const long rmax = std::max(dim[0], std::max(dim[1], dim[2]));
    double total = 0;
    for (std::size_t j = 0; j < nb && total <= limit; ++j) {
        const double* q = &b[3 * j];
        long c[3];
        cell(q, c);
        double best = std::numeric_limits<double>::infinity();
        auto scan = [&](long x, long y, long z) {
            if (x < 0 || y < 0 || z < 0 || x >= dim[0] || y >= dim[1] || z >= dim[2]) return;
            const std::uint64_t k = key(x, y, z);
            for (auto it = std::lower_bound(cells.begin(), cells.end(), std::make_pair(k, std::uint32_t(0)));
                 it != cells.end() && it->first == k; ++it) {
                const double* p = &a[3 * it->second];
                best = std::min(best, (p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]));
            }
        };
        for (long r = 0; r <= rmax; ++r) {
            for (long x = -r; x <= r; ++x)  // the cells at Chebyshev distance r
                for (long y = -r; y <= r; ++y) {
                    if (std::labs(x) == r || std::labs(y) == r) {
                        for (long z = -r; z <= r; ++z) scan(c[0] + x, c[1] + y, c[2] + z);
                    } else {
                        scan(c[0] + x, c[1] + y, c[2] - r);
                        scan(c[0] + x, c[1] + y, c[2] + r);
                    }
                }
            // every point outside the cells searched is at least `reach` away
            // (none if q, clamped onto the grid, is still outside them)
            double reach = 1e300;
            for (int k = 0; k < 3; ++k)
                reach = std::min(reach, std::min(q[k] - (lo[k] + (c[k] - r) * h), lo[k] + (c[k] + r + 1) * h - q[k]));
            if (reach > 0 && best <= reach * reach) break;
            if (reach > 0 && total + std::min(best, reach * reach) > limit) { best = std::min(best, reach * reach); break; }  // loses anyway
        }
        total += best;
    }
    return total;
}

// compare for two glTF assets: mesh k of OTHER against mesh k of ORIGINAL,
// each over its welded surface vertices (as embed reports its PSNR).
int compare_gltf(const std::string& pa, const std::string& pb) {
    gltf::Asset x = gltf::Asset::read_file(pa), y = gltf::Asset::read_file(pb);
    if (x.meshes().size() != y.meshes().size())
        throw Error(Status::invalid_mesh, pb + " has " + std::to_string(y.meshes().size()) + " meshes, " + pa + " has " +
                                              std::to_string(x.meshes().size()));
    double lowest = std::numeric_limits<double>::infinity();
    std::size_t compared = 0;
    std::string why_not;
    for (std::size_t k = 0; k < x.meshes().size(); ++k) {
        const gltf::MeshPart& mx = x.meshes()[k];
        const gltf::MeshPart& my = y.meshes()[k];
        const std::size_t n = mx.surface.vertex_count();
        std::printf("mesh %d '%s': ", mx.mesh_index, mx.name.c_str());
        std::string skip;
        if (n == 0 || my.surface.vertex_count() == 0) skip = "no triangle surface";
        else if (my.surface.vertex_count() != n)
            skip = std::to_string(my.surface.vertex_count()) + " vertices, the original has " + std::to_string(n);
        if (!skip.empty()) {
            std::printf("not compared: %s\n", skip.c_str());
            if (why_not.empty()) why_not = "mesh " + std::to_string(mx.mesh_index) + ": " + skip;
            continue;
        }
        // By index; but a Draco re-encode may store the points in another
        // order: then pair each vertex of OTHER with its nearest original
        // vertex when that explains the data far better (a mark moves
        // vertices much less than their spacing).
        const std::vector<double>& A = mx.surface.positions;
        const std::vector<double>& B = my.surface.positions;
        double se = 0;
        std::size_t moved = 0;
        for (std::size_t i = 0; i < n; ++i) {
            double d = 0;
            for (int c = 0; c < 3; ++c) d += (A[3 * i + c] - B[3 * i + c]) * (A[3 * i + c] - B[3 * i + c]);
            se += d;
            moved += d > 0;
        }
        bool by_nearest = false;
        if (moved > n / 2) {
            const double se_near = nearest_se(A, B, se / 100);
            if (se_near < se / 100) { se = se_near; by_nearest = true; }
        }
        double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
        for (std::size_t i = 0; i < n; ++i)
            for (int c = 0; c < 3; ++c) { lo[c] = std::min(lo[c], A[3 * i + c]); hi[c] = std::max(hi[c], A[3 * i + c]); }
        const double diag = std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) + (hi[2] - lo[2]) * (hi[2] - lo[2]));
        const double db = se == 0 ? std::numeric_limits<double>::infinity()
                                  : 20.0 * std::log10(diag / std::sqrt(se / static_cast<double>(n)));
        std::printf("PSNR %.2f dB over %zu vertices%s\n", db, n,
                    by_nearest ? " (paired by nearest position: the other file stores them in another order)" : "");
        lowest = std::min(lowest, db);
        ++compared;
    }
    if (compared == 0) throw Error(Status::invalid_mesh, "no mesh of " + pb + " can be compared with " + pa + " (" + why_not + ")");
    std::printf("PSNR %.2f dB (lowest of %zu compared mesh%s)\n", lowest, compared, compared == 1 ? "" : "es");
    return 0;
}
#endif

int cmd_compare(const Args& a) {
    need_positional(a, 2, "ORIGINAL OTHER");
    const std::string pa = a.positional[0], pb = a.positional[1];
#ifdef MESHMARK_CLI_WITH_GLTF
    if (is_gltf(pa) || is_gltf(pb)) {
        if (!is_gltf(pa) || !is_gltf(pb)) throw Usage("compare needs two glTF files (.glb or .gltf) or two mesh files");
        return compare_gltf(pa, pb);
    }
#endif
    io::Document x = io::Document::read(pa);
    io::Document y = io::Document::read(pb);
    if (x.mesh().vertex_count() != y.mesh().vertex_count())
        throw Error(Status::invalid_mesh, pb + " has " + std::to_string(y.mesh().vertex_count()) + " vertices, " + pa +
                                              " has " + std::to_string(x.mesh().vertex_count()));
    double db = psnr(x.mesh(), y.mesh().positions.data());
    std::printf("PSNR %.2f dB\n", db);
    return 0;
}

// SIGINT, SIGTERM, SIGHUP: remove the outputs being written, then die of the
// signal as before.
void remove_outputs_and_die(int sig) {
    io::remove_pending_outputs();
    std::signal(sig, SIG_DFL);
    std::raise(sig);
}

// For the time of one command: the handlers above, and SIGXFSZ ignored, so
// that a file size limit makes the write fail (EFBIG) and be reported and
// cleaned up like any failed write instead of killing the process. The
// caller's handlers come back afterwards (the Python console script runs
// this in the interpreter's process).
class SignalGuard {
public:
    SignalGuard() {
        struct sigaction sa;
        std::memset(&sa, 0, sizeof sa);
        sigemptyset(&sa.sa_mask);
        for (std::size_t i = 0; i < kCount; ++i) {
            sa.sa_handler = kSignals[i] == SIGXFSZ ? SIG_IGN : remove_outputs_and_die;
            sigaction(kSignals[i], &sa, &old_[i]);
        }
    }
    ~SignalGuard() {
        for (std::size_t i = 0; i < kCount; ++i) sigaction(kSignals[i], &old_[i], nullptr);
    }
    SignalGuard(const SignalGuard&) = delete;
    SignalGuard& operator=(const SignalGuard&) = delete;

private:
    static constexpr std::size_t kCount = 4;
    static constexpr int kSignals[kCount] = {SIGINT, SIGTERM, SIGHUP, SIGXFSZ};
    struct sigaction old_[kCount];
};
constexpr int SignalGuard::kSignals[SignalGuard::kCount];
// A message as one printable line: control characters (a newline or an
// escape sequence from a name in a file) are written as \xHH.
std::string one_line(const std::string& message) {
    std::string out;
    for (unsigned char c : message) {
        if (c >= 0x20 && c != 0x7f) {
            out += static_cast<char>(c);
        } else {
            char hex[8];
            std::snprintf(hex, sizeof hex, "\\x%02x", c);
            out += hex;
        }
    }
    return out;
}

int exit_code(Status s) {
    switch (s) {
        case Status::capacity: return 4;
        case Status::invalid_argument: return 2;
        case Status::internal: return 5;
        default: return 3;
    }
}

// --verbose: the library's diagnostics to stderr, one line each, for the
// command's duration (the caller's own callback, e.g. Python's, set again after).
class VerboseLog {
public:
    explicit VerboseLog(bool on) : on_(on) {
        if (on_) previous_ = meshmark::set_log_callback([](const std::string& m) { std::fprintf(stderr, "%s\n", m.c_str()); });
    }
    ~VerboseLog() {
        if (on_) meshmark::set_log_callback(std::move(previous_));
    }
    VerboseLog(const VerboseLog&) = delete;
    VerboseLog& operator=(const VerboseLog&) = delete;

private:
    bool on_;
    meshmark::LogCallback previous_;
};

}  // namespace

extern "C" int meshmark_cli_main(int argc, char** argv) {
    try {
        if (argc >= 2 && (!std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") || !std::strcmp(argv[1], "help"))) {
            std::printf("%s", kHelp);
            return 0;
        }
        if (argc >= 2 && (!std::strcmp(argv[1], "version") || !std::strcmp(argv[1], "--version"))) {
            std::printf("meshmark %s\n", MESHMARK_VERSION_STRING);
            return 0;
        }
        Args a = parse(argc, argv);
        const VerboseLog verbose(a.has("--verbose") || std::getenv("MESHMARK_DEBUG") != nullptr);
        SignalGuard signals;
        apply_limits(a);
        if (a.command == "embed") return cmd_embed(a);
        if (a.command == "detect") return cmd_detect(a);
        if (a.command == "recover") return cmd_recover(a);
        if (a.command == "info") return cmd_info(a);
        if (a.command == "compare") return cmd_compare(a);
        if (a.command == "keygen") return cmd_keygen(a);
        if (a.command == "verify-original") return cmd_verify_original(a);
        throw Usage("unknown command '" + a.command + "'");
    } catch (const Usage& e) {
        std::fprintf(stderr, "meshmark: error: %s (see meshmark --help)\n", one_line(e.what()).c_str());
        return 2;
    } catch (const Error& e) {
        std::fprintf(stderr, "meshmark: error: %s\n", one_line(e.what()).c_str());
        return exit_code(e.code());
    } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "meshmark: error: out of memory\n");
        return 5;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "meshmark: error: internal: %s\n", one_line(e.what()).c_str());
        return 5;
    }
}
