#include "io/text_lines.hpp"

#include <cerrno>
#include <charconv>
#include <cstring>

#include "model/types.hpp"

namespace packrelax {

std::string_view trim(std::string_view s) {
  const auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!s.empty() && blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && blank(s.back())) s.remove_suffix(1);
  return s;
}

LineReader::LineReader(std::filesystem::path path) : path_(std::move(path)) {
  std::error_code ec;
  if (!std::filesystem::exists(path_, ec)) {
    throw InputError("cannot open '" + path_.string() + "': no such file");
  }
  if (!std::filesystem::is_regular_file(path_, ec)) {
    throw InputError("cannot open '" + path_.string() + "': not a regular file");
  }
  in_.open(path_, std::ios::binary);
  if (!in_) throw InputError("cannot open '" + path_.string() + "': " + std::strerror(errno));
}

bool LineReader::next_data_line() {
  while (std::getline(in_, line_)) {
    ++line_number_;
    if (!line_.empty() && line_.back() == '\r') line_.pop_back();
    const auto t = trim(line_);
    if (t.empty()) continue;
    std::size_t marker = 0;
    if (t[0] == '#' || t[0] == '%') marker = 1;
    else if (t.starts_with("//")) marker = 2;
    if (marker > 0) {
      if (!seen_data_) leading_comments_.push_back({line_number_, std::string(trim(t.substr(marker)))});
      continue;
    }
    seen_data_ = true;
    return true;
  }
  if (in_.bad()) fail("read error");
  return false;
}

void LineReader::fail(const std::string& message) const { fail_at(line_number_, message); }

void LineReader::fail_at(std::size_t line, const std::string& message) const {
  throw InputError(path_.string() + ":" + std::to_string(line) + ": " + message);
}

void LineReader::fail_file(const std::string& message) const {
  throw InputError(path_.string() + ": " + message);
}

void split_fields(std::string_view line, std::vector<std::string_view>& fields) {
  fields.clear();
  if (line.find(',') != std::string_view::npos) {
    std::size_t start = 0;
    while (true) {
      const auto comma = line.find(',', start);
      fields.push_back(trim(line.substr(start, comma == std::string_view::npos ? comma : comma - start)));
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    return;
  }
  std::size_t k = 0;
  while (k < line.size()) {
    while (k < line.size() && (line[k] == ' ' || line[k] == '\t')) ++k;
    const auto start = k;
    while (k < line.size() && line[k] != ' ' && line[k] != '\t') ++k;
    if (k > start) fields.push_back(line.substr(start, k - start));
  }
}

std::optional<double> parse_double(std::string_view token) {
  if (token.starts_with('+')) token.remove_prefix(1);
  if (token.empty()) return std::nullopt;
  double v = 0;
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
  // ERANGE (overflow to ±inf, or underflow) is reported as not-a-number-we-accept.
  if (ec != std::errc() || end != token.data() + token.size()) return std::nullopt;
  return v;
}

std::optional<std::int64_t> parse_int64(std::string_view token) {
  if (token.starts_with('+')) token.remove_prefix(1);
  if (token.empty()) return std::nullopt;
  std::int64_t v = 0;
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
  if (ec != std::errc() || end != token.data() + token.size()) return std::nullopt;
  return v;
}

}  // namespace packrelax
