#pragma once
// Packing readers: plain text / CSV sphere lists and LAMMPS/LIGGGHTS dump files.
//
// The result is a validated Packing in the *file's own length units* (apply the length unit with
// io/units.hpp); `nominal_diameter` is left 0 and `source` is the path.
//
// Text format (FileFormat::Text):
//   - comment lines ('#', '%', '//') and blank lines anywhere; fields separated by blanks or commas;
//     lines end in LF, CR LF or CR; a UTF-8 byte-order mark is skipped (see io/text_lines.hpp).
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
//     a header are ignored columns, each named in a warning; in ReadOptions::columns they are an
//     error.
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
// lines (input echoed in a message is cut at a few dozen characters), more than 1024 fields or
// 2^20 characters on a line, empty or non-numeric fields, non-integer ids, NaN/inf, radius ≤ 0,
// duplicate ids (both lines named), far outliers, centres spanning more than a double can hold,
// coincident centres, and fewer spheres than ReadOptions::min_spheres.
//   - Far outliers (checked with at least 20 spheres): the bulk of the packing is the box
//     median ± 3 MAD (median absolute deviation) per axis, which a few stray spheres cannot move;
//     its typical spacing is (box volume / spheres inside)^(1/dims) over the axes it spans. A
//     centre farther outside that box (along any axis) than both 100 typical spacings and twice
//     the box's largest width is a far outlier (a tomography artefact at x = 1e9, a corrupt line); the error lists
//     them (up to 10) with their ids and lines.
//   - Coincident centres: closer than 1e-9 × the length scale (the median measured diameter, else
//     the bulk's typical spacing); found by hashing in O(n).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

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

// Non-fatal findings (a header column ignored because its name is unknown) are appended to
// `warnings` when given, one message each, "<file>:<line>: ...".
Packing read_packing(const std::filesystem::path& path, const ReadOptions& options = {},
                     std::vector<std::string>* warnings = nullptr);

}  // namespace packrelax
