#include "io/reader.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <unordered_map>

#include "io/csv.hpp"
#include "io/reader_detail.hpp"

namespace packrelax {
namespace detail {

double median(std::vector<double> v) {
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  if (v.size() % 2 == 1) return *mid;
  return 0.5 * (*mid + *std::max_element(v.begin(), mid));
}

const char* column_name(Column c) {
  switch (c) {
    case Column::Ignored: return "-";
    case Column::Id: return "id";
    case Column::X: return "x";
    case Column::Y: return "y";
    case Column::Z: return "z";
    case Column::Radius: return "r";
    case Column::Diameter: return "d";
    case Column::Xs: return "xs";
    case Column::Ys: return "ys";
    case Column::Zs: return "zs";
  }
  return "?";
}

namespace {

std::optional<Column> exact_name(const std::string& n, ScaledNames scaled) {
  static const std::unordered_map<std::string, Column> names = {
      {"id", Column::Id},       {"atom_id", Column::Id},    {"particle_id", Column::Id},
      {"index", Column::Id},    {"x", Column::X},           {"y", Column::Y},
      {"z", Column::Z},         {"xu", Column::X},          {"yu", Column::Y},
      {"zu", Column::Z},        {"r", Column::Radius},      {"radius", Column::Radius},
      {"rad", Column::Radius},  {"d", Column::Diameter},    {"diameter", Column::Diameter},
      {"diam", Column::Diameter}};
  static const std::unordered_map<std::string, Column> scaled_names = {
      {"xs", Column::Xs}, {"ys", Column::Ys}, {"zs", Column::Zs},
      {"xsu", Column::Xs}, {"ysu", Column::Ys}, {"zsu", Column::Zs}};
  if (auto it = names.find(n); it != names.end()) return it->second;
  if (scaled == ScaledNames::Accept) {
    if (auto it = scaled_names.find(n); it != scaled_names.end()) return it->second;
  }
  return std::nullopt;
}

}  // namespace

std::optional<Column> column_from_name(std::string_view name, ScaledNames scaled) {
  name = trim(name);
  if (name.size() >= 2 && (name.front() == '"' || name.front() == '\'') && name.back() == name.front()) {
    name = name.substr(1, name.size() - 2);
  }
  std::string n(name);
  std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return std::tolower(c); });
  if (auto c = exact_name(n, scaled)) return c;
  // "d_file", "x_mm": the part before the first '_' names the quantity.
  if (auto us = n.find('_'); us != std::string::npos && us > 0) return exact_name(n.substr(0, us), scaled);
  return std::nullopt;
}

namespace {

// The bulk of the packing, found by statistics that a few stray spheres cannot move: per axis the
// median m and the median absolute deviation (MAD) of the centres. The bulk box is m ± 3 MAD,
// which covers the whole of a uniformly filled box, cylinder or ball (their extremes lie within
// 2 to 3 MAD of the median).
struct Bulk {
  Vec3 mid = Vec3::Zero();
  Vec3 half = Vec3::Zero();  // half-widths of the bulk box (3 MAD)
  double size = 0;           // largest width of the bulk box
  double spacing = 0;        // (bulk box volume / spheres in it)^(1/dims) over the dims it spans; 0 if none
};

Bulk find_bulk(const std::vector<Vec3>& c) {
  Bulk b;
  std::vector<double> v(c.size());
  for (int a = 0; a < 3; ++a) {
    for (std::size_t k = 0; k < c.size(); ++k) v[k] = c[k][a];
    b.mid[a] = median(v);
    for (std::size_t k = 0; k < c.size(); ++k) v[k] = std::abs(c[k][a] - b.mid[a]);
    b.half[a] = 3.0 * median(v);
  }
  b.size = 2.0 * b.half.maxCoeff();
  if (!(b.size > 0) || !std::isfinite(b.size)) return b;
  std::size_t inside = 0;
  for (const auto& x : c) inside += ((x - b.mid).cwiseAbs().array() <= b.half.array()).all() ? 1 : 0;
  double volume = 1.0;
  int dims = 0;
  for (int a = 0; a < 3; ++a) {
    if (b.half[a] > 1e-9 * b.half.maxCoeff()) {
      volume *= 2.0 * b.half[a];
      ++dims;
    }
  }
  b.spacing = std::pow(volume / static_cast<double>(std::max<std::size_t>(inside, 1)), 1.0 / dims);
  return b;
}

// A number for a message: 4 significant digits.
std::string short_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

// How far (largest per-axis excess) a centre lies outside the bulk box.
double beyond_bulk(const Bulk& b, const Vec3& x) {
  return ((x - b.mid).cwiseAbs() - b.half).cwiseMax(0.0).maxCoeff();
}

// Far outliers (see reader.hpp): centres farther outside the bulk box than both
// kOutlierSpacings typical spacings and kOutlierSizes times the bulk's own size. A stray sphere
// that far is a reconstruction artefact or a corrupt line, and it would stretch every grid sized
// by the bounding box (container columns, neighbour cells) by orders of magnitude.
constexpr std::size_t kOutlierMinSpheres = 20;
constexpr double kOutlierSpacings = 100.0;
constexpr double kOutlierSizes = 2.0;
constexpr std::size_t kOutliersListed = 10;

void check_outliers(const RawSpheres& raw, const Bulk& bulk, const LineReader& in) {
  const std::size_t n = raw.centres.size();
  if (n < kOutlierMinSpheres || !(bulk.spacing > 0) || !std::isfinite(bulk.spacing)) return;
  const double limit = std::max(kOutlierSpacings * bulk.spacing, kOutlierSizes * bulk.size);
  std::vector<std::size_t> far;
  for (std::size_t k = 0; k < n; ++k) {
    if (!(beyond_bulk(bulk, raw.centres[k]) <= limit)) far.push_back(k);
  }
  if (far.empty()) return;
  std::string list;
  for (std::size_t m = 0; m < std::min(far.size(), kOutliersListed); ++m) {
    const std::size_t k = far[m];
    const Vec3& x = raw.centres[k];
    const auto id = raw.ids.empty() ? static_cast<std::int64_t>(k + 1) : raw.ids[k];
    list += std::string(m ? "; " : "") + "id " + std::to_string(id) + " at line " + std::to_string(raw.lines[k]) +
            " (" + short_number(x.x()) + ", " + short_number(x.y()) + ", " + short_number(x.z()) + ")";
  }
  if (far.size() > kOutliersListed) list += "; and " + std::to_string(far.size() - kOutliersListed) + " more";
  in.fail_at(raw.lines[far[0]],
             std::to_string(far.size()) + " of " + std::to_string(n) + " sphere centres " +
                 (far.size() == 1 ? "lies" : "lie") + " far outside the bulk of the packing: " + list + ". " +
                 (far.size() == 1 ? "It is" : "They are") + " more than " + short_number(limit) +
                 " file units (over " + short_number(kOutlierSpacings) + " typical spacings of " +
                 short_number(bulk.spacing) + ", and " + short_number(kOutlierSizes) +
                 " x the bulk's size) outside the box holding its central spheres: stray spheres (tomography "
                 "artefacts) or corrupt lines? Remove them from the file");
}

// Coincident centres in O(n): hash every centre into cubic cells of edge `tol`; a pair closer than
// tol lies in the same or an adjacent cell. Returns the first such pair (in file order of the
// second sphere), if any.
std::optional<std::pair<std::size_t, std::size_t>> find_coincident(const std::vector<Vec3>& c, double tol) {
  if (c.size() < 2) return std::nullopt;
  Vec3 lo = c[0], hi = c[0];
  for (const auto& p : c) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  // Cells of edge ≥ tol; no smaller than 1e-15 x the extent, so that cell indices stay far inside
  // int64 even for an absurd tolerance/extent ratio (the distance test still uses tol).
  const double edge = std::max(tol, 1e-15 * (hi - lo).maxCoeff());
  using Key = std::array<std::int64_t, 3>;
  struct KeyHash {
    // Unsigned arithmetic: wraps modulo 2^64 where signed products of large cell indices would
    // overflow.
    std::size_t operator()(const Key& k) const {
      const auto u = [](std::int64_t v) { return static_cast<std::uint64_t>(v); };
      return static_cast<std::size_t>((u(k[0]) * 73856093u) ^ (u(k[1]) * 19349663u) ^ (u(k[2]) * 83492791u));
    }
  };
  std::unordered_multimap<Key, std::size_t, KeyHash> cells;
  cells.reserve(c.size());
  const double tol2 = tol * tol;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Vec3 q = (c[i] - lo) / edge;
    const Key k{static_cast<std::int64_t>(std::floor(q.x())), static_cast<std::int64_t>(std::floor(q.y())),
                static_cast<std::int64_t>(std::floor(q.z()))};
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          auto [b, e] = cells.equal_range(Key{k[0] + dx, k[1] + dy, k[2] + dz});
          for (auto it = b; it != e; ++it) {
            if ((c[it->second] - c[i]).squaredNorm() <= tol2) return std::pair{it->second, i};
          }
        }
    cells.emplace(k, i);
  }
  return std::nullopt;
}

// The length the coincidence tolerance is relative to (see reader.hpp).
double length_scale(const RawSpheres& raw, const Bulk& bulk) {
  if (!raw.radii.empty()) return 2.0 * median(raw.radii);
  if (bulk.spacing > 0 && std::isfinite(bulk.spacing)) return bulk.spacing;
  Vec3 lo = raw.centres[0], hi = raw.centres[0];
  for (const auto& p : raw.centres) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return (hi - lo).maxCoeff() / std::cbrt(static_cast<double>(raw.centres.size()));
}

// The centres' extent must be a finite double, or no distance between them means anything.
void check_extent(const RawSpheres& raw, const LineReader& in) {
  Vec3 lo = raw.centres[0], hi = raw.centres[0];
  for (const auto& p : raw.centres) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(hi[a] - lo[a])) {
      in.fail_file(std::string("the centres' ") + static_cast<char>('x' + a) + " spans " + format_double(lo[a]) +
                   " .. " + format_double(hi[a]) + ", beyond the range of a double: corrupt values?");
    }
  }
}

}  // namespace

Packing finish_packing(RawSpheres raw, const LineReader& in, const ReadOptions& options) {
  const std::size_t n = raw.centres.size();
  if (n == 0) in.fail_file("no spheres in the file (empty or only comments/header)");
  if (n < options.min_spheres) {
    in.fail_file(std::to_string(n) + " spheres, fewer than the " + std::to_string(options.min_spheres) +
                 " required");
  }
  if (!raw.ids.empty()) {
    std::unordered_map<std::int64_t, std::size_t> first;
    first.reserve(n);
    for (std::size_t k = 0; k < n; ++k) {
      auto [it, inserted] = first.emplace(raw.ids[k], k);
      if (!inserted) {
        in.fail_at(raw.lines[k], "duplicate id " + std::to_string(raw.ids[k]) + " (first at line " +
                                     std::to_string(raw.lines[it->second]) + ")");
      }
    }
  }
  const Bulk bulk = find_bulk(raw.centres);
  check_outliers(raw, bulk, in);
  check_extent(raw, in);
  const double scale = length_scale(raw, bulk);
  // All centres identical gives scale 0: then only exactly equal centres count, which they are.
  const double tol = scale > 0 ? 1e-9 * scale : std::numeric_limits<double>::min();
  if (auto pair = find_coincident(raw.centres, tol)) {
    in.fail_at(raw.lines[pair->second], "sphere centre coincides with the one at line " +
                                            std::to_string(raw.lines[pair->first]) + " (distance " +
                                            format_double((raw.centres[pair->first] - raw.centres[pair->second]).norm()) +
                                            " < 1e-9 x length scale)");
  }
  Packing p;
  if (raw.ids.empty()) {
    p.ids.resize(n);
    for (std::size_t k = 0; k < n; ++k) p.ids[k] = static_cast<std::int64_t>(k + 1);
  } else {
    p.ids = std::move(raw.ids);
  }
  p.centres = std::move(raw.centres);
  p.radii = std::move(raw.radii);
  p.source = in.path().string();
  return p;
}

}  // namespace detail

void ReadOptions::validate() const {
  if (min_spheres == 0) throw InputError("read options: min_spheres must be at least 1");
}

FileFormat parse_file_format(std::string_view name) {
  if (name == "auto") return FileFormat::Auto;
  if (name == "text") return FileFormat::Text;
  if (name == "dump") return FileFormat::LammpsDump;
  throw InputError("unknown file format '" + std::string(name) + "' (choices: auto, text, dump)");
}

FileFormat detect_format(const std::filesystem::path& path) {
  LineReader in(path);
  // A dump has no comments, so the first data line is its first non-blank line.
  if (in.next_data_line() && trim(in.line()).starts_with("ITEM:")) return FileFormat::LammpsDump;
  return FileFormat::Text;
}

Packing read_packing(const std::filesystem::path& path, const ReadOptions& options,
                     std::vector<std::string>* warnings) {
  options.validate();
  std::vector<std::string> ignored_warnings;
  std::vector<std::string>& w = warnings ? *warnings : ignored_warnings;
  const FileFormat format = options.format == FileFormat::Auto ? detect_format(path) : options.format;
  if (format == FileFormat::LammpsDump) {
    if (!options.columns.empty()) {
      throw InputError(path.string() + ": is a LAMMPS dump; --columns applies to text files only "
                                       "(a dump names its columns in 'ITEM: ATOMS')");
    }
    return detail::read_dump(path, options);
  }
  return detail::read_text(path, options, w);
}

}  // namespace packrelax
