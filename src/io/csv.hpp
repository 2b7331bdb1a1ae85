#pragma once
// CSV tables: a streaming writer (header line, then rows; doubles at full precision "%.17g" so
// that every value reads back bit-for-bit) and a streaming reader of header-named numeric tables
// (run-directory files such as spheres.csv, contacts.csv, traces.csv).
//
// Format written: one header line of column names, then one line per row, fields separated by
// ',' with no spaces; strings are quoted only when they contain ',' or '"'.
// Format read: the first non-comment line is the header; comment and blank lines are skipped
// (see text_lines.hpp); every row must have exactly as many fields as the header.
#include <concepts>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "io/text_lines.hpp"

namespace packrelax {

// "%.17g": the shortest printf form that round-trips every double.
std::string format_double(double v);

class CsvWriter {
 public:
  // Writes the header line immediately.
  CsvWriter(std::ostream& out, std::vector<std::string> columns);

  CsvWriter& operator<<(double v);
  CsvWriter& operator<<(std::string_view v);
  template <std::integral T>
  CsvWriter& operator<<(T v) {  // bool prints as 0/1
    begin_field();
    out_ << static_cast<long long>(v);
    return *this;
  }
  // Ends the row; throws std::logic_error if it does not have one field per column (a
  // programming error, checked even in release builds because a shifted column is silent).
  void end_row();

 private:
  void begin_field();
  std::ostream& out_;
  std::size_t ncolumns_;
  std::size_t nfields_ = 0;
};

class CsvReader {
 public:
  // Opens `path` and reads its header line; InputError if missing, empty or without a header.
  explicit CsvReader(std::filesystem::path path);

  const std::vector<std::string>& columns() const { return columns_; }
  std::optional<std::size_t> find(std::string_view name) const;
  // Index of column `name`; InputError "<file>: missing column 'name'" if absent.
  std::size_t require(std::string_view name) const;

  // Advances to the next row; false at end of file. InputError if the field count is wrong.
  bool next();
  // Field `col` of the current row as a finite number / an integer / a 0-1 flag;
  // InputError naming file, line and column otherwise.
  double number(std::size_t col) const;
  std::int64_t integer(std::size_t col) const;
  bool flag(std::size_t col) const;

  std::size_t line_number() const { return lines_.line_number(); }
  const std::filesystem::path& path() const { return lines_.path(); }
  [[noreturn]] void fail(const std::string& message) const { lines_.fail(message); }

 private:
  LineReader lines_;
  std::vector<std::string> columns_;
  std::vector<std::string_view> fields_;
};

}  // namespace packrelax
