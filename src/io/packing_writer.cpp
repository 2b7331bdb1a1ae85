#include "io/packing_writer.hpp"

#include "io/atomic_file.hpp"
#include "io/csv.hpp"

namespace packrelax {

void write_packing_csv(const std::filesystem::path& path, const Packing& packing) {
  const bool radii = packing.has_radii();
  const bool fixed = !packing.mobility.empty();
  std::vector<std::string> columns{"id", "x", "y", "z"};
  if (radii) columns.push_back("r");
  if (fixed) columns.push_back("fixed");
  write_file_atomically(path, [&](std::ostream& out) {
    CsvWriter csv(out, columns);
    for (std::size_t k = 0; k < packing.size(); ++k) {
      const Vec3& c = packing.centres[k];
      csv << packing.ids[k] << c.x() << c.y() << c.z();
      if (radii) csv << packing.radii[k];
      if (fixed) csv << packing.is_fixed(k);
      csv.end_row();
    }
  });
}

void write_packing_vtp(const std::filesystem::path& path, const Packing& packing,
                       const std::vector<VtkField>& extra) {
  std::vector<double> radii = packing.radii;
  if (radii.empty() && packing.nominal_diameter > 0) radii.assign(packing.size(), 0.5 * packing.nominal_diameter);
  std::vector<VtkField> fields{{"id", packing.ids}};
  fields.insert(fields.end(), extra.begin(), extra.end());
  write_points_vtp(path, packing.centres, radii, packing.mobility, fields);
}

}  // namespace packrelax
