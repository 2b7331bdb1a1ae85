#pragma once
// Line-oriented text input shared by every packrelax reader (packing text files, LAMMPS dumps,
// run-directory CSV files), so that they agree on comments, separators and error messages.
//
// - Comment lines start (after leading blanks) with '#', '%' or '//'; blank lines are skipped.
// - A line ends at "\n", "\r\n" or a lone "\r" (files saved with classic Mac OS line endings).
//   A UTF-8 byte-order mark at the start of the file is skipped; a UTF-16 one is an error.
// - A line is split on commas if it contains one (each field trimmed; an empty field is kept so
//   the caller can reject it), otherwise on runs of blanks/tabs.
// - Limits, so that a corrupt or binary file fails fast instead of exhausting memory: a line holds
//   at most kMaxLineLength characters and kMaxFields fields (far beyond any sphere list or table).
// - Errors read "<file>:<line>: <message>" and are thrown as InputError; input echoed in a message
//   goes through quote_input, which caps its length.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace packrelax {

inline constexpr std::size_t kMaxLineLength = std::size_t{1} << 20;  // characters per line
inline constexpr std::size_t kMaxFields = 1024;                      // fields per line
inline constexpr std::size_t kMaxQuotedLength = 40;                  // characters of echoed input

struct CommentLine {
  std::size_t line = 0;  // 1-based line number
  std::string text;      // the comment without its marker, trimmed
};

class LineReader {
 public:
  // Opens `path`; throws InputError if it does not exist, is not a regular file or cannot be read.
  explicit LineReader(std::filesystem::path path);

  // Advances to the next line that is neither blank nor a comment; false at end of file.
  bool next_data_line();
  std::string_view line() const { return line_; }
  std::size_t line_number() const { return line_number_; }
  // Splits line() into fields (see split_fields); fails at this line if it has more than
  // kMaxFields fields.
  void split(std::vector<std::string_view>& fields) const;
  // Comment lines met before the first data line (where a commented header can be).
  const std::vector<CommentLine>& leading_comments() const { return leading_comments_; }
  const std::filesystem::path& path() const { return path_; }

  // "<file>:<line>: message" at the current line (or at `line` if given).
  [[noreturn]] void fail(const std::string& message) const;
  [[noreturn]] void fail_at(std::size_t line, const std::string& message) const;
  // "<file>: message", for whole-file problems (empty file, too few spheres).
  [[noreturn]] void fail_file(const std::string& message) const;

 private:
  // Reads the next physical line into line_ (without its end-of-line); false at end of file.
  bool read_line();

  std::filesystem::path path_;
  std::ifstream in_;
  std::string line_;
  std::size_t line_number_ = 0;
  bool seen_data_ = false;
  std::vector<CommentLine> leading_comments_;
};

// Splits a line into fields (see the header comment for the rule); views point into `line`.
// Stops after max_fields + 1 fields and returns false if the line has more than max_fields.
bool split_fields(std::string_view line, std::vector<std::string_view>& fields,
                  std::size_t max_fields = kMaxFields);

// `token` for an error message: at most kMaxQuotedLength characters (then "..."), control
// characters shown as '?'. quote_input adds single quotes around it.
std::string clip_input(std::string_view token);
std::string quote_input(std::string_view token);

// A full-token decimal number (a leading '+' is allowed). "nan"/"inf" parse (the caller decides
// whether non-finite values are acceptable); anything else with trailing characters does not.
std::optional<double> parse_double(std::string_view token);
// A full-token integer (optional sign, digits only) in int64 range.
std::optional<std::int64_t> parse_int64(std::string_view token);

std::string_view trim(std::string_view s);

}  // namespace packrelax
