#include "relax/run_dir.hpp"

#include "io/json_io.hpp"
#include "io/state_io.hpp"
#include "io/vtk.hpp"

namespace packrelax::relax {

void write_run_directory(const std::filesystem::path& dir, const StaticState& st, nlohmann::json summary) {
  std::filesystem::create_directories(dir);
  write_state(dir, st);
  // No container fit here: the quarter cut is about the middle of the packing's bounding box (the
  // analysis' spheres.vtp of `packrelax run` uses the fitted container axis instead).
  const Vec3 cut = default_cut_centre(st.positions);
  write_state_spheres_vtp(dir / "state.vtp", st, cut);
  write_state_contacts_vtp(dir / "contacts.vtp", st, cut);
  write_state_summary_fields(summary, st);
  write_json(dir / "summary.json", summary);
}

}  // namespace packrelax::relax
