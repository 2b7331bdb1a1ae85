#!/usr/bin/env python3
"""Head-on rebound of one mobile sphere on a frozen one in LIGGGHTS and LAMMPS, with the decks of
peers.py (no gravity): checks that LAMMPS's tsuji parameter e' reproduces LIGGGHTS's restitution
damping. Prints, per code, the rebound speed and its ratio to the impact speed.

    python3 benchmarks/crosscheck/rebound.py [--restitution 0.5] [--speed 0.05] [--workdir DIR]

Acrylic, d = 1.59 mm, dt = 0.15 T_R, gap 1e-4 d at the start, 20 000 steps. Python 3 with numpy.
"""
import argparse
import os
import shutil
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "liggghts"))
sys.path.insert(0, HERE)
import peers  # noqa: E402
import run_liggghts  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--restitution", type=float, default=0.5)
    ap.add_argument("--speed", type=float, default=0.05, help="impact speed [m/s] (%(default)s)")
    ap.add_argument("--workdir", default="rebound_check")
    a = ap.parse_args(argv)
    d, E, nu, rho = 1.59e-3, 3.2e9, 0.3, 1150.0
    setup = {"youngs": E, "poisson": nu, "friction": 0.28, "diameter": d, "gravity": np.array([0.0, 0.0, -1.0]),
             "dt": 0.15 * run_liggghts.rayleigh_time(0.5 * d, E, nu, rho)}
    os.makedirs(a.workdir, exist_ok=True)
    run_liggghts.write_data(os.path.join(a.workdir, "relax.data"), [(1, 0, 0, 0, 1), (2, 0, 0, d * 1.0001, 0)], d, rho,
                            2 * d)
    tail = ("velocity mobile set 0 0 %r\nvariable vz equal vz[2]\nthermo_style custom step v_vz\nthermo 20000\n"
            "run 20000\n" % -a.speed)
    decks = {
        "LIGGGHTS": (peers.liggghts_deck(setup, a.restitution, 20000, 0.05),
                     [shutil.which("liggghts") or "liggghts", "-echo", "none", "-log", "none"]),
        "LAMMPS": (peers.lammps_deck(setup, a.restitution, 20000, 0.05)[0],
                   [shutil.which("lmp") or "lmp", "-echo", "none", "-log", "none", "-nocite"]),
    }
    for code, (deck, cmd) in decks.items():
        deck = "\n".join(s for s in deck.splitlines() if not s.startswith("fix             grav")) + "\n" + tail
        path = os.path.join(a.workdir, "in." + code.lower())
        with open(path, "w") as f:
            f.write(deck)
        out = subprocess.run(cmd + ["-in", os.path.basename(path)], cwd=a.workdir, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, universal_newlines=True).stdout
        rows = [s.split() for s in out.splitlines() if s.split()[:1] == ["20000"]]
        if not rows:
            print("%s: no result; its output is in %s" % (code, a.workdir))
            continue
        v = float(rows[-1][1])
        print("%s: impact %.6g m/s, rebound %.9g m/s, ratio %.6f (requested e = %g)" % (code, a.speed, v, v / a.speed,
                                                                                      a.restitution))
    return 0


if __name__ == "__main__":
    sys.exit(main())
