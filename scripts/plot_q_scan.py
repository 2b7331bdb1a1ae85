#!/usr/bin/env python3
"""Draw q(eps), the fraction of contacts at the slipping threshold |F_t| >= mu F_n (1 - eps),
from the q_scan.csv of one or more `packrelax analyze` output folders, with the eps that q uses
(analysis.json: q_epsilon) marked, so that the reader sees how sharp the threshold is.

Usage:
  plot_q_scan.py LABEL=DIR [LABEL=DIR ...] -o OUT.png
  (DIR: an analysis folder holding q_scan.csv and analysis.json; LABEL names its curve)

Writes OUT.png and OUT.pdf. eps = 0 is drawn at the left edge of the log axis (marked "0").
Exit status: 0 on success, 2 on bad arguments or a malformed input file, 3 when matplotlib is
not available. Only matplotlib and the standard library are used.
"""

import argparse
import csv
import json
import math
import os
import sys


class InputError(Exception):
    pass


def read_scan(folder):
    path = os.path.join(folder, "q_scan.csv")
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        raise InputError(f"{path}: {e.strerror}") from e
    eps, q = [], []
    for k, row in enumerate(rows, start=2):
        try:
            e = float(row["epsilon"])
            v = float(row["q"]) if row["q"] else math.nan
        except (KeyError, ValueError, TypeError) as err:
            raise InputError(f"{path}:{k}: expected numeric columns epsilon and q") from err
        eps.append(e)
        q.append(v)
    if not eps:
        raise InputError(f"{path}: no rows")
    info = {}
    jpath = os.path.join(folder, "analysis.json")
    try:
        with open(jpath) as f:
            j = json.load(f)
        info = {"eps": j.get("q_epsilon"), "q": j.get("q"), "route": j.get("route")}
    except OSError:
        pass
    except json.JSONDecodeError as e:
        raise InputError(f"{jpath}: {e}") from e
    return eps, q, info


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("curves", nargs="+", metavar="LABEL=DIR")
    p.add_argument("-o", "--out", required=True, help="output .png (a .pdf is written beside it)")
    a = p.parse_args(argv)
    curves = []
    for c in a.curves:
        label, sep, folder = c.partition("=")
        if not sep or not label or not folder:
            raise InputError(f"curve '{c}': expected LABEL=DIR")
        curves.append((label, folder))
    return curves, a.out


def plot(curves, out):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("plot_q_scan.py: matplotlib is not available", file=sys.stderr)
        return 3
    data = [(label, *read_scan(folder)) for label, folder in curves]
    positive = [e for _, eps, _, _ in data for e in eps if e > 0]
    e_zero = min(positive) / 10 if positive else 1e-17  # where eps = 0 is drawn
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    marked = set()
    for label, eps, q, info in data:
        x = [e if e > 0 else e_zero for e in eps]
        (line,) = ax.plot(x, q, marker=".", label=label)
        e = info.get("eps")
        if isinstance(e, (int, float)) and e > 0 and e not in marked:
            ax.axvline(e, color="0.5", ls="--", lw=0.8)
            marked.add(e)
        if isinstance(info.get("q"), (int, float)) and isinstance(e, (int, float)):
            ax.plot([e if e > 0 else e_zero], [info["q"]], "o", mfc="none", color=line.get_color())
    ax.set_xscale("log")
    hi = max(positive) if positive else 1.0
    ax.set_xlim(e_zero / 2, hi * 2)
    lo_dec, hi_dec = math.ceil(math.log10(e_zero * 1.5)), math.floor(math.log10(hi))
    decades = list(range(hi_dec, lo_dec - 1, -2))[::-1]
    ax.set_xticks([e_zero] + [10.0**k for k in decades])
    ax.set_xticklabels(["0"] + [f"$10^{{{k}}}$" for k in decades])
    ax.minorticks_off()
    ax.set_xlabel(r"$\varepsilon$ (contact counted when $|F_t| \geq \mu F_n (1-\varepsilon)$)")
    ax.set_ylabel("q")
    ax.set_title("fraction of contacts at the slipping threshold")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    base, _ = os.path.splitext(out)
    fig.savefig(base + ".png", dpi=150)
    fig.savefig(base + ".pdf")
    print(base + ".png")
    print(base + ".pdf")
    return 0


def main(argv):
    try:
        curves, out = parse_args(argv)
        return plot(curves, out)
    except InputError as e:
        print(f"plot_q_scan.py: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
