#include "relax/run_dir.hpp"

#include <system_error>

#include "io/json_io.hpp"
#include "io/state_io.hpp"
#include "io/vtk.hpp"
#include "model/types.hpp"

namespace packrelax::relax {

void write_state_files(const std::filesystem::path& dir, const StaticState& st) {
  std::filesystem::create_directories(dir);
  write_state(dir, st);
  // No container fit here: the quarter cut is about the middle of the packing's bounding box (the
  // analysis' spheres.vtp of `packrelax run` uses the fitted container axis instead).
  const Vec3 cut = default_cut_centre(st.positions);
  write_state_spheres_vtp(dir / "state.vtp", st, cut);
  write_state_contacts_vtp(dir / "contacts.vtp", st, cut);
}

void write_summary(const std::filesystem::path& dir, const StaticState& st, nlohmann::json summary) {
  write_state_summary_fields(summary, st);
  write_json(dir / "summary.json", summary);
}

void write_run_directory(const std::filesystem::path& dir, const StaticState& st, nlohmann::json summary) {
  write_state_files(dir, st);
  write_summary(dir, st, std::move(summary));
}

const std::vector<std::string>& run_directory_files() {
  static const std::vector<std::string> names = {"summary.json", "spheres.csv",  "contacts.csv",  "state.vtp",
                                                 "contacts.vtp", "traces.csv",   "checkpoint.bin"};
  return names;
}

void remove_run_directory_files(const std::filesystem::path& dir, const std::string& keep) {
  namespace fs = std::filesystem;
  auto is_listed_temporary = [&](const std::string& name) {
    for (const auto& f : run_directory_files())
      if (f != keep && name.rfind("." + f + ".tmp.", 0) == 0) return true;
    return false;
  };
  std::error_code ec;
  for (const auto& f : run_directory_files())
    if (f != keep && fs::is_regular_file(dir / f, ec)) fs::remove(dir / f, ec);
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file(ec) && is_listed_temporary(e.path().filename().string())) fs::remove(e.path(), ec);
}

bool run_directory_complete(const std::filesystem::path& dir) {
  std::error_code ec;
  return std::filesystem::is_regular_file(dir / "summary.json", ec);
}

void require_complete_run_directory(const std::filesystem::path& dir) {
  if (!run_directory_complete(dir))
    throw InputError(dir.string() + ": the run directory is incomplete: it has no summary.json (the run did not "
                     "finish writing it, or this is not a run directory)");
}

}  // namespace packrelax::relax
