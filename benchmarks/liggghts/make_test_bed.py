#!/usr/bin/env python3
"""Build the LIGGGHTS/packrelax benchmark bed from the shipped PackingGeneration sample.

Reads data/pg_10000_periodic.txt (columns `x y z d_file`, `#` comments, 10 000 spheres in units of
the true diameter d = 1, periodic cube of side L = 20.0823593086113 d), treats the periodic cube as
a plain (non-periodic) box, scales it to metres with the bead diameter (default 1.59 mm acrylic),
marks as fixed every sphere whose centre lies within SHELL diameters (default 4) of any box face
(--faces bbox: of any face of the centres' bounding box, which is what bench_explicit does),
and writes CSV `id,x,y,z,fixed` (ids 1..N in file order, coordinates in metres with 17 significant
digits, fixed 0/1).  Python 3 standard library only; deterministic output.

    python3 benchmarks/liggghts/make_test_bed.py --out /tmp/pg_box_shell4.csv
"""
import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_INPUT = os.path.normpath(os.path.join(HERE, "..", "..", "data", "pg_10000_periodic.txt"))
DEFAULT_BOX = 20.0823593086113  # periodic box side of the sample, in units of d


def read_xyz(path):
    pts = []
    with open(path) as f:
        for line in f:
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            c = s.split()
            pts.append((float(c[0]), float(c[1]), float(c[2])))
    return pts


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--input", default=DEFAULT_INPUT, help="x y z d_file text file (units of d)")
    ap.add_argument("--box", type=float, default=DEFAULT_BOX, help="box side in units of d [%(default)s]")
    ap.add_argument("--diameter", type=float, default=1.59e-3, help="bead diameter in m [%(default)s]")
    ap.add_argument("--shell", type=float, default=4.0, help="fixed shell thickness in d [%(default)s]")
    ap.add_argument("--faces", choices=("box", "bbox"), default="box",
                    help="shell measured from the faces of [0, L]^3 ('box', default: 2173 mobile) or from the "
                         "bounding box of the centres ('bbox', as benchmarks/bench_explicit.cpp does: 2169 mobile)")
    ap.add_argument("--out", required=True, help="output CSV (id,x,y,z,fixed; metres)")
    a = ap.parse_args(argv)

    pts = read_xyz(a.input)
    if a.faces == "box":
        lo, hi = [0.0, 0.0, 0.0], [a.box] * 3
    else:
        lo = [min(p[k] for p in pts) for k in range(3)]
        hi = [max(p[k] for p in pts) for k in range(3)]
    L = a.box
    n_fixed = 0
    with open(a.out, "w") as f:
        f.write("id,x,y,z,fixed\n")
        for i, (x, y, z) in enumerate(pts, start=1):
            # distance of the centre to the nearest of the six faces of [0, L]^3, in d
            c = (x, y, z)
            dmin = min(min(c[k] - lo[k], hi[k] - c[k]) for k in range(3))
            fixed = 1 if dmin < a.shell else 0
            n_fixed += fixed
            s = a.diameter
            f.write("%d,%.17g,%.17g,%.17g,%d\n" % (i, x * s, y * s, z * s, fixed))
    print("make_test_bed: %d spheres, %d fixed, %d mobile (shell %g d, d = %g m, box %.6g m) -> %s"
          % (len(pts), n_fixed, len(pts) - n_fixed, a.shell, a.diameter, L * a.diameter, a.out),
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
