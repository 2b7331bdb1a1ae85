#!/usr/bin/env python3
"""Tests of scripts/plot_routes.py (bench_routes convergence figure) on a tiny synthetic traces CSV.

Plain unittest; run with `python3 tests/scripts/test_plot_routes.py` or through ctest.
"""

import os
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.normpath(os.path.join(HERE, "..", "..", "scripts", "plot_routes.py"))
HEADER = "bed,mu,route,phase,step_or_outer_iteration,wall_s,max_force_ratio,max_torque_ratio\n"


class PlotRoutes(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="plot_routes_")

    def tearDown(self):
        shutil.rmtree(self.tmp)

    def run_script(self, *args):
        p = subprocess.run([sys.executable, SCRIPT] + list(args), capture_output=True, text=True)
        return p.returncode, p.stdout, p.stderr

    def write(self, text):
        path = os.path.join(self.tmp, "routes_traces.csv")
        with open(path, "w") as fh:
            fh.write(text)
        return path

    def test_one_panel_per_bed_and_friction_and_both_formats(self):
        rows = [HEADER]
        for bed in ("a", "b"):
            for route, rate in (("explicit", 0.5), ("implicit", 0.05)):
                for k in range(30):
                    rows.append("%s,0.28,%s,dem,%d,%g,%g,\n" % (bed, route, k, rate * k, 10.0 ** (-0.4 * k)))
        rows.append("a,0.28,hybrid,implicit,3,1.0,0,\n")  # a zero ratio is skipped, not a crash
        out = os.path.join(self.tmp, "fig")
        rc, stdout, err = self.run_script(self.write("".join(rows)), "-o", out)
        self.assertEqual(rc, 0, stdout + err)
        for ext, magic in (("png", b"\x89PNG\r\n\x1a\n"), ("pdf", b"%PDF-")):
            with open(out + "." + ext, "rb") as fh:
                self.assertEqual(fh.read(len(magic)), magic)
        self.assertFalse(os.path.exists(out + ".png.tmp"))

    def test_bad_input_is_a_clear_error(self):
        for text, what in ((HEADER, "no rows"), ("bed,mu\na,1\n", "missing column"),
                           (HEADER + "a,0.28,explicit,dem,1,x,1e-3,\n", "must be numbers"),
                           (HEADER + "a,0.28,explicit,dem,1,1.0,0,\n", "no finite positive")):
            out = os.path.join(self.tmp, "bad")
            rc, stdout, err = self.run_script(self.write(text), "-o", out)
            self.assertEqual(rc, 2, what)
            self.assertIn(what, err)
            self.assertFalse(os.path.exists(out + ".png"), what)
        rc, _, err = self.run_script(os.path.join(self.tmp, "none.csv"))
        self.assertEqual(rc, 2)
        self.assertIn("not found", err)


if __name__ == "__main__":
    unittest.main()
