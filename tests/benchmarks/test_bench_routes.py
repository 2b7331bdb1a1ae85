#!/usr/bin/env python3
"""Test of benchmarks/bench_routes: its table is recomputed from the run directories it saves.

bench_routes --relax-stops relaxes a 270-mobile crop of the shipped polydisperse sample by the
explicit and the hybrid route. From each route's contacts.csv and spheres.csv alone this test
recomputes the final max force ratio (static law, gravity included), the contact count, z_c and
the explicit/hybrid network comparison, and checks them against bench_routes' CSVs; it also checks
that the threshold crossing times are ordered and consistent with the final ratios.

Plain unittest; needs BENCH_ROUTES (the binary) and PACKRELAX_SOURCE_DIR in the environment.
"""

import csv
import json
import math
import os
import shutil
import subprocess
import tempfile
import unittest

BENCH = os.environ.get("BENCH_ROUTES", "")
SOURCE = os.environ.get("PACKRELAX_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
SAMPLE = os.path.join(SOURCE, "data", "poured_cylinder_10k_poly2.csv")
THRESHOLDS = ["1e-2", "1e-4", "1e-6", "1e-8", "1e-10", "1e-12"]


def read_rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def seconds(cell):
    return math.inf if cell in ("never", "stalled", "") else float(cell)


def load_run(run_dir):
    """Mobile flags, contacts touching a mobile sphere, and the recomputed static balance."""
    spheres = read_rows(os.path.join(run_dir, "spheres.csv"))
    with open(os.path.join(run_dir, "summary.json")) as fh:
        summary = json.load(fh)
    material = summary["material"]
    gravity = summary.get("gravity", [0.0, 0.0, -9.81])
    fixed = [s["fixed"] == "1" for s in spheres]
    radius = [float(s["r"]) for s in spheres]
    net = [[0.0, 0.0, 0.0] for _ in spheres]
    for k, s in enumerate(spheres):
        if not fixed[k]:
            m = material["density"] * 4.0 / 3.0 * math.pi * radius[k] ** 3
            net[k] = [m * g for g in gravity]
    contacts, magnitudes = {}, []
    for c in read_rows(os.path.join(run_dir, "contacts.csv")):
        i, j = int(c["i"]), int(c["j"])
        if (fixed[i] and fixed[j]) or float(c["overlap"]) <= 0:
            continue
        n = [float(c["nx"]), float(c["ny"]), float(c["nz"])]
        ft = [float(c["ftx"]), float(c["fty"]), float(c["ftz"])]
        fn = float(c["fn"])
        f = [fn * n[a] + ft[a] for a in range(3)]  # the force on i (n points from j to i)
        for a in range(3):
            net[i][a] += f[a]
            net[j][a] -= f[a]
        contacts[(min(i, j), max(i, j))] = fn
        magnitudes.append(math.sqrt(sum(x * x for x in f)))
    mean_fc = sum(magnitudes) / len(magnitudes)
    # Spheres the route froze (listed in summary.json, 0-based rows) are not balanced by it.
    rattlers = summary.get("rattlers", {})
    frozen = set(rattlers.get("frozen", [])) | set(rattlers.get("frozen_few_contacts", []))
    ratio = max(math.sqrt(sum(x * x for x in net[k])) for k in range(len(spheres))
                if not fixed[k] and k not in frozen) / mean_fc
    ends = sum((not fixed[i]) + (not fixed[j]) for i, j in contacts)
    z_c = ends / sum(not f for f in fixed)
    return {"contacts": contacts, "max_force_ratio": ratio, "z_c": z_c}


@unittest.skipUnless(BENCH and os.path.exists(BENCH), "BENCH_ROUTES is not set to the bench_routes binary")
class BenchRoutes(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="bench_routes_")
        cls.csv = os.path.join(cls.tmp, "routes.csv")
        cls.runs = os.path.join(cls.tmp, "runs")
        cmd = [BENCH, "--quiet", "--relax-stops", "--routes", "explicit,hybrid", "--threads", "1",
               "--budget-seconds", "240", "--csv", cls.csv, "--save-runs", cls.runs,
               "--bed", SAMPLE, "--length-unit", "d", "--shell", "8", "--name", "crop8"]
        cls.proc = subprocess.run(cmd, capture_output=True, text=True)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp)

    def setUp(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stdout + self.proc.stderr)
        self.rows = {r["route"]: r for r in read_rows(self.csv)}
        self.assertEqual(sorted(self.rows), ["explicit", "hybrid"])
        self.saved = {route: load_run(os.path.join(self.runs, "crop8", "mu0.28_" + route)) for route in self.rows}

    def test_final_balance_and_network_are_those_of_the_saved_states(self):
        for route, row in self.rows.items():
            saved = self.saved[route]
            reported = float(row["final_max_force_ratio"])
            self.assertLessEqual(abs(saved["max_force_ratio"] - reported), 1e-3 * reported + 1e-13, route)
            self.assertEqual(len(saved["contacts"]), int(row["n_contacts"]), route)
            self.assertAlmostEqual(saved["z_c"], float(row["z_c"]), places=4, msg=route)

    def test_routes_stop_where_relax_stops_them(self):
        explicit, hybrid = self.rows["explicit"], self.rows["hybrid"]
        self.assertEqual(explicit["converged"], "1")
        self.assertEqual(explicit["stop"], "equilibrium")
        self.assertLessEqual(float(explicit["final_max_force_ratio"]), 1e-4)
        self.assertEqual(hybrid["converged"], "1")
        if hybrid["stop"].startswith("ran on:"):
            # The implicit stage did not balance the bed: the DEM ran on to the explicit route's stop.
            self.assertEqual(hybrid["dem_steps"], explicit["dem_steps"])
            self.assertEqual(self.saved["hybrid"]["contacts"].keys(), self.saved["explicit"]["contacts"].keys())
        else:
            self.assertEqual(hybrid["stop"], "converged")
            self.assertLessEqual(float(hybrid["final_max_force_ratio"]), float(hybrid["target"]))

    def test_crossing_times_are_ordered_and_match_the_final_ratio(self):
        for route, row in self.rows.items():
            wall = float(row["wall_s"])
            times = [seconds(row["t_force_" + t + "_s"]) for t in THRESHOLDS]
            self.assertEqual(times, sorted(times), route)
            for t, when in zip(THRESHOLDS, times):
                if float(row["final_max_force_ratio"]) <= float(t):
                    self.assertLessEqual(when, wall, route + " " + t)
                if math.isfinite(when):
                    self.assertLessEqual(when, wall, route + " " + t)

    def test_pairs_table_is_the_comparison_of_the_saved_networks(self):
        pairs = read_rows(os.path.join(self.tmp, "routes_pairs.csv"))
        self.assertEqual(len(pairs), 1)
        p = pairs[0]
        self.assertEqual((p["route_a"], p["route_b"]), ("explicit", "hybrid"))
        a, b = self.saved["explicit"]["contacts"], self.saved["hybrid"]["contacts"]
        common = a.keys() & b.keys()
        self.assertEqual(int(p["n_a"]), len(a))
        self.assertEqual(int(p["n_b"]), len(b))
        self.assertEqual(int(p["common"]), len(common))
        self.assertAlmostEqual(float(p["common_over_union"]), len(common) / len(a.keys() | b.keys()), places=5)
        # The same over the load-bearing contacts: F_n >= 1e-3 of the route's mean.
        bearing_a = {k for k, f in a.items() if f >= 1e-3 * sum(a.values()) / len(a)}
        bearing_b = {k for k, f in b.items() if f >= 1e-3 * sum(b.values()) / len(b)}
        self.assertAlmostEqual(float(p["bearing_common_over_union"]),
                               len(bearing_a & bearing_b) / len(bearing_a | bearing_b), places=5)
        dfn = sum(abs(a[k] - b[k]) for k in common)
        mean_fn = sum(0.5 * (a[k] + b[k]) for k in common)
        self.assertLessEqual(abs(float(p["mean_abs_dfn_over_mean_fn"]) - dfn / mean_fn), 1e-5 * dfn / mean_fn + 1e-12)


if __name__ == "__main__":
    unittest.main()
