#pragma once
// Region selection: which spheres the relaxation moves (Mobile) and which it holds (Fixed).
//
// Lengths are in units of the nominal diameter d, in the packing's coordinate frame (x/d), unless
// `origin` is ContainerCentre, in which case explicit-region coordinates are offsets from
// ContainerFit::centre (also in d). A file read with `--length-unit d` therefore takes region
// coordinates exactly as they appear in the file; a caller holding lengths in other units divides
// them by d first.
//
//  * Shell (default; paper §IV "4 sphere-diameters away from the sample boundaries"): mobile iff
//    the clearance of the centre — its distance to the nearest boundary of the fitted container
//    (side wall, floor, free top surface, or a cluster's radial surface; see container.hpp) — is
//    at least `shell`. The outermost centres have clearance ≈ 1/2, so shell = 4 fixes every
//    sphere whose centre lies within 4 d of the wall.
//  * Box: mobile iff lo ≤ x ≤ hi componentwise.
//  * Cylinder: vertical axis through (centre.x, centre.y); mobile iff the horizontal distance to
//    the axis is ≤ radius and z_lo ≤ z ≤ z_hi.
//  * Sphere: mobile iff |x − centre| ≤ radius.
//  * MobileCount: the `mobile_count` spheres nearest (Euclidean) to ContainerFit::centre — the
//    centroid of a cluster; for a bed the axis / box middle at half the bed height. Ties are broken
//    by index, so the choice is deterministic. This ignores walls: RegionSummary reports the
//    smallest clearance among the mobile spheres so the caller can warn when the set reaches the
//    outer layer (a mobile sphere with no fixed neighbour between it and a wall can escape).
#include <cstddef>
#include <cstdint>
#include <string>

#include "geometry/container.hpp"
#include "model/packing.hpp"
#include "model/types.hpp"

namespace packrelax {

enum class RegionKind : std::uint8_t { Shell, Box, Cylinder, Sphere, MobileCount };
enum class RegionOrigin : std::uint8_t { Absolute, ContainerCentre };

const char* to_string(RegionKind k);
// "shell", "box", "cylinder", "sphere", "mobile-count"; throws InputError listing the choices.
RegionKind parse_region_kind(const std::string& name);

struct RegionOptions {
  RegionKind kind = RegionKind::Shell;
  RegionOrigin origin = RegionOrigin::Absolute;  // frame of box_lo/box_hi/centre/z_lo/z_hi
  double shell = 4.0;             // Shell: minimum clearance of a mobile centre [d] (> 0)
  Vec3 box_lo = Vec3::Zero();     // Box corners [d]
  Vec3 box_hi = Vec3::Zero();
  Vec3 centre = Vec3::Zero();     // Cylinder axis point (x, y; z ignored) or Sphere centre [d]
  double radius = 0.0;            // Cylinder / Sphere radius [d]
  double z_lo = -1e300, z_hi = 1e300;  // Cylinder height range [d]; unbounded by default
  std::size_t mobile_count = 0;   // MobileCount: N ≥ 1

  // Checks only the fields the chosen kind uses; throws InputError naming them.
  void validate() const;
  // One line, e.g. "shell 4 d inside the container" or "sphere r = 8 d about (0, 0, 9) d".
  std::string describe() const;
};

struct RegionSummary {
  RegionKind kind = RegionKind::Shell;
  std::string region;             // RegionOptions::describe()
  std::size_t total = 0, mobile = 0, fixed = 0;
  double min_mobile_clearance = 0;  // smallest container clearance of a mobile centre [d]
  double max_clearance = 0;         // deepest centre in the container [d]
  std::string describe() const;
};

// Fills packing.mobility (one entry per sphere) and returns the counts. `fit` must come from
// fit_container on the same packing (same d). Throws InputError, leaving packing.mobility
// untouched, when the options are invalid, when the region selects no sphere (the message says
// how many spheres there are and what would select some: the deepest clearance for a shell, the
// extent of the centres for an explicit region), or when mobile_count exceeds the sphere count.
RegionSummary select_region(Packing& packing, const ContainerFit& fit, const RegionOptions& options);

}  // namespace packrelax
