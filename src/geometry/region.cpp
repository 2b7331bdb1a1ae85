#include "geometry/region.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <vector>

namespace packrelax {
namespace {

std::string fmt(double v, int prec = 4) {
  std::ostringstream os;
  os.precision(prec);
  os << v;
  return os.str();
}

std::string fmt(const Vec3& v) {
  std::ostringstream os;
  os.precision(4);
  os << '(' << v.x() << ", " << v.y() << ", " << v.z() << ')';
  return os.str();
}

bool finite(const Vec3& v) { return v.allFinite(); }

}  // namespace

const char* to_string(RegionKind k) {
  switch (k) {
    case RegionKind::Shell: return "shell";
    case RegionKind::Box: return "box";
    case RegionKind::Cylinder: return "cylinder";
    case RegionKind::Sphere: return "sphere";
    case RegionKind::MobileCount: return "mobile-count";
  }
  return "?";
}

RegionKind parse_region_kind(const std::string& name) {
  if (name == "shell") return RegionKind::Shell;
  if (name == "box") return RegionKind::Box;
  if (name == "cylinder") return RegionKind::Cylinder;
  if (name == "sphere") return RegionKind::Sphere;
  if (name == "mobile-count") return RegionKind::MobileCount;
  throw InputError("unknown region '" + name + "': choose shell, box, cylinder, sphere or mobile-count");
}

void RegionOptions::validate() const {
  switch (kind) {
    case RegionKind::Shell:
      if (!(std::isfinite(shell) && shell > 0))
        throw InputError("region: the shell thickness must be a positive number of diameters (got " + fmt(shell) +
                         ")");
      break;
    case RegionKind::Box:
      if (!finite(box_lo) || !finite(box_hi))
        throw InputError("region: the box corners must be finite");
      if (!(box_lo.array() < box_hi.array()).all())
        throw InputError("region: the box needs lo < hi in x, y and z (got lo " + fmt(box_lo) + ", hi " +
                         fmt(box_hi) + ")");
      break;
    case RegionKind::Cylinder:
      if (!finite(centre)) throw InputError("region: the cylinder axis point must be finite");
      if (!(std::isfinite(radius) && radius > 0))
        throw InputError("region: the cylinder radius must be positive (got " + fmt(radius) + ")");
      if (std::isnan(z_lo) || std::isnan(z_hi) || !(z_lo < z_hi))
        throw InputError("region: the cylinder needs z_lo < z_hi (got " + fmt(z_lo) + ", " + fmt(z_hi) + ")");
      break;
    case RegionKind::Sphere:
      if (!finite(centre)) throw InputError("region: the sphere centre must be finite");
      if (!(std::isfinite(radius) && radius > 0))
        throw InputError("region: the sphere radius must be positive (got " + fmt(radius) + ")");
      break;
    case RegionKind::MobileCount:
      if (mobile_count == 0) throw InputError("region: the mobile count must be at least 1");
      break;
  }
}

std::string RegionOptions::describe() const {
  const std::string about = origin == RegionOrigin::ContainerCentre ? " relative to the container centre" : "";
  switch (kind) {
    case RegionKind::Shell: return "shell: centres at least " + fmt(shell) + " d inside the container";
    case RegionKind::Box: return "box " + fmt(box_lo) + " .. " + fmt(box_hi) + " d" + about;
    case RegionKind::Cylinder: {
      std::string s = "vertical cylinder r = " + fmt(radius) + " d about (x, y) = (" + fmt(centre.x()) + ", " +
                      fmt(centre.y()) + ") d";
      if (z_lo > -1e299 || z_hi < 1e299) s += ", z in [" + fmt(z_lo) + ", " + fmt(z_hi) + "] d";
      return s + about;
    }
    case RegionKind::Sphere: return "sphere r = " + fmt(radius) + " d about " + fmt(centre) + " d" + about;
    case RegionKind::MobileCount:
      return "the " + std::to_string(mobile_count) + " spheres nearest the container centre";
  }
  return "?";
}

std::string RegionSummary::describe() const {
  std::ostringstream os;
  os << "region: " << region << "\n  " << mobile << " mobile, " << fixed << " fixed of " << total
     << " spheres; smallest clearance of a mobile centre " << fmt(min_mobile_clearance)
     << " d (deepest centre " << fmt(max_clearance) << " d)";
  return os.str();
}

RegionSummary select_region(Packing& packing, const ContainerFit& fit, const RegionOptions& o) {
  o.validate();
  const std::size_t n = packing.size();
  if (n == 0) throw InputError("region: the packing has no spheres");
  const std::vector<double> clear = boundary_clearance(packing, fit);  // checks d as well
  const double d = packing.nominal_diameter;
  std::vector<Vec3> x(n);
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (std::size_t k = 0; k < n; ++k) {
    x[k] = packing.centres[k] / d;
    lo = lo.cwiseMin(x[k]);
    hi = hi.cwiseMax(x[k]);
  }
  const Vec3 shift = o.origin == RegionOrigin::ContainerCentre ? fit.centre : Vec3::Zero();
  const std::string span = "the " + std::to_string(n) + " centres span " + fmt(lo) + " .. " + fmt(hi) + " d" +
                           (o.origin == RegionOrigin::ContainerCentre
                                ? " (the container centre is " + fmt(fit.centre) + " d)"
                                : std::string());

  std::vector<Mobility> mob(n, Mobility::Fixed);
  switch (o.kind) {
    case RegionKind::Shell:
      for (std::size_t k = 0; k < n; ++k)
        if (clear[k] >= o.shell) mob[k] = Mobility::Mobile;
      break;
    case RegionKind::Box: {
      const Vec3 blo = o.box_lo + shift, bhi = o.box_hi + shift;
      for (std::size_t k = 0; k < n; ++k)
        if ((x[k].array() >= blo.array()).all() && (x[k].array() <= bhi.array()).all()) mob[k] = Mobility::Mobile;
      break;
    }
    case RegionKind::Cylinder: {
      const Vec3 c = o.centre + shift;
      const double zl = o.z_lo + shift.z(), zh = o.z_hi + shift.z();
      for (std::size_t k = 0; k < n; ++k)
        if ((x[k].head<2>() - c.head<2>()).norm() <= o.radius && x[k].z() >= zl && x[k].z() <= zh)
          mob[k] = Mobility::Mobile;
      break;
    }
    case RegionKind::Sphere: {
      const Vec3 c = o.centre + shift;
      for (std::size_t k = 0; k < n; ++k)
        if ((x[k] - c).norm() <= o.radius) mob[k] = Mobility::Mobile;
      break;
    }
    case RegionKind::MobileCount: {
      if (o.mobile_count > n)
        throw InputError("region: " + std::to_string(o.mobile_count) + " mobile spheres asked for, but the packing has only " +
                         std::to_string(n) + "; ask for at most " + std::to_string(n) +
                         " (and fewer than that, or nothing holds the mobile spheres in place)");
      std::vector<double> dist(n);
      for (std::size_t k = 0; k < n; ++k) dist[k] = (x[k] - fit.centre).norm();
      std::vector<std::size_t> idx(n);
      std::iota(idx.begin(), idx.end(), std::size_t{0});
      const auto nth = idx.begin() + static_cast<std::ptrdiff_t>(o.mobile_count);
      std::partial_sort(idx.begin(), nth, idx.end(), [&](std::size_t a, std::size_t b) {
        return dist[a] != dist[b] ? dist[a] < dist[b] : a < b;
      });
      for (auto it = idx.begin(); it != nth; ++it) mob[*it] = Mobility::Mobile;
      break;
    }
  }

  RegionSummary s;
  s.kind = o.kind;
  s.region = o.describe();
  s.total = n;
  s.mobile = static_cast<std::size_t>(std::count(mob.begin(), mob.end(), Mobility::Mobile));
  s.fixed = n - s.mobile;
  s.max_clearance = *std::max_element(clear.begin(), clear.end());
  if (s.mobile == 0) {
    if (o.kind == RegionKind::Shell)
      throw InputError("region: a shell of " + fmt(o.shell) + " d leaves no mobile sphere among the " +
                       std::to_string(n) + " spheres: the deepest centre is only " + fmt(s.max_clearance) +
                       " d inside the " + to_string(fit.kind) + "; use a shell thinner than " +
                       fmt(s.max_clearance) + " d");
    throw InputError("region: the " + o.describe() + " contains none of the spheres; " + span);
  }
  s.min_mobile_clearance = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < n; ++k)
    if (mob[k] == Mobility::Mobile) s.min_mobile_clearance = std::min(s.min_mobile_clearance, clear[k]);
  packing.mobility = std::move(mob);
  return s;
}

}  // namespace packrelax
