#!/usr/bin/env python3
"""Adds Gaussian position noise to the centres of a packing CSV, leaving every other column as it is.

The tomography-like step of data/poured_cylinder_10k_poly2.csv: `packrelax perturb` cannot jitter
centres without rewriting the radius column (it always writes r = (d/2)(1 + S g), so S = 0 would set
every radius to d/2), and the polydisperse pour's radii must stay as poured.

  x_i += E d g_x,  y_i += E d g_y,  z_i += E d g_z,  g standard normal, one per axis
  (E = --noise, in units of d; d = --diameter, in file units, default 1).

Input: a CSV with a header line naming the columns x, y and z (e.g. `id,x,y,z,r` as `packrelax
generate` writes it). The other fields (ids, radii) are copied as text, so they keep their exact
bytes; the new coordinates are printed with 17 significant digits (round-trip precision).
Reproducible for --seed on any platform and Python 3 version: the normals come from a Box-Muller
transform on random.Random(seed).random(), the one sequence Python guarantees for a seed.

Usage: python3 data/add_position_noise.py IN.csv OUT.csv [--noise 0.001] [--diameter 1] [--seed 1]
"""
import argparse
import math
import random
import sys


def normals(seed):
    """Standard normals, two per pair of uniforms (Box-Muller)."""
    rng = random.Random(seed)
    while True:
        u1 = 1.0 - rng.random()  # in (0, 1]: the logarithm is finite
        u2 = rng.random()
        rho = math.sqrt(-2.0 * math.log(u1))
        yield rho * math.cos(2.0 * math.pi * u2)
        yield rho * math.sin(2.0 * math.pi * u2)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("input")
    ap.add_argument("output")
    ap.add_argument("--noise", type=float, default=0.001, help="E: sd of the noise per axis, in units of d")
    ap.add_argument("--diameter", type=float, default=1.0, help="d in the file's length units")
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    if not (math.isfinite(a.noise) and a.noise >= 0):
        sys.exit("add_position_noise: --noise must be a finite number >= 0")
    if not (math.isfinite(a.diameter) and a.diameter > 0):
        sys.exit("add_position_noise: --diameter must be > 0")
    sigma = a.noise * a.diameter
    with open(a.input) as f:
        lines = f.read().splitlines()
    if not lines:
        sys.exit(f"add_position_noise: {a.input} is empty")
    header = [h.strip() for h in lines[0].split(",")]
    try:
        cols = [header.index(c) for c in ("x", "y", "z")]
    except ValueError:
        sys.exit(f"add_position_noise: {a.input}: the header must name x, y and z (got {lines[0]!r})")
    g = normals(a.seed)
    out = [lines[0]]
    n, sum2, dmax = 0, 0.0, 0.0
    for k, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        fields = line.split(",")
        if len(fields) != len(header):
            sys.exit(f"add_position_noise: {a.input}:{k}: {len(fields)} fields, the header has {len(header)}")
        d2 = 0.0
        for c in cols:
            dx = sigma * next(g)
            fields[c] = format(float(fields[c]) + dx, ".17g")
            d2 += dx * dx
        out.append(",".join(fields))
        n += 1
        sum2 += d2
        dmax = max(dmax, math.sqrt(d2))
    with open(a.output, "w") as f:
        f.write("\n".join(out) + "\n")
    rms = math.sqrt(sum2 / n) / a.diameter if n else 0.0
    print(f"add_position_noise: {n} centres, noise {a.noise} d per axis (seed {a.seed}): displacement rms "
          f"{rms:.3g} d, max {dmax / a.diameter:.3g} d; wrote {a.output}", file=sys.stderr)


if __name__ == "__main__":
    main()
