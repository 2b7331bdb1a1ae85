#include "io/reader.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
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
  // Keep cell indices far inside int64 even for an absurd tolerance/extent ratio.
  tol = std::max(tol, 1e-15 * (hi - lo).maxCoeff());
  using Key = std::array<std::int64_t, 3>;
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      return static_cast<std::size_t>(k[0] * 73856093LL ^ k[1] * 19349663LL ^ k[2] * 83492791LL);
    }
  };
  std::unordered_multimap<Key, std::size_t, KeyHash> cells;
  cells.reserve(c.size());
  const double tol2 = tol * tol;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Vec3 q = (c[i] - lo) / tol;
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
double length_scale(const RawSpheres& raw) {
  if (!raw.radii.empty()) return 2.0 * median(raw.radii);
  Vec3 lo = raw.centres[0], hi = raw.centres[0];
  for (const auto& p : raw.centres) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return (hi - lo).maxCoeff() / std::cbrt(static_cast<double>(raw.centres.size()));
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
  const double scale = length_scale(raw);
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

Packing read_packing(const std::filesystem::path& path, const ReadOptions& options) {
  options.validate();
  const FileFormat format = options.format == FileFormat::Auto ? detect_format(path) : options.format;
  if (format == FileFormat::LammpsDump) {
    if (!options.columns.empty()) {
      throw InputError(path.string() + ": is a LAMMPS dump; --columns applies to text files only "
                                       "(a dump names its columns in 'ITEM: ATOMS')");
    }
    return detail::read_dump(path, options);
  }
  return detail::read_text(path, options);
}

}  // namespace packrelax
