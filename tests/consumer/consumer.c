/* Uses the installed C ABI: version and capacity of a tetrahedron (0 bits). */
#include <stdio.h>
#include "meshmark/meshmark.h"
int main(void) {
    const double v[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
    const uint32_t f[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
    meshmark_mesh_desc m = {v, 4, 0, f, 4};
    size_t bits = 99;
    if (meshmark_version() != MESHMARK_VERSION) return 1;
    if (meshmark_capacity(&m, NULL, &bits) != MESHMARK_OK || bits != 0) return 2;
    printf("consumer_c: meshmark %s, capacity %zu\n", meshmark_version_string(), bits);
    return 0;
}
