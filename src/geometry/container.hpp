#pragma once
// Container fit: what holds the packing (a vertical cylinder, an axis-aligned box, or nothing at
// all — a free cluster), where its floor is and where the free top surface of the bed lies.
//
// Every length in this header is in units of the nominal diameter d (coordinates are x/d in the
// packing's own frame); `ContainerFit::diameter` keeps d [m] to convert back.
//
// The boundary is always the surface *touched* by the outermost spheres, i.e. the outermost
// centres pushed out by d/2. A rigid wall is touched by many spheres, so this recovers the wall;
// for a free surface or a cut it is the envelope of the outer spheres.
//
// Algorithms (all on the centres, scaled by 1/d):
//  * Outer shell in xy: the plane is divided into `sectors` equal angular sectors about a
//    provisional axis; each sector keeps its centre of largest radial distance.
//  * Cylinder: Kasa (algebraic) circle fit — least squares of x² + y² + Dx + Ey + F = 0 — to the
//    outer-shell points, re-binned about the new axis and refitted until the axis stops moving;
//    sectors whose outermost centre lies more than `outlier_depth` inside the circle (sparse
//    sectors, or no sphere touching the wall there) are dropped before the last fit.
//    Outer-centre radius ρ = fitted radius; wall radius R = ρ + 1/2.
//  * Box: walls at the extreme centres ± 1/2 in x and y (no rotation: the box is axis-aligned).
//  * Cluster: centre = centroid of the centres; outer surface = radial "free surface": the
//    directions about the centre are cut into equal-area sectors (uniform in cos θ and φ, sized so
//    one sector covers ≈ `cluster_sector_area` d² at the cluster's radius); the surface in a
//    sector lies at (largest centre distance in that sector) + 1/2. Empty sectors take the median.
//    Chosen over a bounding sphere because it follows a non-spherical cluster; the bounding
//    sphere radius is reported too.
//  * Floor and top (cylinder and box): the xy bounding rectangle is cut into square columns of
//    edge `column_width`; each column keeps its lowest and its highest centre. A surface is Flat
//    (a floor, or a lid) when at least `flat_fraction` of the occupied columns have their extreme
//    centre within `flat_tolerance` of the global extreme — a flat wall orders a full layer of
//    touching spheres, whereas a free surface or a cut does not. A Flat surface is the plane at
//    (median of the centres within `flat_tolerance` of the extreme) ∓ 1/2; a Rough one is the
//    column height function (lowest centre − 1/2 per column below, highest centre + 1/2 above),
//    i.e. the free top surface of the bed. A cluster has no top; its floor is reported only when
//    Flat (a heap on a plate), otherwise its bottom is part of the radial surface.
//
// Auto-detection (ContainerChoice::Auto):
//  1. Fit both a circle (as above) and the bounding rectangle to the xy outer shell; the xy model
//     is the one with the smaller rms distance of the outer-shell points to its outline.
//  2. Walls are vertical if the outline holds at every height: the z range is cut into slabs of
//     `slab_thickness`; a slab (with ≥ 3 centres) "reaches the wall" when its own outermost centres
//     lie within `wall_reach` of the global outline (circle: ρ − max r; box: mean of the four
//     side deficits). If at least `vertical_fraction` of the slabs reach it, the packing is in a
//     Cylinder or Box (the xy model); otherwise it is a wall-less Cluster (a ball's slabs shrink
//     towards its poles). Fewer than 8 spheres: Box, since no shape can be told apart.
#include <cstdint>
#include <string>
#include <vector>

#include "model/packing.hpp"
#include "model/types.hpp"

namespace packrelax {

enum class ContainerKind : std::uint8_t { Cylinder, Box, Cluster };
// What the user asked for: detect, or force one kind.
enum class ContainerChoice : std::uint8_t { Auto, Cylinder, Box, Cluster };
// Floor / top of a bed. None: not a boundary of this container (the top of a cluster).
enum class SurfaceKind : std::uint8_t { None, Flat, Rough };

const char* to_string(ContainerKind k);
const char* to_string(ContainerChoice c);
const char* to_string(SurfaceKind k);
// "auto", "cylinder", "box", "cluster" (case-sensitive); throws InputError listing the choices.
ContainerChoice parse_container_choice(const std::string& name);

struct ContainerOptions {
  ContainerChoice kind = ContainerChoice::Auto;
  int sectors = 72;                  // angular sectors for the xy outer shell (≥ 8)
  double outlier_depth = 0.5;        // [d] sector maxima this far inside the circle are dropped
  double slab_thickness = 1.0;       // [d] slabs of the vertical-wall test
  double wall_reach = 0.35;          // [d] a slab reaches the wall within this deficit
  double vertical_fraction = 0.6;    // share of slabs that must reach the wall
  double column_width = 2.0;         // [d] columns of the floor/top height functions
  double flat_tolerance = 0.1;       // [d] band above the lowest / below the highest centre
  double flat_fraction = 0.5;        // share of columns with their extreme in that band
  double cluster_sector_area = 4.0;  // [d²] area of one radial-surface sector at the surface

  // Throws InputError naming the offending field.
  void validate() const;
};

// A function z(x, y) sampled on square columns; queries outside the grid use the nearest column.
struct HeightMap {
  double x0 = 0, y0 = 0, cell = 1;  // lower-left corner and column edge [d]
  int nx = 0, ny = 0;
  std::vector<double> z;            // nx*ny, row-major in y ([iy*nx + ix]) [d]
  bool empty() const { return z.empty(); }
  double at(double x, double y) const;
  double min() const;
  double max() const;
  double mean() const;
};

// Outer surface of a cluster as a radius per direction sector about `centre`.
struct RadialSurface {
  Vec3 centre = Vec3::Zero();      // [d]
  int n_cos = 0, n_phi = 0;        // sectors uniform in cos θ ∈ [−1, 1] and φ ∈ [−π, π)
  std::vector<double> radius;      // surface radius per sector [d] (outermost centre + 1/2)
  bool empty() const { return radius.empty(); }
  double at(const Vec3& direction) const;  // direction need not be normalised; 0 → mean radius
};

struct ContainerFit {
  ContainerKind kind = ContainerKind::Box;
  ContainerChoice requested = ContainerChoice::Auto;
  double diameter = 0;          // d [m]; every other length here is in units of d
  std::size_t spheres = 0;

  // Centre of the container: axis (cylinder) or middle (box) in xy, and half-way between the
  // floor and the mean top height in z; the centroid of the centres for a cluster.
  Vec3 centre = Vec3::Zero();

  // Cylinder (vertical axis through centre.x(), centre.y()).
  double wall_radius = 0;          // R
  double outer_centre_radius = 0;  // ρ = R − 1/2
  // Box: side walls (x, y); lo.z / hi.z repeat the floor plane and the highest top.
  Vec3 box_lo = Vec3::Zero(), box_hi = Vec3::Zero();
  // Cluster.
  RadialSurface surface;
  double bounding_radius = 0;      // largest centre distance from the centroid + 1/2

  // Floor and top surface (boundaries of a bed; see the header comment).
  SurfaceKind floor_kind = SurfaceKind::None;
  double floor_z = 0;              // Flat: the floor plane; Rough: min of floor_map
  HeightMap floor_map;             // Rough only
  SurfaceKind top_kind = SurfaceKind::None;
  double top_z = 0;                // Flat: the lid plane; Rough: mean of top_map
  HeightMap top_map;               // Rough only
  double floor_flat_share = 0, top_flat_share = 0;  // the statistics behind Flat / Rough

  // Detection statistics (always computed when there are ≥ 8 spheres).
  double circle_rms = 0;           // rms distance of the xy outer shell to the fitted circle
  double rectangle_rms = 0;        // ... to the bounding rectangle
  double vertical_share = 0;       // share of z slabs whose outermost centres reach the outline
  int outer_points = 0;            // sector maxima used in the last circle fit
  std::string reason;              // one line: why this kind

  // Distance [d] from a point (in d units) to the nearest boundary of the container: side wall,
  // floor, top surface, or the cluster's radial surface. Positive inside; an outermost centre has
  // clearance ≈ 1/2.
  double clearance(const Vec3& x) const;
  // Multi-line human-readable summary, lengths in d.
  std::string describe() const;
};

// Fits the container of `packing` (centres and nominal_diameter are used; radii are not).
// Throws InputError when the packing is empty, d is not positive, the options are invalid, or a
// forced kind cannot be fitted (a cylinder needs ≥ 3 centres not on one line, and no stray centre
// so far away that it dominates the circle fit). Grids (columns, slabs, sectors) have at most 2^20
// bins; past that (a stray centre far away) their bins are widened, so the fit ends in time
// proportional to the packing, whatever its bounding box.
ContainerFit fit_container(const Packing& packing, const ContainerOptions& options = {});

// Clearance of every sphere of `packing` [d] (see ContainerFit::clearance).
std::vector<double> boundary_clearance(const Packing& packing, const ContainerFit& fit);

}  // namespace packrelax
