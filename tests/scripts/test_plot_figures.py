#!/usr/bin/env python3
"""Tests of scripts/plot_figures.py on tiny synthetic CSVs (same columns as packrelax's).

Plain unittest; run with `python3 tests/scripts/test_plot_figures.py` or through ctest.
"""

import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.normpath(os.path.join(HERE, "..", "..", "scripts", "plot_figures.py"))
sys.path.insert(0, HERE)
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
import vtp_fixture  # noqa: E402


def write_csv(path, header, rows):
    with open(path, "w") as fh:
        fh.write(",".join(header) + "\n")
        for r in rows:
            fh.write(",".join("" if v is None else repr(v) if isinstance(v, float) else str(v)
                              for v in r) + "\n")


def song(phi):
    return 2.0 * math.sqrt(3.0) * phi / (1.0 - phi)


def make_analysis(d, forces=True, phi=0.62, zc=5.0, json_alpha=0.6):
    """A synthetic analysis folder with the files and columns of `packrelax analyze`."""
    os.makedirs(d, exist_ok=True)
    write_csv(os.path.join(d, "gr.csv"), ["r", "r_lo", "r_hi", "g", "n_ref"],
              [(0.005 + 0.01 * i, 0.01 * i, 0.01 * (i + 1),
                0.0 if i < 98 else (20.0 if i == 99 else 1.0 + 0.3 * math.sin(i / 5.0)), 50)
               for i in range(300)])
    write_csv(os.path.join(d, "zr.csv"), ["r", "z"],
              [(0.01 * i, 0.0 if i < 100 else zc + 3.0 * (0.01 * i - 1.0) ** 0.6)
               for i in range(201)])
    write_csv(os.path.join(d, "gz.csv"), ["x", "r", "gz"],
              [(1e-3 * i, 0.5 + 1e-3 * i, zc + 1.0 - math.exp(-i / 5.0)) for i in range(60)])
    write_csv(os.path.join(d, "dzdr.csv"), ["x", "dzdr", "fit"],
              [(x, 3.0 * 0.6 * x ** -0.4 * (1.1 if i % 2 else 0.9), 3.0 * 0.6 * x ** -0.4)
               for i, x in enumerate([0.01 * 1.26 ** k for k in range(12)])])
    write_csv(os.path.join(d, "zr_erf.csv"), ["r", "z", "erf_model"],
              [(0.9 + 0.01 * i, 0.1 * i * i / 100.0, 0.1 * i * i / 100.0 + 0.01)
               for i in range(11)])
    write_csv(os.path.join(d, "pz.csv"), ["z", "count", "p", "p_grand_canonical", "p_lambda"],
              [(z, c, c / 20.0, c / 20.0 + 0.01, c / 20.0 - 0.005)
               for z, c in enumerate([0, 0, 1, 3, 6, 6, 3, 1])])
    write_csv(os.path.join(d, "z_vs_phi.csv"),
              ["volume", "phi_local", "z_mean", "z_std", "count", "song"],
              [(0.5236 / p, p, 4.0 + 10 * (p - 0.6), 0.8, 5, song(p))
               for p in (0.58, 0.6, 0.62, 0.64, 0.66)])
    write_csv(os.path.join(d, "lstar_curve.csv"),
              ["l", "z_internal", "z_internal_std", "cells", "spheres_per_cell"],
              [(2, 2.0, 0.1, 3, 9.4), (4, 3.5, 0.1, 2, 40.0), (6, 4.2, 0.2, 1, 120.0)])
    write_csv(os.path.join(d, "tables.csv"),
              ["N_mobile", "phi", "z_c", "q", "z_iso", "l_star_d", "z_DE", "gz_at_0.004d",
               "max_gz"],
              [(50, phi, zc, 0.05 if forces else None, 4.07 if forces else None, None,
                zc + 1.5, zc + 0.5, zc + 0.9)])
    import json
    meta = {"phi": phi, "z_c": zc, "has_forces": forces, "gz_probe_x_d": 0.004,
            "alpha": {"value": json_alpha, "ci_low": json_alpha - 0.05,
                      "ci_high": json_alpha + 0.05, "status": "converged"},
            "pz_fit": {"grand_canonical": {"z_star": 14.5, "status": "converged"},
                       "lambda": {"lambda": 0.2, "status": "converged"}},
            "z_de": zc + 1.5, "z_de_fit": {"status": "converged"},
            "z_iso": 4.07 if forces else None, "l_star": None}
    with open(os.path.join(d, "analysis.json"), "w") as fh:
        json.dump(meta, fh)
    if not forces:
        return
    write_csv(os.path.join(d, "depth_profile.csv"),
              ["layer", "depth", "spheres", "z_mean", "z_std", "contacts", "fn_mean", "fn_std"],
              [(i, 0.5 + i, 10, 5.0, 1.0, 25, 0.5 + 0.1 * i, 0.4) for i in range(6)])
    write_csv(os.path.join(d, "force_distribution.csv"), ["f", "pdf_global", "pdf_layer"],
              [(0.05 + 0.1 * i, math.exp(-0.1 * i), 0.0 if i == 3 else math.exp(-0.12 * i))
               for i in range(30)])
    write_csv(os.path.join(d, "force_vs_z.csv"),
              ["z", "spheres", "ftot_global_mean", "ftot_global_std", "ftot_layer_mean",
               "ftot_layer_std"],
              [(z, 10, 1.6 * z - 3, 1.0, 1.5 * z - 2.8, 1.0) for z in range(3, 9)])
    write_csv(os.path.join(d, "force_vs_phi.csv"),
              ["phi_local", "spheres", "ftot_global_mean", "ftot_global_std", "ftot_layer_mean",
               "ftot_layer_std"],
              [(p, 5, 10 * (p - 0.55), 0.5, 9 * (p - 0.55), 0.5) for p in (0.58, 0.6, 0.62)])
    write_csv(os.path.join(d, "pressure_vs_volume.csv"),
              ["volume", "spheres", "p_global_mean", "p_global_std", "p_layer_mean",
               "p_layer_std"],
              [(v, 5, 2.0 - v, 0.2, 1.9 - v, 0.2) for v in (0.78, 0.82, 0.86)])


def make_traces(path):
    write_csv(path, ["step", "time_s", "barycentre_height_d", "barycentre_change_d",
                     "mean_displacement_d", "max_displacement_d", "mean_contacts",
                     "kinetic_energy_J", "max_force_ratio", "mean_force_ratio",
                     "sliding_fraction"],
              [(1000 * i, 4e-4 * i, 9.16 + 1e-4 * math.sin(i / 3.0), 1e-4 * math.sin(i / 3.0),
                0.002, 0.01 * min(i, 5), 4.5, 1e-9, 1e-3, 1e-4, 0.2) for i in range(20)])


PER_STATE = ["fig02_gr", "fig03_zr", "fig04_dzdr_loglog", "fig07_gz",
             "fig09_deconvolution_erf", "fig10_z_vs_local_phi", "fig11_pz", "fig17_lstar_curve"]
CROSS = ["fig05_alpha_vs_phi", "fig06_zc_vs_phi", "fig08_near_contacts_vs_phi"]
FORCE = ["fig12_contacts_force_vs_depth", "fig13_force_distribution",
         "fig14_total_force_vs_z", "fig15_force_vs_local_phi",
         "fig16_pressure_vs_voronoi_volume"]
ALL = ["fig01_barycentre_height", "fig18_convergence"] + PER_STATE + CROSS + FORCE


class PlotFiguresTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="plot_figures_test_")
        self.run_dir = os.path.join(self.tmp, "run")
        make_analysis(os.path.join(self.run_dir, "analysis"), forces=True)
        make_analysis(os.path.join(self.run_dir, "analysis_input"), forces=False, zc=3.2)
        make_traces(os.path.join(self.run_dir, "traces.csv"))
        self.out = os.path.join(self.tmp, "figs")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def run_script(self, *args):
        p = subprocess.run([sys.executable, SCRIPT, "--dpi", "60"] + list(args), capture_output=True,
                           text=True, timeout=300)
        return p.returncode, p.stdout, p.stderr

    def assert_figures(self, names, present=True):
        for n in names:
            for ext in ("png", "pdf"):
                p = os.path.join(self.out, "%s.%s" % (n, ext))
                if present:
                    self.assertTrue(os.path.isfile(p), "missing " + p)
                    self.assertGreater(os.path.getsize(p), 500, "too small: " + p)
                else:
                    self.assertFalse(os.path.exists(p), "unexpected " + p)

    def test_full_run_with_samples(self):
        s1 = os.path.join(self.tmp, "s1")
        s2 = os.path.join(self.tmp, "s2")
        make_analysis(s1, phi=0.59, zc=4.6, json_alpha=0.7)
        make_analysis(s2, phi=0.63, zc=5.4, json_alpha=0.52)
        rc, out, err = self.run_script(
            "--relaxed", os.path.join(self.run_dir, "analysis"),
            "--input", os.path.join(self.run_dir, "analysis_input"),
            "--run", self.run_dir, "--sample", "A=" + s1, "--sample", "B=" + s2,
            "-o", self.out)
        self.assertEqual(rc, 0, out + err)
        self.assert_figures(ALL)
        with open(os.path.join(self.out, "fig01_barycentre_height.pdf"), "rb") as fh:
            self.assertEqual(fh.read(5), b"%PDF-")
        with open(os.path.join(self.out, "fig02_gr.png"), "rb") as fh:
            self.assertEqual(fh.read(8), b"\x89PNG\r\n\x1a\n")
        self.assertIn("fig16_pressure_vs_voronoi_volume.pdf", out)  # list of files written

    def test_run_dir_discovery(self):
        rc, out, err = self.run_script("--run", self.run_dir, "-o", self.out)
        self.assertEqual(rc, 0, out + err)
        self.assert_figures(ALL)

    def test_combined_table(self):
        tab = os.path.join(self.tmp, "combined.csv")
        write_csv(tab, ["sample", "N_mobile", "phi", "z_c", "q", "z_iso", "l_star_d", "z_DE",
                        "gz_at_0.004d", "max_gz", "alpha", "alpha_ci_low", "alpha_ci_high"],
                  [("g1", 100, 0.58, 4.5, 0.1, 4.1, 9.0, 6.0, 5.2, 5.5, 0.7, 0.6, 0.8),
                   ("g2", 100, 0.61, 5.0, 0.1, 4.1, 10.0, 6.5, 5.8, 6.0, 0.6, 0.5, 0.7),
                   ("g3", 100, 0.64, 5.6, 0.1, 4.1, None, None, 6.3, 6.6, None, None, None)])
        rc, out, err = self.run_script("--tables", tab, "-o", self.out)
        self.assertEqual(rc, 0, out + err)
        self.assert_figures(CROSS)
        self.assert_figures(PER_STATE + FORCE, present=False)

    def test_z_de_of_a_relaxed_sample_comes_from_its_input(self):
        # The paper's z_DE (Table III) deconvolves the experiment-like INPUT geometry; a relaxed
        # state's z(r < d) only counts its tiny overlaps, so the cross-sample figures must not use it.
        import importlib.util
        import json
        spec = importlib.util.spec_from_file_location("plot_figures", SCRIPT)
        pf = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(pf)
        root = os.path.join(self.tmp, "sampleX")
        rel, inp = os.path.join(root, "analysis_relaxed"), os.path.join(root, "analysis_input")
        make_analysis(rel, zc=4.2)
        make_analysis(inp, forces=False, zc=3.4)  # z_de = zc + 1.5 = 4.9
        with open(os.path.join(rel, "analysis.json")) as fh:
            meta = json.load(fh)
        meta["z_de"] = 0.53
        with open(os.path.join(rel, "analysis.json"), "w") as fh:
            json.dump(meta, fh)
        s = pf.sample_from_state("X", pf.State("X", rel), pf.State("X input", inp))
        self.assertAlmostEqual(s.z_de, 4.9)
        self.assertAlmostEqual(s.z_c, 4.2)
        # Without an input, a state's own z_DE is used only when its fit converged.
        meta["z_de_fit"] = {"status": "not_converged"}
        with open(os.path.join(rel, "analysis.json"), "w") as fh:
            json.dump(meta, fh)
        os.remove(os.path.join(rel, "tables.csv"))
        self.assertIsNone(pf.sample_from_state("X", pf.State("X", rel)).z_de)
        # Through --sample NAME=.../analysis_relaxed the sibling analysis_input is found.
        rc, out, err = self.run_script("--sample", "X=" + rel, "-o", self.out)
        self.assertEqual(rc, 0, out + err)

    def test_raw_state_skips_force_figures(self):
        rc, out, err = self.run_script("--input", os.path.join(self.run_dir, "analysis_input"),
                                       "-o", self.out)
        self.assertEqual(rc, 0, out + err)
        self.assert_figures(PER_STATE)
        self.assert_figures(FORCE + ["fig01_barycentre_height"], present=False)
        self.assertIn("skipping fig13_force_distribution", out)
        self.assertIn("skipping fig01_barycentre_height", out)

    def test_missing_optional_files(self):
        rel = os.path.join(self.run_dir, "analysis")
        for f in ("analysis.json", "gz.csv", "pz.csv", "force_vs_phi.csv", "tables.csv"):
            os.remove(os.path.join(rel, f))
        # a header-only file: no data, skipped rather than an error
        write_csv(os.path.join(rel, "dzdr.csv"), ["x", "dzdr", "fit"], [])
        rc, out, err = self.run_script("--relaxed", rel, "-o", self.out)
        self.assertEqual(rc, 0, out + err)
        self.assert_figures(["fig02_gr", "fig03_zr", "fig13_force_distribution",
                             "fig14_total_force_vs_z"])
        self.assert_figures(["fig07_gz", "fig11_pz", "fig15_force_vs_local_phi",
                             "fig04_dzdr_loglog"], present=False)

    def _assert_malformed(self, fname, text, expect):
        rel = os.path.join(self.run_dir, "analysis")
        with open(os.path.join(rel, fname), "w") as fh:
            fh.write(text)
        rc, out, err = self.run_script("--run", self.run_dir, "-o", self.out)
        self.assertNotEqual(rc, 0, "malformed %s accepted:\n%s%s" % (fname, out, err))
        self.assertIn(fname, err)
        self.assertIn(expect, err)
        self.assertFalse(os.path.exists(self.out) and os.listdir(self.out),
                         "figures written despite a malformed input")

    def test_malformed_ragged_row(self):
        self._assert_malformed("gr.csv", "r,r_lo,r_hi,g,n_ref\n0.1,0,0.2,1.0,5\n0.3,0.2\n",
                               "fields")

    def test_malformed_non_numeric(self):
        self._assert_malformed("pz.csv", "z,count,p,p_grand_canonical,p_lambda\n"
                                         "0,1,abc,0.1,0.1\n", "not a number")

    def test_malformed_missing_column(self):
        self._assert_malformed("force_vs_z.csv", "z,spheres,ftot_global_mean\n3,1,2\n",
                               "missing column")

    def test_malformed_empty_file(self):
        self._assert_malformed("zr.csv", "", "empty")

    def test_malformed_traces(self):
        with open(os.path.join(self.run_dir, "traces.csv"), "w") as fh:
            fh.write("step,time_s,barycentre_height_d\n0,0,9.1\n1,x,9.2\n")
        rc, out, err = self.run_script("--run", self.run_dir, "-o", self.out)
        self.assertNotEqual(rc, 0)
        self.assertIn("traces.csv", err)

    def test_implicit_traces(self):
        # implicit runs write outer_iteration,max_force_or_torque_ratio (no barycentre)
        tr = os.path.join(self.tmp, "traces_implicit.csv")
        write_csv(tr, ["outer_iteration", "max_force_or_torque_ratio"],
                  [(i, 10.0 ** -i) for i in range(6)])
        rc, out, err = self.run_script("--traces", tr, "-o", self.out)
        self.assertEqual(rc, 0, out + err)
        self.assert_figures(["fig18_convergence"])
        self.assert_figures(["fig01_barycentre_height"], present=False)
        self.assertIn("skipping fig01_barycentre_height", out)

    # ---- fig00: the paper's Figure 1 from a spheres .vtp --------------------------------------

    FIG00 = ["fig00_packing_cutaway"]

    def test_figure1_from_ten_thousand_spheres(self):
        vtp = os.path.join(self.tmp, "spheres.vtp")
        vtp_fixture.write_spheres_vtp(vtp, n=10000)
        t0 = time.time()
        rc, out, err = self.run_script("--spheres", vtp, "-o", self.out)
        self.assertEqual(rc, 0, out + err)
        # Timings are never assertions; printed so that a slow-down is visible in the log.
        print("\nfig00 with 10 000 spheres (PNG + PDF, script start-up included): %.1f s"
              % (time.time() - t0))
        self.assert_figures(self.FIG00)
        with open(os.path.join(self.out, "fig00_packing_cutaway.pdf"), "rb") as fh:
            self.assertEqual(fh.read(5), b"%PDF-")
        with open(os.path.join(self.out, "fig00_packing_cutaway.png"), "rb") as fh:
            self.assertEqual(fh.read(8), b"\x89PNG\r\n\x1a\n")
        self.assertIn("fig00_packing_cutaway.png", out)

    def test_figure1_found_in_the_relaxed_analysis_folder(self):
        vtp_fixture.write_spheres_vtp(os.path.join(self.run_dir, "analysis", "spheres.vtp"))
        rc, out, err = self.run_script("--run", self.run_dir, "-o", self.out)
        self.assertEqual(rc, 0, out + err)
        self.assert_figures(self.FIG00 + ALL)

    def test_figure1_without_forces_is_drawn_in_one_colour(self):
        vtp = os.path.join(self.tmp, "raw.vtp")
        vtp_fixture.write_spheres_vtp(vtp, forces=False)
        rc, out, err = self.run_script("--spheres", vtp, "-o", self.out)
        self.assertEqual(rc, 0, out + err)
        self.assert_figures(self.FIG00)
        self.assertIn("no total_force", out)

    def test_figure1_without_a_spheres_file_is_skipped(self):
        rc, out, err = self.run_script("--run", self.run_dir, "-o", self.out)
        self.assertEqual(rc, 0, out + err)
        self.assert_figures(self.FIG00, present=False)
        self.assertIn("skipping fig00_packing_cutaway", out)

    def _assert_bad_vtp(self, expect, **kw):
        vtp = os.path.join(self.tmp, "bad.vtp")
        vtp_fixture.write_spheres_vtp(vtp, **kw)
        rc, out, err = self.run_script("--spheres", vtp, "--run", self.run_dir, "-o", self.out)
        self.assertEqual(rc, 2, out + err)
        self.assertIn("bad.vtp", err)
        self.assertIn(expect, err)
        self.assertFalse(os.path.exists(self.out) and os.listdir(self.out),
                         "figures written despite a malformed spheres file")

    def test_figure1_spheres_file_without_quarter_cut(self):
        self._assert_bad_vtp("quarter_cut", omit=("quarter_cut",))

    def test_figure1_spheres_file_with_a_short_array(self):
        self._assert_bad_vtp("has 7 values for 200 points", bad_count=7)

    def test_figure1_spheres_file_not_xml(self):
        vtp = os.path.join(self.tmp, "bad.vtp")
        with open(vtp, "w") as fh:
            fh.write("<VTKFile><PolyData>\n")
        rc, out, err = self.run_script("--spheres", vtp, "-o", self.out)
        self.assertEqual(rc, 2, out + err)
        self.assertIn("not a readable VTK XML file", err)

    def test_figure1_spheres_file_missing(self):
        rc, out, err = self.run_script("--spheres", os.path.join(self.tmp, "none.vtp"),
                                       "-o", self.out)
        self.assertEqual(rc, 2, out + err)
        self.assertIn("spheres file not found", err)

    def test_no_inputs(self):
        rc, out, err = self.run_script("-o", self.out)
        self.assertNotEqual(rc, 0)
        self.assertIn("nothing to plot", err)


def _plotting_available():
    """matplotlib importable here or by the interpreter the script falls back to."""
    for py in (sys.executable, "/usr/bin/python3"):
        if os.path.exists(py) and subprocess.run(
                [py, "-c", "import matplotlib, numpy"], capture_output=True).returncode == 0:
            return True
    return False


if __name__ == "__main__":
    if not _plotting_available():
        print("test_plot_figures: matplotlib/numpy not available; skipping")
        sys.exit(0)
    unittest.main(verbosity=2)
