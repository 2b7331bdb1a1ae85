#!/usr/bin/env python3
"""Writes data/fcc_small.txt: an FCC block of 5x5x5 cubic cells (500 spheres) of diameter 1.

Nearest neighbours touch (distance exactly 1), so the lattice constant is a = sqrt(2).
Format: '# ' comment lines, then 'id x y z' per line, ids 1..500, lengths in units of d.
Usage: python3 data/make_fcc_small.py > data/fcc_small.txt
"""
import math

A = math.sqrt(2.0)
CELLS = 5
BASIS = [(0.0, 0.0, 0.0), (0.5, 0.5, 0.0), (0.5, 0.0, 0.5), (0.0, 0.5, 0.5)]

print("# FCC block, 5x5x5 cubic cells, 500 spheres of diameter 1 (lattice constant sqrt(2)); units of d")
print("# columns: id x y z  (made by data/make_fcc_small.py)")
n = 0
for i in range(CELLS):
    for j in range(CELLS):
        for k in range(CELLS):
            for bx, by, bz in BASIS:
                n += 1
                print(n, repr((i + bx) * A), repr((j + by) * A), repr((k + bz) * A))
