// `packrelax info`: what a packing looks like before any relaxation — size, container, region,
// diameters, neighbour distances and the overlaps created by giving every sphere the nominal
// diameter (the starting condition of the virtual-packing protocol, paper §IV).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli_common.hpp"
#include "commands.hpp"
#include "geometry/neighbors.hpp"

namespace packrelax::cli {
namespace {

nlohmann::json to_json(const Stats& s) {
  return {{"n", s.n}, {"min", s.min}, {"max", s.max}, {"mean", s.mean}, {"stddev", s.stddev}, {"median", s.median}};
}

std::string fmt(const char* f, double a) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, a);
  return buf;
}

std::string line(const char* label, const Stats& s) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%-30s min %.5f  median %.5f  mean %.5f  max %.5f  (sd %.5f)\n", label, s.min,
                s.median, s.mean, s.max, s.stddev);
  return buf;
}

// How the overlaps at the nominal diameter compare with tomography data. Beads of polydispersity S
// (sd/mean of the diameter) whose measured centres touch at their own diameters overlap at the mean
// diameter by S/sqrt(pi) on average and by up to ~3 S: 0.6-1.7 % d for the 1-3 % of real beads (paper
// Sec. II), ~5 % d at most. Far below (mean < 0.3 % d): centres of equal, ideal spheres, which leave
// the relaxation little trapped stress to release. Far above (mean > 3 % d or max > 10 % d): more
// than any bead spread explains; the nominal diameter is likely too large.
struct OverlapAssessment {
  std::string verdict;  // "below_tomography", "like_tomography", "above_tomography", "none"
  std::string text;
};

OverlapAssessment assess_overlaps(std::size_t pairs, const Stats& ov) {
  const std::string mean = fmt("%.2f", 100 * ov.mean), max = fmt("%.2f", 100 * ov.max);
  if (pairs == 0)
    return {"none", "no pair overlaps at the nominal diameter: the relaxation starts without trapped stress "
                    "(tomography of 1-3 % polydisperse beads gives mean overlaps of 0.6-1.7 % d)"};
  if (ov.mean > 0.03 || ov.max > 0.10)
    return {"above_tomography", "the overlaps at the nominal diameter (mean " + mean + " % d, max " + max +
                                    " % d) are far above what tomography of 1-3 % polydisperse beads gives (mean "
                                    "0.6-1.7 % d, max ~5 % d): is the nominal diameter (--diameter) too large?"};
  if (ov.mean < 0.003)
    return {"below_tomography", "mean overlap " + mean + " % d at the nominal diameter, far below the 0.6-1.7 % d "
                                    "of tomography of 1-3 % polydisperse beads: the centres look like those of "
                                    "equal spheres, and the relaxation releases little trapped stress"};
  return {"like_tomography", "mean overlap " + mean + " % d, max " + max +
                                 " % d at the nominal diameter, as tomography of 1-3 % polydisperse beads gives"};
}

struct InfoArgs {
  PackingInputOptions input;
  MaterialCliOptions material;
  RegionCliOptions region;
  bool json = false;
};

int run_info(const InfoArgs& a) {
  const Material material = make_material(a.material);
  LoadedPacking lp = load_packing(a.input, material, 1);
  Packing& p = lp.packing;
  const double d = p.nominal_diameter;
  const std::size_t n = p.size();

  Vec3 lo = p.centres[0], hi = p.centres[0];
  for (const auto& x : p.centres) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }

  const ContainerFit fit = fit_container(p, make_container_options(a.region));
  const RegionSummary region = select_region(p, fit, make_region_options(a.region));

  std::vector<double> nn = nearest_neighbor_distances(p.centres);
  for (double& x : nn) x /= d;
  const Stats nn_stats = n > 1 ? stats_of(nn) : Stats{};

  // Overlaps once every sphere has the nominal diameter: pairs closer than d.
  std::size_t overlapping_pairs = 0;
  std::vector<double> overlaps;
  std::vector<char> touched(n, 0);
  for (const auto& pr : find_pairs_within(p.centres, d)) {
    ++overlapping_pairs;
    overlaps.push_back((d - pr.distance) / d);
    touched[pr.i] = touched[pr.j] = 1;
  }
  const Stats ov = stats_of(overlaps);
  const double touched_fraction =
      static_cast<double>(std::count(touched.begin(), touched.end(), 1)) / static_cast<double>(n);

  const OverlapAssessment assessment = assess_overlaps(overlapping_pairs, ov);
  if (assessment.verdict == "above_tomography") warn(lp, a.input.path + ": " + assessment.text);

  Stats diam;
  if (p.has_radii()) {
    std::vector<double> dd;
    for (double r : p.radii) dd.push_back(2 * r / d);
    diam = stats_of(dd);
  }

  if (a.json) {
    nlohmann::json j;
    j["file"] = a.input.path;
    j["n"] = n;
    j["length_unit"] = a.input.length_unit;
    j["warnings"] = lp.warnings;
    j["nominal_diameter"] = {{"file_units", lp.file_diameter}, {"metres", d}, {"source", lp.diameter_source}};
    j["bounds_d"] = {{"lo", {lo.x() / d, lo.y() / d, lo.z() / d}}, {"hi", {hi.x() / d, hi.y() / d, hi.z() / d}}};
    if (p.has_radii()) j["measured_diameter_over_d"] = to_json(diam);
    j["container"] = container_json(fit);
    j["region"] = region_json(region);
    j["nearest_neighbour_distance_over_d"] = to_json(nn_stats);
    j["overlap_at_nominal_diameter"] = {{"pairs", overlapping_pairs},
                                        {"pairs_per_sphere", 2.0 * static_cast<double>(overlapping_pairs) /
                                                                 static_cast<double>(n)},
                                        {"spheres_overlapping_fraction", touched_fraction},
                                        {"overlap_over_d", to_json(ov)},
                                        {"assessment", assessment.verdict},
                                        {"assessment_text", assessment.text}};
    std::cout << j.dump(2) << "\n";
    return 0;
  }

  std::cout << "file                           " << a.input.path << "\n"
            << "spheres                        " << n << "\n"
            << "nominal diameter d             " << lp.file_diameter << " file units = " << fmt("%.6g", d)
            << " m (" << lp.diameter_source << ")\n";
  char buf[256];
  std::snprintf(buf, sizeof buf, "bounds of centres [d]          x %.3f .. %.3f  y %.3f .. %.3f  z %.3f .. %.3f\n",
                lo.x() / d, hi.x() / d, lo.y() / d, hi.y() / d, lo.z() / d, hi.z() / d);
  std::cout << buf;
  if (p.has_radii()) {
    std::cout << line("measured diameter / d", diam)
              << "polydispersity (sd/mean)       " << fmt("%.4f", diam.stddev / diam.mean) << "\n";
  } else {
    std::cout << "measured diameters             none in the file\n";
  }
  std::cout << "container\n" << fit.describe() << "\n";
  std::cout << "region\n" << region.describe() << "\n";
  if (n > 1) std::cout << line("nearest-neighbour distance / d", nn_stats);
  std::snprintf(buf, sizeof buf,
                "overlaps at nominal d          %zu pairs (%.3f per sphere), %.1f %% of spheres overlap\n",
                overlapping_pairs, 2.0 * static_cast<double>(overlapping_pairs) / static_cast<double>(n),
                100.0 * touched_fraction);
  std::cout << buf;
  if (overlapping_pairs) std::cout << line("overlap / d", ov);
  std::cout << "overlaps against tomography    " << assessment.text << "\n";
  return 0;
}

}  // namespace

Command add_info_command(CLI::App& app) {
  auto args = std::make_shared<InfoArgs>();
  CLI::App* cmd = app.add_subcommand("info", "Describe a packing: size, container, region, distances, overlaps");
  add_packing_options(*cmd, args->input);
  add_material_options(*cmd, args->material);
  add_region_options(*cmd, args->region);
  cmd->add_flag("--json", args->json, "Machine-readable JSON on stdout");
  return [args] { return run_info(*args); };
}

}  // namespace packrelax::cli
