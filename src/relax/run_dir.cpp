#include "relax/run_dir.hpp"

#include <array>

#include "io/json_io.hpp"
#include "io/state_io.hpp"
#include "io/vtk.hpp"

namespace packrelax::relax {

void write_run_directory(const std::filesystem::path& dir, const StaticState& st, nlohmann::json summary) {
  std::filesystem::create_directories(dir);
  write_state(dir, st);

  std::vector<double> disp(st.size());
  std::vector<std::int64_t> z(st.size(), 0);
  for (std::size_t i = 0; i < st.size(); ++i) disp[i] = (st.positions[i] - st.initial_positions[i]).norm();
  for (const ContactRecord& c : st.contacts) {
    ++z[static_cast<std::size_t>(c.i)];
    ++z[static_cast<std::size_t>(c.j)];
  }
  std::vector<VtkField> fields;
  fields.push_back({"displacement", disp});
  fields.push_back({"contacts", z});
  if (st.has_forces && st.net_force.size() == st.size()) {
    fields.push_back({"net_force", st.net_force});
    fields.push_back({"net_torque", st.net_torque});
  }
  write_points_vtp(dir / "state.vtp", st.positions, st.radii, st.mobility, fields);

  std::vector<std::array<Index, 2>> edges;
  std::vector<double> fn, ft, mob;
  std::vector<std::int64_t> sliding, with_fixed;
  for (const ContactRecord& c : st.contacts) {
    edges.push_back({c.i, c.j});
    fn.push_back(c.normal_force);
    ft.push_back(c.tangential_force.norm());
    mob.push_back(c.mobilisation);
    sliding.push_back(c.sliding ? 1 : 0);
    with_fixed.push_back(c.with_fixed ? 1 : 0);
  }
  write_lines_vtp(dir / "contacts.vtp", st.positions, edges,
                  {{"normal_force", fn}, {"tangential_force", ft}, {"mobilisation", mob},
                   {"sliding", sliding}, {"with_fixed", with_fixed}});

  write_state_summary_fields(summary, st);
  write_json(dir / "summary.json", summary);
}

}  // namespace packrelax::relax
