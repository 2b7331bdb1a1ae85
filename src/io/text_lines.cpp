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

bool LineReader::read_line() {
  line_.clear();
  std::streambuf* buf = in_.rdbuf();
  int c = buf->sbumpc();
  if (c == std::char_traits<char>::eof()) return false;
  while (c != std::char_traits<char>::eof() && c != '\n' && c != '\r') {
    if (line_.size() == kMaxLineLength) {
      fail_at(line_number_ + 1, "line longer than " + std::to_string(kMaxLineLength) +
                                    " characters (a binary or corrupt file?)");
    }
    line_.push_back(static_cast<char>(c));
    c = buf->sbumpc();
  }
  if (c == '\r' && buf->sgetc() == '\n') buf->sbumpc();
  if (line_number_ == 0) {
    if (line_.starts_with("\xEF\xBB\xBF")) {
      line_.erase(0, 3);
    } else if (line_.starts_with("\xFF\xFE") || line_.starts_with("\xFE\xFF")) {
      fail_at(1, "the file is UTF-16 text; save it as UTF-8 or ASCII");
    }
  }
  return true;
}

bool LineReader::next_data_line() {
  while (read_line()) {
    ++line_number_;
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

void LineReader::split(std::vector<std::string_view>& fields) const {
  if (!split_fields(line_, fields)) fail("more than " + std::to_string(kMaxFields) + " fields on one line");
}

void LineReader::fail(const std::string& message) const { fail_at(line_number_, message); }

void LineReader::fail_at(std::size_t line, const std::string& message) const {
  throw InputError(path_.string() + ":" + std::to_string(line) + ": " + message);
}

void LineReader::fail_file(const std::string& message) const {
  throw InputError(path_.string() + ": " + message);
}

bool split_fields(std::string_view line, std::vector<std::string_view>& fields, std::size_t max_fields) {
  fields.clear();
  if (line.find(',') != std::string_view::npos) {
    std::size_t start = 0;
    while (fields.size() <= max_fields) {
      const auto comma = line.find(',', start);
      fields.push_back(trim(line.substr(start, comma == std::string_view::npos ? comma : comma - start)));
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    return fields.size() <= max_fields;
  }
  std::size_t k = 0;
  while (k < line.size() && fields.size() <= max_fields) {
    while (k < line.size() && (line[k] == ' ' || line[k] == '\t')) ++k;
    const auto start = k;
    while (k < line.size() && line[k] != ' ' && line[k] != '\t') ++k;
    if (k > start) fields.push_back(line.substr(start, k - start));
  }
  return fields.size() <= max_fields;
}

std::string clip_input(std::string_view token) {
  const bool cut = token.size() > kMaxQuotedLength;
  if (cut) token = token.substr(0, kMaxQuotedLength);
  std::string s;
  for (char c : token) {
    const auto u = static_cast<unsigned char>(c);
    s += (u < 0x20 || u == 0x7f) ? '?' : c;
  }
  return cut ? s + "..." : s;
}

std::string quote_input(std::string_view token) {
  std::string s(1, '\'');
  s += clip_input(token);
  s += '\'';
  return s;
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
