"""Side-by-side comparison of static states of one packing (crosscheck.py).

Per state, over the contacts with at least one mobile sphere and over the mobile spheres:
  z_c        (2 n_mobile-mobile + n_mobile-fixed) / n_mobile   (packrelax's z_mean)
  q(eps)     fraction of those contacts with F_n > 0 and |F_t| >= mu F_n (1 - eps)  (model/slip_threshold.hpp)
  mean F_n   [N]
  barycentre change of the mobile spheres along z, mean displacement |x - x0|, both in d
Against the first state (packrelax):
  KS         two-sample Kolmogorov-Smirnov distance of the F_n distributions
  common     contacts (unordered id pairs) in both states / contacts in either (over the union), and
             / contacts of the state that has more (over the larger)
  corr F_n   Pearson correlation of F_n over the contacts in common
  unshared   the contacts in only one of the two states, and their median F_n over the mean F_n of both
  centres    the median distance between a mobile sphere's centres in the two states [d]
"""
import os
import sys

import numpy as np

EPSILONS = (1e-6, 1e-3, 1e-2, 0.1)


def pair_keys(a, b, base):
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    return lo * base + hi


def ks_distance(x, y):
    if len(x) == 0 or len(y) == 0:
        return float("nan")
    x, y = np.sort(x), np.sort(y)
    grid = np.concatenate([x, y])
    cx = np.searchsorted(x, grid, side="right") / len(x)
    cy = np.searchsorted(y, grid, side="right") / len(y)
    return float(np.max(np.abs(cx - cy)))


def measures(setup, st):
    fixed = setup["fixed"]
    ids = setup["ids"]
    fixed_of = dict(zip(ids.tolist(), fixed.tolist()))
    c = st["contacts"]
    fa = np.array([fixed_of[int(i)] for i in c["a"]], dtype=bool)
    fb = np.array([fixed_of[int(i)] for i in c["b"]], dtype=bool)
    keep = ~(fa & fb)
    fa, fb = fa[keep], fb[keep]
    fn, ft = c["fn"][keep], c["ft"][keep]
    mu = setup["friction"]
    n_mobile = int((~fixed).sum())
    n_mm = int(np.sum(~fa & ~fb))
    n_mf = int(np.sum(fa ^ fb))
    m = {"contacts": int(len(fn)), "z_c": (2.0 * n_mm + n_mf) / n_mobile}
    for eps in EPSILONS:
        m["q(%g)" % eps] = float(np.mean((fn > 0) & (ft >= mu * fn * (1.0 - eps)))) if len(fn) else float("nan")
    m["mean_Fn_N"] = float(np.mean(fn)) if len(fn) else float("nan")
    d = setup["diameter"]
    mob = ~fixed
    x, x0 = st["x"][mob], setup["x0"][mob]
    m["barycentre_change_d"] = float((x[:, 2].mean() - x0[:, 2].mean()) / d)
    m["mean_displacement_d"] = float(np.mean(np.linalg.norm(x - x0, axis=1)) / d)
    return m, pair_keys(c["a"][keep], c["b"][keep], int(ids.max()) + 1), fn


def compare(setup, states):
    cols = []
    ref_keys = ref_fn = None
    for k, st in enumerate(states):
        m, keys, fn = measures(setup, st)
        m["code"] = st["code"]
        m["converged"] = bool(st.get("converged"))
        m["steps"] = st.get("steps")
        m["wall_s"] = st.get("wall_s")
        m["criteria"] = st.get("criteria")
        if k == 0:
            ref_keys, ref_fn = keys, fn
        else:
            common, ia, ib = np.intersect1d(ref_keys, keys, return_indices=True)
            union = len(np.union1d(ref_keys, keys))
            m["KS_Fn_vs_first"] = ks_distance(ref_fn, fn)
            m["common_vs_first"] = len(common) / union if union else float("nan")
            larger = max(len(ref_keys), len(keys))
            m["common_of_larger_vs_first"] = len(common) / larger if larger else float("nan")
            m["corr_Fn_vs_first"] = float(np.corrcoef(ref_fn[ia], fn[ib])[0, 1]) if len(common) > 1 else float("nan")
            unshared = np.concatenate([ref_fn[~np.isin(ref_keys, keys)], fn[~np.isin(keys, ref_keys)]])
            both_mean = 0.5 * (ref_fn.mean() + fn.mean()) if len(fn) and len(ref_fn) else float("nan")
            m["unshared_contacts"] = int(len(unshared))
            m["unshared_median_Fn_rel"] = float(np.median(unshared) / both_mean) if len(unshared) else float("nan")
            mob = ~setup["fixed"]
            m["median_centre_difference_d"] = float(
                np.median(np.linalg.norm(st["x"][mob] - states[0]["x"][mob], axis=1)) / setup["diameter"])
        cols.append(m)
    return {"n_spheres": int(len(setup["ids"])), "n_mobile": int((~setup["fixed"]).sum()),
            "diameter_m": setup["diameter"], "friction": setup["friction"], "dt_s": setup["dt"],
            "law": setup["law"], "codes": cols}


ROWS = [("steps", "steps", "%d"), ("converged", "reached the criterion", "%s"),
        ("max_force_ratio", "max force ratio (static law)", "%.2e"),
        ("mean_force_ratio", "mean force ratio", "%.2e"), ("max_torque_ratio", "max torque ratio", "%.2e"),
        ("kinetic_energy_ratio", "E_kin/E_el", "%.1e"), ("contacts", "contacts", "%d"), ("z_c", "z_c", "%.3f")] + \
       [("q(%g)" % e, "q(%g)" % e, "%.4f") for e in EPSILONS] + \
       [("mean_Fn_N", "mean F_n [N]", "%.4g"), ("KS_Fn_vs_first", "KS(F_n) vs first column", "%.4f"),
        ("common_vs_first", "contacts in common (of union)", "%.4f"),
        ("common_of_larger_vs_first", "contacts in common (of larger)", "%.4f"),
        ("corr_Fn_vs_first", "corr(F_n) over common", "%.4f"),
        ("unshared_contacts", "contacts in only one of the two", "%d"),
        ("unshared_median_Fn_rel", "their median F_n / mean F_n", "%.4f"),
        ("median_centre_difference_d", "median centre difference [d]", "%.2e"),
        ("barycentre_change_d", "barycentre change [d]", "%.3e"),
        ("mean_displacement_d", "mean displacement [d]", "%.4f"), ("wall_s", "wall [s]", "%.0f")]


def cell(m, key, fmt):
    v = m.get(key, m.get("criteria", {}) and (m.get("criteria") or {}).get(key))
    if v is None:
        return "-"
    if isinstance(v, float) and not np.isfinite(v):
        return "nan"
    return fmt % v


def format_table(report):
    cols = report["codes"]
    law = report.get("law") or {}
    head = ("packing: %d spheres, %d mobile; packrelax law: %s"
            % (report["n_spheres"], report["n_mobile"], ", ".join("%s=%s" % kv for kv in sorted(law.items()))))
    lines = [head, "| quantity | " + " | ".join(m["code"] for m in cols) + " |",
             "|---|" + "---|" * len(cols)]
    for key, label, fmt in ROWS:
        lines.append("| %s | " % label + " | ".join(cell(m, key, fmt) for m in cols) + " |")
    return "\n".join(lines)


def main(argv):
    """compare.py RUNDIR_A RUNDIR_B ...: the table of packrelax run directories of one packing, against the first."""
    import crosscheck
    if len(argv) < 2:
        print("usage: compare.py RUNDIR_A RUNDIR_B [...]", file=sys.stderr)
        return 2
    setup, first = crosscheck.load_packrelax(argv[0])
    states = [first]
    for d in argv[1:]:
        s, st = crosscheck.load_packrelax(d)
        if not (np.array_equal(s["ids"], setup["ids"]) and np.array_equal(s["fixed"], setup["fixed"])):
            crosscheck.fail("%s has another packing or selection than %s" % (d, argv[0]))
        states.append(st)
    for st, d in zip(states, argv):
        st["code"] = os.path.basename(os.path.normpath(d))
    print(format_table(compare(setup, states)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
