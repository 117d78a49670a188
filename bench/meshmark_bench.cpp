// meshmark-bench: how long embed, detect and recover take on real corpus
// models, and how much memory they need. A benchmark, not a test.
//
//   meshmark-bench [--models A,B,...] [--reps N] [--corpus DIR] [--seed S]
//                  [--bits N] [--target-psnr DB] [--timeout SECONDS]
//
// Each model runs in a forked child process, so its peak resident memory
// (getrusage ru_maxrss) is its own and not the high-water mark of the models
// before it. In the child: read the file once, then N repetitions of
//   embed (nbits, fixed seed) -> detect (marked mesh, record read back from
//   its JSON) -> recover (marked mesh),
// each stage timed with a monotonic clock (wall) and with the process CPU
// clock. The library is single-threaded; the child checks that it ran on one
// thread. The machine may be shared: the load average is printed with every
// model, and the figures to quote are the medians.
//
// Results are checked, not just timed: detection of the marked mesh must read
// BER 0 and say "detected", recovery must detect too, and every repetition must
// give the same marked positions (the embedder is deterministic for a seed).
// The output is Markdown (tables) on stdout; the exit status is 1 if any model
// that loaded failed a check, 0 otherwise (a model that cannot be read or that
// refuses the payload is reported, not counted as a failure).

#include <sys/resource.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <dirent.h>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "meshmark/io.hpp"
#include "meshmark/meshmark.hpp"
#ifdef MESHMARK_BENCH_WITH_GLTF
#include "meshmark/gltf.hpp"
#endif

#ifndef MESHMARK_BENCH_SOURCE_DIR
#define MESHMARK_BENCH_SOURCE_DIR "."
#endif
#ifndef MESHMARK_BENCH_BUILD_TYPE
#define MESHMARK_BENCH_BUILD_TYPE "?"
#endif
#ifndef MESHMARK_BENCH_COMPILER
#define MESHMARK_BENCH_COMPILER "?"
#endif

namespace {

// Default set: corpus models from ~10 k to ~135 k vertices (OBJ/PLY, plus a
// ~109 k-vertex glTF model in case igea.ply, the largest, cannot be read).
const char* kDefaultModels[] = {
    "classic/correspondence/dragon.obj",   // 10 k
    "classic/alecjacobson/rocker-arm.obj", // 10 k
    "classic/alecjacobson/beast.obj",      // 32 k
    "classic/libigl/armadillo.obj",        // 43 k
    "classic/alecjacobson/horse.ply",      // 48 k
    "classic/alecjacobson/nefertiti.obj",  // 50 k
    "classic/euclid/dragon.ply",           // 50 k
#ifdef MESHMARK_BENCH_WITH_GLTF
    "draco/threedscans_eagle.glb",         // 109 k
#endif
    "classic/alecjacobson/igea.ply",       // 134 k
};

// The goal of issue 2: 50 k vertices embedded in <= 1 s, detected in <= 0.3 s.
const double kGoalEmbed = 1.0, kGoalDetect = 0.3;
const std::size_t kGoalMinV = 45000, kGoalMaxV = 55000;

struct Options {
    std::vector<std::string> models;
    int reps = 3;
    int nbits = 12;
    std::uint64_t seed = 20261214;
    int timeout = 900;
    double target_psnr = 0;  // EmbedOptions::target_psnr (0: off)
    std::string corpus;
};

[[noreturn]] void usage_error(const std::string& msg) {
    std::fprintf(stderr, "meshmark-bench: error: %s\n", msg.c_str());
    std::fprintf(stderr,
                 "usage: meshmark-bench [--models A,B,...] [--reps N] [--corpus DIR] [--seed S]\n"
                 "                      [--bits N] [--target-psnr DB] [--timeout SECONDS]\n");
    std::exit(2);
}

long parse_int(const std::string& flag, const std::string& v, long lo, long hi) {
    char* end = nullptr;
    errno = 0;
    long x = std::strtol(v.c_str(), &end, 10);
    if (v.empty() || *end != '\0' || errno != 0 || x < lo || x > hi)
        usage_error(flag + " wants an integer from " + std::to_string(lo) + " to " +
                    std::to_string(hi) + ", not '" + v + "'");
    return x;
}

bool is_dir(const std::string& p) {
    DIR* d = opendir(p.c_str());
    if (!d) return false;
    closedir(d);
    return true;
}

std::string find_corpus(const std::string& given) {
    if (!given.empty()) {
        if (!is_dir(given)) usage_error("--corpus " + given + ": not a folder");
        return given;
    }
    if (const char* env = std::getenv("MESHMARK_CORPUS")) {
        if (*env) {
            if (!is_dir(env)) usage_error(std::string("MESHMARK_CORPUS=") + env + ": not a folder");
            return env;
        }
    }
    for (const std::string& p : {std::string(MESHMARK_BENCH_SOURCE_DIR) + "/../shared/corpus",
                                 std::string("../shared/corpus")})
        if (is_dir(p)) {
            char* real = realpath(p.c_str(), nullptr);
            std::string out = real ? real : p;
            std::free(real);
            return out;
        }
    usage_error("no corpus folder: set MESHMARK_CORPUS or pass --corpus DIR");
}

Options parse(int argc, char** argv) {
    Options o;
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) usage_error(a + " needs a value");
            return argv[++i];
        };
        if (a == "--help" || a == "-h") {
            std::printf(
                "meshmark-bench: time embed, detect and recover and measure peak memory per model.\n"
                "  --models A,B,...  corpus-relative (or absolute) paths; default: 10 k to 135 k vertices\n"
                "  --reps N          repetitions per model (default 3); median and min are reported\n"
                "  --corpus DIR      corpus folder (default: $MESHMARK_CORPUS, else ../shared/corpus)\n"
                "  --seed S          embedding seed (default 20261214)\n"
                "  --bits N          payload length (default 12)\n"
                "  --target-psnr DB  embed with this PSNR budget (the strength search; default off)\n"
                "  --timeout S       per-model limit in seconds (default 900)\n");
            std::exit(0);
        } else if (a == "--models") {
            std::string v = value();
            std::stringstream ss(v);
            std::string item;
            while (std::getline(ss, item, ','))
                if (!item.empty()) o.models.push_back(item);
            if (o.models.empty()) usage_error("--models wants a comma-separated list of model paths");
        } else if (a == "--reps") {
            o.reps = static_cast<int>(parse_int(a, value(), 1, 1000));
        } else if (a == "--bits") {
            o.nbits = static_cast<int>(parse_int(a, value(), 1, 256));
        } else if (a == "--seed") {
            o.seed = static_cast<std::uint64_t>(parse_int(a, value(), 1, 0x7fffffffL));
        } else if (a == "--target-psnr") {
            o.target_psnr = static_cast<double>(parse_int(a, value(), 70, 200));
        } else if (a == "--timeout") {
            o.timeout = static_cast<int>(parse_int(a, value(), 1, 86400));
        } else if (a == "--corpus") {
            o.corpus = value();
        } else {
            usage_error("unknown argument '" + a + "'");
        }
    }
    if (o.models.empty())
        for (const char* m : kDefaultModels) o.models.push_back(m);
    o.corpus = find_corpus(o.corpus);
    return o;
}

std::string read_line(const char* path) {
    std::ifstream f(path);
    std::string s;
    std::getline(f, s);
    return s;
}

std::string load_average() {
    std::string s = read_line("/proc/loadavg");  // "1.00 0.80 0.50 2/300 1234"
    std::stringstream ss(s);
    std::string a, b, c;
    ss >> a >> b >> c;
    return a.empty() ? std::string("?") : a + " " + b + " " + c;
}

std::string cpu_model() {
    std::ifstream f("/proc/cpuinfo");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind("model name", 0) == 0) {
            auto p = line.find(':');
            if (p != std::string::npos) return line.substr(p + 2);
        }
    return "?";
}

double wall_now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double cpu_now() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

long maxrss_kib() {
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    return ru.ru_maxrss;  // KiB on Linux
}

int thread_count() {
    DIR* d = opendir("/proc/self/task");
    if (!d) return -1;
    int n = 0;
    while (dirent* e = readdir(d))
        if (e->d_name[0] != '.') ++n;
    closedir(d);
    return n;
}

// What a child sends back through its pipe: plain old data, same binary.
constexpr int kMaxReps = 1000;
struct Result {
    int status = 0;  // 0 ran; 1 could not read the model; 2 embed refused/failed; 3 later stage threw
    char message[600] = {0};
    char source[160] = {0};  // what was measured (for glTF: which mesh)
    std::uint64_t vertices = 0, faces = 0;
    double load_wall = 0;
    long rss_start_kib = 0, rss_loaded_kib = 0, rss_peak_kib = 0;
    int reps = 0;
    double embed_wall[kMaxReps], detect_wall[kMaxReps], recover_wall[kMaxReps];
    double embed_cpu[kMaxReps], detect_cpu[kMaxReps], recover_cpu[kMaxReps];
    double analyze_wall[kMaxReps], analyze_cpu[kMaxReps];  // analyze() alone: the share of the fixed analysis
    std::uint64_t patches = 0, capacity = 0;
    // checks (from every repetition)
    int bits = 0;
    int iterations = 0;
    double psnr_marked = 0, psnr_recovered = 0;
    double ber_worst = 0, p_value_worst = 0, recover_ber_worst = 0;
    bool all_detected = true, all_recover_detected = true, deterministic = true;
    int threads = 0;
    char load_at_start[40] = {0};
};

void set_message(Result& r, const std::string& m) {
    std::snprintf(r.message, sizeof r.message, "%s", m.c_str());
}

// Loads a model into a meshmark::Mesh: OBJ/PLY/OFF/STL through io::Document,
// .glb/.gltf through meshmark::gltf (its first usable mesh).
meshmark::Mesh load_model(const std::string& path, std::string& source) {
#ifdef MESHMARK_BENCH_WITH_GLTF
    if (meshmark::gltf::handles(path)) {
        meshmark::gltf::Asset asset = meshmark::gltf::Asset::read_file(path);
        const auto& meshes = asset.meshes();
        for (std::size_t k = 0; k < meshes.size(); ++k)
            if (meshes[k].unusable.empty()) {
                source = "glTF mesh " + std::to_string(meshes[k].mesh_index) + " of " +
                         std::to_string(meshes.size()) + (meshes[k].draco ? ", Draco-decoded" : "");
                return meshes[k].surface;
            }
        throw meshmark::Error(meshmark::Status::invalid_mesh, "no usable mesh in the asset");
    }
#endif
    source = "io::Document";
    return meshmark::io::Document::read(path).mesh();
}

void run_child(const Options& o, const std::string& path, Result& r) {
    std::snprintf(r.load_at_start, sizeof r.load_at_start, "%s", load_average().c_str());
    r.rss_start_kib = maxrss_kib();
    meshmark::Mesh mesh;
    std::string source;
    try {
        double t0 = wall_now();
        mesh = load_model(path, source);
        r.load_wall = wall_now() - t0;
    } catch (const std::exception& e) {
        r.status = 1;
        set_message(r, e.what());
        return;
    }
    std::snprintf(r.source, sizeof r.source, "%s", source.c_str());
    r.vertices = mesh.vertex_count();
    r.faces = mesh.face_count();
    r.rss_loaded_kib = maxrss_kib();
    const meshmark::MeshView view(mesh);

    meshmark::EmbedOptions eo;
    eo.nbits = o.nbits;
    eo.seed = o.seed;
    eo.target_psnr = o.target_psnr;
    std::vector<double> first_positions;
    std::string first_record;
    for (int rep = 0; rep < o.reps; ++rep) {
        // analyze(): curvature, patches and ordering, the part every stage starts with.
        double w0 = wall_now(), c0 = cpu_now();
        try {
            const meshmark::Analysis an = meshmark::analyze(view, eo.params);
            r.analyze_wall[rep] = wall_now() - w0;
            r.analyze_cpu[rep] = cpu_now() - c0;
            r.patches = an.patches.size();
            r.capacity = an.capacity;
        } catch (const std::exception& e) {
            r.status = 2;
            set_message(r, std::string("analyze: ") + e.what());
            return;
        }
        meshmark::EmbedResult er;
        w0 = wall_now(), c0 = cpu_now();
        try {
            er = meshmark::embed(view, eo);
        } catch (const std::exception& e) {
            r.status = 2;
            const auto* me = dynamic_cast<const meshmark::Error*>(&e);
            set_message(r, std::string(me ? meshmark::status_name(me->code()) : "exception") + ": " + e.what());
            return;
        }
        r.embed_wall[rep] = wall_now() - w0;
        r.embed_cpu[rep] = cpu_now() - c0;

        try {
            // Detection as a user runs it: the record comes back from its JSON.
            const std::string json = er.record.to_json();
            const meshmark::Record record = meshmark::Record::from_json(json);
            const meshmark::MeshView marked(er.positions.data(), mesh.vertex_count(), mesh.faces.data(),
                                            mesh.face_count());
            w0 = wall_now(), c0 = cpu_now();
            const meshmark::Report rep_d = meshmark::detect(marked, record);
            r.detect_wall[rep] = wall_now() - w0;
            r.detect_cpu[rep] = cpu_now() - c0;

            w0 = wall_now(), c0 = cpu_now();
            const meshmark::RecoverResult rc = meshmark::recover(marked, record);
            r.recover_wall[rep] = wall_now() - w0;
            r.recover_cpu[rep] = cpu_now() - c0;

            r.bits = static_cast<int>(er.record.bits.size());
            r.iterations = er.iterations;
            r.psnr_marked = meshmark::psnr(view, er.positions.data());
            r.psnr_recovered = meshmark::psnr(view, rc.positions.data());
            r.ber_worst = std::max(r.ber_worst, rep_d.ber);
            r.p_value_worst = std::max(r.p_value_worst, rep_d.p_value);
            r.recover_ber_worst = std::max(r.recover_ber_worst, rc.report.ber);
            r.all_detected = r.all_detected && rep_d.detected && rep_d.bits == rep_d.expected_bits &&
                             rep_d.expected_bits == er.record.bits;
            r.all_recover_detected = r.all_recover_detected && rc.report.detected;
            if (rep == 0) {
                first_positions = er.positions;
                first_record = json;
            } else if (er.positions != first_positions || json != first_record) {
                r.deterministic = false;
            }
        } catch (const std::exception& e) {
            r.status = 3;
            set_message(r, std::string("after embedding: ") + e.what());
            return;
        }
        r.reps = rep + 1;
    }
    r.threads = thread_count();
    r.rss_peak_kib = maxrss_kib();
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double minimum(const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); }

std::string fmt(const char* f, double x) {
    char buf[64];
    std::snprintf(buf, sizeof buf, f, x);
    return buf;
}

std::string basename_of(const std::string& p) {
    auto s = p.find_last_of('/');
    return s == std::string::npos ? p : p.substr(s + 1);
}

struct Row {
    std::string model;
    Result* r;
    std::string failure;  // the child died or timed out
};

}  // namespace

int main(int argc, char** argv) {
    const Options o = parse(argc, argv);
    if (o.reps > kMaxReps) usage_error("--reps is at most 1000");

    const std::string load_start = load_average();
    std::time_t now = std::time(nullptr);
    char date[64];
    std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));

    std::printf("## meshmark-bench\n\n");
    std::printf("- date: %s; meshmark %s; build %s, %s\n", date, MESHMARK_VERSION_STRING,
                MESHMARK_BENCH_BUILD_TYPE, MESHMARK_BENCH_COMPILER);
    std::printf("- CPU: %s, %ld online; the library is single-threaded\n", cpu_model().c_str(),
                sysconf(_SC_NPROCESSORS_ONLN));
    std::printf("- payload %d bits, seed %llu, %d repetition%s per model; each model in its own process\n",
                o.nbits, static_cast<unsigned long long>(o.seed), o.reps, o.reps == 1 ? "" : "s");
    if (o.target_psnr > 0) std::printf("- embedding with a PSNR budget of %g dB (target_psnr: the strength search)\n", o.target_psnr);
    std::printf("- corpus: %s\n", o.corpus.c_str());
    std::printf("- load average (1, 5, 15 min) at start: %s\n\n", load_start.c_str());
    std::fflush(stdout);

    std::vector<Row> rows;
    bool any_failed = false;
    for (const std::string& m : o.models) {
        const std::string path = (!m.empty() && m[0] == '/') ? m : o.corpus + "/" + m;
        Row row{m, new Result(), ""};
        int fds[2];
        if (pipe(fds) != 0) {
            std::perror("meshmark-bench: pipe");
            return 3;
        }
        std::fprintf(stderr, "meshmark-bench: %s ...\n", m.c_str());
        pid_t pid = fork();
        if (pid < 0) {
            std::perror("meshmark-bench: fork");
            return 3;
        }
        if (pid == 0) {
            close(fds[0]);
            alarm(static_cast<unsigned>(o.timeout));
            Result* res = new Result();
            run_child(o, path, *res);
            const char* p = reinterpret_cast<const char*>(res);
            std::size_t left = sizeof(Result);
            while (left > 0) {
                ssize_t w = write(fds[1], p, left);
                if (w < 0 && errno == EINTR) continue;
                if (w <= 0) _exit(4);
                p += w;
                left -= static_cast<std::size_t>(w);
            }
            close(fds[1]);
            _exit(0);
        }
        close(fds[1]);
        char* p = reinterpret_cast<char*>(row.r);
        std::size_t got = 0;
        while (got < sizeof(Result)) {
            ssize_t n = read(fds[0], p + got, sizeof(Result) - got);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) break;
            got += static_cast<std::size_t>(n);
        }
        close(fds[0]);
        int wstatus = 0;
        while (waitpid(pid, &wstatus, 0) < 0 && errno == EINTR) {
        }
        if (got != sizeof(Result)) {
            if (WIFSIGNALED(wstatus))
                row.failure = WTERMSIG(wstatus) == SIGALRM
                                  ? "timed out after " + std::to_string(o.timeout) + " s"
                                  : std::string("child killed by signal ") + strsignal(WTERMSIG(wstatus));
            else
                row.failure = "child exited with status " + std::to_string(WEXITSTATUS(wstatus)) +
                              " without a result";
        }
        {
            const Result& r = *row.r;
            if (!row.failure.empty())
                std::fprintf(stderr, "meshmark-bench:   %s\n", row.failure.c_str());
            else if (r.reps == 0)
                std::fprintf(stderr, "meshmark-bench:   %s\n", r.message);
            else
                std::fprintf(stderr, "meshmark-bench:   %llu vertices: embed %.2f s, detect %.2f s, recover %.2f s (first run, wall)\n",
                             static_cast<unsigned long long>(r.vertices), r.embed_wall[0], r.detect_wall[0],
                             r.recover_wall[0]);
        }
        rows.push_back(row);
    }

    // ---------------------------------------------------------------- timings table
    std::printf("### Time per stage (seconds: median / min of the repetitions; CPU = median process CPU time)\n\n");
    std::printf("| model | vertices | faces | load | embed | embed CPU | detect | detect CPU | recover | recover CPU | peak RSS (MiB) | load avg |\n");
    std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n");
    std::string analysis_rows;
    std::vector<std::string> notes;
    for (const Row& row : rows) {
        const Result& r = *row.r;
        const std::string name = row.model;
        if (!row.failure.empty()) {
            std::printf("| %s | | | | %s | | | | | | | |\n", name.c_str(), row.failure.c_str());
            any_failed = true;
            continue;
        }
        if (r.status == 1) {
            std::printf("| %s | | | | not read | | | | | | | %s |\n", name.c_str(), r.load_at_start);
            notes.push_back(basename_of(name) + " could not be read: " + r.message);
            continue;
        }
        if (r.reps == 0) {
            std::printf("| %s | %llu | %llu | %.2f | %s | | | | | | | %s |\n", name.c_str(),
                        static_cast<unsigned long long>(r.vertices), static_cast<unsigned long long>(r.faces),
                        r.load_wall, r.status == 2 ? "refused" : "failed", r.load_at_start);
            notes.push_back(basename_of(name) + (r.status == 2 ? " refused the payload: " : " failed: ") + r.message);
            if (r.status == 3) any_failed = true;
            continue;
        }
        std::vector<double> ew(r.embed_wall, r.embed_wall + r.reps), dw(r.detect_wall, r.detect_wall + r.reps),
            rw(r.recover_wall, r.recover_wall + r.reps), ec(r.embed_cpu, r.embed_cpu + r.reps),
            dc(r.detect_cpu, r.detect_cpu + r.reps), rc(r.recover_cpu, r.recover_cpu + r.reps);
        std::printf("| %s | %llu | %llu | %.2f | %.3f / %.3f | %.3f | %.3f / %.3f | %.3f | %.3f / %.3f | %.3f | %.0f | %s |\n",
                    name.c_str(), static_cast<unsigned long long>(r.vertices),
                    static_cast<unsigned long long>(r.faces), r.load_wall, median(ew), minimum(ew), median(ec),
                    median(dw), minimum(dw), median(dc), median(rw), minimum(rw), median(rc),
                    static_cast<double>(r.rss_peak_kib) / 1024.0, r.load_at_start);
        {
            std::vector<double> aw(r.analyze_wall, r.analyze_wall + r.reps), ac(r.analyze_cpu, r.analyze_cpu + r.reps);
            char buf[512];
            std::snprintf(buf, sizeof buf, "| %s | %llu | %llu | %.3f / %.3f | %.3f | %.0f %% | %.0f %% |\n", name.c_str(),
                          static_cast<unsigned long long>(r.patches), static_cast<unsigned long long>(r.capacity),
                          median(aw), minimum(aw), median(ac), 100.0 * median(ac) / median(ec),
                          100.0 * median(ac) / median(dc));
            analysis_rows += buf;
        }
        if (r.status == 3) {
            notes.push_back(basename_of(name) + " failed after " + std::to_string(r.reps) + " repetitions: " + r.message);
            any_failed = true;
        }
        if (std::string(r.source) != "io::Document")
            notes.push_back(basename_of(name) + ": " + r.source);
    }
    std::printf("\n");
    if (!analysis_rows.empty()) {
        std::printf("### analyze() alone (curvature, patches, ordering; seconds: median / min; CPU median; share of the embed and detect CPU medians)\n\n");
        std::printf("| model | patches | capacity (bits) | analyze | analyze CPU | of embed | of detect |\n");
        std::printf("|---|---:|---:|---:|---:|---:|---:|\n");
        std::printf("%s\n", analysis_rows.c_str());
    }

    // ---------------------------------------------------------------- checks table
    std::printf("### Checks (every repetition)\n\n");
    std::printf("| model | bits | loop iterations | detect BER | p-value | recover detects | marked PSNR (dB) | recovered PSNR (dB) | same output every run | threads | RSS after load (MiB) | result |\n");
    std::printf("|---|---:|---:|---:|---:|---|---:|---:|---|---:|---:|---|\n");
    for (const Row& row : rows) {
        const Result& r = *row.r;
        if (!row.failure.empty() || r.reps == 0) continue;
        const bool ok = r.all_detected && r.ber_worst == 0 && r.all_recover_detected && r.deterministic &&
                        r.threads == 1 && r.status == 0;
        if (!ok) any_failed = true;
        std::printf("| %s | %d | %d | %s | %.2g | %s | %.1f | %.1f | %s | %d | %.0f | %s |\n", row.model.c_str(),
                    r.bits, r.iterations, fmt("%.3f", r.ber_worst).c_str(), r.p_value_worst,
                    r.all_recover_detected ? "yes" : "NO", r.psnr_marked, r.psnr_recovered,
                    r.deterministic ? "yes" : "NO", r.threads, static_cast<double>(r.rss_loaded_kib) / 1024.0,
                    ok ? "ok" : "FAILED");
    }
    std::printf("\n");

    // ---------------------------------------------------------------- goal
    std::printf("### Goal: %zu k-%zu k vertices embedded in <= %.1f s and detected in <= %.1f s (wall, median, one core)\n\n",
                kGoalMinV / 1000, kGoalMaxV / 1000, kGoalEmbed, kGoalDetect);
    // Judged on the wall-clock median, as asked; on a shared machine the wall
    // time includes waiting for a core, so the CPU-time median (what one core
    // spends) is judged too.
    int considered = 0, met_wall = 0, met_cpu = 0;
    for (const Row& row : rows) {
        const Result& r = *row.r;
        if (!row.failure.empty() || r.reps == 0 || r.vertices < kGoalMinV || r.vertices > kGoalMaxV) continue;
        std::vector<double> ew(r.embed_wall, r.embed_wall + r.reps), dw(r.detect_wall, r.detect_wall + r.reps),
            ec(r.embed_cpu, r.embed_cpu + r.reps), dc(r.detect_cpu, r.detect_cpu + r.reps);
        const double e = median(ew), d = median(dw), e_cpu = median(ec), d_cpu = median(dc);
        const bool ok_wall = e <= kGoalEmbed && d <= kGoalDetect;
        const bool ok_cpu = e_cpu <= kGoalEmbed && d_cpu <= kGoalDetect;
        ++considered;
        met_wall += ok_wall ? 1 : 0;
        met_cpu += ok_cpu ? 1 : 0;
        std::printf("- %s (%llu vertices): wall embed %.3f s, detect %.3f s: %s; CPU embed %.3f s, detect %.3f s: %s\n",
                    basename_of(row.model).c_str(), static_cast<unsigned long long>(r.vertices), e, d,
                    ok_wall ? "met" : "NOT met", e_cpu, d_cpu, ok_cpu ? "met" : "NOT met");
    }
    if (considered == 0)
        std::printf("- no model of that size was measured\n");
    else
        std::printf("- wall time: goal %s (%d of %d models); CPU time: goal %s (%d of %d models)\n",
                    met_wall == considered ? "met" : "NOT met", met_wall, considered,
                    met_cpu == considered ? "met" : "NOT met", met_cpu, considered);
    std::printf("\n");
    for (const std::string& n : notes) std::printf("- note: %s\n", n.c_str());
    std::printf("- load average (1, 5, 15 min) at end: %s\n", load_average().c_str());
    for (Row& row : rows) delete row.r;
    return any_failed ? 1 : 0;
}
