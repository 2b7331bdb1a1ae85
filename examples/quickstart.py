#!/usr/bin/env python3
"""Quick start of the packrelax Python module: read the shipped tomography-like sample, relax it by
the hybrid route, print the paper's Table I row, and plot g(r) and the distribution of the normal
forces into PNG files.

    PYTHONPATH=build/python python3 examples/quickstart.py [OUT_DIR]

OUT_DIR (default out/quickstart) receives the run directory (relaxed/) and the figures.
"""
import sys
from pathlib import Path

import packrelax

ROOT = Path(__file__).resolve().parents[1]
out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/quickstart")
out.mkdir(parents=True, exist_ok=True)

# The sample is in units of the bead diameter d (data/README.md): --length-unit d --diameter 1.
p = packrelax.read_packing(str(ROOT / "data" / "voropp_cylinder_tomo.csv"), length_unit="d", diameter=1)
region = packrelax.select(p, shell=4.0)
print(f"{len(p)} spheres, d = {p.nominal_diameter * 1e3:.2f} mm, {region['mobile']} mobile, "
      f"container {region['container']['kind']}")

state = packrelax.relax(p, mode="hybrid", material="acrylic")
print(f"relax: {state.status}: {state.message.splitlines()[0]}")
state.write(str(out / "relaxed"), overwrite=True)

a = packrelax.analyze(state)
print("\n| Sample | N | phi | z_c | q | z_iso | l* |\n|---|---|---|---|---|---|---|")


def cell(v, fmt):
    return "—" if v is None else format(v, fmt)


print(f"| voropp_cylinder_tomo | {a['n']} | {cell(a['phi'], '.4f')} | {cell(a['z_c'], '.2f')} | "
      f"{cell(a['q'], '.3f')} | {cell(a['z_iso'], '.2f')} | {cell(a['l_star'], '.1f')} |\n")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no figures")
    sys.exit(0)

gr = a["curves"]["gr"]
fig, ax = plt.subplots(figsize=(5, 3.5))
ax.plot(gr["r"], gr["g"], lw=1)
ax.set_xlabel("r / d")
ax.set_ylabel("g(r)")
ax.set_title("pair correlation of the relaxed packing")
fig.tight_layout()
fig.savefig(out / "gr.png", dpi=120)

fd = a["curves"]["force_distribution"]
fig, ax = plt.subplots(figsize=(5, 3.5))
ax.semilogy(fd["f"], fd["pdf_global"], "o-", ms=3)
ax.set_xlabel("F_n / <F_n>")
ax.set_ylabel("P(F_n / <F_n>)")
ax.set_title("normal-force distribution")
fig.tight_layout()
fig.savefig(out / "force_distribution.png", dpi=120)
print(f"figures: {out / 'gr.png'}, {out / 'force_distribution.png'}")
