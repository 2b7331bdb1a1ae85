#!/usr/bin/env python3
"""Tests of scripts/paraview_figure1.py (the paper's Figure 1 in ParaView).

Input checks run with any Python 3 (the script validates its input before importing ParaView).
The rendering tests need ParaView's pvpython and a display (DISPLAY, or xvfb-run for a virtual
one) and are skipped otherwise; with PACKRELAX_BINARY set (ctest sets it) they render the output
of a real `packrelax run` on the shipped cylinder, else a synthetic spheres file.

Plain unittest; run with `python3 tests/scripts/test_paraview_figure1.py` or through ctest.
"""

import os
import re
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
SCRIPT = os.path.join(ROOT, "scripts", "paraview_figure1.py")
sys.path.insert(0, HERE)
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
import vtp_fixture  # noqa: E402

PVPYTHON = shutil.which("pvpython")
XVFB = shutil.which("xvfb-run")
CAN_RENDER = PVPYTHON is not None and (XVFB is not None or bool(os.environ.get("DISPLAY")))
PNG = b"\x89PNG\r\n\x1a\n"


def render_command(*args):
    cmd = [PVPYTHON, SCRIPT] + list(args)
    # A virtual X display: Debian's ParaView is built for X and cannot render without one.
    return ([XVFB, "-a", "-s", "-screen 0 1280x1024x24"] + cmd) if XVFB else cmd


def run_render(*args):
    """Runs the script under the virtual display. xvfb-run -a can lose the race for a display
    number to another xvfb-run started at the same moment ("bad X server connection"): that is the
    test machine, not the script, so such a run is retried (at most twice)."""
    for _ in range(3):
        p = subprocess.run(render_command(*args), capture_output=True, text=True, timeout=600)
        if "bad X server connection" not in p.stderr:
            break
    return p


class InputChecks(unittest.TestCase):
    """Bad inputs stop with exit 2 and a message naming the file, before ParaView starts."""

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="paraview_figure1_test_")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def run_plain(self, *args):
        p = subprocess.run([sys.executable, SCRIPT] + list(args), capture_output=True, text=True,
                           timeout=120)
        return p.returncode, p.stdout, p.stderr

    def test_pvd_naming_a_missing_file(self):
        vtp_fixture.write_spheres_vtp(os.path.join(self.tmp, "spheres.vtp"))
        pvd = os.path.join(self.tmp, "s.pvd")
        vtp_fixture.write_pvd(pvd, [("spheres", "spheres.vtp"), ("contacts", "gone/contacts.vtp")])
        rc, out, err = self.run_plain(pvd, "--png", os.path.join(self.tmp, "x.png"))
        self.assertEqual(rc, 2, out + err)
        self.assertIn("contacts.vtp, which does not exist", err)

    def test_pvd_without_spheres(self):
        vtp_fixture.write_spheres_vtp(os.path.join(self.tmp, "c.vtp"))
        pvd = os.path.join(self.tmp, "s.pvd")
        vtp_fixture.write_pvd(pvd, [("contacts", "c.vtp")])
        rc, out, err = self.run_plain(pvd)
        self.assertEqual(rc, 2, out + err)
        self.assertIn("no data set named 'spheres'", err)

    def test_spheres_without_quarter_cut(self):
        vtp = os.path.join(self.tmp, "spheres.vtp")
        vtp_fixture.write_spheres_vtp(vtp, omit=("quarter_cut",))
        rc, out, err = self.run_plain(self.tmp)  # a directory holding spheres.vtp
        self.assertEqual(rc, 2, out + err)
        self.assertIn("spheres.vtp: no point array quarter_cut", err)

    def test_directory_without_data(self):
        rc, out, err = self.run_plain(self.tmp)
        self.assertEqual(rc, 2, out + err)
        self.assertIn("no .pvd, spheres.vtp or state.vtp", err)

    def test_bad_size(self):
        vtp = os.path.join(self.tmp, "spheres.vtp")
        vtp_fixture.write_spheres_vtp(vtp)
        p = subprocess.run([sys.executable, SCRIPT, vtp, "--size", "big"], capture_output=True,
                           text=True, timeout=120)
        self.assertEqual(p.returncode, 2)
        self.assertIn("--size", p.stderr)


@unittest.skipUnless(CAN_RENDER, "needs ParaView's pvpython and a display or xvfb-run "
                                 "(Debian: apt-get install paraview python3-paraview xvfb)")
class Rendering(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="paraview_figure1_render_")
        binary = os.environ.get("PACKRELAX_BINARY")
        if binary and os.path.exists(binary):
            out = os.path.join(cls.tmp, "run")
            p = subprocess.run([binary, "run", os.path.join(ROOT, "data", "voropp_cylinder_tomo.csv"),
                                "--length-unit", "d", "--diameter", "1", "--mode", "explicit",
                                "--figures", "off", "--progress-every", "0", "-o", out],
                               capture_output=True, text=True, timeout=600)
            if p.returncode != 0:
                raise RuntimeError("packrelax run failed:\n" + p.stderr)
            cls.sample = os.path.join(out, "voropp_cylinder_tomo")
            cls.spheres = os.path.join(cls.sample, "analysis_relaxed", "spheres.vtp")
        else:
            cls.sample = os.path.join(cls.tmp, "synthetic")
            os.makedirs(cls.sample)
            cls.spheres = os.path.join(cls.sample, "spheres.vtp")
            vtp_fixture.write_spheres_vtp(cls.spheres, n=600)
            vtp_fixture.write_pvd(os.path.join(cls.sample, "synthetic.pvd"),
                                  [("spheres", "spheres.vtp")])
        cls.expected = expected_counts(cls.spheres)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_figure1_cut_and_full_views_and_a_state_file(self):
        cut, full = os.path.join(self.tmp, "fig1.png"), os.path.join(self.tmp, "fig1_full.png")
        pvsm = os.path.join(self.tmp, "fig1.pvsm")
        p = run_render(self.sample, "--png", cut, "--png-full", full, "--pvsm",
                       pvsm, "--size", "640x480", "--resolution", "8")
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        for f in (cut, full):
            with open(f, "rb") as fh:
                data = fh.read()
            self.assertEqual(data[:8], PNG, f)
            self.assertGreater(len(data), 20000, "%s looks empty (%d bytes)" % (f, len(data)))
        with open(cut, "rb") as a, open(full, "rb") as b:
            self.assertNotEqual(a.read(), b.read(), "the cut view equals the full view")
        # The spheres ParaView kept are exactly those of the file's flags.
        m = {k: re.search(r"%s view: (\d+) mobile, (\d+) fixed spheres" % k, p.stdout)
             for k in ("full", "cut")}
        for k in ("full", "cut"):
            self.assertIsNotNone(m[k], p.stdout)
            self.assertEqual((int(m[k].group(1)), int(m[k].group(2))), self.expected[k], k)
        with open(pvsm) as fh:
            state = fh.read()
        self.assertIn("quarter_cut", state)
        self.assertIn("Threshold", state)

    def test_colour_by_local_phi_of_the_spheres_file(self):
        png = os.path.join(self.tmp, "phi.png")
        p = run_render(self.spheres, "--png", png, "--colour", "local_phi",
                       "--contacts", "--size", "480x360", "--resolution", "6")
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        self.assertNotIn("no array 'local_phi'", p.stderr)
        with open(png, "rb") as fh:
            self.assertEqual(fh.read(8), PNG)


def expected_counts(vtp):
    """{view: (mobile, fixed)} from the file's mobile and quarter_cut flags."""
    import xml.etree.ElementTree as ET
    arrays = {da.get("Name"): [float(v) for v in (da.text or "").split()]
              for da in ET.parse(vtp).getroot().iter("DataArray")}
    mob, cut = arrays["mobile"], arrays["quarter_cut"]
    full = (sum(1 for v in mob if v == 1), sum(1 for v in mob if v == 0))
    kept = [m for m, c in zip(mob, cut) if c == 0]
    return {"full": full, "cut": (sum(1 for v in kept if v == 1), sum(1 for v in kept if v == 0))}


if __name__ == "__main__":
    if not CAN_RENDER:
        print("test_paraview_figure1: no pvpython/display: only the input checks run")
    unittest.main(verbosity=2)
