// Run-directory state: write_state / read_state round trip, and bad run directories.
#include "io/state_io.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "io/csv.hpp"
#include "io/json_io.hpp"
#include "io_test_util.hpp"

namespace packrelax {
namespace {

using io_test::expect_input_error;

StaticState sample_state(bool forces) {
  StaticState s;
  s.ids = {10, 20, 30};
  s.initial_positions = {Vec3(0, 0, 0), Vec3(1e-3, 0, 0), Vec3(0, 1e-3, 0)};
  s.positions = {Vec3(0, 0, -1e-6), Vec3(1e-3 + 1.0 / 3.0 * 1e-7, 0, 0), Vec3(0, 1e-3, 0)};
  s.radii = {5e-4, 5e-4, 5e-4};
  s.mobility = {Mobility::Mobile, Mobility::Mobile, Mobility::Fixed};
  ContactRecord a;
  a.i = 0;
  a.j = 1;
  a.overlap = 1.25e-7;
  a.normal = Vec3(-1, 0, 0);
  a.normal_force = 0.01;
  a.tangential_force = Vec3(0, 1e-3, -2e-4);
  a.mobilisation = 0.36;
  ContactRecord b = a;
  b.j = 2;
  b.normal = Vec3(0, -1, 0);
  b.sliding = true;
  b.with_fixed = true;
  b.mobilisation = 1.0;
  s.contacts = {a, b};
  if (forces) {
    s.net_force = {Vec3(1e-12, 0, -3e-13), Vec3(0, 0, 0), Vec3(0.1, 0.2, 0.3)};
    s.net_torque = {Vec3(0, 1e-15, 0), Vec3(0, 0, 0), Vec3(0, 0, 0)};
  }
  s.has_forces = forces;
  s.diameter = 1e-3;
  s.material = Material::preset("glass");
  s.material.friction = 0.5;  // an override survives the round trip
  s.gravity = Vec3(0, 0, -9.80665);
  s.route = forces ? "explicit" : "raw";
  return s;
}

void write_run(const std::filesystem::path& dir, const StaticState& s) {
  write_state(dir, s);
  nlohmann::json summary = {{"converged", true}, {"steps", 1234}};
  write_state_summary_fields(summary, s);
  write_json(dir / "summary.json", summary);
}

void expect_same(const StaticState& a, const StaticState& b) {
  EXPECT_EQ(a.ids, b.ids);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.initial_positions, b.initial_positions);
  EXPECT_EQ(a.radii, b.radii);
  EXPECT_EQ(a.mobility, b.mobility);
  EXPECT_EQ(a.has_forces, b.has_forces);
  EXPECT_EQ(a.net_force, b.net_force);
  EXPECT_EQ(a.net_torque, b.net_torque);
  ASSERT_EQ(a.contacts.size(), b.contacts.size());
  for (std::size_t k = 0; k < a.contacts.size(); ++k) {
    const auto &x = a.contacts[k], &y = b.contacts[k];
    EXPECT_EQ(x.i, y.i);
    EXPECT_EQ(x.j, y.j);
    EXPECT_EQ(x.overlap, y.overlap);
    EXPECT_EQ(x.normal, y.normal);
    EXPECT_EQ(x.normal_force, y.normal_force);
    EXPECT_EQ(x.tangential_force, y.tangential_force);
    EXPECT_EQ(x.mobilisation, y.mobilisation);
    EXPECT_EQ(x.sliding, y.sliding);
    EXPECT_EQ(x.with_fixed, y.with_fixed);
  }
  EXPECT_EQ(a.diameter, b.diameter);
  EXPECT_EQ(a.gravity, b.gravity);
  EXPECT_EQ(a.route, b.route);
  EXPECT_EQ(a.material.name, b.material.name);
  EXPECT_EQ(a.material.youngs_modulus, b.material.youngs_modulus);
  EXPECT_EQ(a.material.poisson_ratio, b.material.poisson_ratio);
  EXPECT_EQ(a.material.density, b.material.density);
  EXPECT_EQ(a.material.friction, b.material.friction);
  EXPECT_EQ(a.material.bead_diameter, b.material.bead_diameter);
}

TEST(StateIo, RoundTripWithForces) {
  const auto dir = testing::scratch_dir("state_forces") / "run";  // created by write_state
  const StaticState s = sample_state(true);
  write_run(dir, s);
  expect_same(s, read_state(dir));
  const auto summary = read_json(dir / "summary.json");
  EXPECT_EQ(summary["steps"], 1234);  // the driver's own keys are untouched
  EXPECT_EQ(summary["material"]["name"], "glass");
}

TEST(StateIo, RoundTripRawStateHasNoForceColumns) {
  const auto dir = testing::scratch_dir("state_raw");
  const StaticState s = sample_state(false);
  write_run(dir, s);
  CsvReader csv(dir / "spheres.csv");
  EXPECT_FALSE(csv.find("fx"));
  expect_same(s, read_state(dir));
}

TEST(StateIo, DerivedColumns) {
  const auto dir = testing::scratch_dir("state_derived");
  const StaticState s = sample_state(true);
  write_run(dir, s);
  CsvReader csv(dir / "spheres.csv");
  EXPECT_EQ(csv.columns(), (std::vector<std::string>{"id", "x", "y", "z", "r", "fixed", "displacement", "contacts",
                                                     "fx", "fy", "fz", "tx", "ty", "tz", "x0", "y0", "z0"}));
  std::vector<std::int64_t> contacts;
  std::vector<double> displacement;
  while (csv.next()) {
    contacts.push_back(csv.integer(csv.require("contacts")));
    displacement.push_back(csv.number(csv.require("displacement")));
  }
  EXPECT_EQ(contacts, (std::vector<std::int64_t>{2, 1, 1}));
  EXPECT_DOUBLE_EQ(displacement[0], 1e-6);
  EXPECT_EQ(displacement[2], 0.0);
  CsvReader c(dir / "contacts.csv");
  EXPECT_EQ(c.columns(), (std::vector<std::string>{"i", "j", "id_i", "id_j", "overlap", "nx", "ny", "nz", "fn", "ftx",
                                                   "fty", "ftz", "mobilisation", "sliding", "with_fixed"}));
  ASSERT_TRUE(c.next());
  EXPECT_EQ(c.integer(c.require("id_j")), 20);
}

TEST(StateIo, InconsistentStateIsACallerError) {
  StaticState s = sample_state(true);
  s.radii.pop_back();
  EXPECT_THROW(write_state(testing::scratch_dir("state_bad_sizes"), s), std::invalid_argument);
  s = sample_state(true);
  s.contacts[0].j = 7;
  EXPECT_THROW(write_state(testing::scratch_dir("state_bad_contact"), s), std::invalid_argument);
}

TEST(StateIo, BadRunDirectories) {
  const auto dir = testing::scratch_dir("state_errors");
  expect_input_error([&] { read_state(dir); }, {(dir / "summary.json").string(), "no such file"});
  write_run(dir, sample_state(true));

  auto replace_line = [&](const char* file, int line, const std::string& text) {
    std::ifstream in(dir / file);
    std::vector<std::string> lines;
    for (std::string l; std::getline(in, l);) lines.push_back(l);
    lines[static_cast<std::size_t>(line - 1)] = text;
    std::ofstream out(dir / file);
    for (const auto& l : lines) out << l << '\n';
  };
  replace_line("contacts.csv", 3, "0,5,10,30,1,0,1,0,1,0,0,0,0.5,0,1");
  expect_input_error([&] { read_state(dir); }, {(dir / "contacts.csv").string() + ":3:", "outside the 3 spheres"});
  replace_line("contacts.csv", 3, "0,2,10,20,1,0,1,0,1,0,0,0,0.5,0,1");
  expect_input_error([&] { read_state(dir); }, {(dir / "contacts.csv").string() + ":3:", "id_i/id_j do not match"});
  write_run(dir, sample_state(true));
  replace_line("spheres.csv", 2, "10,0,0,nan,0.0005,0,0,2,0,0,0,0,0,0,0,0,0");
  expect_input_error([&] { read_state(dir); }, {(dir / "spheres.csv").string() + ":2:", "column 'z'", "not finite"});

  write_run(dir, sample_state(true));
  auto summary = read_json(dir / "summary.json");
  summary.erase("diameter_m");
  write_json(dir / "summary.json", summary);
  expect_input_error([&] { read_state(dir); }, {"summary.json", "missing field 'diameter_m'"});
  summary["diameter_m"] = "one";
  write_json(dir / "summary.json", summary);
  expect_input_error([&] { read_state(dir); }, {"summary.json", "'diameter_m' has the wrong type"});
}

}  // namespace
}  // namespace packrelax
