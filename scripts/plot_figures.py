#!/usr/bin/env python3
"""Draw the figures of the virtual-packing paper from packrelax's CSV output.

Inputs (all optional; every figure whose data are absent is skipped with a note):
  --relaxed DIR   analysis folder of the relaxed state  (`packrelax analyze RUN -o DIR`)
  --input DIR     analysis folder of the raw input      (`packrelax analyze FILE -o DIR`)
  --run DIR       relaxation run folder (traces.csv); when --relaxed/--input are not given,
                  DIR/relaxed + DIR/input (layout of `packrelax run`) or DIR/analysis +
                  DIR/analysis_input are used if present
  --sample NAME=DIR   one analysis folder per sample for the cross-sample figures
                  (alpha vs phi, z_c vs phi, near contacts vs phi); repeatable
  --tables FILE   combined table (one row per sample, columns of tables.csv plus optional
                  sample/name, alpha, alpha_ci_low, alpha_ci_high); repeatable
  --spheres FILE  spheres .vtp for the paper's Figure 1 (fig00: mobile spheres coloured by
                  total force, fixed ones faint, a quarter cut away); default RELAXED/spheres.vtp,
                  else RUN/state.vtp (a relax run directory)

Writes <out>/<figure>.png and .pdf (vector) and prints the list of files written.
Exit status: 0 on success (also when figures were skipped), 2 on a malformed input file
or bad arguments (nothing is written then), 3 when matplotlib is not available.

Only matplotlib, numpy and the standard library are used.
"""

import argparse
import csv
import json
import math
import os
import sys

SONG_LABEL = r"Song et al.: $2\sqrt{3}\,\phi/(1-\phi)$"


def _import_plotting():
    """Import numpy + matplotlib (Agg). If this interpreter lacks them but Debian's
    /usr/bin/python3 has them (e.g. a pyenv python first on PATH), re-run under it."""
    try:
        import numpy  # noqa: F401
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot  # noqa: F401
        return
    except ImportError as exc:
        err = exc
    system_py = "/usr/bin/python3"
    if (os.environ.get("PACKRELAX_PLOT_REEXEC") != "1" and os.path.exists(system_py)
            and os.path.realpath(sys.executable) != os.path.realpath(system_py)):
        os.environ["PACKRELAX_PLOT_REEXEC"] = "1"
        os.execv(system_py, [system_py, os.path.abspath(__file__)] + sys.argv[1:])
    sys.stderr.write(
        "plot_figures: matplotlib/numpy not available (%s).\n"
        "  Install them from Debian:  sudo apt-get install python3-matplotlib python3-numpy\n"
        "  (or run scripts/setup.sh), then run this script with /usr/bin/python3.\n" % err)
    sys.exit(3)


class InputError(Exception):
    """A malformed input file (bad CSV/JSON, missing column, non-numeric value)."""


# ----------------------------------------------------------------------------- reading

class Table:
    """A CSV file read as strings, with numeric column access that validates."""

    def __init__(self, path):
        self.path = path
        try:
            with open(path, newline="") as fh:
                rows = [r for r in csv.reader(fh)]
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            raise InputError("%s: cannot read CSV: %s" % (path, exc))
        rows = [r for r in rows if r and not (len(r) == 1 and r[0].strip() == "")]
        if not rows:
            raise InputError("%s: empty file (no header line)" % path)
        self.header = [h.strip() for h in rows[0]]
        if any(h == "" for h in self.header) or len(set(self.header)) != len(self.header):
            raise InputError("%s: bad header %r (empty or duplicate column names)"
                             % (path, rows[0]))
        self.rows = rows[1:]
        for i, r in enumerate(self.rows):
            if len(r) != len(self.header):
                raise InputError("%s: line %d has %d fields, the header has %d"
                                 % (path, i + 2, len(r), len(self.header)))

    def __len__(self):
        return len(self.rows)

    def has(self, name):
        return name in self.header

    def find(self, prefix):
        """First column whose name starts with prefix (e.g. 'gz_at_'), or None."""
        for h in self.header:
            if h.startswith(prefix):
                return h
        return None

    def require(self, *names):
        missing = [n for n in names if n not in self.header]
        if missing:
            raise InputError("%s: missing column(s) %s (header: %s)"
                             % (self.path, ", ".join(missing), ",".join(self.header)))

    def strings(self, name):
        self.require(name)
        j = self.header.index(name)
        return [r[j].strip() for r in self.rows]

    def col(self, name):
        """Numeric column as a float list; empty cells become NaN."""
        self.require(name)
        j = self.header.index(name)
        out = []
        for i, r in enumerate(self.rows):
            s = r[j].strip()
            if s == "":
                out.append(float("nan"))
                continue
            try:
                out.append(float(s))
            except ValueError:
                raise InputError("%s: line %d, column %s: %r is not a number"
                                 % (self.path, i + 2, name, s))
        return out


def read_json(path):
    try:
        with open(path) as fh:
            return json.load(fh)
    except (OSError, ValueError) as exc:
        raise InputError("%s: malformed JSON: %s" % (path, exc))


# Required columns of each CSV of an analysis folder (validated when the file is present).
ANALYSIS_FILES = {
    "gr.csv": ("r", "g"),
    "zr.csv": ("r", "z"),
    "gz.csv": ("x", "gz"),
    "dzdr.csv": ("x", "dzdr", "fit"),
    "zr_erf.csv": ("r", "z", "erf_model"),
    "pz.csv": ("z", "p", "p_grand_canonical", "p_lambda"),
    "z_vs_phi.csv": ("phi_local", "z_mean", "z_std", "song"),
    "lstar_curve.csv": ("l", "z_internal", "z_internal_std"),
    "depth_profile.csv": ("depth", "z_mean", "z_std", "fn_mean", "fn_std"),
    "force_distribution.csv": ("f", "pdf_global", "pdf_layer"),
    "force_vs_z.csv": ("z", "ftot_global_mean", "ftot_global_std",
                       "ftot_layer_mean", "ftot_layer_std"),
    "force_vs_phi.csv": ("phi_local", "ftot_global_mean", "ftot_global_std",
                         "ftot_layer_mean", "ftot_layer_std"),
    "pressure_vs_volume.csv": ("volume", "p_global_mean", "p_global_std",
                               "p_layer_mean", "p_layer_std"),
    "tables.csv": ("phi", "z_c"),
}
# traces.csv: explicit runs record step,time_s,barycentre_height_d,...; implicit runs record
# outer_iteration,max_force_or_torque_ratio. Columns used (checked numeric when present):
TRACES_NUMERIC = ("step", "time_s", "outer_iteration", "barycentre_height_d",
                  "mean_displacement_d", "max_displacement_d", "max_force_ratio",
                  "mean_force_ratio", "max_force_or_torque_ratio")


class State:
    """One analysis folder (relaxed or input state): its tables and analysis.json."""

    def __init__(self, label, path):
        self.label = label
        self.path = path
        self.tables = {}
        self.meta = {}
        if not os.path.isdir(path):
            raise InputError("%s: analysis folder not found (%s)" % (path, label))
        for name, cols in ANALYSIS_FILES.items():
            p = os.path.join(path, name)
            if os.path.isfile(p):
                t = Table(p)
                t.require(*cols)
                for c in cols:
                    t.col(c)  # validate numbers now, before anything is drawn
                self.tables[name] = t
        p = os.path.join(path, "analysis.json")
        if os.path.isfile(p):
            self.meta = read_json(p)
            if not isinstance(self.meta, dict):
                raise InputError("%s: expected a JSON object" % p)

    def get(self, name):
        """The table, or None if absent or without data rows."""
        t = self.tables.get(name)
        return t if t is not None and len(t) > 0 else None


# ----------------------------------------------------------------------------- helpers

def finite(*cols):
    """Rows where all columns are finite, as numpy arrays."""
    import numpy as np
    arr = [np.asarray(c, dtype=float) for c in cols]
    ok = np.ones(len(arr[0]), dtype=bool)
    for a in arr:
        ok &= np.isfinite(a)
    return [a[ok] for a in arr]


def song(phi):
    import numpy as np
    phi = np.asarray(phi, dtype=float)
    return 2.0 * math.sqrt(3.0) * phi / (1.0 - phi)


def num(x):
    """A float from a JSON value or None."""
    try:
        v = float(x)
        return v if math.isfinite(v) else None
    except (TypeError, ValueError):
        return None


STYLE = {"relaxed": dict(color="tab:red", marker="o"),
         "input": dict(color="tab:blue", marker="s")}
STATE_NAME = {"relaxed": "relaxed (virtual packing)", "input": "input (experiment-like)"}


class Plotter:
    def __init__(self, out_dir, formats, dpi):
        self.out_dir = out_dir
        self.formats = formats
        self.dpi = dpi
        self.written = []
        self.skipped = []

    def skip(self, fig_name, why):
        self.skipped.append((fig_name, why))
        print("plot_figures: skipping %s: %s" % (fig_name, why))

    def save(self, fig, name, tight=True):
        import matplotlib.pyplot as plt
        os.makedirs(self.out_dir, exist_ok=True)
        if tight:  # 3D axes with a shared colour bar lay themselves out
            fig.tight_layout()
        for ext in self.formats:
            p = os.path.join(self.out_dir, "%s.%s" % (name, ext))
            fig.savefig(p, dpi=self.dpi)
            self.written.append(p)
        plt.close(fig)


def subplots(ncols=1, nrows=1, w=5.0, h=3.8):
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(nrows, ncols, figsize=(w * ncols, h * nrows), squeeze=False)
    return fig, [a for row in axes for a in row]


# Point arrays fig00 needs in a spheres .vtp (packrelax's io/vtk.hpp writes them).
VTP_REQUIRED = ("radius", "mobile", "quarter_cut")


class Spheres:
    """Points, point arrays and field data of an ASCII VTK PolyData file (.vtp) as packrelax
    writes it (io/vtk.hpp): validated when read, so a malformed file stops before any drawing."""

    def __init__(self, path):
        import numpy as np
        import xml.etree.ElementTree as ET
        self.path = path
        try:
            root = ET.parse(path).getroot()
        except (OSError, ET.ParseError) as exc:
            raise InputError("%s: not a readable VTK XML file: %s" % (path, exc))
        piece = root.find("PolyData/Piece")
        if root.tag != "VTKFile" or root.get("type") != "PolyData" or piece is None:
            raise InputError("%s: not a VTK PolyData file (VTKFile type=\"PolyData\" with a Piece)"
                             % path)
        try:
            n = int(piece.get("NumberOfPoints", ""))
        except ValueError:
            raise InputError("%s: Piece has no valid NumberOfPoints" % path)

        def values(da, rows):
            name = da.get("Name", "?")
            if da.get("format", "ascii") != "ascii":
                raise InputError("%s: array %s is not ASCII (only packrelax's ASCII .vtp is read)"
                                 % (path, name))
            try:
                a = np.array((da.text or "").split(), dtype=float)
            except ValueError:
                raise InputError("%s: array %s has a value that is not a number" % (path, name))
            k = int(da.get("NumberOfComponents", "1"))
            if rows is not None and a.size != rows * k:
                raise InputError("%s: array %s has %d values for %d points x %d components"
                                 % (path, name, a.size, rows, k))
            return a.reshape(-1, k) if k > 1 else a

        pts = piece.find("Points/DataArray")
        if pts is None:
            raise InputError("%s: no Points" % path)
        self.points = values(pts, n).reshape(n, 3)
        self.arrays = {da.get("Name"): values(da, n) for da in piece.findall("PointData/DataArray")}
        self.field = {da.get("Name"): values(da, None)
                      for da in root.findall("PolyData/FieldData/DataArray")}
        missing = [a for a in VTP_REQUIRED if a not in self.arrays]
        if missing:
            raise InputError("%s: missing point array(s) %s (has: %s)"
                             % (path, ", ".join(missing), ", ".join(sorted(self.arrays))))
        self.n = n


def fig_packing(P, sph, colour="total_force"):
    """The paper's Figure 1: the whole sample (left) and one quarter removed (right); mobile
    spheres coloured by their total force, fixed ones as faint translucent points."""
    import numpy as np
    import matplotlib.pyplot as plt
    name = "fig00_packing_cutaway"
    if sph is None:
        return P.skip(name, "no spheres .vtp (analysis_relaxed/spheres.vtp of `packrelax run`, "
                            "state.vtp of a relax run directory, or --spheres)")
    if sph.n == 0:
        return P.skip(name, "%s has no spheres" % sph.path)
    a = sph.arrays
    mobile = a["mobile"] > 0.5
    cut = a["quarter_cut"] > 0.5
    d = sph.field.get("diameter_m")
    d = float(d.ravel()[0]) if d is not None and d.size and d.ravel()[0] > 0 else \
        2.0 * float(np.median(a["radius"]))
    if not d > 0:
        d = 1.0
    c = sph.field.get("quarter_cut_centre")
    if c is None or c.size != 3:
        lo, hi = sph.points.min(axis=0), sph.points.max(axis=0)
        c = 0.5 * (lo + hi)
    x = (sph.points - np.asarray(c, dtype=float).ravel()) / d  # in d, about the cut centre
    force = a.get(colour)
    if force is None:
        print("plot_figures: note: %s: no %s in %s (a raw state has no forces); mobile spheres "
              "drawn in one colour" % (name, colour, sph.path))
    ext = np.maximum(x.max(axis=0) - x.min(axis=0), 1.0)
    panel_pt = 4.4 * 72.0  # drawn width of one 3D panel [pt], about
    diam_pt = 0.75 * panel_pt / (1.45 * float(ext.max()))  # one d on screen, after projection
    size = float(np.clip(diam_pt ** 2, 0.5, 400.0))
    vmin = vmax = None
    if force is not None and mobile.any():
        fm = force[mobile]
        fm = fm[np.isfinite(fm)]
        if fm.size:
            vmin, vmax = float(fm.min()), float(fm.max())
    fig = plt.figure(figsize=(10.5, 5.6))
    sc = None
    axes = []
    for k, (title, keep) in enumerate((("whole sample", np.ones(sph.n, dtype=bool)),
                                        ("one quarter removed", ~cut))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        axes.append(ax)
        f, m = keep & ~mobile, keep & mobile
        # Rasterised: 10^4 markers stay a few seconds to draw and a small PDF.
        ax.scatter(x[f, 0], x[f, 1], x[f, 2], s=size, c="0.5", alpha=0.1, linewidths=0,
                   depthshade=False, rasterized=True)
        if force is not None:
            sc = ax.scatter(x[m, 0], x[m, 1], x[m, 2], s=size, c=force[m], cmap="viridis",
                            vmin=vmin, vmax=vmax, alpha=0.95, linewidths=0, rasterized=True)
        else:
            ax.scatter(x[m, 0], x[m, 1], x[m, 2], s=size, c="tab:blue", alpha=0.95,
                       linewidths=0, rasterized=True)
        ax.view_init(elev=20, azim=45)  # from x > 0, y > 0: into the removed quarter
        ax.set_box_aspect(tuple(ext))
        ax.set_xlabel("$x$ [d]", fontsize=8)
        ax.set_ylabel("$y$ [d]", fontsize=8)
        ax.zaxis.set_rotate_label(False)  # else it reads upside down at this azimuth
        ax.set_zlabel("$z$ [d]", fontsize=8, rotation=90)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.pane.fill = False
        ax.tick_params(labelsize=6)
        ax.set_title("%s (%d mobile, %d fixed shown)" % (title, int(m.sum()), int(f.sum())),
                     fontsize=9)
    if sc is not None:
        cb = fig.colorbar(sc, ax=axes, shrink=0.6, pad=0.02)
        cb.set_label(r"total force $\sum_c |F_c|$ [N]" if colour == "total_force" else colour,
                     fontsize=8)
    fig.suptitle("mobile spheres coloured, fixed boundary spheres translucent (paper Fig. 1)",
                 fontsize=9)
    P.save(fig, name, tight=False)


# ----------------------------------------------------------------------------- figures

def fig_barycentre(P, traces_path, traces):
    name = "fig01_barycentre_height"
    if traces is None:
        return P.skip(name, "no traces.csv (give --run DIR)")
    if len(traces) == 0:
        return P.skip(name, "%s has no data rows" % traces_path)
    if not traces.has("barycentre_height_d"):
        return P.skip(name, "%s has no barycentre_height_d column (an implicit run records "
                            "only its convergence: see fig18)" % traces_path)
    if traces.has("time_s") and any(math.isfinite(v) for v in traces.col("time_s")):
        xcol, xlabel, scale = "time_s", "time [ms]", 1e3
    elif traces.has("step"):
        xcol, xlabel, scale = "step", "step / iteration", 1.0
    else:
        raise InputError("%s: needs a time_s or step column" % traces_path)
    x, h = finite(traces.col(xcol), traces.col("barycentre_height_d"))
    if len(x) == 0:
        return P.skip(name, "no finite barycentre heights in %s" % traces_path)
    x = x * scale
    panels = 2 if (traces.has("mean_displacement_d") and traces.has("max_displacement_d")) else 1
    fig, ax = subplots(panels)
    ax[0].plot(x, h, "-", color="tab:red", lw=1.5, label="barycentre height")
    ax[0].set_xlabel(xlabel)
    ax[0].set_ylabel("barycentre height $h$ [d]")
    ax[0].ticklabel_format(axis="y", useOffset=False)
    h0 = h[0]
    if h0 != 0:
        sec = ax[0].secondary_yaxis("right", functions=(lambda y: 100.0 * (y - h0) / h0,
                                                       lambda p: h0 * (1.0 + p / 100.0)))
        sec.set_ylabel(r"$(h-h_0)/h_0$ [%]")
        ax[0].set_title("final change %+.3f %%" % (100.0 * (h[-1] - h0) / h0), fontsize=9)
    ax[0].legend(loc="best", fontsize=8)
    if panels == 2:
        xm, mean, mx = finite(traces.col(xcol), traces.col("mean_displacement_d"),
                              traces.col("max_displacement_d"))
        ax[1].plot(xm * scale, mean, "-", color="tab:blue", label="mean displacement")
        ax[1].plot(xm * scale, mx, "--", color="tab:gray", label="max displacement")
        ax[1].set_xlabel(xlabel)
        ax[1].set_ylabel("displacement from input [d]")
        ax[1].legend(loc="best", fontsize=8)
    P.save(fig, name)


def fig_convergence(P, traces_path, traces):
    name = "fig18_convergence"
    if traces is None or len(traces) == 0:
        return P.skip(name, "no traces.csv rows")
    ycols = [(c, lab) for c, lab in (
        ("max_force_ratio", r"max $|F|/\langle F_c\rangle$"),
        ("mean_force_ratio", r"mean $|F|/\langle F_c\rangle$"),
        ("max_force_or_torque_ratio", "max force or torque ratio")) if traces.has(c)]
    xcol = next((c for c in ("time_s", "outer_iteration", "step") if traces.has(c)), None)
    if not ycols or xcol is None:
        return P.skip(name, "%s has no residual column" % traces_path)
    scale, xlabel = {"time_s": (1e3, "time [ms]"),
                     "outer_iteration": (1.0, "outer iteration"),
                     "step": (1.0, "step")}[xcol]
    fig, ax = subplots(1)
    a = ax[0]
    drawn = False
    for c, lab in ycols:
        x, y = finite(traces.col(xcol), traces.col(c))
        pos = y > 0
        if pos.any():
            a.semilogy(x[pos] * scale, y[pos], "-", lw=1.3, marker="." if len(x) < 60 else None,
                       label=lab)
            drawn = True
    if not drawn:
        import matplotlib.pyplot as plt
        plt.close(fig)
        return P.skip(name, "no positive residuals in %s" % traces_path)
    a.set_xlabel(xlabel)
    a.set_ylabel("residual (dimensionless)")
    a.set_title("relaxation convergence", fontsize=9)
    a.legend(loc="best", fontsize=7)
    P.save(fig, name)


def _states_with(states, fname):
    return [(k, s) for k, s in states if s.get(fname) is not None]


def fig_gr(P, states):
    name = "fig02_gr"
    have = _states_with(states, "gr.csv")
    if not have:
        return P.skip(name, "no gr.csv in --relaxed/--input")
    ranges = [((0.0, 4.0), "full range"), ((0.9, 1.15), "first peak, r = d"),
              ((1.5, 2.2), r"peaks at $\sqrt{3}d$ and $2d$")]
    fig, ax = subplots(3, w=4.2)
    for a, ((lo, hi), title) in zip(ax, ranges):
        for key, s in have:
            t = s.get("gr.csv")
            r, g = finite(t.col("r"), t.col("g"))
            sel = (r >= lo) & (r <= hi)
            a.plot(r[sel], g[sel], "-", color=STYLE[key]["color"], lw=1.2,
                   label=STATE_NAME[key])
        a.axhline(1.0, color="k", lw=0.6, ls=":")
        for xv in (1.0, math.sqrt(3.0), 2.0):
            if lo < xv < hi:
                a.axvline(xv, color="k", lw=0.6, ls="--")
        a.set_xlim(lo, hi)
        a.set_xlabel("$r$ [d]")
        a.set_ylabel(r"$\tilde g(r)$")
        a.set_title(title, fontsize=9)
        a.legend(loc="best", fontsize=7)
    P.save(fig, name)


def fig_zr(P, states):
    name = "fig03_zr"
    have = _states_with(states, "zr.csv")
    if not have:
        return P.skip(name, "no zr.csv in --relaxed/--input")
    fig, ax = subplots(2)
    rmax = max(max(finite(s.get("zr.csv").col("r"))[0], default=1.0) for _, s in have)
    for a, (lo, hi) in zip(ax, ((0.9, 1.15), (0.0, max(1.2, min(3.0, rmax))))):
        for key, s in have:
            t = s.get("zr.csv")
            r, z = finite(t.col("r"), t.col("z"))
            sel = (r >= lo) & (r <= hi)
            st = STYLE[key]
            every = max(1, int(sel.sum() // 60))
            a.plot(r[sel], z[sel], "-", color=st["color"], marker=st["marker"], ms=3,
                   markevery=every, mfc="none", lw=1.0, label=STATE_NAME[key])
        zc = _zc(dict(have).get("relaxed"))
        if zc is not None:
            a.axhline(zc, color="tab:red", lw=0.7, ls=":", label="$z_c$ = %.2f (relaxed)" % zc)
        a.axvline(1.0, color="k", lw=0.6, ls="--")
        a.set_xlim(lo, hi)
        a.set_xlabel("$r$ [d]")
        a.set_ylabel("$z(r)$ (centres within $r$)")
        a.legend(loc="best", fontsize=7)
    P.save(fig, name)


def _zc(state):
    if state is None:
        return None
    v = num(state.meta.get("z_c"))
    if v is None and state.get("tables.csv") is not None:
        c = state.get("tables.csv").col("z_c")
        v = c[0] if c and math.isfinite(c[0]) else None
    return v


def fig_dzdr(P, states):
    name = "fig04_dzdr_loglog"
    have = _states_with(states, "dzdr.csv")
    if not have:
        return P.skip(name, "no dzdr.csv in --relaxed/--input")
    fig, ax = subplots(1, w=5.5, h=4.2)
    a = ax[0]
    for key, s in have:
        t = s.get("dzdr.csv")
        x, y = finite(t.col("x"), t.col("dzdr"))
        pos = (x > 0) & (y > 0)
        st = STYLE[key]
        a.plot(x[pos], y[pos], ls="none", marker=st["marker"], color=st["color"],
               mfc="none", label=STATE_NAME[key])
        xf, yf = finite(t.col("x"), t.col("fit"))
        pos = (xf > 0) & (yf > 0)
        if pos.any():
            al = s.meta.get("alpha") if isinstance(s.meta.get("alpha"), dict) else {}
            lab = "power-law fit"
            if num(al.get("value")) is not None:
                lab += r" ($\alpha$ = %.3f" % num(al["value"])
                if num(al.get("ci_low")) is not None and num(al.get("ci_high")) is not None:
                    lab += ", 95%% CI [%.3f, %.3f]" % (num(al["ci_low"]), num(al["ci_high"]))
                lab += ")"
            a.plot(xf[pos], yf[pos], "-", color=st["color"], lw=1.3, label=lab)
    a.set_xscale("log")
    a.set_yscale("log")
    a.set_xlabel("$r - d$ [d]")
    a.set_ylabel(r"$\partial z/\partial r$ [1/d]")
    a.set_title(r"$\partial z/\partial r = z_1\alpha(r-d)^{\alpha-1}$", fontsize=9)
    a.legend(loc="best", fontsize=7)
    P.save(fig, name)


def fig_gz(P, states):
    name = "fig07_gz"
    have = _states_with(states, "gz.csv")
    if not have:
        return P.skip(name, "no gz.csv in --relaxed/--input")
    fig, ax = subplots(1, w=5.5, h=4.0)
    a = ax[0]
    probe = 0.004
    for key, s in have:
        probe = num(s.meta.get("gz_probe_x_d")) or probe
        t = s.get("gz.csv")
        x, g = finite(t.col("x"), t.col("gz"))
        sel = x <= 0.05
        a.plot(x[sel], g[sel], "-", color=STYLE[key]["color"], lw=1.3, label=STATE_NAME[key])
    a.axvline(probe, color="k", ls="--", lw=0.7, label="$r-d/2$ = %g d (near contacts)" % probe)
    a.set_xlim(0, 0.05)
    a.set_xlabel("$r - d/2$ [d]")
    a.set_ylabel("$g_z(r)$")
    a.legend(loc="best", fontsize=7)
    P.save(fig, name)


def fig_zr_erf(P, states):
    import numpy as np
    name = "fig09_deconvolution_erf"
    have = _states_with(states, "zr_erf.csv")
    if not have:
        return P.skip(name, "no zr_erf.csv in --relaxed/--input")
    fig, ax = subplots(2)
    r_first, r_lo, r_hi, z_min_pos = None, None, None, None
    for key, s in have:
        t = s.get("zr_erf.csv")
        st = STYLE[key]
        r, z = finite(t.col("r"), t.col("z"))
        if len(r) == 0:
            continue
        r_lo = r.min() if r_lo is None else min(r_lo, r.min())
        r_hi = r.max() if r_hi is None else max(r_hi, r.max())
        nz = r[z > 0]
        if len(nz):
            zpos = z[z > 0].min()
            z_min_pos = zpos if z_min_pos is None else min(z_min_pos, zpos)
            r_first = nz.min() if r_first is None else min(r_first, nz.min())
        fit = s.meta.get("z_de_fit") if isinstance(s.meta.get("z_de_fit"), dict) else {}
        status = fit.get("status")
        rm, m = finite(t.col("r"), t.col("erf_model"))
        draw_fit = len(rm) > 0 and status in (None, "converged")
        if not draw_fit and status is not None:
            why = ""
            if key == "relaxed":
                # Not a failure of the relaxation: the erf model (a jump at d blurred by measurement
                # noise) describes tomography, and the relaxed state has no blur — its contacts sit at
                # d − ξ, inside d. z_DE is the input geometry's.
                why = (" (expected: the relaxed state has no measurement blur, its contacts sit at"
                       " d - overlap, so the erf centred at d does not describe it; z_DE is the input's)")
            print("plot_figures: %s: erf fit of the %s state %s; its model curve is not drawn%s"
                  % (name, key, status, why))
        for a in ax:
            pos = z > 0 if a is ax[1] else np.ones(len(z), dtype=bool)
            a.plot(r[pos], z[pos], ls="none", marker=st["marker"], ms=4, mfc="none",
                   color=st["color"], label="%s: $z(r)$" % STATE_NAME[key])
            if draw_fit:
                lab = "%s: erf fit" % key
                if num(s.meta.get("z_de")) is not None:
                    lab += r", $z_{DE}$ = %.2f" % num(s.meta["z_de"])
                mp = m > 0 if a is ax[1] else np.ones(len(m), dtype=bool)
                a.plot(rm[mp], m[mp], "-", color=st["color"], lw=1.3, label=lab)
    if r_first is not None and r_hi is not None and r_hi > r_first:
        lo = max(r_lo, r_hi - 4.0 * (r_hi - r_first))
        ax[0].set_xlim(lo, r_hi + 0.1 * (r_hi - lo))
    ax[0].set_title("zoom on the rise of $z(r)$ below contact", fontsize=9)
    ax[1].set_yscale("log")
    if z_min_pos is not None:
        ax[1].set_ylim(bottom=0.2 * z_min_pos)
    ax[1].set_title("full fit range, log scale", fontsize=9)
    for a in ax:
        a.set_xlabel("$r$ [d]")
        a.set_ylabel("$z(r)$ for $r < d$")
        a.legend(loc="upper left", fontsize=7)
    P.save(fig, name)


def fig_z_vs_phi(P, states):
    name = "fig10_z_vs_local_phi"
    have = _states_with(states, "z_vs_phi.csv")
    if not have:
        return P.skip(name, "no z_vs_phi.csv in --relaxed/--input")
    import numpy as np
    fig, ax = subplots(1, w=5.5, h=4.2)
    a = ax[0]
    lo, hi = 1.0, 0.0
    for key, s in have:
        t = s.get("z_vs_phi.csv")
        st = STYLE[key]
        phi, z, zs = finite(t.col("phi_local"), t.col("z_mean"), t.col("z_std"))
        if len(phi) == 0:
            continue
        lo, hi = min(lo, phi.min()), max(hi, phi.max())
        a.errorbar(phi, z, yerr=zs, ls="none", marker=st["marker"], mfc="none",
                   color=st["color"], capsize=2, label=STATE_NAME[key])
    if hi > lo:
        pg = np.linspace(lo, min(hi, 0.95), 200)
        a.plot(pg, song(pg), "k--", lw=1.0, label=SONG_LABEL)
    a.set_xlabel(r"local packing fraction $\phi = V_s/V$")
    a.set_ylabel(r"$\langle z\rangle$ (contacts per sphere)")
    a.legend(loc="best", fontsize=7)
    P.save(fig, name)


def fig_pz(P, states):
    name = "fig11_pz"
    have = _states_with(states, "pz.csv")
    if not have:
        return P.skip(name, "no pz.csv in --relaxed/--input")
    fig, ax = subplots(len(have))
    for a, (key, s) in zip(ax, have):
        t = s.get("pz.csv")
        st = STYLE[key]
        z, p = finite(t.col("z"), t.col("p"))
        a.plot(z, p, ls="none", marker=st["marker"], color=st["color"], mfc="none", ms=6,
               label="%s: data" % STATE_NAME[key])
        fits = s.meta.get("pz_fit") if isinstance(s.meta.get("pz_fit"), dict) else {}
        gc = fits.get("grand_canonical") if isinstance(fits.get("grand_canonical"), dict) else {}
        lm = fits.get("lambda") if isinstance(fits.get("lambda"), dict) else {}
        lab1 = r"$c\,(4\pi(z^*-z)/z^*)^z/\Gamma(z+1)$"
        if num(gc.get("z_star")) is not None:
            lab1 += r", $z^*$ = %.2f" % num(gc["z_star"])
        lab2 = r"$c\,(z^*-z)^z e^{-\lambda z}/\Gamma(z+1)$"
        if num(lm.get("lambda")) is not None:
            lab2 += r", $\lambda$ = %.3f" % num(lm["lambda"])
        zg, pg = finite(t.col("z"), t.col("p_grand_canonical"))
        if len(zg):
            a.plot(zg, pg, "-", color="k", lw=1.1, label=lab1)
        zl, pl = finite(t.col("z"), t.col("p_lambda"))
        if len(zl):
            a.plot(zl, pl, "--", color="tab:green", lw=1.1, label=lab2)
        a.set_xlabel("number of contacts $z$")
        a.set_ylabel("$p(z)$")
        top = max([v for v in list(p) + list(pg if len(zg) else []) if math.isfinite(v)]
                  or [1.0])
        a.set_ylim(0, 1.4 * top if top > 0 else 1.0)
        a.legend(loc="upper right", fontsize=7)
    P.save(fig, name)


def fig_lstar(P, states):
    name = "fig17_lstar_curve"
    have = _states_with(states, "lstar_curve.csv")
    if not have:
        return P.skip(name, "no lstar_curve.csv in --relaxed/--input")
    fig, ax = subplots(1)
    a = ax[0]
    for key, s in have:
        t = s.get("lstar_curve.csv")
        st = STYLE[key]
        l, zi, zs = finite(t.col("l"), t.col("z_internal"), t.col("z_internal_std"))
        a.errorbar(l, zi, yerr=zs, marker=st["marker"], mfc="none", color=st["color"],
                   capsize=2, label=STATE_NAME[key])
        zi_iso = num(s.meta.get("z_iso"))
        if zi_iso is not None:
            a.axhline(zi_iso, color=st["color"], ls="--", lw=0.8,
                      label=r"$z_{ISO}$ = 12/(3-q) = %.2f (%s)" % (zi_iso, key))
        ls = num(s.meta.get("l_star"))
        if ls is not None:
            a.axvline(ls, color=st["color"], ls=":", lw=0.8, label="$l^*$ = %.1f d" % ls)
    a.set_xlabel("cell edge $l$ [d]")
    a.set_ylabel("internal-internal contacts per sphere")
    a.legend(loc="best", fontsize=7)
    P.save(fig, name)


# --- force figures (relaxed state only: a raw packing has no forces)

def _force_table(P, name, relaxed, fname):
    if relaxed is None:
        P.skip(name, "no --relaxed analysis folder (forces exist only in a relaxed state)")
        return None
    t = relaxed.get(fname)
    if t is None:
        why = "no %s in %s" % (fname, relaxed.path)
        if relaxed.meta.get("has_forces") is False:
            why += " (the state has no forces)"
        P.skip(name, why)
    return t


def fig_depth(P, relaxed):
    name = "fig12_contacts_force_vs_depth"
    t = _force_table(P, name, relaxed, "depth_profile.csv")
    if t is None:
        return
    dep, z, zs, f, fs = finite(t.col("depth"), t.col("z_mean"), t.col("z_std"),
                               t.col("fn_mean"), t.col("fn_std"))
    fig, ax = subplots(2)
    ax[0].errorbar(dep, z, yerr=zs, marker="o", mfc="none", color="tab:red", capsize=2,
                   label=r"$\langle z\rangle$ $\pm$ std per layer")
    ax[0].set_ylabel(r"contacts per sphere $\langle z\rangle$")
    ax[1].errorbar(dep, f, yerr=fs, marker="s", mfc="none", color="tab:blue", capsize=2,
                   label=r"$\langle F_n\rangle_{layer}/\langle F_n\rangle$ $\pm$ std")
    ax[1].set_ylabel(r"rescaled normal force $F_n/\langle F_n\rangle$")
    for a in ax:
        a.set_xlabel("depth below top analysed centre [d]")
        a.legend(loc="best", fontsize=7)
    P.save(fig, name)


def fig_force_distribution(P, relaxed):
    name = "fig13_force_distribution"
    t = _force_table(P, name, relaxed, "force_distribution.csv")
    if t is None:
        return
    fig, ax = subplots(2)
    for a, col, lab, xl in (
            (ax[0], "pdf_global", "rescaled by the sample mean",
             r"$F_n/\langle F_n\rangle$"),
            (ax[1], "pdf_layer", "rescaled by the layer mean",
             r"$F_n/\langle F_n\rangle_{layer}$")):
        f, p = finite(t.col("f"), t.col(col))
        pos = p > 0
        a.semilogy(f[pos], p[pos], ls="none", marker="o", mfc="none", color="tab:red", label=lab)
        a.set_xlabel(xl)
        a.set_ylabel("probability density")
        a.legend(loc="best", fontsize=7)
    P.save(fig, name)


def _two_rescalings(P, name, t, xcol, ycols, xlabel, ylabel, marker="o", fit=False):
    import numpy as np
    fig, ax = subplots(2)
    for a, (mean, std, lab) in zip(ax, ycols):
        x, y, s = finite(t.col(xcol), t.col(mean), t.col(std))
        a.errorbar(x, y, yerr=s, ls="none", marker=marker, mfc="none", color="tab:red",
                   capsize=2, label=lab)
        if fit and len(x) >= 2:
            k, c = np.polyfit(x, y, 1)
            xx = np.linspace(x.min(), x.max(), 50)
            a.plot(xx, k * xx + c, "k--", lw=0.9, label="linear fit, slope %.2f" % k)
        a.set_xlabel(xlabel)
        a.set_ylabel(ylabel)
        a.legend(loc="best", fontsize=7)
    P.save(fig, name)


def fig_force_vs_z(P, relaxed):
    name = "fig14_total_force_vs_z"
    t = _force_table(P, name, relaxed, "force_vs_z.csv")
    if t is None:
        return
    _two_rescalings(P, name, t, "z", (
        ("ftot_global_mean", "ftot_global_std", "sample-rescaled"),
        ("ftot_layer_mean", "ftot_layer_std", "layer-rescaled")),
        "number of contacts $z$",
        r"total normal force on a sphere $F_{tot}/\langle F_n\rangle$", fit=True)


def fig_force_vs_phi(P, relaxed):
    name = "fig15_force_vs_local_phi"
    t = _force_table(P, name, relaxed, "force_vs_phi.csv")
    if t is None:
        return
    _two_rescalings(P, name, t, "phi_local", (
        ("ftot_global_mean", "ftot_global_std", "sample-rescaled"),
        ("ftot_layer_mean", "ftot_layer_std", "layer-rescaled")),
        r"local packing fraction $\phi = V_s/V$",
        r"total normal force $F_{tot}/\langle F_n\rangle$")


def fig_pressure(P, relaxed):
    name = "fig16_pressure_vs_voronoi_volume"
    t = _force_table(P, name, relaxed, "pressure_vs_volume.csv")
    if t is None:
        return
    _two_rescalings(P, name, t, "volume", (
        ("p_global_mean", "p_global_std", "sample-rescaled"),
        ("p_layer_mean", "p_layer_std", "layer-rescaled")),
        "Voronoi volume $V$ [d$^3$]",
        r"pressure $F_{tot}\,d^2/(A\,\langle F_n\rangle)$")


# --- cross-sample figures

class Sample:
    def __init__(self, name, phi, z_c=None, alpha=None, lo=None, hi=None, near=None,
                 gz_max=None, z_de=None):
        self.name, self.phi, self.z_c = name, phi, z_c
        self.alpha, self.alpha_lo, self.alpha_hi = alpha, lo, hi
        self.near, self.gz_max, self.z_de = near, gz_max, z_de


def _cell(t, name, i):
    if name is None or not t.has(name):
        return None
    v = t.col(name)[i]
    return v if math.isfinite(v) else None


def _z_de(meta):
    """z_DE of an analysis, None unless its erf fit converged."""
    fit = meta.get("z_de_fit") if isinstance(meta.get("z_de_fit"), dict) else {}
    return num(meta.get("z_de")) if fit.get("status", "converged") == "converged" else None


def sample_from_state(name, s, input_state=None):
    """One point of the cross-sample figures. z_DE is the paper's deconvolution of the
    experiment-like INPUT geometry (Table III): taken from input_state when given (for a relaxed
    state, z(r < d) only counts the tiny relaxed overlaps and its erf fit means nothing)."""
    t = s.get("tables.csv")
    m = s.meta
    phi = num(m.get("phi"))
    zc = num(m.get("z_c"))
    near = num(m.get("gz_at_0004"))
    gzmax = num(m.get("gz_max"))
    if input_state is not None:
        zde = _z_de(input_state.meta)
        t_in = input_state.get("tables.csv")
        if zde is None and t_in is not None:
            zde = _cell(t_in, "z_DE", 0)
    else:
        zde = _z_de(m)
    if t is not None:
        phi = phi if phi is not None else _cell(t, "phi", 0)
        zc = zc if zc is not None else _cell(t, "z_c", 0)
        near = near if near is not None else _cell(t, t.find("gz_at_"), 0)
        gzmax = gzmax if gzmax is not None else _cell(t, "max_gz", 0)
        if input_state is None:
            zde = zde if zde is not None else _cell(t, "z_DE", 0)
    al = m.get("alpha") if isinstance(m.get("alpha"), dict) else {}
    alpha = num(al.get("value")) if al.get("status", "converged") == "converged" else None
    return Sample(name, phi, zc, alpha, num(al.get("ci_low")), num(al.get("ci_high")),
                  near, gzmax, zde)


def samples_from_table(path):
    t = Table(path)
    t.require("phi")
    namecol = next((c for c in ("sample", "name", "label", "file") if t.has(c)), None)
    names = t.strings(namecol) if namecol else ["row %d" % (i + 1) for i in range(len(t))]
    out = []
    for i in range(len(t)):
        out.append(Sample(names[i], _cell(t, "phi", i), _cell(t, "z_c", i),
                          _cell(t, "alpha", i), _cell(t, "alpha_ci_low", i),
                          _cell(t, "alpha_ci_high", i), _cell(t, t.find("gz_at_"), i),
                          _cell(t, "max_gz", i), _cell(t, "z_DE", i)))
    return out


def _sample_axes(P, name, samples, attr, what):
    pts = [s for s in samples if s.phi is not None and getattr(s, attr) is not None]
    if not pts:
        P.skip(name, "no sample with both phi and %s" % what)
        return None, None
    return pts, subplots(1, w=5.5, h=4.2)


def _annotate(a, pts, attr):
    if len(pts) <= 12:
        for s in pts:
            a.annotate(s.name, (s.phi, getattr(s, attr)), fontsize=6,
                       xytext=(3, 3), textcoords="offset points")


def _song_line(a, pts, extra=()):
    import numpy as np
    phis = [s.phi for s in pts] + list(extra)
    lo, hi = min(phis) - 0.01, min(max(phis) + 0.01, 0.95)
    pg = np.linspace(lo, hi, 100)
    a.plot(pg, song(pg), "k--", lw=1.0, label=SONG_LABEL)


def fig_alpha_vs_phi(P, samples):
    name = "fig05_alpha_vs_phi"
    pts, figax = _sample_axes(P, name, samples, "alpha", "alpha (analysis.json 'alpha' or an "
                              "'alpha' column in --tables)")
    if pts is None:
        return
    fig, ax = figax
    a = ax[0]
    import numpy as np
    phi = np.array([s.phi for s in pts])
    al = np.array([s.alpha for s in pts])
    lo = np.array([s.alpha - s.alpha_lo if s.alpha_lo is not None else 0.0 for s in pts])
    hi = np.array([s.alpha_hi - s.alpha if s.alpha_hi is not None else 0.0 for s in pts])
    a.errorbar(phi, al, yerr=[np.maximum(lo, 0), np.maximum(hi, 0)], ls="none", marker="o",
               mfc="none", color="tab:red", capsize=3, label=r"$\alpha$ (95% CI)")
    a.axhline(0.5, color="k", ls=":", lw=0.8, label=r"$\alpha$ = 0.5 (frictionless, $\Phi$=0.64)")
    _annotate(a, pts, "alpha")
    a.set_xlabel(r"packing fraction $\Phi$")
    a.set_ylabel(r"exponent $\alpha$")
    a.legend(loc="best", fontsize=7)
    P.save(fig, name)


def fig_zc_vs_phi(P, samples):
    name = "fig06_zc_vs_phi"
    pts, figax = _sample_axes(P, name, samples, "z_c", "z_c")
    if pts is None:
        return
    fig, ax = figax
    a = ax[0]
    a.plot([s.phi for s in pts], [s.z_c for s in pts], ls="none", marker="o", mfc="none",
           color="tab:red", ms=7, label="$z_c$ (force-carrying contacts)")
    de = [s for s in pts if s.z_de is not None]
    if de:
        a.plot([s.phi for s in de], [s.z_de for s in de], ls="none", marker="^", mfc="none",
               color="tab:blue", label=r"$z_{DE}$ (erf deconvolution of the input)")
    _song_line(a, pts)
    _annotate(a, pts, "z_c")
    a.set_xlabel(r"packing fraction $\Phi$")
    a.set_ylabel("contacts per sphere $z_c$")
    a.legend(loc="best", fontsize=7)
    P.save(fig, name)


def fig_near_vs_phi(P, samples):
    name = "fig08_near_contacts_vs_phi"
    pts, figax = _sample_axes(P, name, samples, "near", "g_z at r-d/2 = 0.004d")
    if pts is None:
        return
    fig, ax = figax
    a = ax[0]
    a.plot([s.phi for s in pts], [s.near for s in pts], ls="none", marker="o", mfc="none",
           color="tab:red", ms=7, label="$g_z$ at $r-d/2$ = 0.004 d")
    mx = [s for s in pts if s.gz_max is not None]
    if mx:
        a.plot([s.phi for s in mx], [s.gz_max for s in mx], ls="none", marker="v", mfc="none",
               color="tab:gray", label="max $g_z$")
    _song_line(a, pts)
    _annotate(a, pts, "near")
    a.set_xlabel(r"packing fraction $\Phi$")
    a.set_ylabel("number of near contacts")
    a.legend(loc="best", fontsize=7)
    P.save(fig, name)


# ----------------------------------------------------------------------------- main

def parse_args(argv):
    ap = argparse.ArgumentParser(
        description="Draw the paper's figures (PNG + PDF) from packrelax analysis CSVs.")
    ap.add_argument("--relaxed", metavar="DIR", help="analysis folder of the relaxed state")
    ap.add_argument("--input", metavar="DIR", help="analysis folder of the raw input state")
    ap.add_argument("--run", metavar="DIR", help="run folder holding traces.csv")
    ap.add_argument("--traces", metavar="FILE", help="traces.csv (default: RUN/traces.csv)")
    ap.add_argument("--sample", metavar="NAME=DIR", action="append", default=[],
                    help="analysis folder of one sample for the cross-sample figures")
    ap.add_argument("--tables", metavar="FILE", action="append", default=[],
                    help="combined table, one row per sample (columns of tables.csv)")
    ap.add_argument("--spheres", metavar="FILE",
                    help="spheres .vtp for fig00 (default: RELAXED/spheres.vtp, else "
                         "RUN/state.vtp)")
    ap.add_argument("-o", "--out", metavar="DIR", default="figures",
                    help="output folder (default: ./figures)")
    ap.add_argument("--formats", default="png,pdf",
                    help="comma-separated file formats (default: png,pdf)")
    ap.add_argument("--dpi", type=int, default=150, help="PNG resolution (default 150)")
    return ap.parse_args(argv)


def resolve(args):
    """Fill --relaxed/--input/--traces from --run when not given."""
    if args.run:
        if not os.path.isdir(args.run):
            raise InputError("%s: run folder not found" % args.run)
        for attr, cands in (("relaxed", ("relaxed", "analysis")),
                            ("input", ("input", "analysis_input"))):
            if getattr(args, attr) is None:
                for c in cands:
                    p = os.path.join(args.run, c)
                    if os.path.isdir(p):
                        setattr(args, attr, p)
                        break
        if args.traces is None:
            for c in ("traces.csv", os.path.join("relaxed", "traces.csv")):
                p = os.path.join(args.run, c)
                if os.path.isfile(p):
                    args.traces = p
                    break
    elif args.traces is None and args.relaxed:
        p = os.path.join(os.path.dirname(os.path.abspath(args.relaxed)), "traces.csv")
        if os.path.isfile(p):
            args.traces = p
    if args.spheres is None:
        for d, f in ((args.relaxed, "spheres.vtp"), (args.run, "state.vtp"),
                     (args.run, os.path.join("relaxed", "state.vtp"))):
            if d and os.path.isfile(os.path.join(d, f)):
                args.spheres = os.path.join(d, f)
                break
    elif not os.path.isfile(args.spheres):
        raise InputError("%s: spheres file not found" % args.spheres)


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    formats = [f.strip().lower() for f in args.formats.split(",") if f.strip()]
    if not formats:
        sys.stderr.write("plot_figures: --formats is empty\n")
        return 2
    _import_plotting()
    try:
        resolve(args)
        # Read and validate every input before drawing anything.
        states = []
        if args.relaxed:
            states.append(("relaxed", State("relaxed", args.relaxed)))
        if args.input:
            states.append(("input", State("input", args.input)))
        traces = None
        if args.traces:
            if os.path.isfile(args.traces):
                traces = Table(args.traces)
                if traces.has("barycentre_height_d") and not (
                        traces.has("time_s") or traces.has("step")):
                    raise InputError("%s: needs a time_s or step column" % args.traces)
                for c in TRACES_NUMERIC:
                    if traces.has(c):
                        traces.col(c)
            else:
                print("plot_figures: note: %s not found" % args.traces)
        spheres = Spheres(args.spheres) if args.spheres else None
        samples = []
        for spec in args.sample:
            if "=" not in spec:
                raise InputError("--sample %r: expected NAME=DIR" % spec)
            nm, d = spec.split("=", 1)
            # A run directory's <sample>/analysis_relaxed: z_DE comes from its analysis_input.
            sib = os.path.join(os.path.dirname(os.path.normpath(d)), "analysis_input")
            inp = (State(nm + " input", sib)
                   if os.path.basename(os.path.normpath(d)) == "analysis_relaxed"
                   and os.path.isfile(os.path.join(sib, "analysis.json")) else None)
            samples.append(sample_from_state(nm, State(nm, d), inp))
        for tp in args.tables:
            if not os.path.isfile(tp):
                raise InputError("%s: table not found" % tp)
            samples.extend(samples_from_table(tp))
    except InputError as exc:
        sys.stderr.write("plot_figures: error: %s\n" % exc)
        sys.stderr.write("plot_figures: nothing written\n")
        return 2

    if not states and traces is None and not samples and spheres is None:
        sys.stderr.write("plot_figures: nothing to plot: give --relaxed, --input, --run, "
                         "--sample, --tables or --spheres (see --help)\n")
        return 2

    if not samples and states:
        # One point per analysed state: the relaxed run (and the input for g_z / z_DE).
        key, st = states[0]  # the relaxed state if given, else the input
        inp = dict(states).get("input") if key != "input" else None
        samples = [sample_from_state(STATE_NAME[key], st, inp)]
        print("plot_figures: note: no --sample/--tables given; the cross-sample figures "
              "show the %s state only" % key)

    P = Plotter(args.out, formats, args.dpi)
    relaxed = dict(states).get("relaxed")
    try:
        fig_packing(P, spheres)
        fig_barycentre(P, args.traces, traces)
        if states:
            fig_gr(P, states)
            fig_zr(P, states)
            fig_dzdr(P, states)
        fig_alpha_vs_phi(P, samples)
        fig_zc_vs_phi(P, samples)
        if states:
            fig_gz(P, states)
        fig_near_vs_phi(P, samples)
        if states:
            fig_zr_erf(P, states)
            fig_z_vs_phi(P, states)
            fig_pz(P, states)
        else:
            P.skip("per-state figures 02-04, 07, 09-11, 17 (g(r), z(r), dz/dr, g_z, erf fit, "
                   "<z>(phi), p(z), Z_int(l))", "no --relaxed/--input analysis folder")
        fig_depth(P, relaxed)
        fig_force_distribution(P, relaxed)
        fig_force_vs_z(P, relaxed)
        fig_force_vs_phi(P, relaxed)
        fig_pressure(P, relaxed)
        if states:
            fig_lstar(P, states)
        fig_convergence(P, args.traces, traces)
    except InputError as exc:
        sys.stderr.write("plot_figures: error: %s\n" % exc)
        return 2

    print("plot_figures: wrote %d files in %s:" % (len(P.written), args.out))
    for p in P.written:
        print("  " + p)
    if P.skipped:
        print("plot_figures: skipped %d figure(s) (see notes above)" % len(P.skipped))
    return 0


if __name__ == "__main__":
    sys.exit(main())
