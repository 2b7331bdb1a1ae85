#!/usr/bin/env python3
"""The law-switch table of docs/validation.md: packrelax relaxes one packing with the paper's law, the
LIGGGHTS preset, each single switch of the paper's law set to LIGGGHTS's value, each single switch of
the LIGGGHTS preset set back to the paper's value, and the LAMMPS preset; the table gives z_c, q(eps)
and mean F_n of each static state (the measures of compare.py), with the peers' states of an earlier
crosscheck.py run of the same packing as extra rows.

    python3 benchmarks/crosscheck/switch_table.py PACKING -o DIR [--peers-from CROSSCHECK_DIR] \
        -- --length-unit d --diameter 1

Each variant runs `packrelax relax PACKING <options after --> --law ... -o DIR/<variant> --threads 1`;
a variant whose directory already holds a summary.json is not run again. Python 3 with numpy.
"""
import argparse
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "liggghts"))
sys.path.insert(0, HERE)
import compare  # noqa: E402
import crosscheck  # noqa: E402

VARIANTS = [
    ("paper", ["--law", "paper"]),
    ("paper+off-while-sliding", ["--law", "paper", "--tangential-dashpot", "off-while-sliding"]),
    ("paper+cap-total", ["--law", "paper", "--cap-normal-force", "total"]),
    ("paper+restitution", ["--law", "paper", "--damping-model", "restitution"]),
    ("paper+no-limit", ["--law", "paper", "--limit-normal-force", "false"]),
    ("liggghts", ["--law", "liggghts"]),
    ("liggghts+outside-cap", ["--law", "liggghts", "--tangential-dashpot", "outside-cap"]),
    ("liggghts+cap-elastic", ["--law", "liggghts", "--cap-normal-force", "elastic"]),
    ("liggghts+critical-ratio", ["--law", "liggghts", "--damping-model", "critical-ratio"]),
    ("liggghts+limit", ["--law", "liggghts", "--limit-normal-force", "true"]),
    ("lammps", ["--law", "lammps"]),
]


def main(argv=None):
    argv, extra = crosscheck.split_at_dashes(argv)
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("packing")
    ap.add_argument("-o", "--out", required=True, help="directory of the variants' run directories")
    ap.add_argument("--packrelax", default=os.path.join(HERE, "..", "..", "build", "src", "app", "packrelax"))
    ap.add_argument("--peers-from", default=None, help="a crosscheck.py directory of the same packing")
    ap.add_argument("--only", default="", help="comma-separated variant names (default: all)")
    a = ap.parse_args(argv)
    only = [s for s in a.only.split(",") if s]
    os.makedirs(a.out, exist_ok=True)
    rows = []
    setup0 = None
    for name, opts in VARIANTS:
        if only and name not in only:
            continue
        d = os.path.join(a.out, name)
        if not os.path.exists(os.path.join(d, "summary.json")):
            cmd = [os.path.abspath(a.packrelax), "relax", os.path.abspath(a.packing)] + extra + opts + \
                  ["--threads", "1", "--progress-every", "0", "-o", d, "--overwrite"]
            print("switch_table: " + " ".join(cmd), file=sys.stderr)
            with open(d + ".log", "w") as log:
                rc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT).returncode
            if rc not in (0, 3):
                print("switch_table: %s failed (exit %d), see %s.log" % (name, rc, d), file=sys.stderr)
                continue
        setup, st = crosscheck.load_packrelax(d)
        if setup0 is None:
            setup0 = setup
        elif not (np.array_equal(setup["ids"], setup0["ids"]) and np.array_equal(setup["fixed"], setup0["fixed"])):
            crosscheck.fail("%s has another selection than the first variant" % d)
        m, _, _ = compare.measures(setup, st)
        m["converged"], m["steps"] = st["converged"], st["steps"]
        rows.append(("packrelax " + name, m))
    if a.peers_from and setup0 is not None:
        for code in ("liggghts", "lammps"):
            p = os.path.join(a.peers_from, code, "final_state.npz")
            if os.path.exists(p):
                z = np.load(p)
                st = {"x": z["x"], "contacts": {k: z[k] for k in ("a", "b", "fn", "ft")}}
                if not np.array_equal(z["ids"], setup0["ids"]):
                    crosscheck.fail("%s holds another packing" % p)
                m, _, _ = compare.measures(setup0, st)
                meta = crosscheck.json.loads(str(z["meta"]))
                m["converged"], m["steps"] = meta.get("converged"), meta.get("steps")
                rows.append(("%s (e = %s)" % (meta.get("code", code), meta.get("restitution")), m))
    keys = ["z_c"] + ["q(%g)" % e for e in compare.EPSILONS] + ["mean_Fn_N", "steps", "converged"]
    print("| run | " + " | ".join(keys) + " |")
    print("|---|" + "---|" * len(keys))
    for name, m in rows:
        cells = ["%.3f" % m["z_c"]] + ["%.4f" % m["q(%g)" % e] for e in compare.EPSILONS] + \
                ["%.4g" % m["mean_Fn_N"], "%d" % m["steps"], "%s" % m["converged"]]
        print("| %s | " % name + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
