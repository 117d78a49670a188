/* The C ABI from four threads at once: each embeds, serialises the record,
 * parses it back, detects and recovers on the same model, and every result
 * must be bit-identical to the same calls made alone first. Built normally
 * (meshmark_c_abi_threads) and under ThreadSanitizer (meshmark_c_abi_tsan),
 * where any data race the calls reach fails the test. C99 + POSIX threads. */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "meshmark/meshmark.h"
#include "sphere.h"

#define THREADS 4

typedef struct {
    const meshmark_mesh_desc* mesh;
    double* marked;    /* vertex_count * 3 */
    double* restored;  /* vertex_count * 3 */
    char* record_json; /* malloc'ed copy */
    char* bits;        /* detected payload, malloc'ed copy */
    char error[256];   /* empty if every call succeeded */
} Run;

static char* copy_text(const char* s) {
    size_t n = strlen(s) + 1;
    char* c = malloc(n);
    if (c) memcpy(c, s, n);
    return c;
}

static void fail(Run* r, const char* what) {
    if (!r->error[0]) snprintf(r->error, sizeof r->error, "%s: %s", what, meshmark_last_error());
}

/* Embed, record round trip, detect on the marked copy, recover. */
static void* run_once(void* arg) {
    Run* r = arg;
    meshmark_embed_options eo;
    meshmark_record *rec = NULL, *parsed = NULL;
    meshmark_report* rep = NULL;
    meshmark_mesh_desc marked_mesh = *r->mesh;
    memset(&eo, 0, sizeof eo);
    eo.size = sizeof eo;
    eo.bits = "10110011";
    eo.seed = 7;
    if (meshmark_embed(r->mesh, &eo, r->marked, &rec) != MESHMARK_OK) { fail(r, "embed"); goto done; }
    r->record_json = copy_text(meshmark_record_json(rec));
    if (meshmark_record_from_json(r->record_json, strlen(r->record_json), &parsed) != MESHMARK_OK) {
        fail(r, "record_from_json");
        goto done;
    }
    marked_mesh.positions = r->marked;
    if (meshmark_detect(&marked_mesh, parsed, &rep) != MESHMARK_OK) { fail(r, "detect"); goto done; }
    if (!meshmark_report_detected(rep)) { fail(r, "not detected"); goto done; }
    r->bits = copy_text(meshmark_report_bits(rep));
    if (meshmark_recover(&marked_mesh, parsed, r->restored) != MESHMARK_OK) fail(r, "recover");
done:
    meshmark_report_destroy(rep);
    meshmark_record_destroy(parsed);
    meshmark_record_destroy(rec);
    return NULL;
}

static void run_init(Run* r, const meshmark_mesh_desc* mesh) {
    memset(r, 0, sizeof *r);
    r->mesh = mesh;
    r->marked = malloc(mesh->vertex_count * 3 * sizeof(double));
    r->restored = malloc(mesh->vertex_count * 3 * sizeof(double));
}

static void run_free(Run* r) {
    free(r->marked);
    free(r->restored);
    free(r->record_json);
    free(r->bits);
}

/* 0 if run b gave exactly what run a gave. */
static int compare_runs(const Run* a, const Run* b, size_t n, int t) {
    if (b->error[0]) { fprintf(stderr, "FAIL thread %d: %s\n", t, b->error); return 1; }
    if (memcmp(a->marked, b->marked, n * 3 * sizeof(double)) != 0) { fprintf(stderr, "FAIL thread %d: marked positions differ\n", t); return 1; }
    if (memcmp(a->restored, b->restored, n * 3 * sizeof(double)) != 0) { fprintf(stderr, "FAIL thread %d: recovered positions differ\n", t); return 1; }
    if (strcmp(a->record_json, b->record_json) != 0) { fprintf(stderr, "FAIL thread %d: records differ\n", t); return 1; }
    if (strcmp(a->bits, b->bits) != 0) { fprintf(stderr, "FAIL thread %d: bits %s, alone %s\n", t, b->bits, a->bits); return 1; }
    return 0;
}

int main(void) {
    double* v;
    uint32_t* f;
    size_t nv, nf;
    meshmark_mesh_desc mesh;
    Run alone, runs[THREADS];
    pthread_t threads[THREADS];
    int t, failures = 0;

    bumpy_sphere(32, 64, &v, &nv, &f, &nf);
    memset(&mesh, 0, sizeof mesh);
    mesh.positions = v; mesh.vertex_count = nv; mesh.indices = f; mesh.face_count = nf;

    run_init(&alone, &mesh);
    run_once(&alone);
    if (alone.error[0]) {
        fprintf(stderr, "FAIL alone: %s\n", alone.error);
        return 1;
    }
    for (t = 0; t < THREADS; ++t) run_init(&runs[t], &mesh);
    for (t = 0; t < THREADS; ++t)
        if (pthread_create(&threads[t], NULL, run_once, &runs[t]) != 0) {
            fprintf(stderr, "FAIL: cannot start thread %d\n", t);
            return 1;
        }
    for (t = 0; t < THREADS; ++t) pthread_join(threads[t], NULL);
    for (t = 0; t < THREADS; ++t) failures += compare_runs(&alone, &runs[t], nv, t);

    printf("%d threads: %d identical to the run alone (%zu vertices, bits %s)\n", THREADS, THREADS - failures, nv, alone.bits);
    for (t = 0; t < THREADS; ++t) run_free(&runs[t]);
    run_free(&alone);
    free(v);
    free(f);
    return failures ? 1 : 0;
}
