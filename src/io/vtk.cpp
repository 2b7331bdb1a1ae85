#include "io/vtk.hpp"

#include <set>
#include <stdexcept>

#include "io/atomic_file.hpp"
#include "io/csv.hpp"

namespace packrelax {

std::size_t VtkField::size() const {
  return std::visit([](const auto& v) { return v.size(); }, values);
}

namespace {

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

void check_fields(const std::vector<VtkField>& fields, std::size_t n, const char* kind,
                  std::set<std::string> taken) {
  for (const auto& f : fields) {
    if (f.name.empty()) throw std::invalid_argument(std::string("vtp: a ") + kind + " field has no name");
    if (!taken.insert(f.name).second) {
      throw std::invalid_argument("vtp: " + std::string(kind) + " field '" + f.name + "' given twice");
    }
    if (f.size() != n) {
      throw std::invalid_argument("vtp: " + std::string(kind) + " field '" + f.name + "' has " +
                                  std::to_string(f.size()) + " values for " + std::to_string(n));
    }
  }
}

// Values are written six to a line to keep files readable and lines short.
template <class T, class Put>
void data_array(std::ostream& out, const char* type, const std::string& name, int components,
                const std::vector<T>& values, Put put) {
  out << "        <DataArray type=\"" << type << "\" Name=\"" << xml_escape(name) << "\"";
  if (components != 1) out << " NumberOfComponents=\"" << components << "\"";
  out << " format=\"ascii\">\n";
  for (std::size_t k = 0; k < values.size(); ++k) {
    out << (k % 6 == 0 ? "          " : " ");
    put(values[k]);
    if (k % 6 == 5 || k + 1 == values.size()) out << '\n';
  }
  out << "        </DataArray>\n";
}

void write_field(std::ostream& out, const VtkField& f) {
  std::visit(
      [&](const auto& v) {
        using V = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<V, std::vector<double>>) {
          data_array(out, "Float64", f.name, 1, v, [&](double x) { out << format_double(x); });
        } else if constexpr (std::is_same_v<V, std::vector<Vec3>>) {
          data_array(out, "Float64", f.name, 3, v, [&](const Vec3& x) {
            out << format_double(x.x()) << ' ' << format_double(x.y()) << ' ' << format_double(x.z());
          });
        } else {
          data_array(out, "Int64", f.name, 1, v, [&](std::int64_t x) { out << x; });
        }
      },
      f.values);
}

void write_points(std::ostream& out, const std::vector<Vec3>& points) {
  out << "      <Points>\n";
  write_field(out, VtkField{"Points", points});
  out << "      </Points>\n";
}

// A cell block (Verts or Lines): connectivity and 1-past-the-end offsets.
void write_cells(std::ostream& out, const char* block, const std::vector<std::int64_t>& connectivity,
                 std::size_t per_cell) {
  std::vector<std::int64_t> offsets(connectivity.size() / per_cell);
  for (std::size_t k = 0; k < offsets.size(); ++k) offsets[k] = static_cast<std::int64_t>((k + 1) * per_cell);
  out << "      <" << block << ">\n";
  write_field(out, VtkField{"connectivity", connectivity});
  write_field(out, VtkField{"offsets", offsets});
  out << "      </" << block << ">\n";
}

void begin(std::ostream& out, std::size_t npoints, std::size_t nverts, std::size_t nlines) {
  out << "<?xml version=\"1.0\"?>\n"
         "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
         "  <PolyData>\n"
      << "    <Piece NumberOfPoints=\"" << npoints << "\" NumberOfVerts=\"" << nverts << "\" NumberOfLines=\""
      << nlines << "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
}

void end(std::ostream& out) { out << "    </Piece>\n  </PolyData>\n</VTKFile>\n"; }

void write_data(std::ostream& out, const char* block, const std::vector<VtkField>& fields) {
  if (fields.empty()) return;
  out << "      <" << block << ">\n";
  for (const auto& f : fields) write_field(out, f);
  out << "      </" << block << ">\n";
}

}  // namespace

void write_points_vtp(const std::filesystem::path& path, const std::vector<Vec3>& centres,
                      const std::vector<double>& radii, const std::vector<Mobility>& mobility,
                      const std::vector<VtkField>& point_fields) {
  const std::size_t n = centres.size();
  std::vector<VtkField> fields;
  if (!radii.empty()) fields.push_back({"radius", radii});
  if (!mobility.empty()) {
    std::vector<std::int64_t> fixed(mobility.size());
    for (std::size_t k = 0; k < fixed.size(); ++k) fixed[k] = mobility[k] == Mobility::Fixed;
    fields.push_back({"fixed", std::move(fixed)});
  }
  check_fields(fields, n, "point", {});
  std::set<std::string> taken;
  for (const auto& f : fields) taken.insert(f.name);
  check_fields(point_fields, n, "point", taken);
  fields.insert(fields.end(), point_fields.begin(), point_fields.end());

  std::vector<std::int64_t> verts(n);
  for (std::size_t k = 0; k < n; ++k) verts[k] = static_cast<std::int64_t>(k);
  write_file_atomically(path, [&](std::ostream& out) {
    begin(out, n, n, 0);
    write_data(out, "PointData", fields);
    write_points(out, centres);
    write_cells(out, "Verts", verts, 1);
    end(out);
  });
}

void write_lines_vtp(const std::filesystem::path& path, const std::vector<Vec3>& points,
                     const std::vector<std::array<Index, 2>>& edges, const std::vector<VtkField>& cell_fields,
                     const std::vector<VtkField>& point_fields) {
  check_fields(point_fields, points.size(), "point", {});
  check_fields(cell_fields, edges.size(), "cell", {});
  std::vector<std::int64_t> connectivity;
  connectivity.reserve(2 * edges.size());
  for (const auto& e : edges) {
    for (Index v : e) {
      if (v < 0 || static_cast<std::size_t>(v) >= points.size()) {
        throw std::invalid_argument("vtp: edge index " + std::to_string(v) + " outside 0.." +
                                    std::to_string(points.size()));
      }
      connectivity.push_back(v);
    }
  }
  write_file_atomically(path, [&](std::ostream& out) {
    begin(out, points.size(), 0, edges.size());
    write_data(out, "PointData", point_fields);
    write_data(out, "CellData", cell_fields);
    write_points(out, points);
    write_cells(out, "Lines", connectivity, 2);
    end(out);
  });
}

}  // namespace packrelax
