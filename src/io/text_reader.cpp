// Text / CSV sphere lists: the layout rules and per-line checks documented in reader.hpp.
#include <algorithm>
#include <cctype>
#include <cmath>

#include "io/reader_detail.hpp"

namespace packrelax::detail {
namespace {

enum class UnknownNames : std::uint8_t { Ignore, Reject };

struct Layout {
  std::vector<Column> columns;
  std::string origin;  // where the layout came from, for messages
  // Four unnamed columns: id x y z only if the first field is an integer on every line.
  bool id_must_be_integer_everywhere = false;
};

std::string describe(const std::vector<Column>& cols) {
  std::string s;
  for (auto c : cols) {
    if (!s.empty()) s += ' ';
    s += column_name(c);
  }
  return s;
}

// Empty when the layout is usable; otherwise what is wrong with it.
std::string layout_problem(const std::vector<Column>& cols) {
  auto count = [&](Column c) { return std::count(cols.begin(), cols.end(), c); };
  for (Column c : {Column::X, Column::Y, Column::Z}) {
    if (count(c) == 0) return std::string("no ") + column_name(c) + " column";
  }
  for (Column c : {Column::Id, Column::X, Column::Y, Column::Z, Column::Radius, Column::Diameter}) {
    if (count(c) > 1) return std::string("column ") + column_name(c) + " appears more than once";
  }
  if (count(Column::Radius) && count(Column::Diameter)) return "both a radius and a diameter column";
  return {};
}

// Maps names to columns; nullopt if a name is unknown and unknown names are rejected. With
// UnknownNames::Ignore, the unknown names are appended to `ignored` (if given).
std::optional<std::vector<Column>> columns_from_names(const std::vector<std::string_view>& names,
                                                      UnknownNames unknown, std::string* bad = nullptr,
                                                      std::vector<std::string_view>* ignored = nullptr) {
  std::vector<Column> cols;
  for (auto n : names) {
    if (n == "-" || n == "_" || n == "skip") {
      cols.push_back(Column::Ignored);
    } else if (auto c = column_from_name(n, ScaledNames::Reject)) {
      cols.push_back(*c);
    } else if (unknown == UnknownNames::Ignore) {
      cols.push_back(Column::Ignored);
      if (ignored) ignored->push_back(n);
    } else {
      if (bad) *bad = std::string(n);
      return std::nullopt;
    }
  }
  return cols;
}

// "<file>:<line>: header column(s) 'a', 'b' not known names: ignored", so that a misspelt or
// mangled name (a stray byte, a unit in the name) never drops a column in silence.
std::string ignored_columns_warning(const LineReader& in, std::size_t line,
                                    const std::vector<std::string_view>& ignored) {
  std::string list;
  for (auto n : ignored) list += (list.empty() ? "" : ", ") + quote_input(n);
  return in.path().string() + ":" + std::to_string(line) + ": header column" + (ignored.size() > 1 ? "s " : " ") +
         list + (ignored.size() > 1 ? " are" : " is") +
         " not a known name (id x y z r|radius d|diameter): ignored";
}

Layout layout_from_spec(const std::string& spec) {
  std::vector<std::string_view> names;
  const std::string where = "--columns " + quote_input(spec) + ": ";
  if (!split_fields(spec, names)) throw InputError(where + "more than " + std::to_string(kMaxFields) + " columns");
  std::string bad;
  auto cols = columns_from_names(names, UnknownNames::Reject, &bad);
  if (!cols) {
    throw InputError(where + "unknown column name " + quote_input(bad) + " (known: id x y z r|radius d|diameter, - to skip)");
  }
  if (auto p = layout_problem(*cols); !p.empty()) throw InputError(where + p);
  return {*cols, "--columns", false};
}

bool starts_with_icase(std::string_view s, std::string_view prefix) {
  return s.size() >= prefix.size() &&
         std::equal(prefix.begin(), prefix.end(), s.begin(),
                    [](char a, char b) { return std::tolower(static_cast<unsigned char>(a)) == b; });
}

// Rule 3 of reader.hpp. The last qualifying comment before the data wins (closest to the data).
std::optional<Layout> layout_from_comments(const LineReader& in, std::vector<std::string>& warnings) {
  const auto& comments = in.leading_comments();
  for (auto it = comments.rbegin(); it != comments.rend(); ++it) {
    std::string_view text = it->text;
    std::vector<std::string_view> names;
    if (starts_with_icase(text, "columns:")) {
      text.remove_prefix(8);
      text = text.substr(0, text.find_first_of(";("));
      if (!split_fields(trim(text), names)) {
        in.fail_at(it->line, "commented header: more than " + std::to_string(kMaxFields) + " columns");
      }
      std::vector<std::string_view> ignored;
      auto cols = columns_from_names(names, UnknownNames::Ignore, nullptr, &ignored);
      if (auto p = layout_problem(*cols); !p.empty()) in.fail_at(it->line, "commented header: " + p);
      if (!ignored.empty()) warnings.push_back(ignored_columns_warning(in, it->line, ignored));
      return Layout{*cols, "commented header at line " + std::to_string(it->line), false};
    }
    if (!split_fields(text, names)) continue;  // prose, not a header
    auto cols = columns_from_names(names, UnknownNames::Reject);
    if (cols && layout_problem(*cols).empty()) {
      return Layout{*cols, "commented header at line " + std::to_string(it->line), false};
    }
  }
  return std::nullopt;
}

Layout layout_from_count(const LineReader& in, std::size_t n) {
  using C = Column;
  const std::string origin = "unnamed layout of line " + std::to_string(in.line_number());
  if (n == 3) return {{C::X, C::Y, C::Z}, origin, false};
  if (n == 4) return {{C::Id, C::X, C::Y, C::Z}, origin, true};
  if (n == 5) return {{C::Id, C::X, C::Y, C::Z, C::Radius}, origin, false};
  in.fail(std::to_string(n) + " fields and no header: unnamed layouts are 3 (x y z), 4 (id x y z) or "
          "5 (id x y z r) fields; name the columns in a header line or with --columns");
}

}  // namespace

Packing read_text(const std::filesystem::path& path, const ReadOptions& options, std::vector<std::string>& warnings) {
  LineReader in(path);
  if (!in.next_data_line()) in.fail_file("empty file: no data lines");
  std::vector<std::string_view> f;
  in.split(f);
  const bool first_is_header =
      std::any_of(f.begin(), f.end(), [](std::string_view t) { return !t.empty() && !parse_double(t); });

  Layout layout;
  bool have_row = true;
  if (!options.columns.empty()) {
    layout = layout_from_spec(options.columns);
    if (first_is_header) have_row = in.next_data_line();  // the explicit layout overrides it
  } else if (first_is_header) {
    std::vector<std::string_view> ignored;
    auto cols = columns_from_names(f, UnknownNames::Ignore, nullptr, &ignored);
    if (auto p = layout_problem(*cols); !p.empty()) {
      in.fail("read as a header line (it has non-numeric fields) but: " + p);
    }
    if (!ignored.empty()) warnings.push_back(ignored_columns_warning(in, in.line_number(), ignored));
    layout = {*cols, "header at line " + std::to_string(in.line_number()), false};
    have_row = in.next_data_line();
  } else if (auto from_comment = layout_from_comments(in, warnings)) {
    layout = *from_comment;
  } else {
    layout = layout_from_count(in, f.size());
  }

  const auto& cols = layout.columns;
  RawSpheres raw;
  const bool has_id = std::count(cols.begin(), cols.end(), Column::Id) > 0;
  const bool has_size = std::count(cols.begin(), cols.end(), Column::Radius) +
                            std::count(cols.begin(), cols.end(), Column::Diameter) > 0;
  while (have_row) {
    in.split(f);
    if (f.size() != cols.size()) {
      in.fail("has " + std::to_string(f.size()) + " fields, expected " + std::to_string(cols.size()) +
              " (" + describe(cols) + ", from the " + layout.origin + ")");
    }
    std::int64_t id = 0;
    Vec3 x = Vec3::Zero();
    double r = 0;
    for (std::size_t k = 0; k < cols.size(); ++k) {
      if (cols[k] == Column::Ignored) continue;
      const auto tok = f[k];
      const std::string field = "field " + std::to_string(k + 1) + " (" + column_name(cols[k]) + ")";
      if (tok.empty()) in.fail(field + " is empty");
      if (cols[k] == Column::Id) {
        if (auto v = parse_int64(tok)) {
          id = *v;
          continue;
        }
        if (layout.id_must_be_integer_everywhere && parse_double(tok)) {
          in.fail("4 fields and no header: field 1 (" + quote_input(tok) +
                  ") is not an integer, so it is not an id, and x y z r / x y z d cannot be told "
                  "apart; name the columns in a header line or with --columns (e.g. x,y,z,d)");
        }
        in.fail(field + ": " + quote_input(tok) + " is not an integer");
      }
      const auto v = parse_double(tok);
      if (!v) in.fail(field + ": " + quote_input(tok) + " is not a number");
      if (!std::isfinite(*v)) in.fail(field + ": " + quote_input(tok) + " is not finite");
      switch (cols[k]) {
        case Column::X: x.x() = *v; break;
        case Column::Y: x.y() = *v; break;
        case Column::Z: x.z() = *v; break;
        case Column::Radius: r = *v; break;
        case Column::Diameter: r = 0.5 * *v; break;
        default: break;
      }
      if ((cols[k] == Column::Radius || cols[k] == Column::Diameter) && *v <= 0) {
        in.fail(field + ": " + quote_input(tok) + " must be > 0");
      }
    }
    if (has_id) raw.ids.push_back(id);
    raw.centres.push_back(x);
    if (has_size) raw.radii.push_back(r);
    raw.lines.push_back(in.line_number());
    have_row = in.next_data_line();
  }
  return finish_packing(std::move(raw), in, options);
}

}  // namespace packrelax::detail
