/* The C ABI driven from C99: embed, detect, recover on a generated model,
 * and the error paths. Compiled with -std=c99 -pedantic -Werror. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "meshmark/meshmark.h"
#include "sphere.h"

static int failures = 0, checks = 0;
#define CHECK(cond, ...)                                                   \
    do {                                                                   \
        ++checks;                                                          \
        if (!(cond)) {                                                     \
            ++failures;                                                    \
            fprintf(stderr, "FAIL %s:%d: %s: ", __FILE__, __LINE__, #cond); \
            fprintf(stderr, __VA_ARGS__);                                  \
            fprintf(stderr, "\n");                                         \
        }                                                                  \
    } while (0)

/* The log callback's count of messages, and whether one had a newline. */
static int log_calls = 0, log_newlines = 0;
static void count_log(const char* message, void* user) {
    log_calls += user == (void*)&log_calls;
    log_newlines += strchr(message, '\n') != NULL;
}

int main(void) {
    double* v;
    uint32_t* f;
    size_t nv, nf, bits = 0;
    meshmark_mesh_desc mesh;
    meshmark_embed_options eo;
    meshmark_record* rec = NULL;
    meshmark_record* rec2 = NULL;
    meshmark_report* rep = NULL;
    meshmark_status st;
    double *marked, *restored, db = 0;

    CHECK(meshmark_version() == (uint32_t)MESHMARK_VERSION, "runtime %u vs header %u", meshmark_version(), (unsigned)MESHMARK_VERSION);
    CHECK(strcmp(meshmark_version_string(), MESHMARK_VERSION_STRING) == 0, "%s", meshmark_version_string());

    bumpy_sphere(90, 180, &v, &nv, &f, &nf);
    memset(&mesh, 0, sizeof mesh);
    mesh.positions = v; mesh.vertex_count = nv; mesh.indices = f; mesh.face_count = nf;

    st = meshmark_capacity(&mesh, NULL, &bits);
    CHECK(st == MESHMARK_OK, "capacity: %s", meshmark_last_error());
    CHECK(bits >= 12, "capacity %zu bits", bits);

    memset(&eo, 0, sizeof eo);
    eo.size = sizeof eo;
    eo.bits = "101100111000";
    eo.seed = 42;
    marked = malloc(nv * 3 * sizeof(double));
    restored = malloc(nv * 3 * sizeof(double));
    st = meshmark_embed(&mesh, &eo, marked, &rec);
    CHECK(st == MESHMARK_OK && rec != NULL, "embed: %s", meshmark_last_error());
    if (st != MESHMARK_OK) goto done;
    CHECK(meshmark_record_bit_count(rec) == 12, "%zu bits", meshmark_record_bit_count(rec));
    st = meshmark_psnr(&mesh, marked, &db);
    CHECK(st == MESHMARK_OK && db >= 70.0, "watermarked PSNR %.2f dB", db);

    /* Detect on the marked mesh, through a record parsed back from its JSON. */
    st = meshmark_record_from_json(meshmark_record_json(rec), strlen(meshmark_record_json(rec)), &rec2);
    CHECK(st == MESHMARK_OK, "record round trip: %s", meshmark_last_error());
    {
        meshmark_mesh_desc m2 = mesh;
        m2.positions = marked;
        /* The library's diagnostics arrive at the callback (the registration
         * of the marked mesh is one), one line each, and stop when it is cleared. */
        meshmark_set_log_callback(count_log, &log_calls);
        st = meshmark_detect(&m2, rec2, &rep);
        meshmark_set_log_callback(NULL, NULL);
        CHECK(log_calls > 0 && log_newlines == 0, "log: %d messages, %d with a newline", log_calls, log_newlines);
        CHECK(st == MESHMARK_OK, "detect: %s", meshmark_last_error());
        {
            int seen = log_calls;
            meshmark_report* again = NULL;
            CHECK(meshmark_detect(&m2, rec2, &again) == MESHMARK_OK && log_calls == seen, "log after clearing: %d", log_calls - seen);
            meshmark_report_destroy(again);
        }
        CHECK(meshmark_report_detected(rep) == 1, "not detected: %s", meshmark_report_json(rep));
        CHECK(strcmp(meshmark_report_verdict(rep), "detected") == 0, "verdict %s", meshmark_report_verdict(rep));
        CHECK(strcmp(meshmark_report_bits(rep), "101100111000") == 0, "bits %s", meshmark_report_bits(rep));
        CHECK(meshmark_report_ber(rep) == 0.0, "ber %g", meshmark_report_ber(rep));
        CHECK(meshmark_report_p_value(rep) < 1e-3, "p %g", meshmark_report_p_value(rep));
        {
            /* The detector's own threshold decides: below the mark's p-value it is not detected. */
            meshmark_detect_options dopt;
            meshmark_report* strict = NULL;
            memset(&dopt, 0, sizeof dopt);
            dopt.size = sizeof dopt;
            dopt.alpha = meshmark_report_p_value(rep) / 2;
            st = meshmark_detect_with(&m2, rec2, &dopt, &strict);
            CHECK(st == MESHMARK_OK && meshmark_report_detected(strict) == 0, "alpha %g: %s", dopt.alpha,
                  strict ? meshmark_report_json(strict) : meshmark_last_error());
            /* ... but within 10 alpha: the graded verdict says "probable" */
            CHECK(strict && strcmp(meshmark_report_verdict(strict), "probable") == 0, "verdict %s",
                  strict ? meshmark_report_verdict(strict) : "(none)");
            meshmark_report_destroy(strict);
            strict = NULL;
            dopt.alpha = meshmark_report_p_value(rep) / 20;
            st = meshmark_detect_with(&m2, rec2, &dopt, &strict);
            CHECK(st == MESHMARK_OK && strcmp(meshmark_report_verdict(strict), "not found") == 0, "alpha %g: %s",
                  dopt.alpha, strict ? meshmark_report_json(strict) : meshmark_last_error());
            meshmark_report_destroy(strict);
            strict = NULL;
            dopt.alpha = 1.5;
            st = meshmark_detect_with(&m2, rec2, &dopt, &strict);
            CHECK(st == MESHMARK_INVALID_ARGUMENT && strict == NULL, "alpha 1.5 accepted: %d", (int)st);
        }
        meshmark_report_destroy(rep);
        rep = NULL;

        st = meshmark_recover(&m2, rec2, restored);
        CHECK(st == MESHMARK_OK, "recover: %s", meshmark_last_error());
        st = meshmark_psnr(&mesh, restored, &db);
        CHECK(st == MESHMARK_OK && db >= 90.0, "recovered PSNR %.2f dB", db);
    }
    /* A PSNR budget: 5 dB below the default mark buys a stronger one that
     * keeps it (the patches' own ladder: patches_only); a caller built
     * before the field (size without it) gets the default mark, whatever the
     * memory past its struct holds. */
    {
        meshmark_embed_options eb = eo;
        eb.patches_only = 1;
        meshmark_record* rb = NULL;
        double base = db, budget = 0;
        st = meshmark_psnr(&mesh, marked, &base);
        CHECK(st == MESHMARK_OK, "psnr: %s", meshmark_last_error());
        eb.target_psnr = base - 5;
        st = meshmark_embed(&mesh, &eb, restored, &rb);
        CHECK(st == MESHMARK_OK, "embed with target_psnr: %s", meshmark_last_error());
        st = meshmark_psnr(&mesh, restored, &budget);
        CHECK(st == MESHMARK_OK && budget >= eb.target_psnr && budget < base - 1, "PSNR %.2f dB for a budget of %.2f (default %.2f)",
              budget, eb.target_psnr, base);
        CHECK(rb && strstr(meshmark_record_json(rb), "\"h\": 0.02,") == NULL, "the budget kept h 0.02");
        meshmark_record_destroy(rb);
        rb = NULL;
        eb.size = offsetof(meshmark_embed_options, target_psnr);
        st = meshmark_embed(&mesh, &eb, restored, &rb);
        CHECK(st == MESHMARK_OK, "embed, older size: %s", meshmark_last_error());
        st = meshmark_psnr(&mesh, restored, &budget);
        CHECK(st == MESHMARK_OK && budget == base, "older size: PSNR %.4f dB, default %.4f", budget, base);
        meshmark_record_destroy(rb);
    }
    /* The unmarked mesh is not detected, and recovery on it is refused. */
    st = meshmark_detect(&mesh, rec2, &rep);
    CHECK(st == MESHMARK_OK && meshmark_report_detected(rep) == 0, "unmarked detected: %s", meshmark_report_json(rep));
    meshmark_report_destroy(rep);
    rep = NULL;
    st = meshmark_recover(&mesh, rec2, restored);
    CHECK(st == MESHMARK_NOT_DETECTED, "recover on unmarked: %d", (int)st);
    CHECK(strlen(meshmark_last_error()) > 0, "no message");

    /* Error paths: every one a status and a message, none a crash. */
    {
        const char* bad = "{\"format\":\"meshmark-record\"";
        char* damaged;
        size_t len = strlen(meshmark_record_json(rec));
        meshmark_record* r3 = NULL;
        st = meshmark_record_from_json(bad, strlen(bad), &r3);
        CHECK(st == MESHMARK_INVALID_RECORD && r3 == NULL, "truncated record: %d", (int)st);
        damaged = malloc(len + 1);
        memcpy(damaged, meshmark_record_json(rec), len + 1);
        {
            char* p = strstr(damaged, "\"salient\":");
            if (p) p[11] = (char)(p[11] == '1' ? '2' : '1');  /* change a digit */
        }
        st = meshmark_record_from_json(damaged, len, &r3);
        CHECK(st == MESHMARK_INVALID_RECORD, "damaged record accepted: %d", (int)st);
        CHECK(strstr(meshmark_last_error(), "checksum") != NULL, "message: %s", meshmark_last_error());
        free(damaged);
    }

    /* Input limits: a record with more patches than the limit is refused
     * naming the limit; NULL restores the defaults and it reads again. */
    {
        meshmark_limits lim;
        meshmark_record* r4 = NULL;
        const char* json = meshmark_record_json(rec);
        memset(&lim, 0, sizeof lim);
        lim.size = sizeof lim;
        lim.max_record_patches = 2;
        CHECK(meshmark_set_limits(&lim) == MESHMARK_OK, "set_limits: %s", meshmark_last_error());
        st = meshmark_record_from_json(json, strlen(json), &r4);
        CHECK(st == MESHMARK_INVALID_RECORD && r4 == NULL, "record over the patch limit: %d", (int)st);
        CHECK(strstr(meshmark_last_error(), "max_record_patches") != NULL, "message: %s", meshmark_last_error());
        CHECK(meshmark_set_limits(NULL) == MESHMARK_OK, "set_limits(NULL): %s", meshmark_last_error());
        st = meshmark_record_from_json(json, strlen(json), &r4);
        CHECK(st == MESHMARK_OK, "record after the defaults came back: %s", meshmark_last_error());
        meshmark_record_destroy(r4);
    }
    {
        meshmark_mesh_desc m3 = mesh;
        meshmark_record* none = NULL;
        uint32_t badf[3] = {0, 1, 99999999u};
        m3.indices = badf;
        m3.face_count = 1;
        st = meshmark_detect(&m3, rec2, &rep);
        CHECK(st == MESHMARK_INVALID_MESH && rep == NULL, "bad index: %d", (int)st);
        CHECK(strstr(meshmark_last_error(), "face 0") != NULL, "message: %s", meshmark_last_error());
        v[5] = NAN;
        st = meshmark_embed(&mesh, &eo, marked, &none);
        CHECK(st == MESHMARK_INVALID_MESH, "NaN accepted: %d", (int)st);
        CHECK(strstr(meshmark_last_error(), "vertex 1") != NULL, "message: %s", meshmark_last_error());
        v[5] = 0;
        st = meshmark_embed(NULL, &eo, marked, &none);
        CHECK(st == MESHMARK_INVALID_ARGUMENT, "NULL mesh: %d", (int)st);
        eo.bits = "10x1";
        st = meshmark_embed(&mesh, &eo, marked, &none);
        CHECK(st == MESHMARK_INVALID_ARGUMENT, "bad bits: %d", (int)st);
        eo.bits = NULL;
        eo.nbits = 200; /* more than any capacity */
        st = meshmark_embed(&mesh, &eo, marked, &none);
        CHECK(st == MESHMARK_CAPACITY, "over capacity: %d (%s)", (int)st, meshmark_last_error());
        CHECK(none == NULL, "record on failure");
    }
    CHECK(strcmp(meshmark_status_string(MESHMARK_CAPACITY), "not enough capacity") == 0, "status string");
    meshmark_record_destroy(NULL);
    meshmark_report_destroy(NULL);

done:
    meshmark_record_destroy(rec);
    meshmark_record_destroy(rec2);
    free(v); free(f); free(marked); free(restored);
    printf("%d passed, %d failed\n", checks - failures, failures);
    return failures ? 1 : 0;
}
