#!/usr/bin/env pvpython
"""The paper's Figure 1 in ParaView: the mobile (relaxed) spheres in colour, the fixed boundary
spheres transparent, one quarter of the cylinder cut away to show the interior.

Run with ParaView's Python (not plain python3; Debian: apt-get install paraview python3-paraview):

  pvpython scripts/paraview_figure1.py OUT/SAMPLE --png fig1.png               # with a display
  xvfb-run -a pvpython scripts/paraview_figure1.py OUT/SAMPLE --png fig1.png   # headless

Debian's ParaView is built for X: without a display (no xvfb-run) even
--force-offscreen-rendering crashes; ParaView builds with EGL/OSMesa do not need Xvfb.
Tested with Debian 12's ParaView 5.11.0 under xvfb-run.

INPUT is one of
  * a sample directory of `packrelax run` (OUT/<sample>/): its <sample>.pvd is used;
  * a .pvd written by packrelax (data sets named `spheres` and `contacts`);
  * a spheres file: analysis_relaxed/spheres.vtp, or a relax run directory's state.vtp
    (same fields, without local_phi);
  * a relax run directory (uses its state.vtp and contacts.vtp).

Pipeline (the same clicks in the GUI, see docs/output-format.md, "ParaView"):
  spheres -> Threshold quarter_cut in [0, 0] (removes x > c_x, y > c_y)
          -> Threshold mobile in [1, 1] -> Glyph (Sphere, scale array radius, factor 2)
             coloured by --colour (default total_force = sum of |F_c| of the sphere's contacts)
          -> Threshold mobile in [0, 0] -> Glyph, solid grey, opacity --fixed-opacity (0.15)
  contacts (with --contacts) -> Threshold quarter_cut (cells) -> lines coloured by normal_force

Options: --png PATH (Figure 1 right: the cut view), --png-full PATH (Figure 1 left: the whole
sample), --pvsm PATH (a ParaView state file to open in the GUI with File > Load State),
--colour ARRAY, --fixed-opacity X, --no-cut, --contacts, --size WxH, --resolution N (glyph
sphere facets). Without --png/--png-full/--pvsm the view opens interactively (needs a display).
Exit status 0; 2 for a bad input (message on stderr; checked with plain Python before ParaView
starts); 3 when paraview.simple cannot be imported (not run by pvpython).
"""

import argparse
import os
import sys
import xml.etree.ElementTree as ET


class InputError(Exception):
    pass


def parse_args(argv):
    ap = argparse.ArgumentParser(description="Paper Figure 1 (mobile spheres in colour, fixed "
                                             "ones transparent, a quarter cut away) in ParaView.")
    ap.add_argument("input", help="run sample directory, .pvd, spheres .vtp, or relax run directory")
    ap.add_argument("--png", help="save the cut view (Figure 1, right) to this PNG")
    ap.add_argument("--png-full", help="save the whole sample (Figure 1, left) to this PNG")
    ap.add_argument("--pvsm", help="save a ParaView state file (File > Load State in the GUI)")
    ap.add_argument("--colour", "--color", default="total_force",
                    help="point array colouring the mobile spheres (default total_force; e.g. "
                         "local_phi, contacts, displacement_d, total_normal_force_rescaled)")
    ap.add_argument("--fixed-opacity", type=float, default=0.15,
                    help="opacity of the fixed spheres (default 0.15)")
    ap.add_argument("--no-cut", action="store_true", help="do not remove the quarter")
    ap.add_argument("--contacts", action="store_true",
                    help="also draw the contact network coloured by normal_force")
    ap.add_argument("--size", default="1600x1200", help="image size WxH (default 1600x1200)")
    ap.add_argument("--resolution", type=int, default=16,
                    help="theta/phi resolution of each glyph sphere (default 16)")
    a = ap.parse_args(argv)
    try:
        w, h = (int(v) for v in a.size.lower().split("x"))
        if w < 16 or h < 16:
            raise ValueError
        a.size = [w, h]
    except ValueError:
        ap.error("--size must be WxH, e.g. 1600x1200")
    if not 0.0 <= a.fixed_opacity <= 1.0:
        ap.error("--fixed-opacity must be in [0, 1]")
    if a.resolution < 3:
        ap.error("--resolution must be >= 3")
    return a


def read_pvd(path):
    """{name: absolute file} of a .pvd's data sets (file paths are relative to the .pvd)."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise InputError("%s: not a readable .pvd: %s" % (path, exc))
    out = {}
    base = os.path.dirname(os.path.abspath(path))
    for k, ds in enumerate(root.iter("DataSet")):
        f = ds.get("file")
        if not f:
            raise InputError("%s: a DataSet has no file attribute" % path)
        p = f if os.path.isabs(f) else os.path.join(base, f)
        if not os.path.isfile(p):
            raise InputError("%s: names %s, which does not exist" % (path, p))
        out[ds.get("name") or ("part%d" % k)] = p
    if not out:
        raise InputError("%s: no DataSet" % path)
    return out


def locate(inp):
    """(spheres.vtp, contacts.vtp or None) for any accepted INPUT."""
    if os.path.isdir(inp):
        pvds = sorted(f for f in os.listdir(inp) if f.endswith(".pvd"))
        if len(pvds) == 1:
            return locate(os.path.join(inp, pvds[0]))
        for sph, con in (("analysis_relaxed/spheres.vtp", "analysis_relaxed/contacts.vtp"),
                         ("spheres.vtp", "contacts.vtp"), ("state.vtp", "contacts.vtp"),
                         ("relaxed/state.vtp", "relaxed/contacts.vtp")):
            s = os.path.join(inp, sph)
            if os.path.isfile(s):
                c = os.path.join(inp, con)
                return s, (c if os.path.isfile(c) else None)
        raise InputError("%s: no .pvd, spheres.vtp or state.vtp found" % inp)
    if inp.endswith(".pvd"):
        sets = read_pvd(inp)
        if "spheres" not in sets:
            raise InputError("%s: no data set named 'spheres' (has: %s)" % (inp, ", ".join(sets)))
        return sets["spheres"], sets.get("contacts")
    if inp.endswith(".vtp") and os.path.isfile(inp):
        c = os.path.join(os.path.dirname(os.path.abspath(inp)), "contacts.vtp")
        return inp, (c if os.path.isfile(c) else None)
    raise InputError("%s: not a directory, .pvd or .vtp file" % inp)


REQUIRED = ("radius", "mobile", "quarter_cut")


def check_spheres(path):
    """The point arrays of a spheres .vtp, checked for the ones the figure needs (plain Python,
    so a bad input is reported before ParaView starts)."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise InputError("%s: not a readable VTK XML file: %s" % (path, exc))
    if root.tag != "VTKFile" or root.get("type") != "PolyData":
        raise InputError("%s: not a VTK PolyData (.vtp) file" % path)
    names = [da.get("Name") for da in root.findall("PolyData/Piece/PointData/DataArray")]
    missing = [a for a in REQUIRED if a not in names]
    if missing:
        raise InputError("%s: no point array %s (has: %s); written by an older packrelax?"
                         % (path, ", ".join(missing), ", ".join(names)))
    return names


def threshold(simple, source, array, value, association="POINTS"):
    """Keep cells whose `array` equals `value` (integers), for ParaView 5.10+ and older."""
    t = simple.Threshold(Input=source)
    t.Scalars = [association, array]
    if hasattr(t, "LowerThreshold"):  # ParaView >= 5.10
        t.LowerThreshold = value
        t.UpperThreshold = value
        if hasattr(t, "ThresholdMethod"):
            t.ThresholdMethod = "Between"
    else:
        t.ThresholdRange = [value, value]
    return t


def sphere_glyphs(simple, source, resolution):
    g = simple.Glyph(Input=source, GlyphType="Sphere")
    g.OrientationArray = ["POINTS", "No orientation array"]
    g.ScaleArray = ["POINTS", "radius"]
    g.ScaleFactor = 2.0  # the glyph sphere has radius 0.5: 2 * radius * 0.5 = radius
    g.GlyphMode = "All Points"
    g.GlyphType.ThetaResolution = resolution
    g.GlyphType.PhiResolution = resolution
    return g


def point_arrays(source):
    info = source.GetPointDataInformation()
    return [info.GetArray(k).GetName() for k in range(info.GetNumberOfArrays())]


def field_vector(path, name):
    """A FieldData array of a packrelax .vtp (ASCII), or None."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError):
        return None
    for da in root.iter("DataArray"):
        if da.get("Name") == name and da.text:
            return [float(v) for v in da.text.split()]
    return None


def build(a, spheres_path, contacts_path):
    from paraview import simple

    reader = simple.XMLPolyDataReader(registrationName="spheres", FileName=[spheres_path])
    reader.UpdatePipeline()
    arrays = point_arrays(reader)
    colour = a.colour if a.colour in arrays else None
    if colour is None:
        sys.stderr.write("paraview_figure1: no array '%s' in %s (has: %s; a raw state has no "
                         "forces, a relax run's state.vtp no local_phi): mobile spheres drawn in "
                         "solid blue\n" % (a.colour, spheres_path, ", ".join(arrays)))

    view = simple.GetActiveViewOrCreate("RenderView")
    view.ViewSize = a.size
    view.OrientationAxesVisibility = 0
    if hasattr(view, "UseColorPaletteForBackground"):
        view.UseColorPaletteForBackground = 0
    view.Background = [1.0, 1.0, 1.0]
    if hasattr(view, "EnableRenderOnInteraction"):
        view.EnableRenderOnInteraction = 0

    colour_range = None
    if colour:
        every_mobile = threshold(simple, reader, "mobile", 1)
        every_mobile.UpdatePipeline()
        colour_range = every_mobile.PointData[colour].GetRange()
        simple.Delete(every_mobile)
    sources = {}  # cut (bool) -> the sources shown for that view

    def make(cut):
        base = threshold(simple, reader, "quarter_cut", 0) if cut else reader
        kept = [threshold(simple, base, "mobile", v) for v in (1, 0)]
        counts = []
        for t in kept:
            t.UpdatePipeline()
            counts.append(t.GetDataInformation().GetNumberOfPoints())
        print("paraview_figure1: %s view: %d mobile, %d fixed spheres"
              % ("cut" if cut else "full", counts[0], counts[1]))
        mobile = sphere_glyphs(simple, kept[0], a.resolution)
        fixed = sphere_glyphs(simple, kept[1], a.resolution)
        md = simple.Show(mobile, view)
        if colour:
            simple.ColorBy(md, ("POINTS", colour))
            lut = simple.GetColorTransferFunction(colour)
            lut.ApplyPreset("Viridis (matplotlib)", True)
            # One range for both views: that of every mobile sphere, cut or not.
            if hasattr(lut, "AutomaticRescaleRangeMode"):
                lut.AutomaticRescaleRangeMode = "Never"
            lut.RescaleTransferFunction(colour_range[0], colour_range[1])
            md.SetScalarBarVisibility(view, True)
            bar = simple.GetScalarBar(lut, view)
            bar.Title = colour + (" [N]" if "force" in colour and "rescaled" not in colour else "")
            bar.ComponentTitle = ""
            bar.TitleColor = [0.0, 0.0, 0.0]
            bar.LabelColor = [0.0, 0.0, 0.0]
        else:
            md.ColorArrayName = ["POINTS", ""]
            md.DiffuseColor = [0.2, 0.4, 0.85]  # the paper's blue
            md.AmbientColor = [0.2, 0.4, 0.85]
        fd = simple.Show(fixed, view)
        fd.ColorArrayName = ["POINTS", ""]
        fd.DiffuseColor = [0.6, 0.6, 0.6]
        fd.AmbientColor = [0.6, 0.6, 0.6]
        fd.Opacity = a.fixed_opacity
        out = [mobile, fixed]
        if a.contacts and contacts_path:
            net = simple.XMLPolyDataReader(registrationName="contacts", FileName=[contacts_path])
            if cut:
                net = threshold(simple, net, "quarter_cut", 0, "CELLS")
            nd = simple.Show(net, view)
            simple.ColorBy(nd, ("CELLS", "normal_force"))
            nd.LineWidth = 2.0
            out.append(net)
        return out

    def show(cut):
        for key, srcs in sources.items():
            if key != cut:
                for src in srcs:
                    simple.Hide(src, view)
        if cut in sources:
            for src in sources[cut]:
                simple.Show(src, view)
        else:
            sources[cut] = make(cut)

    # Look into the removed quarter (x > c_x, y > c_y) from above the bed's mid-height.
    centre = field_vector(spheres_path, "quarter_cut_centre")
    b = reader.GetDataInformation().GetBounds()
    mid = [0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.5 * (b[4] + b[5])]
    focal = [centre[0], centre[1], mid[2]] if centre and len(centre) == 3 else mid

    def camera():
        view.CameraFocalPoint = focal
        view.CameraPosition = [focal[0] + 1.0, focal[1] + 1.0, focal[2] + 0.55]
        view.CameraViewUp = [0.0, 0.0, 1.0]
        view.ResetCamera(False)

    if a.png_full:
        show(False)
        camera()
        simple.SaveScreenshot(a.png_full, view, ImageResolution=a.size)
        print("paraview_figure1: wrote " + a.png_full)
    show(not a.no_cut)
    camera()
    if a.png:
        simple.SaveScreenshot(a.png, view, ImageResolution=a.size)
        print("paraview_figure1: wrote " + a.png)
    if a.pvsm:
        simple.SaveState(a.pvsm)
        print("paraview_figure1: wrote " + a.pvsm)
    if not (a.png or a.png_full or a.pvsm):
        simple.Render(view)
        simple.Interact(view)
    # Debian's ParaView 5.11 under Xvfb dies with GLXBadContext (exit 1) when the view outlives
    # the script; deleting it first gives a clean exit.
    simple.Delete(view)


def main(argv=None):
    a = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        spheres, contacts = locate(a.input)
        check_spheres(spheres)
    except InputError as exc:
        sys.stderr.write("paraview_figure1: error: %s\n" % exc)
        return 2
    try:
        import paraview.simple  # noqa: F401
    except ImportError:
        sys.stderr.write("paraview_figure1: %s is checked, but drawing needs ParaView's pvpython "
                         "(Debian: apt-get install paraview python3-paraview), e.g.\n  xvfb-run "
                         "-a pvpython %s %s --png fig1.png\n" % (spheres, sys.argv[0], a.input))
        return 3
    build(a, spheres, contacts)
    return 0


if __name__ == "__main__":
    sys.exit(main())
