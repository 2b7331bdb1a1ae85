#pragma once
// Packing readers: plain text / CSV sphere lists and LAMMPS/LIGGGHTS dump files.
//
// The result is a validated Packing in the *file's own length units* (apply the length unit with
// io/units.hpp); `nominal_diameter` is left 0 and `source` is the path.
//
// Text format (FileFormat::Text):
//   - comment lines ('#', '%', '//') and blank lines anywhere; fields separated by blanks or commas.
//   - The column layout is decided, first rule that applies:
//       1. ReadOptions::columns, e.g. "x,y,z,d" or "id,x,y,z,r" ("-" skips a column). A header
//          line in the file, if any, is then skipped.
//       2. A header line of names: the first data line when it has a non-numeric field.
//       3. A commented header before the data: "# columns: x y z d_file" (text after ';' or '('
//          is a remark), or a comment line made only of known column names ("# id x y z r").
//       4. The field count: 3 = x y z; 5 = id x y z r; 4 = id x y z if the first field is an
//          integer on every line, else an error asking for a header or --columns (x y z r and
//          x y z d are both common, and guessing wrong silently halves or doubles every radius).
//   - Known names (case-insensitive): id (atom_id, particle_id, index), x, y, z, r (radius, rad),
//     d (diameter, diam); "name_suffix" matches "name" (so d_file is a diameter). Unknown names in
//     a header are ignored columns; in ReadOptions::columns they are an error.
//   - A diameter column gives radii d/2. Without an id column the ids are 1..n in file order.
//
// LAMMPS/LIGGGHTS dump (FileFormat::LammpsDump), detected by a first line "ITEM: ...":
//   ITEM: TIMESTEP / ITEM: NUMBER OF ATOMS / ITEM: BOX BOUNDS [xy xz yz] pp pp pp (3 lines) /
//   ITEM: ATOMS <columns>, then one line per atom. Columns in any order: id, x y z (or xu yu zu,
//   or scaled xs ys zs / xsu ysu zsu, orthogonal boxes only), radius or diameter; others ignored.
//   Other ITEM sections are skipped. Frames are counted from 0; ReadOptions::frame < 0 counts from
//   the end (−1, the default, is the last frame).
//
// Validation (InputError "<file>:<line>: ..."): missing file, no data, short/long or malformed
// lines, empty or non-numeric fields, non-integer ids, NaN/inf, radius ≤ 0, duplicate ids (both
// lines named), coincident centres (closer than 1e-9 × the length scale: the median measured
// diameter, else the mean spacing (bounding-box extent / n^(1/3)); found by hashing in O(n)),
// and fewer spheres than ReadOptions::min_spheres.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "model/packing.hpp"

namespace packrelax {

enum class FileFormat : std::uint8_t { Auto, Text, LammpsDump };

struct ReadOptions {
  FileFormat format = FileFormat::Auto;  // Auto: a dump if the first non-blank line is "ITEM: ..."
  std::string columns;                   // text only: explicit layout, e.g. "id,x,y,z,r"; empty = rules 2–4
  int frame = -1;                        // dump only: 0-based frame, negative from the end
  std::size_t min_spheres = 1;           // fewer spheres than this is an error (e.g. an analysis minimum)

  // InputError for min_spheres = 0.
  void validate() const;
};

// "auto" | "text" | "dump"; InputError listing the choices otherwise.
FileFormat parse_file_format(std::string_view name);

// The format of the file's content (Text or LammpsDump); InputError if it cannot be opened.
FileFormat detect_format(const std::filesystem::path& path);

Packing read_packing(const std::filesystem::path& path, const ReadOptions& options = {});

}  // namespace packrelax
