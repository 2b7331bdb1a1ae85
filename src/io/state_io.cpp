#include "io/state_io.hpp"

#include <stdexcept>

#include "io/atomic_file.hpp"
#include "io/csv.hpp"
#include "io/json_io.hpp"

namespace packrelax {
namespace {

void check_sizes(const StaticState& s) {
  const std::size_t n = s.size();
  auto check = [&](std::size_t m, const char* what, bool optional) {
    if (m != n && !(optional && m == 0)) {
      throw std::invalid_argument(std::string("write_state: ") + what + " has " + std::to_string(m) +
                                  " entries for " + std::to_string(n) + " spheres");
    }
  };
  check(s.ids.size(), "ids", false);
  check(s.initial_positions.size(), "initial_positions", false);
  check(s.radii.size(), "radii", false);
  check(s.mobility.size(), "mobility", false);
  if (s.has_forces) {
    check(s.net_force.size(), "net_force", false);
    check(s.net_torque.size(), "net_torque", false);
  }
  for (const auto& c : s.contacts) {
    if (c.i < 0 || c.j < 0 || static_cast<std::size_t>(c.i) >= n || static_cast<std::size_t>(c.j) >= n) {
      throw std::invalid_argument("write_state: contact (" + std::to_string(c.i) + ", " + std::to_string(c.j) +
                                  ") outside 0.." + std::to_string(n));
    }
  }
}

Vec3 read_vec(const CsvReader& csv, const std::array<std::size_t, 3>& cols) {
  return {csv.number(cols[0]), csv.number(cols[1]), csv.number(cols[2])};
}

std::array<std::size_t, 3> require3(const CsvReader& csv, const char* a, const char* b, const char* c) {
  return {csv.require(a), csv.require(b), csv.require(c)};
}

template <class T>
T json_field(const nlohmann::json& j, const std::filesystem::path& file, const char* key) {
  if (!j.contains(key)) throw InputError(file.string() + ": missing field '" + key + "'");
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file.string() + ": field '" + key + "' has the wrong type: " + e.what());
  }
}

}  // namespace

void write_state(const std::filesystem::path& dir, const StaticState& s) {
  check_sizes(s);
  std::filesystem::create_directories(dir);
  const std::size_t n = s.size();
  std::vector<std::int64_t> contacts(n, 0);
  for (const auto& c : s.contacts) {
    ++contacts[static_cast<std::size_t>(c.i)];
    ++contacts[static_cast<std::size_t>(c.j)];
  }

  std::vector<std::string> columns{"id", "x", "y", "z", "r", "fixed", "displacement", "contacts"};
  if (s.has_forces) columns.insert(columns.end(), {"fx", "fy", "fz", "tx", "ty", "tz"});
  columns.insert(columns.end(), {"x0", "y0", "z0"});
  write_file_atomically(dir / "spheres.csv", [&](std::ostream& out) {
    CsvWriter csv(out, columns);
    for (std::size_t k = 0; k < n; ++k) {
      const Vec3& x = s.positions[k];
      const Vec3& x0 = s.initial_positions[k];
      csv << s.ids[k] << x.x() << x.y() << x.z() << s.radii[k] << (s.mobility[k] == Mobility::Fixed)
          << (x - x0).norm() << contacts[k];
      if (s.has_forces) {
        const Vec3& f = s.net_force[k];
        const Vec3& t = s.net_torque[k];
        csv << f.x() << f.y() << f.z() << t.x() << t.y() << t.z();
      }
      csv << x0.x() << x0.y() << x0.z();
      csv.end_row();
    }
  });

  write_file_atomically(dir / "contacts.csv", [&](std::ostream& out) {
    CsvWriter csv(out, {"i", "j", "id_i", "id_j", "overlap", "nx", "ny", "nz", "fn", "ftx", "fty", "ftz",
                        "mobilisation", "sliding", "with_fixed"});
    for (const auto& c : s.contacts) {
      const auto i = static_cast<std::size_t>(c.i), j = static_cast<std::size_t>(c.j);
      csv << c.i << c.j << s.ids[i] << s.ids[j] << c.overlap << c.normal.x() << c.normal.y() << c.normal.z()
          << c.normal_force << c.tangential_force.x() << c.tangential_force.y() << c.tangential_force.z()
          << c.mobilisation << c.sliding << c.with_fixed;
      csv.end_row();
    }
  });
}

void write_state_summary_fields(nlohmann::json& summary, const StaticState& s) {
  const Material& m = s.material;
  summary["route"] = s.route;
  summary["material"] = {{"name", m.name},
                         {"youngs_modulus", m.youngs_modulus},
                         {"poisson_ratio", m.poisson_ratio},
                         {"density", m.density},
                         {"friction", m.friction},
                         {"bead_diameter", m.bead_diameter}};
  summary["diameter_m"] = s.diameter;
  summary["gravity"] = {s.gravity.x(), s.gravity.y(), s.gravity.z()};
}

StaticState read_state(const std::filesystem::path& dir) {
  StaticState s;
  {
    const auto file = dir / "summary.json";
    const auto j = read_json(file);
    s.route = json_field<std::string>(j, file, "route");
    const auto m = json_field<nlohmann::json>(j, file, "material");
    const auto mfile = file.string() + " (material)";
    s.material.name = json_field<std::string>(m, mfile, "name");
    s.material.youngs_modulus = json_field<double>(m, mfile, "youngs_modulus");
    s.material.poisson_ratio = json_field<double>(m, mfile, "poisson_ratio");
    s.material.density = json_field<double>(m, mfile, "density");
    s.material.friction = json_field<double>(m, mfile, "friction");
    s.material.bead_diameter = json_field<double>(m, mfile, "bead_diameter");
    s.diameter = json_field<double>(j, file, "diameter_m");
    const auto g = json_field<std::vector<double>>(j, file, "gravity");
    if (g.size() != 3) throw InputError(file.string() + ": 'gravity' must have 3 components");
    s.gravity = Vec3(g[0], g[1], g[2]);
  }
  {
    CsvReader csv(dir / "spheres.csv");
    const auto id = csv.require("id"), r = csv.require("r"), fixed = csv.require("fixed");
    const auto x = require3(csv, "x", "y", "z"), x0 = require3(csv, "x0", "y0", "z0");
    s.has_forces = csv.find("fx").has_value();
    std::array<std::size_t, 3> f{}, t{};
    if (s.has_forces) {
      f = require3(csv, "fx", "fy", "fz");
      t = require3(csv, "tx", "ty", "tz");
    }
    while (csv.next()) {
      s.ids.push_back(csv.integer(id));
      s.positions.push_back(read_vec(csv, x));
      s.initial_positions.push_back(read_vec(csv, x0));
      s.radii.push_back(csv.number(r));
      s.mobility.push_back(csv.flag(fixed) ? Mobility::Fixed : Mobility::Mobile);
      if (s.has_forces) {
        s.net_force.push_back(read_vec(csv, f));
        s.net_torque.push_back(read_vec(csv, t));
      }
    }
  }
  {
    CsvReader csv(dir / "contacts.csv");
    const auto i = csv.require("i"), j = csv.require("j"), id_i = csv.require("id_i"), id_j = csv.require("id_j");
    const auto overlap = csv.require("overlap"), fn = csv.require("fn"), mob = csv.require("mobilisation");
    const auto sliding = csv.require("sliding"), with_fixed = csv.require("with_fixed");
    const auto nrm = require3(csv, "nx", "ny", "nz"), ft = require3(csv, "ftx", "fty", "ftz");
    const auto n = static_cast<std::int64_t>(s.size());
    while (csv.next()) {
      ContactRecord c;
      const std::int64_t ci = csv.integer(i), cj = csv.integer(j);
      if (ci < 0 || cj < 0 || ci >= n || cj >= n) {
        csv.fail("contact (" + std::to_string(ci) + ", " + std::to_string(cj) + ") outside the " +
                 std::to_string(n) + " spheres of spheres.csv");
      }
      if (csv.integer(id_i) != s.ids[static_cast<std::size_t>(ci)] ||
          csv.integer(id_j) != s.ids[static_cast<std::size_t>(cj)]) {
        csv.fail("id_i/id_j do not match the ids of rows i/j in spheres.csv");
      }
      c.i = static_cast<Index>(ci);
      c.j = static_cast<Index>(cj);
      c.overlap = csv.number(overlap);
      c.normal = read_vec(csv, nrm);
      c.normal_force = csv.number(fn);
      c.tangential_force = read_vec(csv, ft);
      c.mobilisation = csv.number(mob);
      c.sliding = csv.flag(sliding);
      c.with_fixed = csv.flag(with_fixed);
      s.contacts.push_back(c);
    }
  }
  return s;
}

}  // namespace packrelax
