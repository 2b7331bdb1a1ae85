#pragma once
// Internal to src/io: what the text and dump readers share (column names, validation).
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "io/reader.hpp"
#include "io/text_lines.hpp"
#include "model/packing.hpp"

namespace packrelax::detail {

enum class Column : std::uint8_t { Ignored, Id, X, Y, Z, Radius, Diameter, Xs, Ys, Zs };

const char* column_name(Column c);

// The column a header name denotes (see reader.hpp), or nullopt when the name is unknown.
// Scaled coordinates (xs ys zs) are only known when `scaled` is Accept (dump files).
enum class ScaledNames : std::uint8_t { Reject, Accept };
std::optional<Column> column_from_name(std::string_view name, ScaledNames scaled);

// Median of a non-empty list (the mean of the two middle values for even n).
double median(std::vector<double> v);

// Spheres as parsed, with the line each came from, before validation.
struct RawSpheres {
  std::vector<std::int64_t> ids;  // empty when the file has no id column
  std::vector<Vec3> centres;
  std::vector<double> radii;      // empty when the file has no radius/diameter column
  std::vector<std::size_t> lines;
};

// Checks duplicate ids, coincident centres and the sphere count, then builds the Packing.
// (Per-value checks — finite, radius > 0 — are done by the parsers, which know the line.)
Packing finish_packing(RawSpheres raw, const LineReader& in, const ReadOptions& options);

// Appends non-fatal findings (header columns it ignores) to `warnings`.
Packing read_text(const std::filesystem::path& path, const ReadOptions& options, std::vector<std::string>& warnings);
Packing read_dump(const std::filesystem::path& path, const ReadOptions& options);

}  // namespace packrelax::detail
