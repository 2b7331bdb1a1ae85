#include "io/vtk.hpp"

#include <cmath>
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
// Field data (tuples = true) also states NumberOfTuples, which the reader needs without a piece size.
template <class T, class Put>
void data_array(std::ostream& out, const char* type, const std::string& name, int components,
                const std::vector<T>& values, Put put, bool tuples) {
  out << "        <DataArray type=\"" << type << "\" Name=\"" << xml_escape(name) << "\"";
  if (components != 1) out << " NumberOfComponents=\"" << components << "\"";
  if (tuples) out << " NumberOfTuples=\"" << values.size() << "\"";
  out << " format=\"ascii\">\n";
  for (std::size_t k = 0; k < values.size(); ++k) {
    out << (k % 6 == 0 ? "          " : " ");
    put(values[k]);
    if (k % 6 == 5 || k + 1 == values.size()) out << '\n';
  }
  out << "        </DataArray>\n";
}

void write_field(std::ostream& out, const VtkField& f, bool tuples = false) {
  std::visit(
      [&](const auto& v) {
        using V = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<V, std::vector<double>>) {
          data_array(out, "Float64", f.name, 1, v, [&](double x) { out << format_double(x); }, tuples);
        } else if constexpr (std::is_same_v<V, std::vector<Vec3>>) {
          data_array(out, "Float64", f.name, 3, v, [&](const Vec3& x) {
            out << format_double(x.x()) << ' ' << format_double(x.y()) << ' ' << format_double(x.z());
          }, tuples);
        } else {
          data_array(out, "Int64", f.name, 1, v, [&](std::int64_t x) { out << x; }, tuples);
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

void begin(std::ostream& out, std::size_t npoints, std::size_t nverts, std::size_t nlines,
           const std::vector<VtkField>& field_data) {
  out << "<?xml version=\"1.0\"?>\n"
         "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
         "  <PolyData>\n";
  if (!field_data.empty()) {
    out << "    <FieldData>\n";
    for (const auto& f : field_data) write_field(out, f, true);
    out << "    </FieldData>\n";
  }
  out << "    <Piece NumberOfPoints=\"" << npoints << "\" NumberOfVerts=\"" << nverts << "\" NumberOfLines=\""
      << nlines << "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
}

void end(std::ostream& out) { out << "    </Piece>\n  </PolyData>\n</VTKFile>\n"; }

void write_data(std::ostream& out, const char* block, const std::vector<VtkField>& fields) {
  if (fields.empty()) return;
  out << "      <" << block << ">\n";
  for (const auto& f : fields) write_field(out, f);
  out << "      </" << block << ">\n";
}

void check_field_data(const std::vector<VtkField>& fields) {
  std::set<std::string> taken;
  for (const auto& f : fields) {
    if (f.name.empty()) throw std::invalid_argument("vtp: a field-data array has no name");
    if (!taken.insert(f.name).second) throw std::invalid_argument("vtp: field-data array '" + f.name + "' given twice");
    if (f.size() == 0) throw std::invalid_argument("vtp: field-data array '" + f.name + "' is empty");
  }
}

std::vector<std::int64_t> contacts_per_sphere(const StaticState& st) {
  std::vector<std::int64_t> z(st.size(), 0);
  for (const ContactRecord& c : st.contacts) {
    ++z[static_cast<std::size_t>(c.i)];
    ++z[static_cast<std::size_t>(c.j)];
  }
  return z;
}

// Contact indices are trusted by every consumer of a StaticState; a bad one here is a caller's bug.
void check_state(const StaticState& st) {
  const std::size_t n = st.size();
  if (st.radii.size() != n || (!st.mobility.empty() && st.mobility.size() != n) ||
      (!st.initial_positions.empty() && st.initial_positions.size() != n) || (!st.ids.empty() && st.ids.size() != n)) {
    throw std::invalid_argument("vtp: the state's per-sphere arrays have inconsistent sizes");
  }
  for (const ContactRecord& c : st.contacts) {
    if (c.i < 0 || c.j < 0 || static_cast<std::size_t>(c.i) >= n || static_cast<std::size_t>(c.j) >= n) {
      throw std::invalid_argument("vtp: contact (" + std::to_string(c.i) + ", " + std::to_string(c.j) +
                                  ") outside 0.." + std::to_string(n));
    }
  }
}

std::vector<VtkField> state_field_data(const StaticState& st, const Vec3& cut_centre) {
  return {{"diameter_m", std::vector<double>{st.diameter}}, {"quarter_cut_centre", std::vector<Vec3>{cut_centre}}};
}

}  // namespace

void write_points_vtp(const std::filesystem::path& path, const std::vector<Vec3>& centres,
                      const std::vector<double>& radii, const std::vector<Mobility>& mobility,
                      const std::vector<VtkField>& point_fields, const std::vector<VtkField>& field_data) {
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
  check_field_data(field_data);
  fields.insert(fields.end(), point_fields.begin(), point_fields.end());

  std::vector<std::int64_t> verts(n);
  for (std::size_t k = 0; k < n; ++k) verts[k] = static_cast<std::int64_t>(k);
  write_file_atomically(path, [&](std::ostream& out) {
    begin(out, n, n, 0, field_data);
    write_data(out, "PointData", fields);
    write_points(out, centres);
    write_cells(out, "Verts", verts, 1);
    end(out);
  });
}

void write_lines_vtp(const std::filesystem::path& path, const std::vector<Vec3>& points,
                     const std::vector<std::array<Index, 2>>& edges, const std::vector<VtkField>& cell_fields,
                     const std::vector<VtkField>& point_fields, const std::vector<VtkField>& field_data) {
  check_fields(point_fields, points.size(), "point", {});
  check_fields(cell_fields, edges.size(), "cell", {});
  check_field_data(field_data);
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
    begin(out, points.size(), 0, edges.size(), field_data);
    write_data(out, "PointData", point_fields);
    write_data(out, "CellData", cell_fields);
    write_points(out, points);
    write_cells(out, "Lines", connectivity, 2);
    end(out);
  });
}

Vec3 default_cut_centre(const std::vector<Vec3>& centres) {
  if (centres.empty()) return Vec3::Zero();
  Vec3 lo = centres.front(), hi = centres.front();
  for (const Vec3& x : centres) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  return 0.5 * (lo + hi);
}

std::vector<std::int64_t> quarter_cut_flags(const std::vector<Vec3>& points, const Vec3& c) {
  std::vector<std::int64_t> cut(points.size());
  for (std::size_t k = 0; k < points.size(); ++k) cut[k] = points[k].x() > c.x() && points[k].y() > c.y();
  return cut;
}

std::vector<double> total_contact_force(const StaticState& st) {
  check_state(st);
  std::vector<double> f(st.size(), 0.0);
  for (const ContactRecord& c : st.contacts) {
    const double m = std::hypot(c.normal_force, c.tangential_force.norm());
    f[static_cast<std::size_t>(c.i)] += m;
    f[static_cast<std::size_t>(c.j)] += m;
  }
  return f;
}

std::vector<double> total_normal_force(const StaticState& st) {
  check_state(st);
  std::vector<double> f(st.size(), 0.0);
  for (const ContactRecord& c : st.contacts) {
    f[static_cast<std::size_t>(c.i)] += c.normal_force;
    f[static_cast<std::size_t>(c.j)] += c.normal_force;
  }
  return f;
}

std::vector<VtkField> state_sphere_fields(const StaticState& st, const Vec3& cut_centre) {
  check_state(st);
  const std::size_t n = st.size();
  // Lengths in d need d; a state without one (never produced by the routes) gets lengths in m.
  const double d = st.diameter > 0 ? st.diameter : 1.0;
  std::vector<std::int64_t> ids(n), mobile(n);
  std::vector<double> disp(n, 0.0);
  std::vector<Vec3> dvec(n, Vec3::Zero());
  for (std::size_t i = 0; i < n; ++i) {
    ids[i] = st.ids.empty() ? static_cast<std::int64_t>(i) : st.ids[i];
    mobile[i] = st.mobility.empty() || st.mobility[i] == Mobility::Mobile;
    if (!st.initial_positions.empty()) {
      dvec[i] = (st.positions[i] - st.initial_positions[i]) / d;
      disp[i] = dvec[i].norm();
    }
  }
  std::vector<VtkField> fields;
  fields.push_back({"id", std::move(ids)});
  fields.push_back({"mobile", std::move(mobile)});
  fields.push_back({"contacts", contacts_per_sphere(st)});
  fields.push_back({"displacement_d", std::move(disp)});
  fields.push_back({"displacement_vector_d", std::move(dvec)});
  fields.push_back({"quarter_cut", quarter_cut_flags(st.positions, cut_centre)});
  if (st.has_forces) {
    fields.push_back({"total_force", total_contact_force(st)});
    fields.push_back({"total_normal_force", total_normal_force(st)});
    if (st.net_force.size() == n) fields.push_back({"net_force", st.net_force});
    if (st.net_torque.size() == n) fields.push_back({"net_torque", st.net_torque});
  }
  return fields;
}

std::vector<VtkField> state_contact_fields(const StaticState& st, const Vec3& cut_centre) {
  check_state(st);
  const double d = st.diameter > 0 ? st.diameter : 1.0;
  const std::size_t m = st.contacts.size();
  std::vector<double> fn(m), ft(m), f(m), mob(m), overlap(m);
  std::vector<Vec3> ftv(m), normal(m), mid(m);
  std::vector<std::int64_t> sliding(m), with_fixed(m);
  for (std::size_t k = 0; k < m; ++k) {
    const ContactRecord& c = st.contacts[k];
    fn[k] = c.normal_force;
    ft[k] = c.tangential_force.norm();
    f[k] = std::hypot(fn[k], ft[k]);
    ftv[k] = c.tangential_force;
    normal[k] = c.normal;
    overlap[k] = c.overlap / d;
    mob[k] = c.mobilisation;
    sliding[k] = c.sliding ? 1 : 0;
    with_fixed[k] = c.with_fixed ? 1 : 0;
    mid[k] = 0.5 * (st.positions[static_cast<std::size_t>(c.i)] + st.positions[static_cast<std::size_t>(c.j)]);
  }
  return {{"normal_force", std::move(fn)},
          {"tangential_force", std::move(ft)},
          {"tangential_force_vector", std::move(ftv)},
          {"force", std::move(f)},
          {"normal", std::move(normal)},
          {"overlap_d", std::move(overlap)},
          {"mobilisation", std::move(mob)},
          {"sliding", std::move(sliding)},
          {"with_fixed", std::move(with_fixed)},
          {"quarter_cut", quarter_cut_flags(mid, cut_centre)}};
}

void write_state_spheres_vtp(const std::filesystem::path& path, const StaticState& st, const Vec3& cut_centre,
                             const std::vector<VtkField>& extra) {
  std::vector<VtkField> fields = state_sphere_fields(st, cut_centre);
  fields.insert(fields.end(), extra.begin(), extra.end());
  write_points_vtp(path, st.positions, st.radii, st.mobility, fields, state_field_data(st, cut_centre));
}

void write_state_contacts_vtp(const std::filesystem::path& path, const StaticState& st, const Vec3& cut_centre,
                              const std::vector<VtkField>& extra) {
  std::vector<VtkField> fields = state_contact_fields(st, cut_centre);
  fields.insert(fields.end(), extra.begin(), extra.end());
  std::vector<std::array<Index, 2>> edges;
  edges.reserve(st.contacts.size());
  for (const ContactRecord& c : st.contacts) edges.push_back({c.i, c.j});
  write_lines_vtp(path, st.positions, edges, fields, {}, state_field_data(st, cut_centre));
}

void write_pvd(const std::filesystem::path& path, const std::vector<PvdEntry>& entries) {
  if (entries.empty()) throw std::invalid_argument("pvd: " + path.string() + ": no data set");
  const std::filesystem::path base = path.parent_path();
  for (const PvdEntry& e : entries) {
    if (e.file.empty() || e.file.is_absolute()) {
      throw std::invalid_argument("pvd: '" + e.file.string() + "' must be a path relative to " + path.string());
    }
    if (!std::filesystem::is_regular_file(base / e.file)) {
      throw std::invalid_argument("pvd: " + path.string() + " would name '" + e.file.string() +
                                  "', which does not exist (write the data sets first)");
    }
  }
  write_file_atomically(path, [&](std::ostream& out) {
    out << "<?xml version=\"1.0\"?>\n"
           "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
           "  <Collection>\n";
    for (const PvdEntry& e : entries) {
      out << "    <DataSet timestep=\"" << format_double(e.timestep) << "\" group=\"\" part=\"" << e.part
          << "\" name=\"" << xml_escape(e.name) << "\" file=\"" << xml_escape(e.file.generic_string()) << "\"/>\n";
    }
    out << "  </Collection>\n</VTKFile>\n";
  });
}

}  // namespace packrelax
