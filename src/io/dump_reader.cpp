// LAMMPS / LIGGGHTS dump files (see reader.hpp for the accepted layout).
//
// Two passes: the first counts the frames (so that "the last frame" needs no buffering of a
// possibly huge file), the second parses only the chosen one.
#include <algorithm>
#include <array>
#include <cmath>

#include "io/reader_detail.hpp"

namespace packrelax::detail {
namespace {

bool is_item(std::string_view line, std::string_view name) {
  line = trim(line);
  if (!line.starts_with("ITEM:")) return false;
  return trim(line.substr(5)).starts_with(name);
}

struct Box {
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
  bool known = false;
  bool triclinic = false;
};

}  // namespace

Packing read_dump(const std::filesystem::path& path, const ReadOptions& options) {
  std::vector<std::size_t> frame_lines;
  {
    LineReader scan(path);
    while (scan.next_data_line()) {
      if (is_item(scan.line(), "TIMESTEP")) frame_lines.push_back(scan.line_number());
    }
    if (frame_lines.empty()) scan.fail_file("no 'ITEM: TIMESTEP' line: not a LAMMPS dump");
  }
  const auto nframes = static_cast<long long>(frame_lines.size());
  const long long frame = options.frame < 0 ? nframes + options.frame : options.frame;
  if (frame < 0 || frame >= nframes) {
    throw InputError(path.string() + ": frame " + std::to_string(options.frame) + " requested, the file has " +
                     std::to_string(nframes) + " frame(s) (0.." + std::to_string(nframes - 1) +
                     ", or negative counting from the end)");
  }

  LineReader in(path);
  while (in.next_data_line() && in.line_number() < frame_lines[static_cast<std::size_t>(frame)]) {
  }
  const std::string where = "frame " + std::to_string(frame) + ": ";
  auto next = [&](const char* what) {
    if (!in.next_data_line()) in.fail(where + "file ends before " + what);
  };
  std::vector<std::string_view> f;

  next("the timestep value");
  in.split(f);
  if (f.size() != 1 || !parse_int64(f[0])) in.fail(where + "expected one integer timestep");

  std::optional<std::int64_t> natoms;
  Box box;
  next("'ITEM: ATOMS'");
  while (!is_item(in.line(), "ATOMS")) {
    if (is_item(in.line(), "TIMESTEP")) in.fail(where + "next frame begins before 'ITEM: ATOMS'");
    if (is_item(in.line(), "NUMBER OF ATOMS")) {
      next("the number of atoms");
      in.split(f);
      const auto v = f.size() == 1 ? parse_int64(f[0]) : std::nullopt;
      if (!v || *v < 0) in.fail(where + "expected one non-negative integer (number of atoms)");
      natoms = v;
      next("'ITEM: ATOMS'");
    } else if (is_item(in.line(), "BOX BOUNDS")) {
      box.triclinic = in.line().find("xy") != std::string_view::npos;
      for (int a = 0; a < 3; ++a) {
        next("the three box-bounds lines");
        in.split(f);
        const std::size_t want = box.triclinic ? 3 : 2;
        if (f.size() != want) in.fail(where + "expected " + std::to_string(want) + " box-bounds numbers");
        const auto lo = parse_double(f[0]), hi = parse_double(f[1]);
        if (!lo || !hi || !std::isfinite(*lo) || !std::isfinite(*hi)) in.fail(where + "bad box bounds");
        box.lo[a] = *lo;
        box.hi[a] = *hi;
      }
      box.known = true;
      next("'ITEM: ATOMS'");
    } else {
      // Another section (TIME, UNITS, ...): skip its lines up to the next ITEM.
      do next("'ITEM: ATOMS'");
      while (!trim(in.line()).starts_with("ITEM:"));
    }
  }
  if (!natoms) in.fail(where + "'ITEM: ATOMS' before 'ITEM: NUMBER OF ATOMS'");

  // Column names follow "ITEM: ATOMS".
  const std::string header(trim(trim(in.line()).substr(5)).substr(5));
  std::vector<std::string_view> names;
  if (!split_fields(header, names)) in.fail(where + "more than " + std::to_string(kMaxFields) + " columns");
  std::vector<Column> cols;
  for (auto n : names) cols.push_back(column_from_name(n, ScaledNames::Accept).value_or(Column::Ignored));
  auto has = [&](Column c) { return std::count(cols.begin(), cols.end(), c); };
  for (Column c : {Column::Id, Column::Radius, Column::Diameter}) {
    if (has(c) > 1) in.fail(where + "column '" + column_name(c) + "' appears twice");
  }
  if (has(Column::Radius) && has(Column::Diameter)) in.fail(where + "both radius and diameter columns");
  // Per axis: true coordinates, or scaled ones mapped through the box.
  for (int a = 0; a < 3; ++a) {
    const Column plain = std::array{Column::X, Column::Y, Column::Z}[a];
    const Column sc = std::array{Column::Xs, Column::Ys, Column::Zs}[a];
    const std::string axis(1, static_cast<char>('x' + a));
    if (has(plain) + has(sc) == 0) in.fail(where + "no " + axis + " (or " + axis + "s) column in 'ITEM: ATOMS'");
    if (has(plain) + has(sc) > 1) in.fail(where + "more than one " + axis + " column");
    const bool scaled = has(sc) > 0;
    if (scaled && !box.known) in.fail(where + "scaled coordinates but no 'ITEM: BOX BOUNDS'");
    if (scaled && box.triclinic) in.fail(where + "scaled coordinates in a triclinic box are not supported");
  }

  RawSpheres raw;
  const auto n = static_cast<std::size_t>(*natoms);
  for (std::size_t k = 0; k < n; ++k) {
    if (!in.next_data_line()) {
      in.fail(where + "file ends after " + std::to_string(k) + " of " + std::to_string(n) + " atoms");
    }
    if (trim(in.line()).starts_with("ITEM:")) {
      in.fail(where + "'ITEM:' after " + std::to_string(k) + " of " + std::to_string(n) + " atoms");
    }
    in.split(f);
    if (f.size() != cols.size()) {
      in.fail("has " + std::to_string(f.size()) + " fields, 'ITEM: ATOMS' names " + std::to_string(cols.size()));
    }
    Vec3 x = Vec3::Zero();
    double r = 0;
    for (std::size_t c = 0; c < cols.size(); ++c) {
      if (cols[c] == Column::Ignored) continue;
      const std::string field = "field " + std::to_string(c + 1) + " (" + clip_input(names[c]) + ")";
      if (cols[c] == Column::Id) {
        const auto id = parse_int64(f[c]);
        if (!id) in.fail(field + ": " + quote_input(f[c]) + " is not an integer");
        raw.ids.push_back(*id);
        continue;
      }
      const auto v = parse_double(f[c]);
      if (!v) in.fail(field + ": " + quote_input(f[c]) + " is not a number");
      if (!std::isfinite(*v)) in.fail(field + ": " + quote_input(f[c]) + " is not finite");
      switch (cols[c]) {
        case Column::X: x.x() = *v; break;
        case Column::Y: x.y() = *v; break;
        case Column::Z: x.z() = *v; break;
        case Column::Xs: x.x() = box.lo.x() + *v * (box.hi.x() - box.lo.x()); break;
        case Column::Ys: x.y() = box.lo.y() + *v * (box.hi.y() - box.lo.y()); break;
        case Column::Zs: x.z() = box.lo.z() + *v * (box.hi.z() - box.lo.z()); break;
        case Column::Radius: r = *v; break;
        case Column::Diameter: r = 0.5 * *v; break;
        default: break;
      }
      if ((cols[c] == Column::Radius || cols[c] == Column::Diameter) && *v <= 0) {
        in.fail(field + ": " + quote_input(f[c]) + " must be > 0");
      }
    }
    raw.centres.push_back(x);
    if (has(Column::Radius) || has(Column::Diameter)) raw.radii.push_back(r);
    raw.lines.push_back(in.line_number());
  }
  return finish_packing(std::move(raw), in, options);
}

}  // namespace packrelax::detail
