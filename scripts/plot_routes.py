#!/usr/bin/env python3
"""Max force ratio against wall time for each route of a bench_routes run (docs/performance.md).

    python3 scripts/plot_routes.py OUT_DIR/routes_traces.csv [-o routes_convergence] [--formats png,pdf]

Reads the --traces CSV of benchmarks/bench_routes (columns bed, mu, route, phase, wall_s,
max_force_ratio, ...) and draws one panel per (bed, mu): max_i |F_i + m_i g| / <|F_c|> on a log
axis against the wall time since the start of each route, one line per route, with the force-ratio
thresholds as dotted lines. Exit 0 on success, 2 on a missing or malformed file.
"""

import argparse
import csv
import math
import os
import sys

COLOURS = {"explicit": "tab:blue", "implicit": "tab:red", "hybrid": "tab:green"}


def read_traces(path):
    if not os.path.isfile(path):
        raise ValueError("%s: file not found" % path)
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    need = {"bed", "mu", "route", "wall_s", "max_force_ratio"}
    if not rows:
        raise ValueError("%s: no rows" % path)
    missing = need - set(rows[0].keys())
    if missing:
        raise ValueError("%s: missing column(s) %s" % (path, ", ".join(sorted(missing))))
    curves = {}
    for k, r in enumerate(rows, start=2):
        try:
            t, f = float(r["wall_s"]), float(r["max_force_ratio"])
        except ValueError:
            raise ValueError("%s:%d: wall_s and max_force_ratio must be numbers" % (path, k))
        if not (math.isfinite(t) and math.isfinite(f) and f > 0):
            continue  # a ratio of 0 or NaN cannot go on a log axis
        curves.setdefault((r["bed"], r["mu"]), {}).setdefault(r["route"], []).append((t, f))
    if not curves:
        raise ValueError("%s: no finite positive force ratio" % path)
    return curves


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("traces", help="routes_traces.csv written by bench_routes --traces")
    ap.add_argument("-o", "--out", default="routes_convergence", help="output path without extension")
    ap.add_argument("--formats", default="png,pdf", help="comma-separated matplotlib formats")
    args = ap.parse_args(argv)
    try:
        curves = read_traces(args.traces)
    except ValueError as exc:
        sys.stderr.write("plot_routes: error: %s\n" % exc)
        return 2
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = sorted(curves)
    fig, axes = plt.subplots(1, len(keys), figsize=(4.6 * len(keys), 3.8), squeeze=False)
    for a, key in zip(axes[0], keys):
        bed, mu = key
        for route in sorted(curves[key]):
            pts = sorted(curves[key][route])
            a.plot([p[0] for p in pts], [p[1] for p in pts], "-", lw=1.0,
                   color=COLOURS.get(route), label=route)
        for thr in (1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12):
            a.axhline(thr, color="0.8", lw=0.6, ls=":")
        a.set_yscale("log")
        a.set_xlabel("wall time since the route started [s]")
        a.set_ylabel(r"max force ratio $\max_i |F_i + m_i g| / \langle |F_c| \rangle$")
        a.set_title("%s, $\\mu$ = %s" % (bed, mu), fontsize=9)
        a.legend(fontsize=7, loc="best")
    fig.tight_layout()
    written = []
    for fmt in [f for f in args.formats.split(",") if f]:
        path = "%s.%s" % (args.out, fmt)
        tmp = path + ".tmp"
        fig.savefig(tmp, format=fmt, dpi=150)
        os.replace(tmp, path)  # never a half-written figure in place of a good one
        written.append(path)
    for p in written:
        print("plot_routes: wrote %s" % p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
