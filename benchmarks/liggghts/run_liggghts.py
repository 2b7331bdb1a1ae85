#!/usr/bin/env python3
"""LIGGGHTS 3.8 half of the packrelax explicit-route benchmark.

Reads a packing CSV `id,x,y,z,fixed` (metres, fixed 0/1), writes a LIGGGHTS input deck and data
file into --workdir, runs `liggghts -in in.bench` there with one process (or `mpirun -np N` for
--threads N > 1: the Debian build has no OpenMP pair styles, so "threads" are MPI ranks), parses
the "Loop time of X on P procs for N steps with M atoms" line and the neighbour statistics, and
prints ONE JSON line on stdout:

  {"code": "LIGGGHTS 3.8.0", "steps": N, "mobile": Nm, "atoms": Na, "loop_time_s": X,
   "mobile_sphere_steps_per_s": N*Nm/X, "pairs_per_step": <neighbour-list pairs>, ...}

Everything else (progress, LIGGGHTS's own output) goes to stderr / files in --workdir.
Python 3 standard library only.  Exit status 0 on success, 1 if LIGGGHTS failed, 2 on bad input.

    python3 benchmarks/liggghts/run_liggghts.py BED.csv --diameter 1.59e-3 --steps 20000 \
        --workdir /tmp/lg_bench
"""
import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time


def rayleigh_time(radius, youngs, poisson, density):
    """T_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766), G = E / (2 (1 + nu))."""
    shear = youngs / (2.0 * (1.0 + poisson))
    return math.pi * radius * math.sqrt(density / shear) / (0.1631 * poisson + 0.8766)


def read_packing(path):
    """Return a list of (id, x, y, z, fixed) from a CSV with header id,x,y,z,fixed."""
    rows = []
    with open(path) as f:
        header = None
        for line in f:
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            parts = [p.strip() for p in s.replace(";", ",").split(",")]
            if len(parts) == 1:  # tolerate whitespace-separated files too
                parts = s.split()
            if header is None:
                try:
                    float(parts[0])
                except ValueError:
                    header = [p.lower() for p in parts]
                    continue
                header = ["id", "x", "y", "z", "fixed"]
            rec = dict(zip(header, parts))
            try:
                rows.append((int(float(rec["id"])), float(rec["x"]), float(rec["y"]), float(rec["z"]),
                             1 if int(float(rec.get("fixed", "0"))) else 0))
            except (KeyError, ValueError) as e:
                raise SystemExit("run_liggghts: bad line in %s: %r (%s)" % (path, s, e))
    if not rows:
        raise SystemExit("run_liggghts: no spheres in %s" % path)
    return rows


def write_data(path, rows, diameter, density, margin):
    lo = [min(r[k] for r in rows) - margin for k in (1, 2, 3)]
    hi = [max(r[k] for r in rows) + margin for k in (1, 2, 3)]
    with open(path, "w") as f:
        f.write("LIGGGHTS data file written by benchmarks/liggghts/run_liggghts.py\n\n")
        f.write("%d atoms\n2 atom types\n\n" % len(rows))
        for k, ax in enumerate("xyz"):
            f.write("%.17g %.17g %slo %shi\n" % (lo[k], hi[k], ax, ax))
        # atom_style granular: atom-ID atom-type diameter density x y z
        f.write("\nAtoms\n\n")
        for (i, x, y, z, fx) in rows:
            f.write("%d %d %.17g %.17g %.17g %.17g %.17g\n" % (i, 2 if fx else 1, diameter, density, x, y, z))
    return lo, hi


# SI units, granular atoms, a fixed box, one process or several; also used by the static-state
# cross-check (benchmarks/crosscheck/peers.py).
HEADER = """\
units           si
atom_style      granular
atom_modify     map array
boundary        f f f
newton          off
communicate     single vel yes
processors      * * *
# E > 1e9 Pa is refused by the material checks unless hard_particles is on
hard_particles  yes
"""

# The material (two atom types with the same properties) and the contact law; also used by the
# static-state cross-check (benchmarks/crosscheck/peers.py).
MATERIAL_AND_LAW = """\
fix             m1 all property/global youngsModulus peratomtype {E} {E}
fix             m2 all property/global poissonsRatio peratomtype {nu} {nu}
fix             m3 all property/global coefficientRestitution peratomtypepair 2 {e} {e} {e} {e}
fix             m4 all property/global coefficientFriction peratomtypepair 2 {mu} {mu} {mu} {mu}

# Hertz normal + Mindlin-like tangential spring with history and Coulomb cap (default tangential damping on)
pair_style      gran model hertz tangential history
pair_coeff      * *
"""


def material_and_law(youngs, poisson, restitution, friction):
    return MATERIAL_AND_LAW.format(E=repr(youngs), nu=repr(poisson), e=repr(restitution), mu=repr(friction))


DECK = """\
# LIGGGHTS 3.8 benchmark deck written by benchmarks/liggghts/run_liggghts.py
# type 1 = mobile spheres (integrated), type 2 = fixed spheres (never integrated, fixed-fixed excluded)
{header}
read_data       {data}

group           mobile type 1
group           fixed type 2

# neighbour list: skin {skin_d} d (packrelax's default); bin size left at the LAMMPS default, half the
# cut-off (d + skin)/2, which suits monodisperse spheres; checked every step, rebuilt when a sphere
# has moved more than skin/2 (same rule as packrelax)
neighbor        {skin} bin
neigh_modify    delay 0 every 1 check yes exclude group fixed fixed

{material_and_law}
timestep        {dt}
fix             grav all gravity {g} vector 0.0 0.0 -1.0
fix             integr mobile nve/sphere

# near-static start: read_data leaves every velocity and spin at zero
velocity        all set 0.0 0.0 0.0
compute         ncon all contact/atom
compute         sumcon all reduce sum c_ncon
compute         kem mobile ke
thermo_style    custom step atoms c_kem c_sumcon
thermo_modify   norm no lost error
thermo          {thermo}
{dump}
run             {steps}
"""


def parse_output(text):
    out = {}
    m = re.search(r"LIGGGHTS \(Version LIGGGHTS-PUBLIC ([0-9.]+)", text)
    out["code"] = "LIGGGHTS " + (m.group(1) if m else "?")
    m = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs?(?: \([^)]*\))? for (\d+) steps with (\d+) atoms", text)
    if m:
        out["loop_time_s"] = float(m.group(1))
        out["procs"] = int(m.group(2))
        out["steps"] = int(m.group(3))
        out["atoms"] = int(m.group(4))
    for key, pat in (("neighbor_pairs", r"Total # of neighbors = (\d+)"),
                     ("neighbor_list_builds", r"Neighbor list builds = (\d+)"),
                     ("dangerous_builds", r"Dangerous builds = (\d+)")):
        m = re.search(pat, text)
        if m:
            out[key] = int(m.group(1))
    # time breakdown: old style "Pair  time (%) = 9.1 (80.2)" or the newer table "Pair | min | avg | max | %varavg | %total"
    br = {}
    for m in re.finditer(r"^(\w+)\s+time \(%\) = ([0-9.eE+-]+) \(([0-9.eE+-]+)\)", text, re.M):
        br[m.group(1).lower()] = float(m.group(2))
    if not br:
        for m in re.finditer(r"^(\w+)\s*\|\s*[0-9.eE+-]+\s*\|\s*([0-9.eE+-]+)\s*\|", text, re.M):
            br[m.group(1).lower()] = float(m.group(2))
    if br:
        out["time_breakdown_s"] = br
    # the last thermo line: step atoms ke_mobile contacts (contact/atom counts each contact at both spheres)
    thermo = re.findall(r"^\s*(\d+)\s+(\d+)\s+([0-9.eE+-]+)\s+([0-9.eE+-]+)\s*$", text, re.M)
    if thermo:
        first, last = thermo[0], thermo[-1]
        out["contacts_start"] = int(round(float(first[3]))) // 2
        out["contacts_end"] = int(round(float(last[3]))) // 2
        out["ke_mobile_end_J"] = float(last[2])
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("packing", help="CSV id,x,y,z,fixed (metres, fixed 0/1)")
    ap.add_argument("--diameter", type=float, required=True, help="sphere diameter [m]")
    ap.add_argument("--youngs", type=float, default=3.2e9, help="Young's modulus [Pa] (%(default)s)")
    ap.add_argument("--poisson", type=float, default=0.3, help="Poisson ratio (%(default)s)")
    ap.add_argument("--density", type=float, default=1150.0, help="density [kg/m^3] (%(default)s)")
    ap.add_argument("--friction", type=float, default=0.28, help="Coulomb coefficient (%(default)s)")
    ap.add_argument("--restitution", type=float, default=0.1,
                    help="LIGGGHTS coefficientRestitution, 0.05 < e <= 1 (sets its normal/tangential damping; "
                         "%(default)s: damping ratio sqrt(5/6)*|ln e|/sqrt(ln^2 e + pi^2) = 0.54)")
    ap.add_argument("--dt", type=float, default=None, help="time step [s] (default --dt-rayleigh * T_R)")
    ap.add_argument("--dt-rayleigh", type=float, default=0.15, help="dt / T_R when --dt is not given (%(default)s)")
    ap.add_argument("--steps", type=int, default=20000, help="steps to run (%(default)s)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="run LIGGGHTS this many times; loop_time_s is the fastest, the median is also given (%(default)s)")
    ap.add_argument("--threads", type=int, default=1, help="processes (1: plain liggghts; >1: mpirun -np N)")
    ap.add_argument("--skin", type=float, default=0.05, help="neighbour skin in units of d (%(default)s, as packrelax)")
    ap.add_argument("--gravity", type=float, default=9.81, help="|g| along -z [m/s^2] (%(default)s)")
    ap.add_argument("--dump", action="store_true",
                    help="also dump all spheres at step 0 and the last step (17-digit format) to dump.bench")
    ap.add_argument("--liggghts", default=shutil.which("liggghts") or "/usr/bin/liggghts", help="binary (%(default)s)")
    ap.add_argument("--mpirun", default=shutil.which("mpirun") or "mpirun", help="launcher for --threads > 1")
    ap.add_argument("--workdir", default="liggghts_bench", help="directory for deck, data, log (%(default)s)")
    ap.add_argument("--timeout", type=float, default=600.0, help="kill LIGGGHTS after this many s (%(default)s)")
    a = ap.parse_args(argv)
    if a.diameter <= 0 or a.steps <= 0 or a.threads <= 0 or a.repeat <= 0 or not (0.05 < a.restitution <= 1.0):
        print("run_liggghts: need --diameter > 0, --steps > 0, --threads > 0, --repeat > 0, 0.05 < --restitution <= 1 (LIGGGHTS's own bounds)", file=sys.stderr)
        return 2

    rows = read_packing(a.packing)
    n_fixed = sum(r[4] for r in rows)
    n_mobile = len(rows) - n_fixed
    radius = 0.5 * a.diameter
    t_r = rayleigh_time(radius, a.youngs, a.poisson, a.density)
    dt = a.dt if a.dt is not None else a.dt_rayleigh * t_r

    os.makedirs(a.workdir, exist_ok=True)
    data = os.path.join(a.workdir, "bench.data")
    write_data(data, rows, a.diameter, a.density, margin=1.0 * a.diameter)
    dump = ""
    if a.dump:
        # LIGGGHTS 3.8's dump_modify format takes one C format string for the whole line
        dump = ("dump            d1 all custom {n} dump.bench id type x y z vx vy vz fx fy fz radius\n"
                "dump_modify     d1 format \"%d %d" + " %.17g" * 10 + "\"\n").format(n=a.steps)
    deck = DECK.format(header=HEADER, data="bench.data", skin_d=a.skin, skin=repr(a.skin * a.diameter),
                       material_and_law=material_and_law(a.youngs, a.poisson, a.restitution, a.friction), dt=repr(dt),
                       g=repr(a.gravity), thermo=a.steps, steps=a.steps, dump=dump)
    with open(os.path.join(a.workdir, "in.bench"), "w") as f:
        f.write(deck)

    cmd = [a.liggghts, "-in", "in.bench", "-log", "log.liggghts", "-echo", "none"]
    if a.threads > 1:
        cmd = [a.mpirun, "-np", str(a.threads)] + cmd
    env = dict(os.environ, OMP_NUM_THREADS="1")
    if a.threads > 1:
        # Open MPI refuses to start as root unless told twice (containers often run as root)
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    print("run_liggghts: %d spheres (%d mobile, %d fixed), d = %g m, T_R = %.4g s, dt = %.4g s = %.3f T_R, %d steps; %s (in %s)"
          % (len(rows), n_mobile, n_fixed, a.diameter, t_r, dt, dt / t_r, a.steps, " ".join(cmd), a.workdir),
          file=sys.stderr)
    runs = []
    for k in range(a.repeat):
        t0 = time.monotonic()
        try:
            proc = subprocess.run(cmd, cwd=a.workdir, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                  timeout=a.timeout, universal_newlines=True)
        except subprocess.TimeoutExpired:
            print("run_liggghts: LIGGGHTS timed out after %g s" % a.timeout, file=sys.stderr)
            return 1
        wall = time.monotonic() - t0
        text = proc.stdout
        with open(os.path.join(a.workdir, "stdout.txt" if k == 0 else "stdout.%d.txt" % k), "w") as f:
            f.write(text)
        res = parse_output(text)
        if proc.returncode != 0 or "loop_time_s" not in res:
            tail = "\n".join(text.strip().splitlines()[-15:])
            print("run_liggghts: LIGGGHTS failed (exit %d); last lines:\n%s" % (proc.returncode, tail), file=sys.stderr)
            return 1
        print("run_liggghts: run %d/%d: loop time %.4g s" % (k + 1, a.repeat, res["loop_time_s"]), file=sys.stderr)
        runs.append((res["loop_time_s"], wall, res))
    times = sorted(r[0] for r in runs)
    median = times[len(times) // 2] if len(times) % 2 else 0.5 * (times[len(times) // 2 - 1] + times[len(times) // 2])
    # report the fastest repeat (least disturbed by other load on a shared machine); all times listed
    _, wall, res = min(runs, key=lambda r: r[0])

    x = res["loop_time_s"]
    steps = res["steps"]
    out = {
        "code": res["code"],
        "steps": steps,
        "mobile": n_mobile,
        "fixed": n_fixed,
        "atoms": res["atoms"],
        "procs": res["procs"],
        "loop_time_s": x,
        "mobile_sphere_steps_per_s": steps * n_mobile / x if x > 0 else None,
        "pairs_per_step": res.get("neighbor_pairs"),
        "ns_per_pair_step": (1e9 * x / (steps * res["neighbor_pairs"])) if res.get("neighbor_pairs") else None,
        "neighbor_list_builds": res.get("neighbor_list_builds"),
        "dangerous_builds": res.get("dangerous_builds"),
        "contacts_start": res.get("contacts_start"),
        "contacts_end": res.get("contacts_end"),
        "ke_mobile_end_J": res.get("ke_mobile_end_J"),
        "dt_s": dt,
        "dt_over_rayleigh": dt / t_r,
        "rayleigh_time_s": t_r,
        "skin_d": a.skin,
        "restitution": a.restitution,
        "wall_s": round(wall, 3),
        "repeats": a.repeat,
        "loop_times_s": [r[0] for r in runs],
        "loop_time_median_s": median,
        "mobile_sphere_steps_per_s_median": steps * n_mobile / median if median > 0 else None,
        "time_breakdown_s": res.get("time_breakdown_s"),
        "workdir": os.path.abspath(a.workdir),
    }
    print(json.dumps(out))
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
