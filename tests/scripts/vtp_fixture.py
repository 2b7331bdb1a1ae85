"""Synthetic spheres/contacts .vtp files and a .pvd in the layout packrelax writes
(src/io/vtk.hpp), for the tests of scripts/plot_figures.py and scripts/paraview_figure1.py."""

import math
import os
import random


def _array(name, values, kind="Float64", components=1, tuples=False):
    head = '        <DataArray type="%s" Name="%s"' % (kind, name)
    if components != 1:
        head += ' NumberOfComponents="%d"' % components
    if tuples:
        head += ' NumberOfTuples="%d"' % (len(values) // components)
    text = " ".join(repr(float(v)) if kind == "Float64" else str(int(v)) for v in values)
    return head + ' format="ascii">\n          ' + text + "\n        </DataArray>\n"


def cylinder(n, seed=1, d=1.6e-3, shell=2.0):
    """n sphere centres [m] in a cylinder of height ~ its diameter; the outer `shell` d fixed."""
    rng = random.Random(seed)
    radius_d = max(3.0, (n / 0.6 * (math.pi / 6.0) / (2.0 * math.pi)) ** (1.0 / 3.0))
    pts, fixed = [], []
    while len(pts) < n:
        x, y = rng.uniform(-radius_d, radius_d), rng.uniform(-radius_d, radius_d)
        if x * x + y * y > radius_d * radius_d:
            continue
        z = rng.uniform(0.0, 2.0 * radius_d)
        pts.append((x * d, y * d, z * d))
        edge = min(radius_d - math.hypot(x, y), z, 2.0 * radius_d - z)
        fixed.append(1 if edge < shell else 0)
    return pts, fixed


def write_spheres_vtp(path, n=200, seed=1, d=1.6e-3, forces=True, omit=(), bad_count=None):
    """A spheres.vtp like analysis_relaxed/spheres.vtp; `omit` drops arrays by name,
    `bad_count` writes that many values in quarter_cut (a malformed file)."""
    pts, fixed = cylinder(n, seed, d)
    rng = random.Random(seed + 1)
    arrays = [
        ("radius", [0.5 * d] * n, "Float64", 1),
        ("fixed", fixed, "Int64", 1),
        ("mobile", [1 - f for f in fixed], "Int64", 1),
        ("contacts", [rng.randint(0, 9) for _ in range(n)], "Int64", 1),
        ("displacement_d", [rng.uniform(0, 0.01) for _ in range(n)], "Float64", 1),
        ("quarter_cut", [1 if p[0] > 0 and p[1] > 0 else 0 for p in pts], "Int64", 1),
        ("local_phi", [rng.uniform(0.55, 0.7) if f == 0 else float("nan") for f in fixed],
         "Float64", 1),
    ]
    if forces:
        arrays.append(("total_force", [rng.expovariate(1e3) for _ in range(n)], "Float64", 1))
    out = ['<?xml version="1.0"?>\n',
           '<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">\n', "  <PolyData>\n",
           "    <FieldData>\n", _array("diameter_m", [d], tuples=True),
           _array("quarter_cut_centre", [0.0, 0.0, 0.0], components=3, tuples=True),
           "    </FieldData>\n",
           '    <Piece NumberOfPoints="%d" NumberOfVerts="%d" NumberOfLines="0" '
           'NumberOfStrips="0" NumberOfPolys="0">\n' % (n, n), "      <PointData>\n"]
    for name, values, kind, comp in arrays:
        if name in omit:
            continue
        if name == "quarter_cut" and bad_count is not None:
            values = values[:bad_count]
        out.append(_array(name, values, kind, comp))
    out += ["      </PointData>\n", "      <Points>\n",
            _array("Points", [c for p in pts for c in p], components=3), "      </Points>\n",
            "      <Verts>\n", _array("connectivity", range(n), "Int64"),
            _array("offsets", range(1, n + 1), "Int64"), "      </Verts>\n",
            "    </Piece>\n", "  </PolyData>\n", "</VTKFile>\n"]
    with open(path, "w") as fh:
        fh.write("".join(out))
    return pts, fixed


def write_pvd(path, entries):
    """entries: (name, relative file) pairs."""
    with open(path, "w") as fh:
        fh.write('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                 "  <Collection>\n")
        for k, (name, f) in enumerate(entries):
            fh.write('    <DataSet timestep="0" group="" part="%d" name="%s" file="%s"/>\n'
                     % (k, name, f))
        fh.write("  </Collection>\n</VTKFile>\n")
