#!/usr/bin/env python3
"""Cross-code check: packrelax and LIGGGHTS 3.8 (and LAMMPS when present) relax the same packing.

1. `packrelax relax PACKING <packrelax options>` gives packrelax's mobile/fixed selection, its
   material, diameter, gravity, time step and law (summary.json, spheres.csv, contacts.csv).
2. The same spheres at their input positions, the fixed ones frozen (`fix freeze`: never moved,
   and a frozen partner counts as infinitely heavy in m*, as in packrelax), are relaxed by
   LIGGGHTS (`pair_style gran model hertz tangential history`, the restitution of packrelax's run)
   in chunks of --chunk-steps. After each chunk the positions, velocities and the pair-local contact
   records (positions, overlap, tangential spring) are dumped and the static law is evaluated from
   them exactly as packrelax does (springs and Hertz forces, no dashpot, the spring capped at
   mu k_n xi^1.5). The run stops when packrelax's criteria hold: max_i |F_i + m_i g| / <|F_c|>
   <= --max-force-ratio, the mean ratio <= --mean-force-ratio, max_i |T_i| / (<|F_c|> R_i)
   <= --max-force-ratio, and E_kin/E_el <= --kinetic-energy-ratio (1e-10; 0: not required).
3. LAMMPS (`pair_style granular`, hertz/material with the restitution damping of LIGGGHTS, tangential
   mindlin) does the same when its binary is found.
4. The static states are compared side by side (see compare.py) and written to DIR/crosscheck.json.

    python3 benchmarks/crosscheck/crosscheck.py PACKING -o DIR -- --length-unit d --diameter 1 --law liggghts

Everything after `--` goes to `packrelax relax` (--threads 1 and -o DIR/packrelax are added).
Python 3 with numpy. Exit status: 0 all codes reached the criterion, 1 a code failed or did not
reach it, 2 bad arguments.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "liggghts"))
sys.path.insert(0, HERE)
import compare  # noqa: E402
import peers  # noqa: E402
import statics  # noqa: E402


def fail(msg, code=2):
    print("crosscheck: " + msg, file=sys.stderr)
    sys.exit(code)


# ---- packrelax ---------------------------------------------------------------------------------------

def run_packrelax(binary, packing, extra, outdir, reuse):
    """Run `packrelax relax` into outdir (or reuse a complete run directory there)."""
    if reuse and os.path.exists(os.path.join(outdir, "summary.json")):
        print("crosscheck: reusing packrelax run %s" % outdir, file=sys.stderr)
        return
    cmd = [binary, "relax", packing] + extra + ["--threads", "1", "--progress-every", "0", "-o", outdir, "--overwrite"]
    print("crosscheck: " + " ".join(cmd), file=sys.stderr)
    t0 = time.monotonic()
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True)
    with open(outdir + ".log", "w") as f:
        f.write(proc.stdout)
    if proc.returncode not in (0, 3) or not os.path.exists(os.path.join(outdir, "summary.json")):
        fail("packrelax failed (exit %d):\n%s" % (proc.returncode, "\n".join(proc.stdout.splitlines()[-10:])), 1)
    print("crosscheck: packrelax finished in %.0f s (exit %d)" % (time.monotonic() - t0, proc.returncode),
          file=sys.stderr)


def read_csv(path):
    with open(path) as f:
        names = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {n: data[:, k] for k, n in enumerate(names)}


def load_packrelax(outdir):
    """The packrelax run as a setup (selection, material, law, dt) and a static state."""
    with open(os.path.join(outdir, "summary.json")) as f:
        summary = json.load(f)
    sp = read_csv(os.path.join(outdir, "spheres.csv"))
    ct = read_csv(os.path.join(outdir, "contacts.csv"))
    ids = sp["id"].astype(np.int64)
    radii = sp["r"]
    if np.ptp(radii) > 1e-12 * radii.max():
        fail("the packrelax run has spheres of different radii; the cross-check needs one diameter")
    mat = summary["material"]
    setup = {
        "ids": ids,
        "fixed": sp["fixed"].astype(bool),
        "x0": np.column_stack([sp["x0"], sp["y0"], sp["z0"]]),
        "radius": float(radii[0]),
        "diameter": 2.0 * float(radii[0]),
        "youngs": mat["youngs_modulus"], "poisson": mat["poisson_ratio"], "density": mat["density"],
        "friction": mat["friction"],
        "gravity": np.array(summary["gravity"], dtype=float),
        "dt": summary["dt_s"],
        "law": summary.get("law", {}),
    }
    ft = np.column_stack([ct["ftx"], ct["fty"], ct["ftz"]]) if len(ct["fn"]) else np.zeros((0, 3))
    state = {
        "code": "packrelax",
        "ids": ids,
        "x": np.column_stack([sp["x"], sp["y"], sp["z"]]),
        "contacts": {"a": ct["id_i"].astype(np.int64), "b": ct["id_j"].astype(np.int64), "fn": ct["fn"],
                     "ft": np.linalg.norm(ft, axis=1)},
        "converged": bool(summary.get("converged")),
        "steps": int(summary.get("steps", 0)),
        "criteria": {"max_force_ratio": summary["static_residual"]["max_force_ratio"],
                     "mean_force_ratio": summary["static_residual"]["mean_force_ratio"],
                     "max_torque_ratio": summary["static_residual"]["max_torque_ratio"],
                     "kinetic_energy_ratio": summary.get("residual", {}).get("kinetic_energy_ratio")},
        "law": summary.get("law", {}),
        "wall_s": summary.get("performance", {}).get("wall_seconds"),
    }
    return setup, state


def save_state(path, st):
    c = st["contacts"]
    meta = {k: st.get(k) for k in ("code", "converged", "steps", "wall_s", "criteria", "restitution")}
    np.savez(path, ids=st["ids"], x=st["x"], a=c["a"], b=c["b"], fn=c["fn"], ft=c["ft"], meta=json.dumps(meta))


def load_state(path, setup, restitution):
    if not os.path.exists(path):
        fail("no peer state %s (run crosscheck.py without --peers-from there first)" % path)
    z = np.load(path)
    if not np.array_equal(z["ids"], setup["ids"]):
        fail("%s holds another packing's spheres than this packrelax run" % path)
    st = json.loads(str(z["meta"]))
    if st.get("restitution") != restitution:
        fail("%s was relaxed with restitution %s, not %s" % (path, st.get("restitution"), restitution))
    st.update(ids=z["ids"], x=z["x"], contacts={k: z[k] for k in ("a", "b", "fn", "ft")})
    return st


def run_peer(code, driver_factory, setup, a, states):
    """Relax with one peer code (or load its state from --peers-from) and append its state; 0 when it
    reached the criterion, else 1."""
    sub = code.lower()
    if a.peers_from:
        st = load_state(os.path.join(a.peers_from, sub, "final_state.npz"), setup, a.restitution_used)
        print("crosscheck: %s state from %s" % (code, a.peers_from), file=sys.stderr)
    else:
        try:
            st = relax_with(code, driver_factory, setup, a)
            st["restitution"] = a.restitution_used
        except RuntimeError as err:
            print("crosscheck: %s: %s" % (code, err), file=sys.stderr)
            return 1
        save_state(os.path.join(a.out, sub, "final_state.npz"), st)
    states.append(st)
    return 0 if st["converged"] else 1


def relax_with(code, driver_factory, setup, a):
    """Advance a peer code chunk by chunk until the packrelax criteria hold (or --max-steps)."""
    t0 = time.monotonic()
    drv = driver_factory()
    last = 0  # the dumps of step 0 (setup) are dropped after the first chunk
    history = []
    try:
        while True:
            step = drv.advance(a.chunk_timeout)
            st = drv.frame_state(setup, *drv.frame(step))
            if last is not None and last != step:
                drv.drop(last)
            last = step
            c = st["criteria"]
            history.append([step, c["max_force_ratio"], c["mean_force_ratio"], c["max_torque_ratio"],
                            c["kinetic_energy_ratio"]])
            ok = statics.criteria_met(c, a.max_force_ratio, a.mean_force_ratio, a.kinetic_energy_ratio)
            if a.verbose or ok or step % (20 * a.chunk_steps) == 0:
                print("crosscheck: %s step %d: force %.3e mean %.3e torque %.3e E_kin/E_el %.2e  contacts %d"
                      % (code, step, c["max_force_ratio"], c["mean_force_ratio"], c["max_torque_ratio"],
                         c["kinetic_energy_ratio"], len(st["contacts"]["a"])), file=sys.stderr)
            if ok or step >= a.max_steps:
                st["converged"] = ok
                st["steps"] = step
                break
    finally:
        drv.close()
    st["code"] = code
    st["wall_s"] = round(time.monotonic() - t0, 1)
    st["trace"] = history
    return st


def split_at_dashes(argv):
    """(the script's arguments, the packrelax options after `--`)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if "--" not in argv:
        return argv, []
    k = argv.index("--")
    return argv[:k], argv[k + 1:]


def main(argv=None):
    argv, extra = split_at_dashes(argv)
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("packing", help="packing file, as packrelax reads it")
    ap.add_argument("-o", "--out", required=True, help="directory for the three runs and crosscheck.json")
    ap.add_argument("--packrelax", default=os.path.join(HERE, "..", "..", "build", "src", "app", "packrelax"),
                    help="packrelax binary (%(default)s)")
    ap.add_argument("--liggghts", default=shutil.which("liggghts") or "/usr/bin/liggghts", help="(%(default)s)")
    ap.add_argument("--lammps", default=shutil.which("lmp") or shutil.which("lmp_serial") or "",
                    help="LAMMPS binary; empty or 'none': no LAMMPS column (%(default)s)")
    ap.add_argument("--codes", default="liggghts,lammps", help="peer codes to run (%(default)s)")
    ap.add_argument("--reuse", action="store_true", help="reuse DIR/packrelax when it holds a complete run")
    ap.add_argument("--packrelax-run", default=None,
                    help="compare this complete packrelax run directory of PACKING instead of running packrelax")
    ap.add_argument("--peers-from", default=None,
                    help="take the peers' static states from an earlier crosscheck directory of the same packing "
                         "and selection instead of running them (their relaxation does not depend on packrelax's law)")
    ap.add_argument("--restitution", type=float, default=None,
                    help="restitution of the peers (default: packrelax's law.restitution, else 0.5)")
    ap.add_argument("--chunk-steps", type=int, default=1000, help="steps between criterion checks (%(default)s)")
    ap.add_argument("--max-steps", type=int, default=3000000, help="peer step limit (%(default)s)")
    ap.add_argument("--max-force-ratio", type=float, default=1e-4, help="(%(default)s, as packrelax)")
    ap.add_argument("--mean-force-ratio", type=float, default=1e-5, help="(%(default)s, as packrelax)")
    ap.add_argument("--kinetic-energy-ratio", type=float, default=1e-10,
                    help="E_kin/E_el the peers must also reach (%(default)s, as packrelax; 0: not required)")
    ap.add_argument("--skin", type=float, default=0.05, help="neighbour skin in d (%(default)s)")
    ap.add_argument("--chunk-timeout", type=float, default=1800.0, help="s per chunk (%(default)s)")
    ap.add_argument("--verbose", action="store_true", help="a line per chunk")
    a = ap.parse_args(argv)
    a.chunk = a.chunk_steps
    if a.chunk_steps <= 0 or a.max_steps <= 0 or a.max_force_ratio <= 0 or a.mean_force_ratio <= 0:
        fail("need --chunk-steps, --max-steps, --max-force-ratio, --mean-force-ratio > 0")
    if not os.path.exists(a.packing):
        fail("no such packing: %s" % a.packing)
    os.makedirs(a.out, exist_ok=True)

    if a.packrelax_run:
        pr_dir = a.packrelax_run
        if not os.path.exists(os.path.join(pr_dir, "summary.json")):
            fail("%s is not a complete run directory (no summary.json)" % pr_dir)
    else:
        pr_dir = os.path.join(a.out, "packrelax")
        run_packrelax(os.path.abspath(a.packrelax), os.path.abspath(a.packing), extra, pr_dir, a.reuse)
    setup, pr = load_packrelax(pr_dir)
    e = a.restitution if a.restitution is not None else (setup["law"].get("restitution") or 0.5)
    if not (0.05 < e <= 1.0):
        fail("restitution %g outside LIGGGHTS's range (0.05, 1]" % e)
    a.restitution_used = e
    n_mobile = int((~setup["fixed"]).sum())
    print("crosscheck: %d spheres, %d mobile, d = %g m, dt = %.4g s, mu = %g, e = %g"
          % (len(setup["ids"]), n_mobile, setup["diameter"], setup["dt"], setup["friction"], e), file=sys.stderr)

    states = [pr]
    codes = [c.strip() for c in a.codes.split(",") if c.strip()]
    status = 0
    if "liggghts" in codes:
        if not os.path.exists(a.liggghts):
            fail("no LIGGGHTS binary %s (apt-get install -y liggghts)" % a.liggghts, 1)
        status |= run_peer("LIGGGHTS", lambda: peers.Liggghts(a.liggghts, os.path.join(a.out, "liggghts"), setup, e,
                                                              a.chunk, a.skin), setup, a, states)
    if "lammps" in codes and a.lammps and a.lammps != "none" and os.path.exists(a.lammps):
        status |= run_peer("LAMMPS", lambda: peers.Lammps(a.lammps, os.path.join(a.out, "lammps"), setup, e,
                                                          a.chunk, a.skin), setup, a, states)

    report = compare.compare(setup, states)
    report["restitution"] = e
    report["packing"] = os.path.abspath(a.packing)
    report["packrelax_options"] = extra
    with open(os.path.join(a.out, "crosscheck.json"), "w") as f:
        json.dump(report, f, indent=1)
    print(compare.format_table(report))
    return status


if __name__ == "__main__":
    sys.exit(main())
