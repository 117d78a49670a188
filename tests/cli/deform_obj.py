"""Writes a deformed copy of an OBJ in the same vertex order, for the CLI tests
of re-posed copies (docs/method.md §5, "a window's shape").

    deform_obj.py IN OUT QUANTILE STRETCH [SY SZ]

Vertices whose x is above the QUANTILE of the x coordinates are pushed away
from it along x by the factor STRETCH; then every y is scaled by SY and every
z by SZ (default 1). Other lines are copied as they are."""
import sys

src, dst, quantile, stretch = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
sy, sz = (float(sys.argv[5]), float(sys.argv[6])) if len(sys.argv) > 6 else (1.0, 1.0)
lines = open(src).read().splitlines()
xs = sorted(float(l.split()[1]) for l in lines if l.startswith("v "))
cut = xs[min(len(xs) - 1, int(len(xs) * quantile))]
out = []
for l in lines:
    if l.startswith("v "):
        p = l.split()
        x = float(p[1])
        if x > cut:
            x = cut + stretch * (x - cut)
        l = "v %r %r %r" % (x, sy * float(p[2]), sz * float(p[3]))
    out.append(l)
open(dst, "w").write("\n".join(out) + "\n")
