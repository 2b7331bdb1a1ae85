#include "geometry/container.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

namespace packrelax {
namespace {

using Vec2 = Eigen::Vector2d;
constexpr double kPi = std::numbers::pi;

// Most bins (columns, slabs, sectors) of one grid. A normal bed needs a few thousand; a stray
// centre far away would otherwise ask for billions. Past the cap the bins are widened.
constexpr double kMaxBins = 1 << 20;

// Bin of coordinate v (in bin widths from the grid's origin) among n bins, clamped to [0, n-1];
// NaN gives 0. (Casting a huge or NaN double straight to int is undefined.)
int bin_index(double v, int n) {
  if (!(v >= 0)) return 0;
  if (v >= static_cast<double>(n - 1)) return n - 1;
  return static_cast<int>(v);
}

// Number of bins of width w covering extent: floor(extent / w) + 1, capped at kMaxBins.
int bin_count(double extent, double w) {
  const double n = std::floor(extent / w) + 1.0;
  return n < kMaxBins ? std::max(1, static_cast<int>(n)) : static_cast<int>(kMaxBins);
}

// The smallest multiple of w (by powers of 2) for which an nx × ny grid over the extents has at
// most kMaxBins bins.
double widened_bin(double w, double ex, double ey) {
  while ((std::floor(ex / w) + 1.0) * (std::floor(ey / w) + 1.0) > kMaxBins) w *= 2.0;
  return w;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  if (v.size() % 2 == 1) return *mid;
  const double hi = *mid;
  const double lo = *std::max_element(v.begin(), mid);
  return 0.5 * (lo + hi);
}

// Outermost point (largest distance from `axis`) in each angular sector.
std::vector<Vec2> outer_shell(const std::vector<Vec3>& p, const Vec2& axis, int sectors) {
  std::vector<double> best(sectors, -1.0);
  std::vector<Vec2> pt(sectors);
  for (const auto& x : p) {
    const Vec2 q(x.x() - axis.x(), x.y() - axis.y());
    const double r = q.norm();
    const int s = bin_index(std::floor((std::atan2(q.y(), q.x()) + kPi) / (2 * kPi) * sectors), sectors);
    if (r > best[s]) {
      best[s] = r;
      pt[s] = x.head<2>();
    }
  }
  std::vector<Vec2> out;
  for (int s = 0; s < sectors; ++s)
    if (best[s] >= 0) out.push_back(pt[s]);
  return out;
}

struct Circle {
  Vec2 c = Vec2::Zero();
  double r = 0;
  bool ok = false;
};

// Kasa fit: minimise Σ (x² + y² + D x + E y + F)², linear in (D, E, F).
Circle kasa_fit(const std::vector<Vec2>& pts) {
  Circle out;
  if (pts.size() < 3) return out;
  // Centre the data first so the normal equations stay well conditioned far from the origin.
  Vec2 m = Vec2::Zero();
  for (const auto& q : pts) m += q;
  m /= static_cast<double>(pts.size());
  Eigen::MatrixXd A(pts.size(), 3);
  Eigen::VectorXd b(pts.size());
  for (std::size_t k = 0; k < pts.size(); ++k) {
    const Vec2 q = pts[k] - m;
    A(k, 0) = q.x();
    A(k, 1) = q.y();
    A(k, 2) = 1.0;
    b(k) = -q.squaredNorm();
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  if (qr.rank() < 3) return out;
  const Eigen::Vector3d sol = qr.solve(b);
  const Vec2 c(-0.5 * sol(0), -0.5 * sol(1));
  const double r2 = c.squaredNorm() - sol(2);
  if (!(r2 > 0) || !std::isfinite(r2)) return out;
  out.c = c + m;
  out.r = std::sqrt(r2);
  out.ok = true;
  return out;
}

double rms(const std::vector<double>& v) {
  if (v.empty()) return 0;
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}

struct CircleResult {
  Circle circle;
  double rms = 0;
  int used = 0;
};

// Iterated Kasa fit of the xy outer shell (see the header).
CircleResult fit_circle(const std::vector<Vec3>& p, Vec2 axis, const ContainerOptions& o) {
  CircleResult res;
  Circle c;
  std::vector<Vec2> shell;
  for (int it = 0; it < 20; ++it) {
    shell = outer_shell(p, axis, o.sectors);
    Circle next = kasa_fit(shell);
    if (!next.ok) return res;
    const double move = (next.c - axis).norm();
    axis = next.c;
    c = next;
    if (move < 1e-9) break;
  }
  // Drop recessed sectors (no sphere touching the wall there) and refit once.
  std::vector<Vec2> kept;
  for (const auto& q : shell)
    if ((q - c.c).norm() > c.r - o.outlier_depth) kept.push_back(q);
  if (kept.size() >= 3 && kept.size() < shell.size()) {
    const Circle again = kasa_fit(kept);
    if (again.ok) c = again;
  } else {
    kept = shell;
  }
  std::vector<double> resid;
  for (const auto& q : shell) resid.push_back((q - c.c).norm() - c.r);
  res.circle = c;
  res.rms = rms(resid);
  res.used = static_cast<int>(kept.size());
  return res;
}

// Distance of each outer-shell point to the nearest side of the rectangle [lo, hi].
double rectangle_rms(const std::vector<Vec2>& shell, const Vec2& lo, const Vec2& hi) {
  std::vector<double> d;
  for (const auto& q : shell)
    d.push_back(std::min({q.x() - lo.x(), hi.x() - q.x(), q.y() - lo.y(), hi.y() - q.y()}));
  return rms(d);
}

// Share of z slabs (with ≥ 3 centres) whose outermost centres reach the xy outline.
double vertical_share(const std::vector<Vec3>& p, ContainerKind kind, const Circle& circ,
                      const Vec2& lo, const Vec2& hi, double zmin, double zmax,
                      const ContainerOptions& o) {
  double slab = o.slab_thickness;
  while (std::ceil((zmax - zmin) / slab) > kMaxBins) slab *= 2.0;
  const int nslab = std::max(1, static_cast<int>(std::ceil((zmax - zmin) / slab)));
  std::vector<int> count(nslab, 0);
  std::vector<double> rmax(nslab, 0.0);
  std::vector<Vec2> slo(nslab, Vec2::Constant(std::numeric_limits<double>::infinity()));
  std::vector<Vec2> shi(nslab, Vec2::Constant(-std::numeric_limits<double>::infinity()));
  for (const auto& x : p) {
    const int s = bin_index((x.z() - zmin) / slab, nslab);
    ++count[s];
    rmax[s] = std::max(rmax[s], (x.head<2>() - circ.c).norm());
    slo[s] = slo[s].cwiseMin(x.head<2>());
    shi[s] = shi[s].cwiseMax(x.head<2>());
  }
  int used = 0, reach = 0;
  for (int s = 0; s < nslab; ++s) {
    if (count[s] < 3) continue;
    ++used;
    double deficit;
    if (kind == ContainerKind::Cylinder) {
      deficit = circ.r - rmax[s];
    } else {
      deficit = 0.25 * ((slo[s] - lo).sum() + (hi - shi[s]).sum());
    }
    if (deficit <= o.wall_reach) ++reach;
  }
  return used == 0 ? 0.0 : static_cast<double>(reach) / used;
}

enum class End { Bottom, Top };

// Floor or top of a bed: Flat plane or Rough column height function (see the header).
void fit_end(const std::vector<Vec3>& p, const Vec2& lo, const Vec2& hi, End end,
             const ContainerOptions& o, SurfaceKind& kind, double& plane, HeightMap& map,
             double& share) {
  const double sign = end == End::Bottom ? -1.0 : 1.0;  // outward direction along z
  HeightMap m;
  m.cell = widened_bin(o.column_width, hi.x() - lo.x(), hi.y() - lo.y());
  m.x0 = lo.x();
  m.y0 = lo.y();
  m.nx = bin_count(hi.x() - lo.x(), m.cell);
  m.ny = bin_count(hi.y() - lo.y(), m.cell);
  const double none = -std::numeric_limits<double>::infinity();
  std::vector<double> ext(static_cast<std::size_t>(m.nx) * m.ny, none);  // outermost sign*z
  double global = none;
  for (const auto& x : p) {
    const int ix = bin_index((x.x() - m.x0) / m.cell, m.nx);
    const int iy = bin_index((x.y() - m.y0) / m.cell, m.ny);
    auto& e = ext[static_cast<std::size_t>(iy) * m.nx + ix];
    e = std::max(e, sign * x.z());
    global = std::max(global, sign * x.z());
  }
  int occupied = 0, flat = 0;
  std::vector<double> filled;
  for (double e : ext) {
    if (e == none) continue;
    ++occupied;
    filled.push_back(e);
    if (e >= global - o.flat_tolerance) ++flat;
  }
  share = occupied == 0 ? 0.0 : static_cast<double>(flat) / occupied;
  if (share >= o.flat_fraction) {
    std::vector<double> band;
    for (const auto& x : p)
      if (sign * x.z() >= global - o.flat_tolerance) band.push_back(sign * x.z());
    kind = SurfaceKind::Flat;
    plane = sign * (median(band) + 0.5);
    map = HeightMap{};
    return;
  }
  // Empty columns (corners outside a cylinder) take the median so queries there stay sensible.
  const double fill = median(filled);
  m.z.resize(ext.size());
  for (std::size_t k = 0; k < ext.size(); ++k) m.z[k] = sign * ((ext[k] == none ? fill : ext[k]) + 0.5);
  kind = SurfaceKind::Rough;
  map = std::move(m);
  plane = end == End::Bottom ? map.min() : map.mean();
}

RadialSurface fit_radial_surface(const std::vector<Vec3>& p, const Vec3& c, double rbound,
                                 const ContainerOptions& o) {
  RadialSurface s;
  s.centre = c;
  const double area = 4 * kPi * rbound * rbound;
  // At most half the bin cap, so that rounding n_cos and n_phi below cannot exceed it.
  const double nsect = std::clamp(area / o.cluster_sector_area, 1.0, 0.5 * kMaxBins);
  // Square-ish sectors: a cos θ bin of width 2/n_cos spans ≈ 2/n_cos rad at the equator, a φ bin
  // 2π/n_phi rad, so n_phi ≈ π n_cos and n_cos ≈ √(nsect/π).
  s.n_cos = std::max(1, static_cast<int>(std::lround(std::sqrt(nsect / kPi))));
  s.n_phi = std::max(1, static_cast<int>(std::lround(kPi * s.n_cos)));
  s.radius.assign(static_cast<std::size_t>(s.n_cos) * s.n_phi, -1.0);
  for (const auto& x : p) {
    const Vec3 v = x - c;
    const double r = v.norm();
    if (r == 0) continue;
    const int ic = bin_index((v.z() / r + 1.0) * 0.5 * s.n_cos, s.n_cos);
    const int ip = bin_index((std::atan2(v.y(), v.x()) + kPi) / (2 * kPi) * s.n_phi, s.n_phi);
    auto& R = s.radius[static_cast<std::size_t>(ic) * s.n_phi + ip];
    R = std::max(R, r + 0.5);
  }
  std::vector<double> seen;
  for (double R : s.radius)
    if (R >= 0) seen.push_back(R);
  const double fill = seen.empty() ? 0.5 : median(seen);
  for (double& R : s.radius)
    if (R < 0) R = fill;
  return s;
}

std::string fmt(double v, int prec = 4) {
  std::ostringstream os;
  os.precision(prec);
  os << v;
  return os.str();
}

}  // namespace

const char* to_string(ContainerKind k) {
  switch (k) {
    case ContainerKind::Cylinder: return "cylinder";
    case ContainerKind::Box: return "box";
    case ContainerKind::Cluster: return "cluster";
  }
  return "?";
}

const char* to_string(ContainerChoice c) {
  switch (c) {
    case ContainerChoice::Auto: return "auto";
    case ContainerChoice::Cylinder: return "cylinder";
    case ContainerChoice::Box: return "box";
    case ContainerChoice::Cluster: return "cluster";
  }
  return "?";
}

const char* to_string(SurfaceKind k) {
  switch (k) {
    case SurfaceKind::None: return "none";
    case SurfaceKind::Flat: return "flat";
    case SurfaceKind::Rough: return "rough";
  }
  return "?";
}

ContainerChoice parse_container_choice(const std::string& name) {
  if (name == "auto") return ContainerChoice::Auto;
  if (name == "cylinder") return ContainerChoice::Cylinder;
  if (name == "box") return ContainerChoice::Box;
  if (name == "cluster") return ContainerChoice::Cluster;
  throw InputError("unknown container '" + name + "': choose auto, cylinder, box or cluster");
}

void ContainerOptions::validate() const {
  auto positive = [](double v, const char* name) {
    if (!(std::isfinite(v) && v > 0))
      throw InputError(std::string("container options: ") + name + " must be positive and finite (got " +
                       fmt(v) + ")");
  };
  auto share = [](double v, const char* name) {
    if (!(v > 0 && v <= 1))
      throw InputError(std::string("container options: ") + name + " must lie in (0, 1] (got " + fmt(v) + ")");
  };
  if (sectors < 8 || sectors > 100000)
    throw InputError("container options: sectors must lie in [8, 100000] (got " + std::to_string(sectors) + ")");
  positive(outlier_depth, "outlier_depth");
  positive(slab_thickness, "slab_thickness");
  positive(wall_reach, "wall_reach");
  share(vertical_fraction, "vertical_fraction");
  positive(column_width, "column_width");
  positive(flat_tolerance, "flat_tolerance");
  share(flat_fraction, "flat_fraction");
  positive(cluster_sector_area, "cluster_sector_area");
}

double HeightMap::at(double x, double y) const {
  if (z.empty()) return std::numeric_limits<double>::quiet_NaN();
  const int ix = bin_index(std::floor((x - x0) / cell), nx);
  const int iy = bin_index(std::floor((y - y0) / cell), ny);
  return z[static_cast<std::size_t>(iy) * nx + ix];
}
double HeightMap::min() const { return z.empty() ? 0 : *std::min_element(z.begin(), z.end()); }
double HeightMap::max() const { return z.empty() ? 0 : *std::max_element(z.begin(), z.end()); }
double HeightMap::mean() const {
  if (z.empty()) return 0;
  double s = 0;
  for (double v : z) s += v;
  return s / static_cast<double>(z.size());
}

double RadialSurface::at(const Vec3& direction) const {
  if (radius.empty()) return 0;
  const double r = direction.norm();
  if (!(r > 0)) {
    double s = 0;
    for (double v : radius) s += v;
    return s / static_cast<double>(radius.size());
  }
  const int ic = bin_index((direction.z() / r + 1.0) * 0.5 * n_cos, n_cos);
  const int ip = bin_index((std::atan2(direction.y(), direction.x()) + kPi) / (2 * kPi) * n_phi, n_phi);
  return radius[static_cast<std::size_t>(ic) * n_phi + ip];
}

double ContainerFit::clearance(const Vec3& x) const {
  double c = std::numeric_limits<double>::infinity();
  switch (kind) {
    case ContainerKind::Cylinder:
      c = wall_radius - (x.head<2>() - centre.head<2>()).norm();
      break;
    case ContainerKind::Box:
      c = std::min({x.x() - box_lo.x(), box_hi.x() - x.x(), x.y() - box_lo.y(), box_hi.y() - x.y()});
      break;
    case ContainerKind::Cluster:
      c = surface.at(x - surface.centre) - (x - surface.centre).norm();
      break;
  }
  if (floor_kind == SurfaceKind::Flat) c = std::min(c, x.z() - floor_z);
  if (floor_kind == SurfaceKind::Rough) c = std::min(c, x.z() - floor_map.at(x.x(), x.y()));
  if (top_kind == SurfaceKind::Flat) c = std::min(c, top_z - x.z());
  if (top_kind == SurfaceKind::Rough) c = std::min(c, top_map.at(x.x(), x.y()) - x.z());
  return c;
}

std::string ContainerFit::describe() const {
  std::ostringstream os;
  os << "container: " << to_string(kind) << " (" << (requested == ContainerChoice::Auto ? "detected" : "forced")
     << "; " << reason << ")\n";
  os << "  lengths in d = " << fmt(diameter, 6) << " m; " << spheres << " spheres\n";
  switch (kind) {
    case ContainerKind::Cylinder:
      os << "  axis (x, y) = (" << fmt(centre.x()) << ", " << fmt(centre.y()) << "), wall radius "
         << fmt(wall_radius) << " (outer centres at " << fmt(outer_centre_radius) << ", fit rms "
         << fmt(circle_rms, 3) << " over " << outer_points << " sectors)\n";
      break;
    case ContainerKind::Box:
      os << "  side walls x in [" << fmt(box_lo.x()) << ", " << fmt(box_hi.x()) << "], y in ["
         << fmt(box_lo.y()) << ", " << fmt(box_hi.y()) << "]\n";
      break;
    case ContainerKind::Cluster:
      os << "  centre (" << fmt(centre.x()) << ", " << fmt(centre.y()) << ", " << fmt(centre.z())
         << "), bounding radius " << fmt(bounding_radius) << ", radial surface " << surface.n_cos << "x"
         << surface.n_phi << " sectors, radius " << fmt(*std::min_element(surface.radius.begin(), surface.radius.end()))
         << " .. " << fmt(*std::max_element(surface.radius.begin(), surface.radius.end())) << "\n";
      break;
  }
  auto end = [&](const char* name, SurfaceKind k, double z, const HeightMap& m, double sh) {
    os << "  " << name << ": " << to_string(k);
    if (k == SurfaceKind::Flat) os << " plane at z = " << fmt(z);
    if (k == SurfaceKind::Rough)
      os << " height function over " << m.nx << "x" << m.ny << " columns, z " << fmt(m.min()) << " .. "
         << fmt(m.max()) << " (mean " << fmt(m.mean()) << ")";
    os << " [" << fmt(100 * sh, 3) << " % of columns at the extreme layer]\n";
  };
  end("floor", floor_kind, floor_z, floor_map, floor_flat_share);
  if (kind != ContainerKind::Cluster) end("top", top_kind, top_z, top_map, top_flat_share);
  os << "  detection: circle rms " << fmt(circle_rms, 3) << ", rectangle rms " << fmt(rectangle_rms, 3)
     << ", slabs reaching the outline " << fmt(100 * vertical_share, 3) << " %";
  return os.str();
}

ContainerFit fit_container(const Packing& packing, const ContainerOptions& o) {
  o.validate();
  const double d = packing.nominal_diameter;
  if (!(std::isfinite(d) && d > 0))
    throw InputError("container fit: the nominal diameter must be positive (got " + fmt(d) + ")");
  if (packing.size() == 0) throw InputError("container fit: the packing has no spheres");
  std::vector<Vec3> p(packing.size());
  for (std::size_t k = 0; k < p.size(); ++k) {
    if (!packing.centres[k].allFinite())
      throw InputError("container fit: centre " + std::to_string(k) + " is not finite");
    p[k] = packing.centres[k] / d;
  }

  ContainerFit f;
  f.requested = o.kind;
  f.diameter = d;
  f.spheres = p.size();
  Vec3 lo3 = p[0], hi3 = p[0], mean = Vec3::Zero();
  for (const auto& x : p) {
    lo3 = lo3.cwiseMin(x);
    hi3 = hi3.cwiseMax(x);
    mean += x;
  }
  mean /= static_cast<double>(p.size());
  if (!(hi3 - lo3).allFinite() || !mean.allFinite())
    throw InputError("container fit: the centres span more diameters than a double can hold (d = " + fmt(d) +
                     "); check the length unit and the file for corrupt values");
  const Vec2 lo = lo3.head<2>(), hi = hi3.head<2>();

  // Shape statistics, also when the kind is forced, so describe() can show how well it fits.
  CircleResult circ;
  if (p.size() >= 3) circ = fit_circle(p, 0.5 * (lo + hi), o);
  if (circ.circle.ok) {
    f.circle_rms = circ.rms;
    f.outer_points = circ.used;
    f.rectangle_rms = rectangle_rms(outer_shell(p, circ.circle.c, o.sectors), lo, hi);
  }

  ContainerKind kind;
  if (o.kind == ContainerChoice::Auto) {
    if (p.size() < 8 || !circ.circle.ok) {
      kind = ContainerKind::Box;
      f.reason = p.size() < 8 ? "fewer than 8 spheres: no shape can be told apart, box assumed"
                              : "centres on a line: no circle fits, box assumed";
    } else {
      const ContainerKind xy = f.circle_rms <= f.rectangle_rms ? ContainerKind::Cylinder : ContainerKind::Box;
      f.vertical_share = vertical_share(p, xy, circ.circle, lo, hi, lo3.z(), hi3.z(), o);
      if (f.vertical_share >= o.vertical_fraction) {
        kind = xy;
        f.reason = std::string(xy == ContainerKind::Cylinder ? "circle" : "rectangle") +
                   " fits the xy outline better and " + fmt(100 * f.vertical_share, 3) +
                   " % of the z slabs reach it: vertical walls";
      } else {
        kind = ContainerKind::Cluster;
        f.reason = "only " + fmt(100 * f.vertical_share, 3) + " % of the z slabs reach the xy outline (< " +
                   fmt(100 * o.vertical_fraction, 3) + " %): no vertical walls, free cluster";
      }
    }
  } else {
    kind = o.kind == ContainerChoice::Cylinder ? ContainerKind::Cylinder
           : o.kind == ContainerChoice::Box    ? ContainerKind::Box
                                               : ContainerKind::Cluster;
    f.reason = "forced by the options";
    if (kind == ContainerKind::Cylinder && !circ.circle.ok)
      throw InputError("container fit: no circle fits the xy outline of the " + std::to_string(p.size()) +
                       " centres (a cylinder needs at least 3 centres not on one line in xy, and no stray centre "
                       "far outside the bed); use a box or cluster container");
    if (circ.circle.ok) {
      const ContainerKind xy = kind == ContainerKind::Box ? ContainerKind::Box : ContainerKind::Cylinder;
      f.vertical_share = vertical_share(p, xy, circ.circle, lo, hi, lo3.z(), hi3.z(), o);
    }
  }
  f.kind = kind;

  if (kind == ContainerKind::Cluster) {
    f.centre = mean;
    double rmax = 0;
    for (const auto& x : p) rmax = std::max(rmax, (x - mean).norm());
    f.bounding_radius = rmax + 0.5;
    f.surface = fit_radial_surface(p, mean, f.bounding_radius, o);
    // Only a flat floor (a heap on a plate) is a separate boundary; otherwise the bottom is part
    // of the radial surface.
    SurfaceKind fk;
    double fz;
    HeightMap fm;
    fit_end(p, lo, hi, End::Bottom, o, fk, fz, fm, f.floor_flat_share);
    if (fk == SurfaceKind::Flat) {
      f.floor_kind = fk;
      f.floor_z = fz;
    }
    return f;
  }

  fit_end(p, lo, hi, End::Bottom, o, f.floor_kind, f.floor_z, f.floor_map, f.floor_flat_share);
  fit_end(p, lo, hi, End::Top, o, f.top_kind, f.top_z, f.top_map, f.top_flat_share);
  const double top_mean = f.top_kind == SurfaceKind::Flat ? f.top_z : f.top_map.mean();
  const double top_max = f.top_kind == SurfaceKind::Flat ? f.top_z : f.top_map.max();
  if (kind == ContainerKind::Cylinder) {
    f.outer_centre_radius = circ.circle.r;
    f.wall_radius = circ.circle.r + 0.5;
    f.centre = Vec3(circ.circle.c.x(), circ.circle.c.y(), 0.5 * (f.floor_z + top_mean));
  } else {
    f.box_lo = Vec3(lo.x() - 0.5, lo.y() - 0.5, f.floor_z);
    f.box_hi = Vec3(hi.x() + 0.5, hi.y() + 0.5, top_max);
    f.centre = Vec3(0.5 * (f.box_lo.x() + f.box_hi.x()), 0.5 * (f.box_lo.y() + f.box_hi.y()),
                    0.5 * (f.floor_z + top_mean));
  }
  return f;
}

std::vector<double> boundary_clearance(const Packing& packing, const ContainerFit& fit) {
  const double d = packing.nominal_diameter;
  if (!(d > 0) || std::abs(d - fit.diameter) > 1e-12 * std::abs(fit.diameter))
    throw InputError("boundary clearance: the container was fitted with d = " + fmt(fit.diameter, 6) +
                     " m but the packing has d = " + fmt(d, 6) + " m; refit the container");
  std::vector<double> c(packing.size());
  for (std::size_t k = 0; k < c.size(); ++k) c[k] = fit.clearance(packing.centres[k] / d);
  return c;
}

}  // namespace packrelax
