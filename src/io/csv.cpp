#include "io/csv.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "model/types.hpp"

namespace packrelax {

std::string format_double(double v) {
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, "%.17g", v);
  return std::string(buf, static_cast<std::size_t>(n));
}

CsvWriter::CsvWriter(std::ostream& out, std::vector<std::string> columns)
    : out_(out), ncolumns_(columns.size()) {
  for (std::size_t k = 0; k < columns.size(); ++k) out_ << (k ? "," : "") << columns[k];
  out_ << '\n';
}

void CsvWriter::begin_field() {
  if (nfields_++ > 0) out_ << ',';
}

CsvWriter& CsvWriter::operator<<(double v) {
  begin_field();
  out_ << format_double(v);
  return *this;
}

CsvWriter& CsvWriter::operator<<(std::string_view v) {
  begin_field();
  if (v.find_first_of(",\"") == std::string_view::npos) {
    out_ << v;
    return *this;
  }
  out_ << '"';
  for (char c : v) out_ << (c == '"' ? "\"\"" : std::string_view(&c, 1));
  out_ << '"';
  return *this;
}

void CsvWriter::end_row() {
  if (nfields_ != ncolumns_) {
    throw std::logic_error("CsvWriter: row has " + std::to_string(nfields_) + " fields for " +
                           std::to_string(ncolumns_) + " columns");
  }
  out_ << '\n';
  nfields_ = 0;
}

CsvReader::CsvReader(std::filesystem::path path) : lines_(std::move(path)) {
  if (!lines_.next_data_line()) lines_.fail_file("empty file (no header line)");
  lines_.split(fields_);
  for (auto f : fields_) {
    if (f.empty()) lines_.fail("empty column name in the header");
    if (find(f)) lines_.fail("column " + quote_input(f) + " appears twice in the header");
    columns_.emplace_back(f);
  }
}

std::optional<std::size_t> CsvReader::find(std::string_view name) const {
  for (std::size_t k = 0; k < columns_.size(); ++k) {
    if (columns_[k] == name) return k;
  }
  return std::nullopt;
}

std::size_t CsvReader::require(std::string_view name) const {
  if (auto k = find(name)) return *k;
  lines_.fail_file("missing column " + quote_input(name));
}

bool CsvReader::next() {
  if (!lines_.next_data_line()) return false;
  lines_.split(fields_);
  if (fields_.size() != columns_.size()) {
    fail("has " + std::to_string(fields_.size()) + " fields, the header has " +
         std::to_string(columns_.size()));
  }
  return true;
}

double CsvReader::number(std::size_t col) const {
  const auto v = parse_double(fields_[col]);
  if (!v) fail("column " + quote_input(columns_[col]) + ": " + quote_input(fields_[col]) + " is not a number");
  if (!std::isfinite(*v)) fail("column " + quote_input(columns_[col]) + ": value is not finite");
  return *v;
}

std::int64_t CsvReader::integer(std::size_t col) const {
  const auto v = parse_int64(fields_[col]);
  if (!v) fail("column " + quote_input(columns_[col]) + ": " + quote_input(fields_[col]) + " is not an integer");
  return *v;
}

bool CsvReader::flag(std::size_t col) const {
  const auto v = parse_int64(fields_[col]);
  if (!v || (*v != 0 && *v != 1)) {
    fail("column " + quote_input(columns_[col]) + ": " + quote_input(fields_[col]) + " is not 0 or 1");
  }
  return *v == 1;
}

}  // namespace packrelax
